"""``run_trials``: closed-loop trials of the three nodes on a private localhost graph (SPEC 5).

    run_trials [--objects SPEC.json ...] [--scene overhead|side] [--json] [--seed N]
               [--rtf X] [--out FOLDER] [--log-dir DIR]
               [--table-height-range LO HI] [--camera-tilt-max RAD] [--mono]
               [--pose-error-m E] [--yaw-error-rad R] [--no-tactile]
               [--baseline centroid|antipodal] [--clear-table N [--scenes K]]

Starts ``sim_bridge``, ``detector`` and ``planner`` as separate processes -- the executables
``ros2 run grasp_vision ...`` starts, with the parameter files in ``config/`` -- on a
``ROS_DOMAIN_ID`` of its own, discovery LOCALHOST and the shared-memory Fast DDS profile
(set here for every process, never taken from the caller's shell). For each object spec
(default: every ``config/objects/*.json``): the scene's set-up parameters
(``config/trials.yaml``), the sim's ``object`` and ``scene`` (standing specs: side),
``sim_bridge/reset``, :data:`FRESH_DOCUMENTS` fresh grasp-candidate documents (of frames
taken at least :data:`SETTLE_S` after the reset),
an ``ExecuteGrasp`` goal on ``planner/execute_grasp`` (sent again, a simulated second later,
while the planner answers that it has no candidates yet: right after start-up its
subscription may still be matching). Then the
judge, in the sim: the object's centre at least :data:`MIN_LIFT_M` above where it rested,
still so after a :data:`HOLD_S` hold, and through a shake of the palm (the finger units'
tips) of :data:`SHAKE_AMPLITUDE_M` up and down at :data:`SHAKE_HZ` for :data:`SHAKE_S`,
with the object's slip relative to the palm (the tips' midpoint) below :data:`MAX_SLIP_M`.
Times are simulated (the sim's stamps). While only the sim acts -- a reset scene settling,
the hold, the hand going home between picks -- the sim runs at :data:`FAST_RTF`, as fast
as the machine allows; the detector and the planner always see the set-up's factor.

With ``--table-height-range`` or ``--camera-tilt-max`` every trial draws (from ``--seed``) a
table height in [LO, HI] and an overhead camera tilt in [0, RAD] towards a random azimuth,
and tells only the sim (side-scene trials keep the table at 0 and the camera level). The
table and the objects are textured, the sim publishes its stereo pair and the detector runs
in stereo mode (``input_mode: stereo``), unless ``--mono``: the one-camera path with the
configured depths, on the same draws. Trial lines then also carry ``table_height_true_m``
and ``thickness_true_m`` (a lying spec's) and the planner's ``table_height_measured_m`` and
``thickness_measured_m`` (world frame, metres; null where it had none).

With ``--pose-error-m`` or ``--yaw-error-rad`` every lying trial draws (from ``--seed``) a
shift of E in a random horizontal direction and a turn of +-R; once the planner says its
plan is made (from an earlier frame), and before the hand moves, the sim moves the object so
(``sim_bridge/nudge_object``), unannounced. ``--no-tactile`` runs the same draws with the
planner's ``tactile_correction`` off. Trial lines then also carry ``pose_error_m``,
``yaw_error_rad`` (the signed turn), ``corrections`` (how many the planner reported in
``capture/status``) with their kinds (``correction_kinds``), and ``contact_residuals_mm``:
per finger, how far its contact lies outside its planned region on the object when the lift
begins (null for a plan without regions, or one that never lifted).

With ``--clear-table N`` the trials are scenes instead: K (``--scenes``, default 8) drawn
from ``--seed``, each N distinct lying specs of ``--objects`` on the table at once
(:func:`draw_scenes`; :meth:`Trials.clear`: picks until the table is clear, a goal finds no
candidate, or 2N attempts; each lifted object judged, then taken away by
``sim_bridge/take_object``; neighbours moved over :data:`DISTURBED_M` reported). One JSON
line per scene, then the totals (:func:`summarise_scenes`); ``--out`` writes them to
``scenes.jsonl``.

Prints one JSON line per trial (``object``, ``success``, ``strategy``, ``phase_reached``,
``lift_height_m``, ``slip_m``, ``time_s``, ``error``) and a summary line (success rate, per
strategy, median wall time per trial); a progress bar goes to stderr. ``--out`` also writes
``trials.jsonl`` there, and per trial the candidates document the executed plan came from
with the planner's choice (``<object>_candidates.json``), that camera frame with the detected
regions and the chosen triplet drawn (``<object>_frame.png``) and a plot of the capture
(fingertip and object trajectories, ``<object>_phases.png``). A node that exits
mid-run is reported and ends the run; nodes are stopped with SIGINT at the end. Each node's
log (its command line first) goes to ``--log-dir``. Exit status 0 when every trial passed the
judge, 1 when one failed or the run broke off, 2 on bad arguments.
"""
from __future__ import annotations

import argparse
import contextlib
import glob
import json
import math
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from grasp_executor import hands
from grasp_vision.config import config_path
from grasp_vision.detector import document_stamp
from sim_bridge.objects import ObjectSpec, load_spec

MIN_LIFT_M = 0.08
DISTURBED_M = 0.02  # --clear-table: a neighbour moved farther (top view) by a pick
HOME_S = 1.0  # --clear-table: for the hand to go home between picks (sim time)
HOLD_S = 2.0
SHAKE_AMPLITUDE_M = 0.02
SHAKE_HZ = 2.0
SHAKE_S = 2.0
MAX_SLIP_M = 0.01
SHAKE_STEP_S = 0.02  # waypoint spacing of the shake's path (palm or finger units)
SHAKE_LEAD_S = 0.001  # its first waypoint: the squeeze restated at once
NODES = ('sim_bridge', 'detector', 'planner')
REMAPS = {'detector': ['-r', 'image:=camera/image_raw', '-r', 'camera_info:=camera/camera_info'],
          'planner': ['-r', 'camera_info:=camera/camera_info']}
