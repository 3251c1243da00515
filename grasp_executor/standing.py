"""Fingertip paths for standing objects with the two-finger-unit hand (SPEC 3.4), ROS-free.

The object stands on the table with its silhouette triangle in the world x-z plane (x along
the table, z up, metres) and its axis along world y, the direction from which the fingertips
approach. Each phase lists waypoints ``(t, tip_f1, tip_f2)``: seconds from the phase start
and the two fingertip-sphere centres (x, y, z) in the world; between waypoints the tips move
in straight lines. ``effort_n`` caps each finger's force in the phase (N). A tip is "in" at
``contact_y`` (the plane of the centre of gravity, Pi_1) and "out" at ``retract_y``, clear
behind the object, where it may move round the object without touching it.

Paper B's edges: s1 = ab (the flank on the pivot's side), s2 = ac (the pushed flank), s3 =
bc (the base). ``capture``, after :func:`grasp_executor.capture.check_capture`:

1. ``approach``: F2 beside the pivot b on s1, F1 on s2 just below the top corner a, each
   ending with a guarded move onto its face (``touch``): where the tips touch corrects the
   later waypoints for the error of the observed outline;
2. ``tip``: F1 pushes along an arc about b (30 deg/s, the last 5 deg at 10 deg/s) while F2,
   a position stop, follows the rotating s1 just above the table, up to ``gamma = epsilon``;
3. ``reposition``: F2 (no longer needed: the table holds b without slipping as
   ``epsilon < alpha``) moves round to where s1 will lie once the object leans past b, above
   the centre of gravity;
4. ``lean``: F1 pushes the centre of gravity past the vertical through b (``gamma_3 =
   -epsilon / 2``); the object leans onto F2;
5. ``place``: F1 moves round onto s3, above the centre of gravity: the object now sits in
   the V of the two fingertips at corner b;
6. ``lift`` both tips 0.10 m keeping their distance, and ``hold``.

``direct`` (psi <= 2 alpha): both tips touch the flanks above the centre of gravity, on a
chord across the top angle's bisector (:func:`pinch_contacts`); F2 holds its place there, a
position stop at the units' largest effort, and F1 squeezes with ``SQUEEZE_MARGIN`` times the
least force of :func:`grasp_executor.capture.direct_pinch_force`, at most ``PINCH_FRACTION``
of the largest (targets ``SQUEEZE_DEPTH_M`` inside its flank, so the effort limit is the
squeeze); lift, hold.
The left/right mirror image is planned for a pivot on the right.
"""
from __future__ import annotations

import math

import numpy as np

from grasp_executor import capture
from grasp_executor.capture import Phase, Triangle, rotate_about
from grasp_executor.hands import FingerUnitsModel

