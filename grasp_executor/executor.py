"""Phase execution against a hand, ROS-free: palm moves, closing until contact, waypoints.

The robot is reached through a :class:`Robot` (the planner node adapts topics to it, tests
adapt the simulated hand). Palm moves are interpolated in straight lines. In a ``close``
phase each proximal joint advances in small steps (flexing, or opening for a finger whose
``senses`` entry is -1) until its finger has contact -- its effort exceeds
``contact_effort`` or it lags its command by ``stall_rad`` (motion stopped) -- and is then
held ``squeeze_rad`` (times the phase's ``force_weights``, which balance the closing forces)
past the angle where it stopped, like the Barrett's TorqueSwitch, its effort capped from
then on at the phase's ``squeeze_efforts`` (N m; the planner's share of each finger in
balancing the closing forces); the palm follows the
fingers as measured (or as commanded, where that is lower), not ahead of them; fingers that
reach their planned angle without contact fail the phase. After each later phase (lift,
hold) at least two fingers must still press on something: a proximal effort above
:data:`HOLD_EFFORT`, a distal effort above :data:`HOLD_DISTAL_EFFORT` (with
``distal_joints``) or a lag behind the squeeze command of :data:`HOLD_LAG_FRACTION` of the
squeeze. Fingers that closed onto their commands without effort hold nothing, and the phase
fails (the object slipped out or stayed on the table). Before closing, every finger must
have reached its preshape: one that has not is blocked, and the descend phase fails.

The finger units (:func:`execute_waypoints`) carry a lifted object by friction alone, so
after their ``lift`` and ``hold`` phases the vertical load on their z joints (the sum of the
z efforts, less what they read at the end of the first phase's moves, before any guarded
move, with the tips still in free space) must be at least
:data:`HELD_LOAD_N`: a dropped object leaves them carrying nothing, and the phase fails.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from grasp_executor import standing
from grasp_executor.capture import Phase
from grasp_executor.hands import FingerUnitsModel
from grasp_executor.tactile import PadReading, PoseEstimate, ShapeEstimate, slipping, travel

PROBE_MIN_TRAVEL_M = 0.01  # a back face within this of the units' far reach leaves no room
HOLD_EFFORT = 0.25  # N m (a tenth of the Barrett's): a finger pressing on the object
# N m (a tenth of the Barrett's distal limit): a finger whose distal link presses on the
# object. A contact whose force passes near the proximal axis loads only the distal joint (a
# lifted mesh held by two distal links read 0.14-0.16 N m there and 0.05 on its proximal
# joint); fingers closing on nothing read 0.01.
HOLD_DISTAL_EFFORT = 0.1
HOLD_LAG_FRACTION = 0.3  # of its squeeze a finger pressing on the object trails its command
# N: the least vertical load the finger units carry with an object in their grip (10 g; a
# held 0.1 kg prism reads 0.98 N, a dropped one 0.00 N).
HELD_LOAD_N = 0.1
# of its effort limit: the least push along a guarded move with which a stalled tip has
# touched. A tip against the prism's back face pushes with the whole limit (0.147 of 0.147 N);
# a free tip reads under 0.06 N while it moves and about 0 while it holds a late command.
GUARD_PUSH_FRACTION = 0.5
CARRIED_PHASES = ('lift', 'hold')  # finger-unit phases after which the object must be held
# Touch (Barrett, with a :class:`Touch`; see :func:`execute`).
MAX_CORRECTION_M = 0.04  # the largest correction from the plan (m, :func:`tactile.travel`)
MAX_CORRECTIONS = 8  # palm corrections in one execution
PROBE_TOLERANCE_M = 0.003  # a probe that shows less than this error squeezes as it stands
# A probe whose touches break the current correction's pose by at most this much (squared
# mm, tactile.ShapeEstimate.misfit) needs none: the touches are where the plan put them.
CONSISTENT_MM2 = 4.0
REGRASPS = 2  # a close that fails (a finger touched nothing) corrects and closes again
MISS_DEPTH_M = 0.02  # a finger that missed measures its surface at least this far beyond
OPENING_MARGIN_M = 0.003  # fingers open this much beyond what a correction moves them
# A fingertip that lands on the object in the descent (it is under the tip) measures the
# surface at least this far towards the finger along its line: the preshape's clearance
# and the tip's width.
LANDING_DEPTH_M = 0.02
LANDING_RISE_M = 0.015  # the palm rises this much before it moves over to the correction
LANDING_MARGIN_M = 0.003  # a tip this far below the object's top, or higher, is on the top
MAX_LANDINGS = 3
GUARDED_DESCENT_M = 0.03  # the last part of the descent, guarded, in steps of
GUARDED_STEP_M = 0.002  # (m per move period; palm corrections move at this pace too)
SLIP_SQUEEZE_RAD = 0.1  # a slipping finger is squeezed this much more, up to its limit
MAX_SLIP_SQUEEZES = 1  # per finger
SLIP_CHECKS = 3  # checks in a row (move steps of the lift and hold) that make a slip
BACK_OFF_RAD = 0.05  # the least a finger opens while the palm is corrected


class Robot(Protocol):
    def move(self, palm: tuple[float, float, float, float], joints: dict[str, float],
             efforts: dict[str, float] | None = None) -> None:
        """Command the palm (x, y, z, yaw[, tilt x, tilt y]; palm facing down, see
        :func:`grasp_executor.hands.palm_quaternion`) and joint targets; ``efforts`` caps
        the named joints' efforts (N m), the others (all, with None) at their maximum."""

    def joints(self) -> tuple[dict[str, float], dict[str, float]]:
        """Current joint positions and efforts by name."""

    def wait(self, seconds: float) -> None:
        """Let ``seconds`` pass (simulated or real); raises TimeoutError when the robot stops
        answering."""

    def play(self, names: list[str], positions: np.ndarray, times: np.ndarray,
             efforts: np.ndarray) -> None:
        """Start a joint trajectory (positions (P, J), times (P,) s, effort limits (P, J))."""