STARTUP_S = 60.0  # wall time for the nodes to offer their services
RESET_S = 60.0
CANDIDATES_S = 60.0
EXECUTE_S = 240.0
POLL_S = 0.01
FRESH_DOCUMENTS = 1  # candidate documents to see after a reset before executing
SETTLE_S = 1.0  # only documents of images this long (sim time) after a reset are fresh
# The sim's real_time_factor while only the sim acts -- the settling after a reset (until
# FAST_LEAD_S before SETTLE_S), the judge's hold, the rest after the shake, the hand going
# home between picks: the parameter's maximum, so as fast as the machine allows. The
# detector and the planner never run at it (their reactions are fixed in wall time).
FAST_RTF = 100.0
FAST_LEAD_S = 0.2
# A reset has settled once the sim clock reads between SETTLE_S - FAST_LEAD_S and this
# much past SETTLE_S: a later reading is a pose of the clock before the reset.
SETTLE_LATE_S = 1.0
BRIDGE_RTF = 1.0  # sim_bridge's own real_time_factor (its default) when the set-up sets none
NOT_YET = 'no grasp candidates received yet'  # the planner's answer before its first document
EXECUTE_RETRIES = 20


class NodeDiedError(RuntimeError):
    """A node process exited while trials were running."""


def environment(domain_id: int) -> dict[str, str]:
    """This process's environment with DDS kept on this machine and on ``domain_id``."""
    env = dict(os.environ)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(domain_id),
               RMW_IMPLEMENTATION='rmw_fastrtps_cpp',
               FASTRTPS_DEFAULT_PROFILES_FILE=config_path('fastdds_localhost.xml'))
    return env


def executable(name: str) -> str:
    """Path of a package executable: next to this one (``lib/grasp_vision`` of a colcon
    install or of the venv), else on PATH."""
    for folder in (os.path.dirname(os.path.abspath(sys.argv[0])),
                   os.path.join(sys.prefix, 'lib', 'grasp_vision')):
        path = os.path.join(folder, name)
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f'executable {name!r} of grasp_vision not found')
    return found


def node_command(name: str, overrides: dict) -> list[str]:
    """The command line of one node: its YAML in config/, remaps, ``-p`` overrides."""
    command = [executable(name), '--ros-args', '--params-file', config_path(f'{name}.yaml')]
    command += REMAPS.get(name, [])
    for key, value in overrides.items():
        command += ['-p', f'{key}:={value}']
    return command


def typed_values(values: dict[str, str]) -> dict:
    """Status key-values (all strings) with numbers and booleans as such; stamps stay text."""
    typed = {}
    for key, text in values.items():
        value: object = text
        if text in ('True', 'False'):
            value = text == 'True'
        elif not key.endswith('stamp'):
            for kind in (int, float):
                try:
                    value = kind(text)
                    break
                except ValueError:
                    continue
        typed[key] = value
    return typed


def shake_offset(elapsed_s: float) -> float:
    """Vertical offset (m) of the shake ``elapsed_s`` after its start."""
    return SHAKE_AMPLITUDE_M * math.sin(2.0 * math.pi * SHAKE_HZ * elapsed_s)


def slip(object_positions: np.ndarray, palm_positions: np.ndarray) -> float:
    """Largest displacement (m) of the object relative to the palm from the first sample:
    positions (N, 3) sampled at the same times."""
    relative = np.asarray(object_positions, float) - np.asarray(palm_positions, float)
    return float(np.linalg.norm(relative - relative[0], axis=1).max()) if len(relative) else 0.0


def barrett_tips(model: hands.BarrettModel, position, quaternion, joints: dict[str, float]
                 ) -> np.ndarray:
    """Fingertip-sphere centres (3, 3) of a Barrett-type hand whose palm is at ``position``
    with orientation ``quaternion`` (x, y, z, w), tilted or not, for joint angles by name."""
    from grasp_executor.configuration import tip_offsets
    level = tip_offsets(model, [joints.get(name, 0.0) for name in model.proximal_joints],
                        joints.get(model.spread_joints[0], 0.0), 0.0)
    # the tips of a palm facing down at yaw 0, turned into the palm's orientation
    level_palm = Rotation.from_quat(hands.palm_quaternion((0.0, 0.0, 0.0, 0.0)))
    turn = Rotation.from_quat(quaternion) * level_palm.inv()
    return np.asarray(position, float) + turn.apply(level)


def contact_residuals(tips: np.ndarray, regions: np.ndarray, planned_pose, pose,
                      radius: float) -> list[float]:
    """How far (mm) each fingertip's contact lies outside its planned region, on the
    object: ``tips`` (3, 3) are the Barrett's fingertip centres (world, m) with the object at
    ``pose`` ((position, quaternion x y z w), world), ``regions`` (3, 2, 2) each finger's
    region ends (world x, y, m) as planned with the object at ``planned_pose``. A tip is
    carried with the object back to its planned pose; its contact's residual is its distance
    from the region's segment less the tip radius ``radius`` (m), and 0 inside."""
    position, quaternion = (np.asarray(v, float) for v in pose)
    planned_position, planned_quaternion = (np.asarray(v, float) for v in planned_pose)
    local = Rotation.from_quat(quaternion).inv().apply(np.asarray(tips, float) - position)
    back = Rotation.from_quat(planned_quaternion).apply(local) + planned_position
    residuals = []
    for point, (a, b) in zip(back[:, :2], np.asarray(regions, float), strict=True):
        along = float(np.clip(np.dot(point - a, b - a) / max(np.dot(b - a, b - a), 1e-12),
                              0.0, 1.0))
        gap = float(np.linalg.norm(point - (a + along * (b - a)))) - radius
        residuals.append(round(max(gap, 0.0) * 1e3, 1))
    return residuals


def draw_nudge(rng: np.random.Generator, shift: float, turn: float
               ) -> tuple[float, float, float]:
    """A shift of ``shift`` (m) in a uniformly drawn horizontal direction and a turn of
    +-``turn`` (rad, the sign drawn)."""
    angle = rng.uniform(0.0, 2.0 * math.pi)
    return (shift * math.cos(angle), shift * math.sin(angle),
            turn * float(rng.choice([-1.0, 1.0])))


def summarise(results: list[dict]) -> dict:
    """Success rate overall and per strategy, median wall time per trial."""
    strategies: dict[str, list[bool]] = {}
    for result in results:
        strategies.setdefault(result['strategy'], []).append(result['success'])
    rate = (sum(r['success'] for r in results) / len(results)) if results else 0.0
    return {'summary': True, 'trials': len(results), 'success_rate': round(rate, 3),
            'per_strategy': {k: {'trials': len(v), 'success_rate': round(sum(v) / len(v), 3)}
                             for k, v in sorted(strategies.items())},
            'median_time_s': round(statistics.median([r['time_s'] for r in results]), 1)
            if results else 0.0}