LIFT_M = 0.10
RETRACT_GAP_M = 0.01  # a retracted tip clears the object's back face by this much
# Direct pinch force over the least that holds the assumed mass statically (capped by
# PINCH_FRACTION): planned for 0.1 kg, 42 wedges of 0.05-0.3 kg below 2 alpha held through the
# judge's shake 41 times at 9x and at 4x, 26 times at 2x.
SQUEEZE_MARGIN = 9.0
RESTATE_S = 0.02  # a phase's first waypoint, the previous phase's last targets
TIP_RATE = math.radians(30.0)  # rad/s
SLOW_RATE = math.radians(10.0)
SLOW_LAST = math.radians(5.0)
STEP_S = 0.1  # waypoint spacing along arcs
TABLE_CLEARANCE_M = 0.0008
PUSH_MARGIN = 3.0  # F1's effort limit over the push paper B's moment balance needs
MIN_PUSH_WEIGHTS = 0.5  # least effort limit of F1, in object weights
MAX_PUSH_N = 8.0
STOP_MARGIN = 2.0  # F2's effort limit while a stop, in F1's effort limits
STOP_GAP_M = 0.0  # F2 follows s1 this far outside it: a stop, not a pusher
SQUEEZE_DEPTH_M = 0.02  # F1's pinch targets this deep: its servo saturates at the squeeze force
# F1's largest squeeze, as a fraction of the units' largest force: F2, a position stop at
# the largest, outlasts it (two saturated squeezers hold the object in a neutral balance, and
# it drifts sideways).
PINCH_FRACTION = 0.75
TOUCH_GAP_M = 0.004  # the approach stops this far from the faces, then touches them
TOUCH_MAX_M = 0.015  # a guarded move that finds no face within this travel fails
PUSH_DEPTH_M = 0.0001  # F1 is driven this far into s2, so it pushes along the normal
# On wide prisms the arc about b leaves s2 nearly along it (over the apex a): F1 then goes up
# to GRAZE_DEPTH_M deeper, fully when the arc's angle into s2 is zero or less, none from
# GRAZE_ANGLE (psi 80-84 degrees gave -3..0 degrees; F1 slid off without tipping them).
GRAZE_DEPTH_M = 0.003
GRAZE_ANGLE = math.radians(10.0)
HOLD_EFFORT_N = 15.0
PRESS_DEPTH_M = 0.001  # final presses aim this far into the faces, with a small effort:
PRESS_WEIGHTS = 1.5  # F1's press onto s3, in object weights (a hard press pops the object)
MIN_PRESS_N = 1.0
CARRY_WEIGHTS = 4.0  # both fingers' effort limits while lifting, in object weights


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _outward(edge: np.ndarray, inside: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Unit normal of the edge direction ``edge`` pointing away from the point ``inside``."""
    normal = np.array([edge[1], -edge[0]])
    return normal if np.dot(normal, start - inside) > 0 else -normal


def _turn(vector: np.ndarray, angle: float) -> np.ndarray:
    return rotate_about(vector, np.zeros(2), angle)


class _Path:
    """Waypoints of both tips, built move by move (x, z in the triangle plane), cut into
    phases by :meth:`mark`."""

    def __init__(self, contact_y: float, retract_y: float, flip: bool) -> None:
        self.y = {'in': contact_y, 'out': retract_y}
        self.flip = flip
        self.points: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.phases: list[Phase] = []
        self.phase_start = 0.0

    def go(self, duration: float, f1, f2) -> None:
        """Both tips to (x, z, 'in'|'out') in ``duration`` seconds."""
        t = (self.points[-1][0] if self.points else 0.0) + duration
        self.points.append((t, *(np.array([p[0], self.y[p[2]], p[1]]) for p in (f1, f2))))

    def stay(self, duration: float) -> None:
        self.go(duration, self.last(0), self.last(1))

    def last(self, finger: int) -> tuple[float, float, str]:
        tip = self.points[-1][1 + finger]
        return float(tip[0]), float(tip[2]), 'in' if tip[1] == self.y['in'] else 'out'

    def touch(self, f1: np.ndarray, f1_planned: float, f2: np.ndarray, f2_planned: float,
              effort: float) -> None:
        """Make the last phase end with guarded moves: from its next-to-last waypoint each
        tip advances along its direction (x, z; zero: it stays) until it touches; the planned
        travels are where the plan expects the touch. The executor then sends the tips to the
        phase's last waypoint, and shifts it and all later waypoints, by the difference."""
        scale = np.array([-1.0 if self.flip else 1.0, 1.0, 1.0])
        self.phases[-1].targets['touch'] = {
            'directions': [np.array([d[0], 0.0, d[1]]) * scale for d in (f1, f2)],
            'planned_m': (f1_planned, f2_planned), 'max_m': TOUCH_MAX_M,
            'effort_n': (effort, effort)}

    def mark(self, name: str, effort: tuple[float, float], conditions: dict) -> None:
        """The moves since the last mark become phase ``name`` (times from its start)."""
        scale = np.array([-1.0 if self.flip else 1.0, 1.0, 1.0])
        waypoints = [(t - self.phase_start, f1 * scale, f2 * scale)
                     for t, f1, f2 in self.points if t > self.phase_start]
        if self.phases:  # restate the last targets: the hand starts from where it is
            _, f1, f2 = self.phases[-1].targets['waypoints'][-1]
            waypoints.insert(0, (min(RESTATE_S, 0.5 * waypoints[0][0]), f1, f2))
        side = 'left' if self.flip else 'right'
        self.phases.append(Phase(name, {'waypoints': waypoints, 'effort_n': effort,
                                        'f1_side': side}, conditions))
        self.phase_start = self.points[-1][0]


def _detour(path: _Path, finger: int, away: np.ndarray, target: np.ndarray,
            lift: float) -> None:
    """Move one tip off its face along ``away`` (3 mm), out, round (above both ends by
    ``lift``) and in at ``target``."""
    other = path.last(1 - finger)
    x, z, _ = path.last(finger)
    x, z = np.array([x, z]) + 0.003 * away
    high = max(z, target[1]) + lift
    hops = [(x, z, 'in'), (x, z, 'out'), (x, high, 'out'), (target[0], high, 'out'),
            (target[0], target[1], 'out'), (target[0], target[1], 'in')]
    for hop, duration in zip(hops, (0.3, 0.5, 0.5, 0.8, 0.5, 0.6), strict=True):
        pair = [other, other]
        pair[finger] = hop
        path.go(duration, *pair)


def retract_y(back_face_y: float, tip_radius: float) -> float:
    """Where a retracted tip centre clears the object's back face (world y, m)."""
    return back_face_y + tip_radius + RETRACT_GAP_M


def plan_standing(triangle: Triangle, mass: float, mu: float, tip_radius: float,
                  contact_y: float, retract_y: float, max_effort: float,
                  epsilon: float | None = None) -> tuple[str, list[Phase]]:
    """Strategy (``direct`` | ``capture``) and phases for a standing triangle (world x-z),
    for fingertips of ``tip_radius`` (m) that push with at most ``max_effort`` (N)."""
    if capture.choose_strategy(triangle.top_angle, mu) == 'direct':
        return 'direct', pinch_phases(triangle, mass, mu, tip_radius, contact_y, retract_y,
                                max_effort)
    flip = not triangle.pivot_is_left
    if flip:
        mirror = np.array([-1.0, 1.0])
        triangle = Triangle(triangle.a * mirror, triangle.right * mirror,
                            triangle.left * mirror, triangle.g * mirror)
    epsilon = 0.5 * math.atan(mu) if epsilon is None else epsilon
    return 'capture', _capture_phases(triangle, mass, mu, tip_radius, contact_y, retract_y,
                                      epsilon, flip)


def _capture_phases(tri: Triangle, mass, mu, radius, contact_y, retract_y, epsilon, flip):
    a, b, c, g = tri.a, tri.left, tri.right, tri.g
    stop, pushes, tip_conditions = capture.check_capture(tri, mass, mu, epsilon)
    u_ab, u_ac, u_bc = _unit(a - b), _unit(c - a), _unit(c - b)
    n_ab, n_ac, n_bc = _outward(u_ab, g, b), _outward(u_ac, g, a), _outward(u_bc, g, b)
    on_s2 = a + u_ac * min(0.012, 0.2 * np.linalg.norm(c - a))  # where F1 pushes
    depth = push_depth(b, on_s2, n_ac)
    f1_contact = on_s2 + n_ac * (radius - depth)

    def on_edge(u, n, angle, distance, gap):
        return b + _turn(u, angle) * distance + _turn(n, angle) * (radius + gap)

    def support(angle: float, gap: float = STOP_GAP_M) -> np.ndarray:
        """F2 beside b on the rotated s1, slid up the face to stay clear of the table."""
        distance = 0.008
        while on_edge(u_ab, n_ab, angle, distance, gap)[1] < radius + TABLE_CLEARANCE_M:
            distance += 0.0005
        return on_edge(u_ab, n_ab, angle, distance, gap)

    path = _Path(contact_y, retract_y, flip)
    least = MIN_PUSH_WEIGHTS * mass * capture.GRAVITY
    push = float(np.clip(PUSH_MARGIN * pushes.max(), least, MAX_PUSH_N))
    push_effort = (push, STOP_MARGIN * push)  # the stop F2 outlasts F1's sideways push
    keep_effort = (float(np.clip(PUSH_MARGIN * pushes[-1], least, MAX_PUSH_N)),
                   STOP_MARGIN * push)
    f1_start = f1_contact + n_ac * (TOUCH_GAP_M + depth)
    f2_start = support(0.0, STOP_GAP_M + TOUCH_GAP_M)
    path.go(1.0, (*f1_start, 'out'), (*f2_start, 'out'))
    path.go(0.8, (*f1_start, 'in'), (*f2_start, 'in'))
    path.go(0.3, (*f1_contact, 'in'), (*support(0.0), 'in'))
    path.mark('approach', push_effort, {})
    path.touch(-n_ac, TOUCH_GAP_M, -n_ab, TOUCH_GAP_M + STOP_GAP_M, least)
    for angle, duration in _arc(0.0, stop):
        path.go(duration, (*rotate_about(f1_contact, b, angle), 'in'), (*support(angle), 'in'))
    path.stay(0.5)
    path.mark('tip', push_effort, dict(tip_conditions, rotate_rad=stop,
                                       push_n=float(pushes.max())))

    gamma_3 = -0.5 * epsilon
    lean = tip_conditions['gamma_start'] - gamma_3
    grip_ab = _grip_distance(u_ab, lean, b, g, np.linalg.norm(a - b))
    grip_bc = _grip_distance(u_bc, lean, b, g, np.linalg.norm(c - b))
    _detour(path, 1, _turn(n_ab, stop), on_edge(u_ab, n_ab, lean, grip_ab, 0.0), 0.015)
    path.mark('reposition', keep_effort, {'table_holds_b': epsilon < math.atan(mu)})
    for angle, duration in _arc(stop, lean - gamma_3, SLOW_RATE):
        path.go(duration, (*rotate_about(f1_contact, b, angle), 'in'), path.last(1))
    path.stay(0.8)
    path.mark('lean', push_effort,
              {'gamma_3': gamma_3, 'epsilon_gt_abs_gamma_3': epsilon > abs(gamma_3)})

    f1_grip = on_edge(u_bc, n_bc, lean, grip_bc, -PRESS_DEPTH_M)
    _detour(path, 0, _turn(n_ac, lean), f1_grip + 0.004 * _turn(n_bc, lean), 0.01)
    path.go(0.6, (*f1_grip, 'in'), path.last(1))
    path.go(0.3, path.last(0), (*on_edge(u_ab, n_ab, lean, grip_ab, -PRESS_DEPTH_M), 'in'))
    g_lean = rotate_about(g, b, lean)
    grip_height = min(b[1] + _turn(u_ab, lean)[1] * grip_ab,
                      b[1] + _turn(u_bc, lean)[1] * grip_bc)
    weight = mass * capture.GRAVITY
    press = max(PRESS_WEIGHTS * weight, MIN_PRESS_N)
    path.mark('place', (press, HOLD_EFFORT_N),
              {'fingers_above_centre_of_gravity': bool(grip_height > g_lean[1]),
               'grip_height_m': grip_height, 'centre_of_gravity_height_m': g_lean[1],
               'press_n': press})
    carry = float(np.clip(CARRY_WEIGHTS * weight, MIN_PRESS_N, HOLD_EFFORT_N))
    _lift_and_hold(path, (carry, carry))
    return path.phases


def push_depth(pivot: np.ndarray, contact: np.ndarray, outward: np.ndarray) -> float:
    """How far F1's targets lie inside s2 (m) while it tips the object about ``pivot``
    from ``contact`` on s2 (outward normal ``outward``): :data:`PUSH_DEPTH_M`, plus
    :data:`GRAZE_DEPTH_M` as the arc's angle into s2 falls from :data:`GRAZE_ANGLE` to 0."""
    arm = contact - pivot
    tangent = np.array([-arm[1], arm[0]]) / np.linalg.norm(arm)
    into = math.asin(float(np.clip(-tangent @ outward, -1.0, 1.0)))
    return PUSH_DEPTH_M + GRAZE_DEPTH_M * float(np.clip(1.0 - into / GRAZE_ANGLE, 0.0, 1.0))


def _lift_and_hold(path: _Path, effort: tuple[float, float]) -> None:
    (x1, z1, _), (x2, z2, _) = path.last(0), path.last(1)
    path.go(3.0, (x1, z1 + LIFT_M, 'in'), (x2, z2 + LIFT_M, 'in'))
    path.mark('lift', effort, {'lift_m': LIFT_M, 'keep_finger_distance': True})
    path.stay(2.0)
    path.mark('hold', effort, {})


def _arc(start: float, end: float, rate: float = TIP_RATE):
    """(angle, duration) steps from ``start`` to ``end`` (rad): ``rate``, slower at the end."""
    steps, angle = [], start
    while angle < end - 1e-9:
        speed = SLOW_RATE if end - angle <= SLOW_LAST else rate
        following = min(end, angle + speed * STEP_S)
        steps.append((following, (following - angle) / speed))
        angle = following
    return steps


def _grip_distance(edge: np.ndarray, lean: float, b: np.ndarray, g: np.ndarray,
                   length: float) -> float:
    """Distance from b along an edge, after the lean, of a grip 1 cm above the centre of
    gravity (the pendulum grasp), kept within 35-75 % of the edge (nearer the corners the
    outline's errors and the lean's turn miss the face)."""
    rise = _turn(edge, lean)[1]
    height = rotate_about(g, b, lean)[1] - b[1] + 0.01
    wanted = height / rise if rise > 1e-6 else length
    return float(np.clip(wanted, 0.35 * length, 0.75 * length))


def pinch_phases(tri: Triangle, mass, mu, radius, contact_y, retract_y, max_effort) -> list[Phase]:
    least = capture.direct_pinch_force(mass, tri.top_angle, mu)
    force = min(SQUEEZE_MARGIN * least, PINCH_FRACTION * max_effort)
    contacts = pinch_contacts(tri)
    height = float(contacts[:, 1].min())
    tips, normals = [], []
    for corner, point in zip((tri.right, tri.left), contacts, strict=True):  # F1, F2
        normal = _outward(_unit(corner - tri.a), tri.g, tri.a)
        tips.append(point + normal * radius)
        normals.append(normal)
    touch_effort = MIN_PUSH_WEIGHTS * mass * capture.GRAVITY
    path = _Path(contact_y, retract_y, False)
    outside = [tip + 0.01 * n for tip, n in zip(tips, normals, strict=True)]
    near = [tip + TOUCH_GAP_M * n for tip, n in zip(tips, normals, strict=True)]
    path.go(1.0, (*outside[0], 'out'), (*outside[1], 'out'))
    path.go(0.8, (*near[0], 'in'), (*near[1], 'in'))
    path.go(0.3, (*tips[0], 'in'), (*tips[1], 'in'))
    path.mark('approach', (touch_effort,) * 2, {})
    path.touch(-normals[0], TOUCH_GAP_M, -normals[1], TOUCH_GAP_M, touch_effort)
    path.go(1.0, (*(tips[0] - SQUEEZE_DEPTH_M * normals[0]), 'in'),
            (*(tips[1] - PRESS_DEPTH_M * normals[1]), 'in'))
    effort = (force, max_effort)
    path.mark('squeeze', effort, {
        'psi': tri.top_angle, 'two_alpha': 2 * math.atan(mu), 'mu': mu,
        'psi_le_two_alpha': True, 'min_squeeze_n': least, 'squeeze_n': force,
        'squeeze_within_effort': least <= force,
        'above_centre_of_gravity': height > tri.g[1]})
    _lift_and_hold(path, effort)
    return path.phases


def pinch_contacts(tri: Triangle) -> np.ndarray:
    """Where the pinch touches the right and left flanks (2, 2): on the chord across the top
    angle's bisector whose midpoint lies halfway up from the centre of gravity to the top
    corner, so each contact's friction cone sees the squeeze at psi / 2 from its normal
    (a level chord sees it at each flank's own angle from the vertical)."""
    flanks = np.array([_unit(tri.right - tri.a), _unit(tri.left - tri.a)])
    bisector = _unit(flanks.sum(axis=0))
    depth = 0.5 * (tri.g[1] - tri.a[1]) / bisector[1]
    return tri.a + depth / math.cos(0.5 * tri.top_angle) * flanks


def finger_of_unit(model: FingerUnitsModel, phase: Phase) -> list[int]:
    """The finger (0 = F1, 1 = F2) each unit plays: F1 is the unit on the phase's
    ``f1_side`` (by home x)."""
    homes = np.array(model.homes)
    f1_unit = int(np.argmax(homes[:, 0]) if phase.targets['f1_side'] == 'right'
                  else np.argmin(homes[:, 0]))
    return [0, 1] if f1_unit == 0 else [1, 0]


def tips_to_joints(model: FingerUnitsModel, phase: Phase, tips: np.ndarray) -> np.ndarray:
    """Fingertip centres (2, 3) of F1, F2 (world) to the six joint positions (m)."""
    offsets = np.asarray(tips, float)[finger_of_unit(model, phase)] - np.array(model.homes)
    return offsets[:, [0, 2, 1]].ravel()  # joint order x, z, y per unit


def joints_to_tips(model: FingerUnitsModel, phase: Phase, joints: np.ndarray) -> np.ndarray:
    """The six joint positions (m) to the fingertip centres (2, 3) of F1, F2 (world)."""
    order = finger_of_unit(model, phase)
    return joints_to_forces(model, phase, joints) + np.array(model.homes)[order]


def joints_to_forces(model: FingerUnitsModel, phase: Phase, efforts: np.ndarray) -> np.ndarray:
    """The six joint efforts (N, each the force its motor applies along its axis) to the
    forces (2, 3) the units' motors apply at F1, F2 (world axes): per finger, its unit's
    joints (x, z, y) as world x, y, z."""
    return np.asarray(efforts, float).reshape(2, 3)[:, [0, 2, 1]][finger_of_unit(model, phase)]


def shifted(phase: Phase, offsets: np.ndarray) -> Phase:
    """The phase with each finger's waypoints moved by its offset (2, 3) (m, world)."""
    waypoints = [(t, f1 + offsets[0], f2 + offsets[1])
                 for t, f1, f2 in phase.targets['waypoints']]
    return Phase(phase.name, {**phase.targets, 'waypoints': waypoints}, phase.conditions)


def joint_trajectory(model: FingerUnitsModel, phase: Phase
                     ) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """A phase as finger-unit joint names, positions (P, 6) in m, times (P,) in s and effort
    limits (P, 6) in N. Raises ValueError when a waypoint is out of the units' reach."""
    names = list(model.joint_names)
    order = finger_of_unit(model, phase)
    times = [t for t, *_ in phase.targets['waypoints']]
    positions = np.array([tips_to_joints(model, phase, np.array(tips))
                          for _, *tips in phase.targets['waypoints']])
    low, high = np.array(model.limits * 2).T
    outside = (positions < low - 1e-9) | (positions > high + 1e-9)
    if outside.any():
        point, joint = np.argwhere(outside)[0]
        raise ValueError(f'{phase.name}: {names[joint]} would need {positions[point, joint]:.3f}'
                         f' m, beyond its limits [{low[joint]:.3f}, {high[joint]:.3f}]')
    per_unit = np.minimum(phase.targets['effort_n'], model.max_effort)[order]
    efforts = np.repeat(np.repeat(per_unit, 3)[None, :], len(times), axis=0)
    return names, positions, np.array(times), efforts