@dataclass(frozen=True)
class ExecutionSettings:
    move_step_m: float = 0.01
    move_period_s: float = 0.03
    close_step_rad: float = 0.02
    close_period_s: float = 0.02
    # N m: a finger whose effort passes this has touched. 0.8 let the first finger to touch
    # push a 30-40 g object aside before it counted; at 0.5, 149 of the 154 dev objects of
    # bench/population_bench.py were lifted against 146 (free motion reads 0.02-0.05).
    contact_effort: float = 0.5
    stall_rad: float = 0.3
    # rad past the stall (times the force weight). The effort caps set the force; the squeeze
    # bounds how far a finger runs on when the object gives way in the lift: at 0.35 the
    # fingers of 2-3 cm pinches curled past the object as the table's support went (dev
    # seed 20, mesh and convex: 50/60 lifted; at 0.15, 58/60).
    squeeze_rad: float = 0.15
    settle_s: float = 0.3
    preshape_tolerance_rad: float = 0.1  # a finger farther from its preshape is blocked


@dataclass
class Touch:
    """Tactile fingertips for :func:`execute` (:mod:`grasp_executor.tactile`).

    ``read()`` gives the newest readings by pad name, or None when there are none fresh (the
    executor then senses by the joint efforts alone); ``pads`` names each proximal joint's
    pad; ``reach(angle)`` is a fingertip centre's reach along its closing line at a proximal
    angle (m); ``limits`` the proximal joints' range (rad); ``report(kind, text)`` is told
    every correction (kind: ``landing``, ``touch``, ``regrasp``, ``slip``).
    """

    read: Callable[[], dict[str, PadReading] | None]
    pads: dict[str, str]
    reach: Callable[[float], float]
    limits: tuple[float, float]
    mu: float = 0.5
    report: Callable[[str, str], None] = lambda kind, text: None
    # The fingertip centres ((3, 3): one world point per proximal joint, in their order) for
    # a palm pose and joint positions by name; with it and the object's outline in the plan,
    # touch is matched to the outline (:class:`grasp_executor.tactile.ShapeEstimate`).
    tips: Callable[[tuple, dict[str, float]], np.ndarray] | None = None
    radius: float = 0.0  # a fingertip's half width (m)

    def pad(self, readings: dict[str, PadReading] | None, joint: str) -> PadReading | None:
        return None if readings is None else readings.get(self.pads.get(joint, ''))

    def touching(self, joints) -> list[str]:
        """The joints among ``joints`` whose pads touch now."""
        readings = self.read()
        return [name for name in joints
                if (pad := self.pad(readings, name)) is not None and pad.touching]


def corrected(palm: tuple, correction: np.ndarray) -> tuple:
    """A palm target (x, y, z, yaw[, tilt x, tilt y]) moved by a correction (tx, ty,
    theta): turned by theta about its own vertical axis and shifted by (tx, ty). A tilt (a
    world-horizontal rotation vector) turns with it, so the tilted hand turns as one body."""
    moved = (palm[0] + correction[0], palm[1] + correction[1], palm[2],
             palm[3] + correction[2])
    if len(palm) < 6:
        return (*moved, *palm[4:])
    c, s = np.cos(correction[2]), np.sin(correction[2])
    return (*moved, c * palm[4] - s * palm[5], s * palm[4] + c * palm[5], *palm[6:])


def _describe(correction: np.ndarray) -> str:
    return (f'({correction[0] * 1e3:+.1f}, {correction[1] * 1e3:+.1f}) mm, '
            f'{correction[2]:+.3f} rad')


def execute_waypoints(robot: Robot, hand: FingerUnitsModel, phases: list[Phase],
                      settle_s: float = 0.3,
                      on_phase: Callable[[Phase], None] | None = None) -> tuple[bool, str, str]:
    """Run fingertip-waypoint phases (:mod:`grasp_executor.standing`) on the finger units;
    returns (success, phase reached, message). A phase with a ``touch`` plays up to its
    next-to-last waypoint, makes the guarded moves, and goes to its last waypoint shifted by
    where the tips touched; so are all later phases."""
    offsets = np.zeros((2, 3))
    empty = None  # the z joints' reading with nothing in the grip
    for planned in phases:
        phase = standing.shifted(planned, offsets)
        if on_phase is not None:
            on_phase(phase)
        touch = phase.targets.get('touch')
        try:
            names, positions, times, efforts = standing.joint_trajectory(hand, phase)
        except ValueError as error:
            return False, phase.name, str(error)
        played = slice(None, -1) if touch else slice(None)
        robot.play(names, positions[played], times[played], efforts[played])
        robot.wait(float(times[played][-1]) + settle_s)
        if empty is None:
            empty = vertical_load(robot, hand)
        if touch:
            found = _touch(robot, hand, phase)
            if found is None:
                return False, phase.name, (f"a fingertip touched nothing within "
                                           f"{touch['max_m'] * 1e3:.0f} mm of where the outline "
                                           'puts its face')
            offsets = offsets + found
            final = np.array(phase.targets['waypoints'][-1][1:], float) + found
            _command(robot, hand, phase, final, phase.targets['effort_n'], times[-1] - times[-2])
            robot.wait(float(times[-1] - times[-2]) + settle_s)
        if phase.name in CARRIED_PHASES:
            carried = vertical_load(robot, hand) - empty
            if carried < HELD_LOAD_N:
                return False, phase.name, (f'the object is no longer held: the fingers carry '
                                           f'{carried:.2f} N, under {HELD_LOAD_N} N')
    return True, phases[-1].name, 'done'