def memory_kb(pid: int | str = 'self') -> dict[str, int]:
    """A process's memory figures from ``/proc/<pid>/status``, in kB, by field name:
    ``VmRSS`` (resident), ``RssShmem`` (its shared-memory part), ..."""
    with open(f'/proc/{pid}/status', encoding='ascii') as status:
        rows = [line.split() for line in status]
    return {row[0].rstrip(':'): int(row[1]) for row in rows if len(row) == 3 and row[2] == 'kB'}


def progress(done: int, total: int, label: str) -> None:
    """One progress-bar line on stderr."""
    width = 30
    filled = int(width * done / max(total, 1))
    print(f"[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label}", file=sys.stderr,
          flush=True)


@dataclass
class Recording:
    """Samples taken while a trial runs: simulated time (s), object position (m), palm or
    finger-unit tip positions (m), the phase running."""

    times: list[float] = field(default_factory=list)
    object: list[np.ndarray] = field(default_factory=list)
    tips: list[np.ndarray] = field(default_factory=list)
    phases: list[tuple[float, str]] = field(default_factory=list)


class Trials:
    """The node processes and the trial logic on a :class:`sim_bridge.node.TrialsClient`."""

    def __init__(self, setup: dict, domain_id: int, log_dir: str, seed: int,
                 stereo: bool = False, textures: bool = False) -> None:
        self.setup = setup
        self.log_dir = log_dir
        self.env = environment(domain_id)
        os.environ.update(self.env)
        self.processes: dict[str, subprocess.Popen] = {}
        self.logs = []
        # The values this run has set on each node: a trial sets its scene's set-up on
        # every node, and a value a node already holds is not sent again (each call waits
        # for a node that may be busy rendering or stepping, 10-190 ms).
        self.parameters: dict[str, dict] = {name: {} for name in NODES}
        sim = {**setup.get('sim_bridge', {}), 'seed': seed}
        if textures or stereo:
            sim.update(textures=True, stereo=stereo)
        overrides = {'sim_bridge': sim, 'detector': {'input_mode': 'stereo'} if stereo else {}}
        for name in NODES:
            command = node_command(name, overrides.get(name, {}))
            log = open(os.path.join(log_dir, f'{name}.log'), 'w', encoding='utf-8')  # noqa: SIM115
            log.write(' '.join(command) + '\n')
            log.flush()
            self.logs.append(log)
            self.processes[name] = subprocess.Popen(command, env=self.env, stdout=log,
                                                    stderr=subprocess.STDOUT)
        self.client = None
        try:
            self._start_client()
            self.units = hands.load_finger_units(
                hands.default_hand_config('finger_units'))
            self.barrett = hands.load_barrett(hands.default_hand_config('barrett'))
            self.wait(lambda: self.client.ready(stereo), STARTUP_S,
                      'the nodes did not offer their services')
        except BaseException:
            self.close()
            raise

    def _start_client(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from sim_bridge.node import TrialsClient
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.client = TrialsClient(context=self.context)
        # One thread: the client's callbacks only keep messages (the trial logic polls
        # them on the main thread), and each hand-over to a pool thread cost more than the
        # callback.
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.client)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    # --- plumbing ------------------------------------------------------------------------

    def check_nodes(self) -> None:
        for name, process in self.processes.items():
            code = process.poll()
            if code is not None:
                raise NodeDiedError(f'node {name} exited with code {code} (log: '
                                    f'{os.path.join(self.log_dir, name + ".log")})')

    def wait(self, condition, timeout: float, what: str, tick=None) -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            self.check_nodes()
            if time.monotonic() > deadline:
                raise TimeoutError(what)
            if tick is not None:
                tick()
            time.sleep(POLL_S)

    def call(self, future, timeout: float, what: str, tick=None):
        self.wait(future.done, timeout, f'{what}: no answer in {timeout:.0f} s', tick)
        return future.result()

    def _settled_documents(self, seen: int) -> int:
        """Candidate documents received since the count was ``seen`` whose image was taken
        at least :data:`SETTLE_S` after the reset and not after the sim's present (the reset
        restarts the sim clock: documents of frames from before it, still arriving, carry
        stamps of the old clock)."""
        client = self.client
        now = client.sim_time()
        with client.lock:
            arrived = client.counts.get('grasp_candidates', 0) - seen
            documents = client.documents[-arrived:] if arrived > 0 else []
        stamps = [float(document_stamp(d) or 'nan') for d in documents]
        return 0 if now is None else sum(SETTLE_S <= stamp <= now for stamp in stamps)

    def wait_sim(self, seconds: float, tick=None, fast: bool = False) -> None:
        """Wait ``seconds`` of simulated time; ``fast``: at :data:`FAST_RTF` (nothing but the
        sim may act meanwhile)."""
        start = self.client.sim_time()
        with self._fast(fast):
            self.wait(lambda: (self.client.sim_time() or 0.0) >= (start or 0.0) + seconds,
                      10.0 + 5.0 * seconds, 'the simulation stopped', tick)

    @contextlib.contextmanager
    def _fast(self, fast: bool = True):
        """The sim at :data:`FAST_RTF` inside (if ``fast``), at the set-up's factor after."""
        if fast:
            self.set_parameters('sim_bridge', {'real_time_factor': FAST_RTF})
        try:
            yield
        finally:
            if fast:
                self.set_parameters('sim_bridge', {'real_time_factor': self.setup.get(
                    'sim_bridge', {}).get('real_time_factor', BRIDGE_RTF)})

    def _settle(self) -> None:
        """Fast-forward a reset scene (the camera paused) to :data:`FAST_LEAD_S` before
        :data:`SETTLE_S` (poses of the old clock, later than that, may still be arriving),
        and raise the camera once the clock reads :data:`SETTLE_S`: its first frame is of
        the settled scene."""
        with self._fast():
            self.wait(lambda: SETTLE_S - FAST_LEAD_S <= (self.client.sim_time() or 0.0)
                      <= SETTLE_S + SETTLE_LATE_S, RESET_S,
                      'the simulation stopped after the reset')
        self.wait(lambda: (self.client.sim_time() or 0.0) >= SETTLE_S, RESET_S,
                  'the simulation stopped after the reset')
        self._camera(True)

    def set_parameters(self, node: str, values: dict) -> None:
        """Set ``values`` on ``node``, those it does not hold already from this run."""
        held = self.parameters[node]
        values = {name: value for name, value in values.items()
                  if name not in held or held[name] != value}
        if not values:
            return
        answer = self.call(self.client.set_parameters(node, values), 10.0,
                           f'{node} set_parameters')
        refused = [r.reason for r in answer.results if not r.successful]
        for (name, value), result in zip(values.items(), answer.results, strict=True):
            if result.successful:
                held[name] = value
            else:
                held.pop(name, None)
        if refused:
            raise ValueError(f'{node} refused parameters: {"; ".join(refused)}')

    def close(self) -> None:
        """Stop the nodes (SIGINT, then kill after 10 s) and this process's ROS client."""
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in self.processes.values():
            try:
                process.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        if self.client is not None:
            self.executor.shutdown()
            self.thread.join(timeout=5.0)
            self.client.destroy_node()
            self.rclpy.try_shutdown(context=self.context)
        for log in self.logs:
            log.close()

    # --- one trial -----------------------------------------------------------------------

    def run(self, path: str, scene: str | None, out: str | None,
            geometry: dict | None = None, nudge: tuple[float, float, float] | None = None
            ) -> dict:
        """One trial; ``geometry`` (the sim's ``table_height_m``, ``camera_tilt_rad`` and
        ``camera_azimuth_rad``) is set on the sim before its reset, and reported; ``nudge``
        (dx, dy m, dyaw rad) moves the object once the plan is made, before the hand
        moves (``sim_bridge/nudge_object``; the nodes are not told)."""
        started = time.monotonic()
        spec = load_spec(path)
        scene = scene or ('side' if getattr(spec, 'standing', False) else 'overhead')
        result = {'object': spec.name, 'success': False, 'strategy': 'none',
                  'phase_reached': 'none', 'lift_height_m': 0.0, 'slip_m': None,
                  'time_s': 0.0, 'error': ''}
        recording = Recording() if out else None
        self.client.executed = ({}, None, None)
        if geometry is not None and scene == 'side':  # the finger units' table stays at 0
            geometry = dict.fromkeys(geometry, 0.0)
        if geometry is not None:
            result.update(table_height_true_m=round(geometry['table_height_m'], 4),
                          table_height_measured_m=None, thickness_measured_m=None,
                          thickness_true_m=spec.thickness_m if hasattr(spec, 'thickness_m')
                          else None)
        if nudge is not None:
            result.update(pose_error_m=round(math.hypot(*nudge[:2]), 4),
                          yaw_error_rad=round(nudge[2], 4), corrections=0,
                          correction_kinds=[], contact_residuals_mm=None)
        try:
            if geometry is not None:
                self.set_parameters('sim_bridge', geometry)
            self._trial(path, scene, result, recording, nudge)
        except (TimeoutError, ValueError) as error:
            result['error'] = str(error)
        result['time_s'] = round(time.monotonic() - started, 1)
        if recording is not None:
            self._save(out, spec.name, scene, recording, result)
        return result

    def _trial(self, path: str, scene: str, result: dict, recording: Recording | None,
               nudge: tuple[float, float, float] | None = None) -> None:
        client = self.client
        for node in NODES:
            self.set_parameters(node, self.setup.get(scene, {}).get(node, {}))
        self.set_parameters('sim_bridge', {'object': os.path.abspath(path), 'scene': scene})
        self._camera(False)
        reset = self.call(client.trigger('sim_bridge/reset'), RESET_S, 'sim_bridge/reset')
        if not reset.success:
            raise ValueError(f'reset refused: {reset.message}')
        seen = client.counts.get('grasp_candidates', 0)
        self._settle()
        self.wait(lambda: self._settled_documents(seen) >= FRESH_DOCUMENTS, CANDIDATES_S,
                  'no grasp candidates after the reset')
        rest = client.position('object_pose')
        sample = self._sampler(scene, recording)  # the plots' samples, with --out only
        if nudge is not None:
            sample = self._nudger(nudge, result, sample)
        answer = self._execute(sample)
        statuses = list(client.statuses)
        if nudge is not None:
            kinds = [s.get('correction', '') for s in statuses if s.get('correction')]
            result.update(corrections=len(kinds), correction_kinds=kinds)
            if result.pop('nudged_at_s', None) is None and any(
                    s.get('phase') != 'plan' for s in statuses):
                raise ValueError('the hand moved before the object was nudged')
        if statuses:
            last = statuses[-1]
            result['strategy'] = last.get('strategy', 'none')
            result['phase_reached'] = last.get('phase', 'none')
        planned = next((s for s in statuses if s.get('phase') == 'plan'
                        and s.get('geometry') == 'measured'), None)
        if planned is not None and 'table_height_true_m' in result:  # else none measured
            if scene == 'side':  # the depth from the front face seen to the back probed
                depth = next((s['depth_m'] for s in statuses if 'depth_m' in s), None)
                result['thickness_measured_m'] = None if depth is None else float(depth)
            else:
                result['table_height_measured_m'] = float(planned['table_z_m'])
                result['thickness_measured_m'] = float(planned['object_top_height_m'])
        if not answer.success:
            result['error'] = answer.message
            return
        self.wait_sim(HOLD_S, sample, fast=True)
        lift = float(client.position('object_pose')[2] - rest[2])
        result['lift_height_m'] = round(lift, 4)
        if lift < MIN_LIFT_M:
            result['error'] = f'object {lift:.3f} m above its rest after the hold'
            return
        result['slip_m'] = round(self._shake(scene, sample), 4)
        lift = float(client.position('object_pose')[2] - rest[2])
        if result['slip_m'] >= MAX_SLIP_M or lift < MIN_LIFT_M:
            result['error'] = (f"slip {result['slip_m']:.3f} m in the shake, object "
                               f'{lift:.3f} m above its rest')
            return
        result['success'] = True

    def clear(self, name: str, documents: list[dict], folder: str) -> dict:
        """One scene of ``--clear-table``: ``documents`` (laid out) on the table at once,
        picked until none is left, a pick finds no candidate, or 2N attempts; each lifted
        object judged (the hold and the shake) and then taken away
        (``sim_bridge/take_object``). Returns the scene's line."""
        started = time.monotonic()
        client = self.client
        path = os.path.join(folder, f'{name}.json')
        with open(path, 'w', encoding='utf-8') as stream:
            json.dump({'name': name, 'objects': documents}, stream)
        left = [d['name'] for d in documents]
        result = {'scene': name, 'objects': list(left), 'cleared': 0, 'attempts': 0,
                  'picks': [], 'disturbed': 0, 'pushes': 0, 'stop': 'cleared', 'time_s': 0.0,
                  'error': ''}
        try:
            for node in NODES:
                self.set_parameters(node, self.setup.get('overhead', {}).get(node, {}))
            self.set_parameters('sim_bridge', {'object': path, 'scene': 'overhead'})
            self._camera(False)
            reset = self.call(client.trigger('sim_bridge/reset'), RESET_S, 'sim_bridge/reset')
            if not reset.success:
                raise ValueError(f'reset refused: {reset.message}')
            self._settle()
            while left and result['attempts'] < 2 * len(documents):
                seen = client.counts.get('grasp_candidates', 0)
                self._camera(True)
                self.wait(lambda seen=seen: self._settled_documents(seen) >= FRESH_DOCUMENTS,
                          CANDIDATES_S, 'no grasp candidates')
                result['attempts'] += 1
                pick = self._pick(left)
                result['picks'].append(pick)
                result['disturbed'] += len(pick['disturbed'])
                result['pushes'] += int('pushed' in pick)
                if pick['stop']:
                    result['stop'] = pick['stop']
                    break
                if pick['success']:
                    left.remove(pick['object'])
                    result['cleared'] += 1
            if left and result['stop'] == 'cleared':
                result['stop'] = 'attempts'
        except (TimeoutError, ValueError) as error:
            result['error'], result['stop'] = str(error), 'error'
        result['time_s'] = round(time.monotonic() - started, 1)
        return result

    def _pick(self, left: list[str]) -> dict:
        """One attempt of :meth:`clear` on the objects ``left`` (the sim's order)."""
        client = self.client
        rests = client.object_positions()
        sample = lambda: None  # noqa: E731
        answer = self._execute(sample)
        pick = {'object': None, 'success': False, 'phase_reached': answer.phase,
                'lift_height_m': 0.0, 'slip_m': None, 'disturbed': [], 'stop': '',
                'error': '' if answer.success else answer.message}
        stale = ' old' in answer.message  # stale candidates are only a failed attempt
        if not answer.success and answer.phase in ('plan', 'none') and not stale:
            pick['stop'] = 'no candidate'
            return pick
        if answer.success:
            self.wait_sim(HOLD_S, sample, fast=True)
        now = client.object_positions()
        if len(now) != len(rests):
            raise ValueError(f'{len(now)} objects on the table where {len(rests)} lay')
        rises = now[:, 2] - rests[:, 2]
        index = int(np.argmax(rises)) if len(rises) else None
        if answer.success and index is not None:
            pick.update(object=left[index], lift_height_m=round(float(rises[index]), 4))
            if rises[index] < MIN_LIFT_M:
                pick['error'] = f'the highest object is {rises[index]:.3f} m above its rest'
            else:
                pick['slip_m'] = round(self._shake('overhead', sample, index), 4)
                lift = float(client.object_positions()[index, 2] - rests[index, 2])
                pick['success'] = pick['slip_m'] < MAX_SLIP_M and lift >= MIN_LIFT_M
                if not pick['success']:
                    pick['error'] = (f"slip {pick['slip_m']:.3f} m in the shake, object "
                                     f'{lift:.3f} m above its rest')
        moved = np.hypot(*(client.object_positions()[:, :2] - rests[:, :2]).T)
        pushed = None  # a push to make room moves its own object most: not a neighbour
        if answer.strategy == 'push' and len(moved):
            pushed = int(np.argmax(moved))
            pick.update(pushed=left[pushed], pushed_m=round(float(moved[pushed]), 4))
        pick['disturbed'] = [left[k] for k in range(len(left)) if moved[k] > DISTURBED_M
                             and not (pick['success'] and k == index) and k != pushed]
        if pick['success']:
            taken = self.call(client.trigger('sim_bridge/take_object'), 10.0,
                              'sim_bridge/take_object')
            if not taken.success or not taken.message.startswith(f'took {left[index]} '):
                raise ValueError(f'take_object: {taken.message}')
        client.publish_home(self.barrett.proximal_joints)  # out of the next frames
        self.wait_sim(HOME_S, fast=True)  # and a dropped object settles
        return pick

    def _execute(self, sample):
        """An ExecuteGrasp goal's result (``sample()`` called while it runs), sent again a
        simulated second later while the planner has no candidates yet. The camera is
        paused while a goal runs: the planner plans from the candidates it holds when the
        goal comes, so nothing in the trial needs a later frame, and rendering and
        detecting them took CPU from the planner's search and the simulation."""
        client = self.client
        for _ in range(EXECUTE_RETRIES):
            client.statuses.clear()
            self._camera(False)
            answer = self.call(client.execute_grasp(), EXECUTE_S, 'planner/execute_grasp',
                               sample)
            if NOT_YET not in answer.message:
                break
            self._camera(True)
            self.wait_sim(1.0)  # the planner has not matched the detector yet (discovery)
        return answer

    def _camera(self, on: bool) -> None:
        """The sim's camera at the set-up's rate (the sim's default if it names none), or
        paused (raised after a pause in which a frame fell due, it takes one at its next
        step)."""
        from sim_bridge.node import CAMERA_RATE_HZ
        rate = self.setup.get('sim_bridge', {}).get('camera_rate_hz', CAMERA_RATE_HZ)
        self.set_parameters('sim_bridge', {'camera_rate_hz': rate if on else 0.0})

    def _nudger(self, nudge, result: dict, sample):
        """``sample`` that also, once the planner says 'planned', nudges the object (the
        sim's answer must come within a second) and, when the lift begins, records the
        contacts' residuals from their planned regions (:func:`contact_residuals`)."""
        client = self.client
        state = {'planned_pose': None, 'regions': None, 'nudged': False}

        def tick() -> None:
            sample()
            with client.lock:
                statuses = list(client.statuses)
                pose = client.latest.get('object_pose')
            plan = _planned(statuses)
            if not state['nudged'] and plan is not None:
                state['planned_pose'] = _pose_pair(pose)
                if 'regions_m' in plan:
                    state['regions'] = np.array(json.loads(plan['regions_m'])).reshape(3, 2, 2)
                answer = self.call(client.nudge(*nudge), 5.0, 'sim_bridge/nudge_object')
                if not answer.success:
                    raise ValueError(f'nudge refused: {answer.message}')
                state['nudged'] = True
                result['nudged_at_s'] = client.sim_time()
            if (result.get('contact_residuals_mm') is None and state['regions'] is not None
                    and statuses and statuses[-1].get('phase') == 'lift'):
                tips = self._tips('overhead')
                if tips is not None:
                    result['contact_residuals_mm'] = contact_residuals(
                        tips, state['regions'], state['planned_pose'], _pose_pair(pose),
                        self.barrett.link_width / 2)
        return tick

    def _grip_sample(self, scene: str, index: int | None = None
                     ) -> tuple[np.ndarray, np.ndarray] | None:
        """The object's position (the object ``index`` of ``object_poses``, else
        ``object_pose``'s) and the palm's (Barrett) or the finger units' tips' midpoint (m,
        world), both from the same simulation step, or None."""
        client = self.client
        grip_topic = 'palm/pose' if scene == 'overhead' else 'joint_states'
        with client.lock:
            pose, grip = client.latest.get('object_pose'), client.latest.get(grip_topic)
            if index is not None:
                poses = client.latest.get('object_poses')
                pose = None if poses is None or index >= len(poses.poses) else poses
        if pose is None or grip is None or pose.header.stamp != grip.header.stamp:
            return None
        p = pose.pose.position if index is None else pose.poses[index].position
        if scene == 'overhead':
            q = grip.pose.position
            middle = np.array([q.x, q.y, q.z])
        else:
            tips = self._unit_tips(dict(zip(grip.name, grip.position, strict=False)))
            if tips is None:
                return None
            middle = tips.mean(axis=0)
        return np.array([p.x, p.y, p.z]), middle

    def _unit_tips(self, joints: dict[str, float] | None = None) -> np.ndarray | None:
        joints = self.client.joint_positions() if joints is None else joints
        if not all(n in joints for n in self.units.joint_names):
            return None
        return np.array([np.array(home) + [joints[x], joints[y], joints[z]]
                         for home, (x, z, y) in zip(self.units.homes, self.units.joints,
                                                    strict=True)])

    def _tips(self, scene: str) -> np.ndarray | None:
        """Fingertip centres (k, 3) now: the units' tips, or the Barrett's from its palm pose
        and joint angles."""
        if scene != 'overhead':
            return self._unit_tips()
        palm = self.client.latest.get('palm/pose')
        joints = self.client.joint_positions()
        if palm is None or not joints:
            return None
        q = palm.pose.orientation
        return barrett_tips(self.barrett, self.client.position('palm/pose'),
                            (q.x, q.y, q.z, q.w), joints)

    def _sampler(self, scene: str, recording: Recording | None):
        """A poll's sample into ``recording`` (nothing without one)."""
        def sample():
            if recording is None:
                return
            now = self.client.sim_time()
            if now is None or (recording.times and now <= recording.times[-1]):
                return
            tips, position = self._tips(scene), self.client.position('object_pose')
            if tips is None or position is None:
                return
            recording.times.append(now)
            recording.object.append(position)
            recording.tips.append(tips)
            if self.client.statuses:
                phase = self.client.statuses[-1].get('phase')
                if not recording.phases or recording.phases[-1][1] != phase:
                    recording.phases.append((now, phase))
        return sample

    def _shake(self, scene: str, sample, index: int | None = None) -> float:
        """Shake the grip up and down; the object's largest slip relative to it (m). The
        whole shake goes to the sim as one path, for the palm (``palm/trajectory``) or the
        finger units (``hand/joint_trajectory``; each new one would start from the measured
        positions, easing the squeeze), so the sim follows it at every physics step
        whatever the wall-clock load, and only the sim acts: it runs fast."""
        client = self.client
        base = client.latest.get('palm/target' if scene == 'overhead'
                                 else 'hand/joint_trajectory')
        if base is None:
            raise ValueError('no command of the planner to shake from')
        times = [SHAKE_LEAD_S + k * SHAKE_STEP_S
                 for k in range(int(round(SHAKE_S / SHAKE_STEP_S)) + 1)]
        if scene == 'overhead':
            client.publish_palm_path(base, times, [(0.0, 0.0, shake_offset(t - SHAKE_LEAD_S))
                                                   for t in times])
        else:
            z_joints = [unit[1] for unit in self.units.joints]
            client.publish_joints(base, times, [{n: shake_offset(t - SHAKE_LEAD_S)
                                                 for n in z_joints} for t in times])
        start = client.sim_time()
        objects, grips = [], []
        with self._fast():
            while client.sim_time() - start < SHAKE_S:
                self.check_nodes()
                pair = self._grip_sample(scene, index)
                if pair is not None:
                    objects.append(pair[0])
                    grips.append(pair[1])
                sample()
                time.sleep(POLL_S)
            self.wait_sim(0.3, sample)  # the path ends where it began, and is held
        return slip(np.array(objects), np.array(grips))

    def _save(self, out: str, name: str, scene: str, recording: Recording,
              result: dict) -> None:
        from sim_bridge import trial_plots
        plan, document, image = self.client.executed
        plan = typed_values(plan)
        if plan and document is not None:
            with open(os.path.join(out, f'{name}_candidates.json'), 'w',
                      encoding='utf-8') as stream:
                json.dump({'executed': plan, 'document': document}, stream, indent=1)
            if image is not None:
                outcome = ('lifted and held' if result['success'] else
                           f"FAILED in {result['phase_reached']}: {result['error']}")
                trial_plots.save_frame(os.path.join(out, f'{name}_frame.png'), image,
                                       document, plan, outcome)
        if recording.times:
            trial_plots.save_phases(os.path.join(out, f'{name}_phases.png'), name, scene,
                                    recording)