def vertical_load(robot: Robot, hand: FingerUnitsModel) -> float:
    """The sum of the finger units' z-joint efforts (N, up positive)."""
    _, efforts = robot.joints()
    return float(sum(efforts.get(unit[1], 0.0) for unit in hand.joints))


def _touch(robot: Robot, hand: FingerUnitsModel, phase: Phase) -> np.ndarray | None:
    """The guarded moves of a phase's ``touch`` from its next-to-last waypoint; returns the
    offsets (2, 3) of the faces from where the plan put them (m), or None when a moving tip
    touched nothing."""
    touch = phase.targets['touch']
    start = np.array(phase.targets['waypoints'][-2][1:], float)
    directions = np.array(touch['directions'], float)
    active = tuple(bool(np.linalg.norm(d) > 0.0) for d in directions)
    found = _guarded(robot, hand, phase, start, directions, active, touch['max_m'],
                     touch['effort_n'])
    if any(a and f is None for a, f in zip(active, found, strict=True)):
        return None
    return np.array([(found[k] - touch['planned_m'][k]) * directions[k] if active[k]
                     else np.zeros(3) for k in range(2)])


def _command(robot, hand, phase, tips, effort_n, duration_s: float = 0.0) -> None:
    """Both tips (2, 3) to ``tips`` in ``duration_s`` with effort limits (F1, F2)."""
    efforts = np.repeat(np.minimum(effort_n, hand.max_effort)[
        standing.finger_of_unit(hand, phase)], 3)
    robot.play(list(hand.joint_names), standing.tips_to_joints(hand, phase, tips)[None, :],
               np.array([duration_s]), efforts[None, :])


def _guarded(robot: Robot, hand: FingerUnitsModel, phase: Phase, start: np.ndarray,
             directions: np.ndarray, active: tuple[bool, bool], max_m: float,
             effort_n: tuple[float, float], step_m: float = 0.00015, period_s: float = 0.02,
             window: int = 6, min_m: float = 0.0) -> list[float | None]:
    """Guarded moves of the ``active`` tips (F1, F2) from ``start`` (2, 3) along
    ``directions`` (2, 3), at ``step_m`` per ``period_s``, with effort limits ``effort_n``: a
    tip has touched when over the last ``window`` steps it advanced less than a third of its
    commands, it trails its command by more than ``window`` steps, and its motors push along
    the move with at least :data:`GUARD_PUSH_FRACTION` of the limit (it stalled against
    something; commands or reports that arrive late and in bunches make a free tip trail
    and stand still, but it then holds its last command with almost no force). Returns each
    tip's travel where it touched (None: inactive or nothing within ``max_m``; stalls before
    ``min_m`` do not count); the tips stay there."""
    travel = np.zeros(2)
    found: list[float | None] = [None, None]
    moving = list(active)
    names = list(hand.joint_names)
    history: list[np.ndarray] = []
    while any(moving):
        for k in range(2):
            if moving[k]:
                travel[k] += step_m
                moving[k] = travel[k] <= max_m
        command = start + travel[:, None] * directions
        _command(robot, hand, phase, command, effort_n)
        robot.wait(period_s)
        positions, efforts = robot.joints()
        tips = standing.joints_to_tips(hand, phase, np.array([positions[n] for n in names]))
        history.append(((tips - start) * directions).sum(axis=1))
        if len(history) <= 2 * window:
            continue
        progress = history[-1] - history[-1 - window]
        push = (standing.joints_to_forces(hand, phase, np.array(
            [efforts.get(n, 0.0) for n in names])) * directions).sum(axis=1)
        for k in range(2):
            if moving[k] and progress[k] < window * step_m / 3 and travel[k] >= min_m:
                if travel[k] - history[-1][k] < window * step_m:
                    continue  # the tip keeps up with its commands: only a delay
                if push[k] < GUARD_PUSH_FRACTION * min(effort_n[k], hand.max_effort):
                    continue  # nothing resists: its commands are late
                found[k] = float(history[-1][k])
                travel[k], moving[k] = found[k], False  # hold where it touched
    return found


def _settle(robot: Robot, hand: FingerUnitsModel, phase: Phase, tips: np.ndarray,
            tolerance_m: float = 0.0005, timeout_s: float = 3.0, period_s: float = 0.05) -> None:
    """Wait (robot time) until both tips are within ``tolerance_m`` of ``tips`` (2, 3)."""
    names = list(hand.joint_names)
    for _ in range(int(timeout_s / period_s)):
        positions, _ = robot.joints()
        now = standing.joints_to_tips(hand, phase, np.array([positions[n] for n in names]))
        if np.abs(now - tips).max() < tolerance_m:
            return
        robot.wait(period_s)
    raise ValueError(f'the finger units did not reach their start within {timeout_s:.0f} s')


def probe_back_face(robot: Robot, hand: FingerUnitsModel, point_xz: np.ndarray,
                    front_y: float, effort_n: float, period_s: float = 0.02) -> float:
    """World y of a standing object's back face: the finger unit on the left comes from
    behind (its farthest reach in y) at ``point_xz`` (inside the silhouette) and advances
    along -y, guarded, at most to ``front_y``. Raises ValueError when it touches nothing.
    Both tips end back at their homes."""
    probe = Phase('probe', {'f1_side': 'left', 'waypoints': []})
    homes = np.array(hand.homes)
    left = int(np.argmin(homes[:, 0]))
    far_y = homes[left, 1] + hand.limits[2][1] - 0.001
    start = homes[[left, 1 - left]].copy()
    start[0] = [point_xz[0], far_y, point_xz[1]]
    names = list(hand.joint_names)
    robot.play(names, np.array([standing.tips_to_joints(hand, probe, start)]), np.array([1.5]),
               None)
    robot.wait(1.5)
    _settle(robot, hand, probe, start)
    found = _guarded(robot, hand, probe, start, np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 0.0]]),
                     (True, False), far_y - front_y, (effort_n, effort_n),
                     min_m=PROBE_MIN_TRAVEL_M)[0]
    robot.play(names, np.array([standing.tips_to_joints(hand, probe, start),
                                np.zeros(len(names))]), np.array([0.5, 1.5]), None)
    robot.wait(1.5 + 0.2)
    if found is None:
        raise ValueError(f'the probe from behind touched no back face before y = {front_y:.3f}')
    return float(far_y - found - hand.tip_radius)


def execute(robot: Robot, phases: list[Phase], proximal_joints: tuple[str, ...],
            settings: ExecutionSettings = ExecutionSettings(),
            palm_height: Callable[[dict[str, float], float], float] | None = None,
            on_phase: Callable[[Phase], None] | None = None,
            distal_joints: tuple[str, ...] = (), touch: Touch | None = None
            ) -> tuple[bool, str, str]:
    """Run the phases; returns (success, phase reached, message).

    ``distal_joints`` (one per proximal joint, in order) lets the hold checks count a finger
    whose distal joint carries the load as pressing.

    ``palm_height(angles, tip_height)`` gives the palm height (m) that puts the fingertips at
    ``tip_height`` for proximal angles; with it, the palm follows the closing fingers so the
    tips stay at the close phase's ``tip_height_m``, and the later phases keep the palm height
    reached.

    With ``touch`` and the close phase's ``touch`` geometry (its planned contacts, lines,
    contact and preshape angles, :func:`grasp_executor.direct.capture_phases`) execution
    corrects the object's position error as it goes, from an estimate of the object's shift
    and turn: matched to the object's outline (:class:`grasp_executor.tactile.ShapeEstimate`)
    where the geometry carries it and ``touch`` the fingertips' kinematics, else along the
    closing lines (:class:`grasp_executor.tactile.PoseEstimate`). The last
    :data:`GUARDED_DESCENT_M` of the descent is guarded, and a fingertip that touches the
    object stops it, the palm rising and moving to the correction before it descends again;
    the close first probes (the fingers stop at their first touch; a pose off the plan
    opens them, moves the palm and probes again, :func:`_close_by_touch`), and a close in
    which a finger touches nothing re-grasps (at most :data:`REGRASPS` times in all) from
    what the pads felt; in the lift and hold a slipping contact
    (:func:`grasp_executor.tactile.slipping`,
    :data:`SLIP_CHECKS` checks in a row) is squeezed :data:`SLIP_SQUEEZE_RAD` harder. Every
    later palm target carries the correction, and each correction is reported.
    """
    palm = None
    shift = 0.0  # how far the close phase moved the palm from its planned height
    joints: dict[str, float] = {}
    squeezes: dict[str, float] = {}  # signed squeeze of each finger once closed (rad)
    efforts: dict[str, float] = {}  # the squeezing fingers' effort caps once closed (N m)
    geometry = next((p.targets.get('touch') for p in phases if p.name == 'close'), None)
    sensing = None if touch is None or not geometry else _Sensing(touch, geometry)
    for phase in phases:
        if on_phase is not None:
            on_phase(phase)
        correction = np.zeros(3) if sensing is None else sensing.correction
        target = corrected(tuple(phase.targets['palm']), correction)
        if phase.name == 'close':
            weights = phase.conditions.get('force_weights', {})
            senses = phase.conditions.get('senses', {})
            height = phase.conditions.get('tip_height_m')
            follow = None if palm_height is None or height is None else (
                lambda command, height=height: palm_height(command, height))
            caps = phase.conditions.get('squeeze_efforts', {})
            closing = _close if sensing is None else _close_by_touch
            ok, message, joints, target = closing(robot, target, joints,
                                                  phase.targets['joints'], proximal_joints,
                                                  weights, senses, settings, follow, sensing,
                                                  caps=caps)
            if not ok:
                return False, phase.name, message
            efforts = dict(caps)
            if sensing is not None:
                sensing.efforts = efforts
            shift = target[2] - phase.targets['palm'][2]
            squeezes = {name: senses.get(name, 1) * settings.squeeze_rad * weights.get(name, 1.0)
                        for name in proximal_joints}
            if sensing is not None:
                robot.wait(settings.settle_s)
                sensing.hold(senses)
        else:
            joints = {**joints, **{k: v for k, v in phase.targets['joints'].items()
                                   if phase.name in ('approach', 'descend')
                                   or k not in proximal_joints}}
            if palm is not None and phase.name not in ('approach', 'descend'):
                target = (*target[:2], target[2] + shift, *target[3:])
            if phase.name == 'descend' and sensing is not None:
                target = sensing.descend(robot, palm, target, joints, settings)
            else:
                watch = None if sensing is None or not squeezes else sensing.watch_slip
                joints = _move(robot, palm, target, joints, settings, watch, efforts)
        palm = target
        robot.wait(settings.settle_s)
        if phase.name == 'descend':
            blocked = _off_target(robot, {name: joints[name] for name in proximal_joints
                                          if name in joints}, settings.preshape_tolerance_rad)
            if blocked:
                return False, phase.name, (f"{', '.join(blocked)} did not reach the preshape "
                                           'before closing: blocked')
        if squeezes and phase.name != 'close':
            free = _not_pressing(robot, joints, squeezes,
                                 dict(zip(proximal_joints, distal_joints, strict=False)))
            if len(free) > 1:
                return False, phase.name, (f"{', '.join(free)} closed onto their squeeze "
                                           'targets without effort: the object is no longer '
                                           'held')
    return True, phases[-1].name, 'done'