def _planned(statuses: list[dict]) -> dict | None:
    """The planner's 'planned' status among ``statuses`` (its values), or None."""
    return next((s for s in statuses if s.get('phase') == 'plan'
                 and 'candidates_stamp' in s), None)


def _pose_pair(pose) -> tuple[np.ndarray, np.ndarray]:
    """(position, quaternion x y z w) of a ``geometry_msgs/PoseStamped``."""
    p, q = pose.pose.position, pose.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])


def _text(result: dict) -> str:
    outcome = 'ok  ' if result['success'] else 'FAIL'
    slip_m = '-' if result['slip_m'] is None else f"{result['slip_m']:.4f}"
    return (f"{outcome} {result['object']:<18} {result['strategy']:<8} "
            f"phase {result['phase_reached']:<10} lift {result['lift_height_m']:+.3f} m "
            f"slip {slip_m} m  {result['time_s']:.1f} s  {result['error']}")


def _summary_text(summary: dict) -> str:
    parts = [f"{k} {v['success_rate'] * 100:.0f} % of {v['trials']}"
             for k, v in summary['per_strategy'].items()]
    return (f"{summary['success_rate'] * 100:.0f} % of {summary['trials']} trials succeeded "
            f"({', '.join(parts)}); median {summary['median_time_s']} s per trial")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='run_trials', description=__doc__.splitlines()[0])
    parser.add_argument('--objects', nargs='+', metavar='SPEC.json',
                        help='object spec files (default: config/objects/*.json)')
    parser.add_argument('--scene', choices=('overhead', 'side'),
                        help='force a scene (default: side for standing specs, else overhead)')
    parser.add_argument('--json', action='store_true', help='JSON lines only (no text)')
    parser.add_argument('--seed', type=int, default=0, help="the sim's pose-jitter seed")
    parser.add_argument('--rtf', type=float, help="the sim's real_time_factor (default: "
                        'config/trials.yaml)')
    parser.add_argument('--baseline', choices=('centroid', 'antipodal'),
                        help="lying objects: the planner's grasp_source baseline instead of "
                        "the detector's triplets")
    parser.add_argument('--out', help='folder for trials.jsonl, frames and plots')
    parser.add_argument('--log-dir', help="folder for the nodes' logs (default: OUT/logs with "
                        '--out, else a temp folder)')
    parser.add_argument('--domain-id', type=int, default=1 + os.getpid() % 200,
                        help='ROS_DOMAIN_ID of the private graph (default: from the pid)')
    parser.add_argument('--table-height-range', type=float, nargs=2, metavar=('LO', 'HI'),
                        help="draw each trial's table height (m, 0-0.3) in [LO, HI]; "
                        'textured scenes, the detector in stereo mode (see --mono)')
    parser.add_argument('--camera-tilt-max', type=float, metavar='RAD',
                        help="draw each trial's overhead camera tilt in [0, RAD] (at most "
                        '0.5), towards a random azimuth; as --table-height-range')
    parser.add_argument('--mono', action='store_true',
                        help='with the draws above: the one-camera path, configured depths')
    parser.add_argument('--pose-error-m', type=float, metavar='E',
                        help='lying objects: once planned, the sim shifts the object by E '
                        '(m, at most 0.05) in a random horizontal direction, unannounced')
    parser.add_argument('--yaw-error-rad', type=float, metavar='R',
                        help='... and turns it by +-R (rad, at most 0.6)')
    parser.add_argument('--no-tactile', action='store_true',
                        help="the planner's tactile corrections off (tactile_correction "
                        'false): the same trials sensed by the joint efforts alone')
    parser.add_argument('--clear-table', type=int, metavar='N',
                        help='scenes of N lying objects of --objects at once, picked until '
                        'the table is clear (one line per scene)')
    parser.add_argument('--scenes', type=int, default=8, metavar='K',
                        help='with --clear-table: how many scenes (default 8)')
    return parser