class _Sensing:
    """The state of one execution's tactile corrections (see :func:`execute`)."""

    def __init__(self, touch: Touch, geometry: dict) -> None:
        self.touch = touch
        self.angles = dict(geometry['angles'])
        self.preshape = dict(geometry.get('preshape', {}))
        self.estimate = PoseEstimate(
            np.array(geometry['centre'], float),
            {k: np.array(v, float) for k, v in geometry['directions'].items()},
            {k: np.array(v, float) for k, v in geometry['contacts'].items()})
        rings = geometry.get('rings')
        self.shape = None if not rings or touch.tips is None else ShapeEstimate(
            self.estimate.centre, [np.array(ring, float) for ring in rings])
        self.top = float(geometry.get('top_m', np.inf))  # the object's top face (world z, m)
        self.correction = np.zeros(3)
        self.corrections = 0
        self.held: dict[str, PadReading] = {}  # contacts at the end of the close
        self.squeezed: dict[str, int] = {}
        self.slips: dict[str, int] = {}  # checks in a row each held finger slipped
        self.efforts: dict[str, float] = {}  # the squeeze's effort caps (execute's, shared)

    def update(self, kind: str, fingers: list[str], least: float = 0.001) -> bool:
        """Solve the estimate after new measurements of ``fingers``; adopt it (clipped to
        :data:`MAX_CORRECTION_M`) when it moves the hand by ``least`` (m) or more. Returns
        whether it did."""
        new = self.estimate.solve() if self.shape is None else self.shape.solve()
        size = travel(new)
        if size > MAX_CORRECTION_M:
            new = new * (MAX_CORRECTION_M / size)
        if travel(new - self.correction) < least or self.corrections >= MAX_CORRECTIONS:
            return False
        self.correction = new
        self.corrections += 1
        what = {'landing': 'landed on the object', 'regrasp': 'missed or touched early'
                }.get(kind, 'touched away from the plan')  # 'touch': the probe's
        self.touch.report(kind, f"{', '.join(fingers)} {what}: palm corrected by "
                          f'{_describe(new)}')
        return True

    def descend(self, robot: Robot, start, target, joints, settings) -> tuple:
        """The descent, stopped where a fingertip lands on something; a landing of some of
        the fingers (the object under their tips) corrects the palm away from them, which
        rises :data:`LANDING_RISE_M`, moves over and descends again (at most
        :data:`MAX_LANDINGS` times). Returns the palm target reached."""
        fingers = list(self.angles)
        fine = replace(settings, move_step_m=GUARDED_STEP_M)
        for _ in range(MAX_LANDINGS + 1):
            goal = corrected(target, self.correction)
            if start is not None and start[2] > goal[2] + GUARDED_DESCENT_M:
                above = (*goal[:2], goal[2] + GUARDED_DESCENT_M, *goal[3:])
                _move(robot, start, above, joints, settings)
                start = above
            landed, reached = _guarded_move(robot, start, goal, joints, fine,
                                            lambda: self.touch.touching(fingers))
            if not landed or len(landed) == len(fingers):
                return reached  # down, or on something under every tip: close from here
            self.note_landing(landed, reached, robot.joints()[0])
            if not self.update('landing', landed):
                return reached
            up = (*reached[:2], reached[2] + LANDING_RISE_M, *reached[3:])
            _move(robot, reached, up, joints, fine)
            over = corrected(target, self.correction)
            start = (*over[:2], up[2], *over[3:])
            _move(robot, up, start, joints, fine)
        return start

    def consistent(self) -> bool:
        """Whether the touches matched to the outline break the pose of the current
        correction by at most :data:`CONSISTENT_MM2`: they are where the plan put them."""
        return self.shape.misfit(self.correction[None])[0] <= CONSISTENT_MM2

    def note_landing(self, landed: list[str], palm: tuple, positions: dict[str, float]
                     ) -> None:
        """The estimate told that the pads of the fingers ``landed`` touched in the descent,
        the others not, with the palm at ``palm`` and the joints at ``positions``. Matched
        to the outline: a tip whose bottom is within :data:`LANDING_MARGIN_M` of the
        object's top or above it has come down on the top (the top reaches under the tip's
        centre: a rounded tip on less of it slides off the edge); a lower one touches the
        side or the top's edge (the outline a tip's radius from its centre, less where the
        centre is above the top)."""
        if self.shape is None:
            for name in landed:
                self.estimate.measure(name, -LANDING_DEPTH_M, self.correction)
            return
        radius = self.touch.radius
        tips = self.tips(palm, positions)
        for name in self.angles:
            centre = tips[name]
            if name not in landed:
                self.shape.clear.append((centre[None, :2], radius))
            elif centre[2] - radius >= self.top - LANDING_MARGIN_M:
                self.shape.landed.append(centre[None, :2])
            else:  # the sphere meets the side, or the top's edge below its centre
                above = max(centre[2] - self.top, 0.0)
                self.shape.touched.append((centre[None, :2],
                                           math.sqrt(max(radius ** 2 - above ** 2, 0.0))))

    def note_close(self, trace: list, touches: dict[str, float], planned: dict[str, float]
                   ) -> None:
        """The estimate told what one close felt: ``trace`` holds each step's palm command,
        joint positions and the fingers stopped by effort before it (:func:`_close`);
        ``touches`` the angle at which each pad first touched, ``planned`` each finger's
        limit. A fingertip is a sphere round its centre where it meets the object's side:
        one below the object's top that had not touched kept a tip radius from the outline,
        and its first touch puts the outline a tip radius from its centre.

        (The fingertips of a closing Barrett finger rise as it passes its contact angle: one
        that closes on nothing may have passed over the object, so a tip above the top tells
        nothing.)"""
        if self.shape is None:
            before = self.correction
            for name, delta in self.deltas(touches).items():
                self.estimate.measure(name, delta, before)
            for name in self.angles:
                if name not in touches:  # its surface lies beyond its closing limit
                    beyond = self.touch.reach(planned[name]) - self.touch.reach(
                        self.angles[name])
                    self.estimate.measure(name, min(beyond, MISS_DEPTH_M), before)
            return
        clear: list[np.ndarray] = []
        first: set[str] = set()
        radius = self.touch.radius
        for step, (palm, positions, stopped) in enumerate(trace):
            done = first | stopped
            waiting = [name for name in self.angles if name not in done]
            tips = self.tips(palm, positions) if waiting else {}
            for name in waiting:
                centre = tips[name]
                if name in touches and positions[name] == touches[name]:
                    first.add(name)
                    if step > 0:  # touching from the start: told by the descent
                        self.shape.touched.append((centre[None, :2], radius))
                elif centre[2] <= self.top:
                    clear.append(centre[:2])
        if clear:
            self.shape.clear.append((np.array(clear), radius))

    def tips(self, palm: tuple, positions: dict[str, float]) -> dict[str, np.ndarray]:
        """Each finger's fingertip centre (3,; world) by proximal joint, the palm at ``palm``
        and the joints at ``positions``."""
        return dict(zip(self.touch.pads, np.asarray(self.touch.tips(palm, positions), float),
                        strict=True))

    def openings(self, positions: dict[str, float], before: np.ndarray) -> dict[str, float]:
        """How far (rad) each finger opens so that the correction from ``before`` to the
        current one does not drive it into the object: by as much as the correction moves
        its fingertip towards the object along its closing line (the shift and the turn
        about the centre at its contact; a finger the estimate does not know, by the whole
        shift and the largest turn's sweep) plus :data:`OPENING_MARGIN_M`, at least
        :data:`BACK_OFF_RAD`."""
        change = self.correction - before
        shift = float(np.hypot(change[0], change[1]))
        c, s = np.cos(before[2]), np.sin(before[2])
        turned = np.array([[c, -s], [s, c]])  # the hand's directions as corrected before
        approach, sweeps = {}, []
        for name, point in self.estimate.contacts.items():
            lever = turned @ (point - self.estimate.centre)
            sweeps.append(float(np.linalg.norm(lever)) * abs(change[2]))
            motion = change[:2] + change[2] * np.array([-lever[1], lever[0]])
            approach[name] = max(float((turned @ self.estimate.directions[name]) @ motion),
                                 0.0)
        widest = shift + max(sweeps, default=0.0)
        openings = {}
        for name, angle in positions.items():
            moved = approach.get(name, widest)
            rate = (self.touch.reach(angle + 0.01) - self.touch.reach(angle - 0.01)) / 0.02
            openings[name] = max(BACK_OFF_RAD, (moved + OPENING_MARGIN_M) / max(rate, 0.02))
        return openings

    def deltas(self, touched: dict[str, float]) -> dict[str, float]:
        """Each touched finger's reach beyond its planned one (m; negative: early) from the
        proximal angles where it touched."""
        return {name: self.touch.reach(angle) - self.touch.reach(self.angles[name])
                for name, angle in touched.items() if name in self.angles}

    def hold(self, senses: dict[str, int]) -> None:
        """Keep the contacts of the flexing fingers as closed: slip is judged against them."""
        readings = self.touch.read()
        self.held = {name: pad for name in self.angles if senses.get(name, 1) > 0
                     and (pad := self.touch.pad(readings, name)) is not None and pad.touching}

    def watch_slip(self, joints: dict[str, float]) -> dict[str, float]:
        """The joint commands with every slipping held finger squeezed more, its effort cap
        lifted (reported)."""
        readings = self.touch.read()
        for name, held in list(self.held.items()):
            now = self.touch.pad(readings, name)
            if now is None or not slipping(held, now, self.touch.mu):
                self.slips[name] = 0
                continue
            self.slips[name] = self.slips.get(name, 0) + 1
            if self.slips[name] < SLIP_CHECKS:
                continue  # a slip must last SLIP_CHECKS checks in a row
            count = self.squeezed.get(name, 0)
            if count >= MAX_SLIP_SQUEEZES or name not in joints:
                continue
            raised = min(joints[name] + SLIP_SQUEEZE_RAD, self.touch.limits[1])
            self.squeezed[name] = count + 1
            self.held[name] = now
            self.efforts.pop(name, None)
            if raised > joints[name]:
                joints = {**joints, name: raised}
                self.touch.report('slip', f'{name} slipped: squeezed to {raised:.2f} rad, '
                                           'at full effort')
        return joints


def _off_target(robot: Robot, commands: dict[str, float], tolerance: float) -> list[str]:
    """Joints (names) farther than ``tolerance`` (rad) from their commands."""
    positions, _ = robot.joints()
    return [name for name, command in commands.items()
            if abs(positions[name] - command) > tolerance]


def _not_pressing(robot: Robot, commands: dict[str, float], squeezes: dict[str, float],
                  distal: dict[str, str]) -> list[str]:
    """Fingers (names) with an effort below :data:`HOLD_EFFORT`, a ``distal`` joint's effort
    below :data:`HOLD_DISTAL_EFFORT`, that trail their commands by less than
    :data:`HOLD_LAG_FRACTION` of their signed ``squeezes``: nothing stops them."""
    positions, efforts = robot.joints()
    return [name for name, squeeze in squeezes.items()
            if abs(efforts[name]) < HOLD_EFFORT
            and (name not in distal or abs(efforts.get(distal[name], 0.0)) < HOLD_DISTAL_EFFORT)
            and (commands[name] - positions[name]) * np.sign(squeeze)
            < HOLD_LAG_FRACTION * abs(squeeze)]


def _path(start, target, settings):
    """Palm targets in a straight line from ``start`` to ``target`` (the last one), a step
    of at most the settings' ``move_step_m`` apart."""
    begin, end = np.array(start, float), np.array(target, float)
    steps = max(1, int(np.ceil(np.linalg.norm(end[:3] - begin[:3]) / settings.move_step_m)))
    return [tuple(begin + (end - begin) * k / steps) for k in range(1, steps + 1)]