def draw_scenes(paths: list[str], count: int, per_scene: int, seed: int) -> list[list[dict]]:
    """``count`` scenes of ``per_scene`` distinct specs of ``paths`` each, laid out on the
    table by :func:`sim_bridge.scenes.layout` (a draw that does not fit is drawn again)."""
    from grasp_vision.textfiles import load_json
    from sim_bridge import scenes
    return scenes.draw([load_json(path) for path in paths], count, per_scene,
                       np.random.default_rng([seed, 12]))


def summarise_scenes(lines: list[dict]) -> dict:
    """Objects cleared of all set out, attempts per object, neighbours disturbed, stops."""
    objects = sum(len(line['objects']) for line in lines)
    cleared = sum(line['cleared'] for line in lines)
    return {'scenes': len(lines), 'objects': objects, 'cleared': cleared,
            'cleared_rate': round(cleared / objects, 4) if objects else 0.0,
            'attempts_per_object': round(sum(line['attempts'] for line in lines)
                                         / objects, 3) if objects else 0.0,
            'disturbed': sum(line['disturbed'] for line in lines),
            'pushes': sum(line.get('pushes', 0) for line in lines),
            'stops': {stop: sum(line['stop'] == stop for line in lines)
                      for stop in sorted({line['stop'] for line in lines})},
            'median_time_s': statistics.median(line['time_s'] for line in lines)
            if lines else 0.0}