def _move(robot, start, target, joints, settings, watch=None, efforts=None
          ) -> dict[str, float]:
    """The palm in a straight line from ``start`` to ``target`` at the settings' pace with
    the joints at ``joints`` and their effort caps ``efforts`` (:meth:`Robot.move`; read at
    every step); ``watch(joints)``, asked after every step, may change the joint commands.
    Returns the joint commands at the end."""
    if start is None:
        robot.move(target, joints, efforts or None)
        return joints
    for here in _path(start, target, settings):
        robot.move(here, joints, efforts or None)
        robot.wait(settings.move_period_s)
        if watch is not None:
            joints = watch(joints)
    return joints


def _guarded_move(robot, start, target, joints, settings, stop
                  ) -> tuple[list[str], tuple]:
    """:func:`_move` that ends at the first step after which ``stop()`` names something;
    returns what it named (empty: the move ended) and the palm target reached."""
    if start is None:
        robot.move(target, joints)
        return [], tuple(target)
    for here in _path(start, target, settings):
        robot.move(here, joints)
        robot.wait(settings.move_period_s)
        named = stop()
        if named:
            return named, here
    return [], tuple(target)


def _close(robot, palm, joints, planned, proximal, weights, senses, settings, follow,
           sensing=None, touches=None, caps=None, trace=None, probe=False):
    """The close phase by the joint efforts (module docstring), each finger's effort capped
    at its ``caps`` entry (N m) once it has contact; with ``sensing``, the proximal angle at
    which each finger's pad first touched goes into ``touches``, and each step's palm
    command, joint positions and the fingers with contact before it into ``trace``. A
    ``probe`` stops each finger where its pad first touches (or its effort shows contact),
    without a squeeze, or at its limit, and succeeds once every finger has stopped."""
    command = {name: joints.get(name, 0.0) for name in proximal}
    contact = {name: False for name in proximal}
    capped: dict[str, float] = {}  # effort caps of the fingers with contact

    def palm_at(angles):
        return palm if follow is None else (*palm[:2], follow(angles), *palm[3:])

    positions, _ = robot.joints()
    while not all(contact.values()):
        for name in proximal:
            if not contact[name]:
                step = senses.get(name, 1) * settings.close_step_rad
                command[name] = _toward(command[name] + step, planned[name], senses.get(name, 1))
        # The palm follows the lower of each finger's command and measured angle (its tip
        # the lower): following the commands alone, which lead the lagging fingers, lowered
        # the palm ahead of them and drove the tips of thin objects' grasps into the table.
        lagging = {name: min(command[name], positions.get(name, command[name]))
                   for name in proximal}
        commanded = palm_at(lagging)
        robot.move(commanded, {**joints, **command}, capped or None)
        robot.wait(settings.close_period_s)
        positions, efforts = robot.joints()
        readings = None if sensing is None else sensing.touch.read()
        if trace is not None:
            trace.append((commanded, positions, frozenset(n for n, c in contact.items() if c)))
        for name in proximal:
            if contact[name]:
                continue
            sense = senses.get(name, 1)
            pad = None if readings is None else sensing.touch.pad(readings, name)
            if pad is not None and pad.touching and touches is not None:
                touches.setdefault(name, positions[name])
            if probe:
                if name in (touches or {}) or command[name] == planned[name] or \
                        abs(efforts[name]) > settings.contact_effort:
                    contact[name] = True
                    command[name] = positions[name]
                continue
            if abs(efforts[name]) > settings.contact_effort or \
                    sense * (command[name] - positions[name]) > settings.stall_rad:
                contact[name] = True
                command[name] = positions[name] + sense * settings.squeeze_rad * weights.get(
                    name, 1.0)
                if caps and name in caps:
                    capped[name] = caps[name]
            elif command[name] == planned[name]:
                return False, f'{name} reached {planned[name]:.2f} rad without contact', \
                    joints, palm
    reached = palm_at({name: positions[name] for name in proximal})
    robot.move(reached, {**joints, **command}, capped or None)
    return True, 'contact', {**joints, **command}, reached


def _close_by_touch(robot, palm, joints, planned, proximal, weights, senses, settings,
                    follow, sensing: _Sensing, caps=None):
    """The close phase with tactile pads.

    Matched to the outline (:class:`grasp_executor.tactile.ShapeEstimate`): the fingers
    first close until their pads touch, each stopping there without pushing, or to their
    limit (a probe, :func:`_close` with ``probe``); what they felt and swept gives the
    object's pose, and a correction of :data:`PROBE_TOLERANCE_M` or more opens the fingers
    (:meth:`_Sensing.openings`, from at least their preshape), moves the palm and probes
    again (at most :data:`REGRASPS` times). The close of the effort rule then squeezes from
    where the fingers stand.

    Every close (without the outline, the only kind): :func:`_close`, which notes where
    each pad first touched; when a finger reaches its limit without contact, the estimate
    takes those touches and the miss, and the hand re-grasps the same way (at most
    :data:`REGRASPS` times in all). (Correcting the line estimate of
    :class:`grasp_executor.tactile.PoseEstimate` from the first touches before the squeeze
    lifted fewer of the development objects: docs/design.md.)"""
    start = corrected(palm, -sensing.correction)  # the planned palm

    def palm_at(angles):
        base = corrected(start, sensing.correction)
        return base if follow is None else (*base[:2], follow(angles), *base[3:])

    def recentre(closed, reached, before):
        positions, _ = robot.joints()
        command.update({name: closed[name] for name in proximal})
        _recentre(robot, reached, palm_at, positions, command, joints, senses,
                  sensing.openings(positions, before), settings, sensing.preshape)

    command = {name: joints.get(name, 0.0) for name in proximal}
    attempt = 0
    while True:
        if sensing.shape is not None:
            touches: dict[str, float] = {}
            trace: list = []
            _, _, closed, reached = _close(
                robot, corrected(start, sensing.correction), {**joints, **command}, planned,
                proximal, weights, senses, settings, follow, sensing, touches, trace=trace,
                probe=True)
            before = sensing.correction
            sensing.note_close(trace, touches, planned)
            missed = [name for name in sensing.angles if name not in touches]
            if attempt < REGRASPS and not sensing.consistent() and sensing.update(
                    'touch', missed or list(touches), PROBE_TOLERANCE_M):
                attempt += 1
                recentre(closed, reached, before)
                continue
            command.update({name: closed[name] for name in proximal})
        touches, trace = {}, []
        ok, message, closed, reached = _close(
            robot, corrected(start, sensing.correction), {**joints, **command}, planned,
            proximal, weights, senses, settings, follow, sensing, touches, caps, trace)
        if ok or attempt >= REGRASPS:
            return ok, message, closed, reached
        # A finger closed on nothing: re-grasp from where the others first touched.
        missed = [name for name in sensing.angles if name not in touches]
        before = sensing.correction
        sensing.note_close(trace, touches, planned)
        if not sensing.update('regrasp', missed or list(touches)):
            return ok, message, closed, reached
        attempt += 1
        recentre(closed, reached, before)


def _recentre(robot, commanded, palm_at, positions, command, joints, senses, opening,
              settings, preshape=None) -> None:
    """Carry out a new correction in the close phase: every finger opens (``command``,
    updated) by its ``opening`` (rad) from where it is or from its ``preshape`` angle,
    whichever is more open (a finger that closed past the object's planned place must not
    sweep into it), the palm first rising from ``commanded`` to the height that keeps the
    opened fingertips where they were (an opened Barrett finger reaches lower), then moving
    to the corrected target (``palm_at``)."""
    for name in command:
        sense = senses.get(name, 1)
        start = positions[name] if preshape is None or name not in preshape else (
            min(positions[name], preshape[name]) if sense > 0 else
            max(positions[name], preshape[name]))
        command[name] = start - sense * opening[name]
    corrected_target = palm_at(command)
    up = (*commanded[:2], max(commanded[2], corrected_target[2]), *commanded[3:])
    fine = replace(settings, move_step_m=GUARDED_STEP_M)
    _move(robot, commanded, up, {**joints, **{n: positions[n] for n in command}}, fine)
    robot.move(up, {**joints, **command})
    robot.wait(settings.settle_s)
    _move(robot, up, corrected_target, {**joints, **command}, fine)
    robot.wait(settings.settle_s)


def _toward(value: float, limit: float, sense: int) -> float:
    """``value`` clipped so it does not pass ``limit`` in the direction ``sense``."""
    return min(value, limit) if sense > 0 else max(value, limit)