def _scene_text(line: dict) -> str:
    return (f"{line['scene']}: cleared {line['cleared']}/{len(line['objects'])} in "
            f"{line['attempts']} attempts ({line.get('pushes', 0)} pushes), "
            f"{line['disturbed']} disturbed, stop "
            f"{line['stop']}, {line['time_s']:.0f} s {line['error']}")


def clear_tables(arguments, paths: list[str], setup: dict, log_dir: str) -> int:
    """``run_trials --clear-table N --scenes K``."""
    for path in paths:
        spec = load_spec(path)
        if not isinstance(spec, ObjectSpec) or spec.standing:
            print(f'run_trials: {path}: --clear-table takes lying object specs',
                  file=sys.stderr)
            return 2
    if not 1 <= arguments.clear_table <= len(paths) or arguments.scenes < 1:
        print(f'run_trials: --clear-table needs 1-{len(paths)} objects (as many as --objects '
              'gives) and --scenes at least 1', file=sys.stderr)
        return 2
    try:
        drawn = draw_scenes(paths, arguments.scenes, arguments.clear_table, arguments.seed)
    except ValueError as error:
        print(f'run_trials: {error}', file=sys.stderr)
        return 2
    folder = tempfile.mkdtemp(prefix='run_trials_scenes_')
    lines: list[dict] = []
    trials = None
    try:
        trials = Trials(setup, arguments.domain_id, log_dir, arguments.seed)
        for k, documents in enumerate(drawn):
            progress(k, len(drawn), f'clearing scene {k}')
            line = trials.clear(f'scene_{k}', documents, folder)
            lines.append(line)
            print(json.dumps(line) if arguments.json else _scene_text(line), flush=True)
        progress(len(drawn), len(drawn), 'done')
    except (NodeDiedError, TimeoutError, FileNotFoundError) as error:
        print(f'\nrun_trials: {error}', file=sys.stderr)
    except KeyboardInterrupt:
        print('\nrun_trials: interrupted', file=sys.stderr)
    finally:
        if trials is not None:
            trials.close()
        shutil.rmtree(folder, ignore_errors=True)
    summary = summarise_scenes(lines)
    print(json.dumps(summary), flush=True)
    if arguments.out:
        with open(os.path.join(arguments.out, 'scenes.jsonl'), 'w', encoding='utf-8') as stream:
            for line in (*lines, summary):
                stream.write(json.dumps(line) + '\n')
    return 0 if len(lines) == len(drawn) and summary['cleared'] == summary['objects'] else 1


def main(argv: list[str] | None = None) -> int:
    arguments = build_parser().parse_args(argv)
    paths = arguments.objects or sorted(glob.glob(config_path('objects', '*.json')))
    if not paths:
        print('run_trials: no object specs', file=sys.stderr)
        return 2
    for path in paths:
        try:
            load_spec(path)
        except (OSError, ValueError) as error:
            print(f'run_trials: {path}: {error}', file=sys.stderr)
            return 2
    low, high = arguments.table_height_range or (0.0, 0.0)
    tilt_max = arguments.camera_tilt_max or 0.0
    if not (0.0 <= low <= high <= 0.3 and 0.0 <= tilt_max <= 0.5):
        print('run_trials: --table-height-range needs 0 <= LO <= HI <= 0.3 (m) and '
              '--camera-tilt-max 0-0.5 (rad)', file=sys.stderr)
        return 2
    drawn = arguments.table_height_range is not None or arguments.camera_tilt_max is not None
    if arguments.mono and not drawn:
        print('run_trials: --mono goes with --table-height-range or --camera-tilt-max',
              file=sys.stderr)
        return 2
    shift, turn = arguments.pose_error_m or 0.0, arguments.yaw_error_rad or 0.0
    if not (0.0 <= shift <= 0.05 and 0.0 <= turn <= 0.6):
        print('run_trials: --pose-error-m needs 0-0.05 (m) and --yaw-error-rad 0-0.6 (rad)',
              file=sys.stderr)
        return 2
    nudged = arguments.pose_error_m is not None or arguments.yaw_error_rad is not None
    draws = np.random.default_rng(arguments.seed)
    nudges = np.random.default_rng([arguments.seed, 11])  # apart: the same with or without
    with open(config_path('trials.yaml'), encoding='utf-8') as stream:
        setup = yaml.safe_load(stream)
    if arguments.rtf:
        setup.setdefault('sim_bridge', {})['real_time_factor'] = arguments.rtf
    if arguments.no_tactile:
        setup.setdefault('overhead', {}).setdefault('planner', {})['tactile_correction'] = (
            False)
    if arguments.baseline:
        setup.setdefault('overhead', {}).setdefault('planner', {})['grasp_source'] = (
            arguments.baseline)
    log_dir = arguments.log_dir or (os.path.join(arguments.out, 'logs') if arguments.out
                                    else tempfile.mkdtemp(prefix='run_trials_'))
    os.makedirs(log_dir, exist_ok=True)
    if arguments.out:
        os.makedirs(arguments.out, exist_ok=True)
    if arguments.clear_table is not None:
        return clear_tables(arguments, paths, setup, log_dir)
    results: list[dict] = []
    trials = None
    try:
        trials = Trials(setup, arguments.domain_id, log_dir, arguments.seed,
                        stereo=drawn and not arguments.mono, textures=drawn)
        for k, path in enumerate(paths):
            progress(k, len(paths), f'running {os.path.basename(path)}')
            geometry = None
            if drawn:  # drawn for every trial alike, so --mono sees the same scenes
                geometry = {'table_height_m': float(draws.uniform(low, high)),
                            'camera_tilt_rad': float(draws.uniform(0.0, tilt_max)),
                            'camera_azimuth_rad': float(draws.uniform(-math.pi, math.pi))}
            nudge = draw_nudge(nudges, shift, turn) if nudged else None
            if nudge is not None and load_spec(path).standing:
                nudge = None  # the finger units' captures are not corrected by touch
            result = trials.run(path, arguments.scene, arguments.out, geometry, nudge)
            results.append(result)
            print(json.dumps(result) if arguments.json else _text(result), flush=True)
        progress(len(paths), len(paths), 'done')
    except (NodeDiedError, TimeoutError, FileNotFoundError) as error:
        print(f'\nrun_trials: {error}', file=sys.stderr)
        results.append({'object': 'run', 'success': False, 'strategy': 'none',
                        'phase_reached': 'none', 'lift_height_m': 0.0, 'slip_m': None,
                        'time_s': 0.0, 'error': str(error)})
        print(json.dumps(results[-1]), flush=True)
    except KeyboardInterrupt:
        print('\nrun_trials: interrupted', file=sys.stderr)
    finally:
        if trials is not None:
            trials.close()
    summary = summarise([r for r in results if r['object'] != 'run'])
    print(json.dumps(summary) if arguments.json else _summary_text(summary), flush=True)
    if arguments.out:
        with open(os.path.join(arguments.out, 'trials.jsonl'), 'w', encoding='utf-8') as stream:
            for line in (*results, summary):
                stream.write(json.dumps(line) + '\n')
        if not arguments.json:
            written = sorted(os.listdir(arguments.out))
            print(f"wrote {len(written)} files to {arguments.out}/: {', '.join(written)}")
    return 0 if results and all(r['success'] for r in results) else 1


if __name__ == '__main__':
    sys.exit(main())
