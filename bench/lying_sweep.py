"""Direct captures of random lying objects in PyBullet, vision in the loop, no ROS.

    .venv/bin/python bench/lying_sweep.py [--count N] [--seed S] [--mu MU] [--kinds ring,frame]
        [--save DIR] [--set NAME=VALUE ...]

Each object (:func:`sim_bridge.library.random_lying`) is rendered by the overhead camera, run
through the detector's core (``config/detector.yaml`` with the true object-plane depth and
``--mu``, default 0.5; the sim's finger-object friction is 0.6), planned by
:func:`grasp_executor.direct.plan_direct` and played on the simulated Barrett hand by the
same executor the planner node uses. Success: the centre of mass ends at least 0.08 m
higher; with ``--shake`` also after ``run_trials``' judge (a 2 s hold, then the palm shaken
+-2 cm at 2 Hz for 2 s, the object's slip relative to the palm under 1 cm). ``--save`` writes
each frame with the executed triplet drawn. This is the loop of ``bench/planner_trials.py``
without the middleware, about ten times faster.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from collections import Counter

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from grasp_executor import baselines, direct, executor, hands  # noqa: E402
from grasp_vision import detector, drawing  # noqa: E402
from grasp_vision.camera import PinholeCamera  # noqa: E402
from grasp_vision.config import config_from_mapping, load_params_file  # noqa: E402
from sim_bridge import bodies, hand_sim, library, trials, world  # noqa: E402
from sim_bridge.objects import spec_from_document  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
MODEL = hands.load_barrett(hands.default_hand_config('barrett'))
HOME = (0.0, 0.4, 0.3)  # the bridge's hand home, out of the camera's view


def shaken(sim: world.SimWorld, hand: hand_sim.SimHand, body: int) -> tuple[float, float]:
    """The judge's hold and shake (:mod:`sim_bridge.trials`) of the palm where it is; returns
    the object's largest slip relative to the palm (m) and its height change over them."""
    robot = hand_sim.InProcessRobot(hand)
    start = bodies.body_pose(sim.bullet, sim.client, body)[0][2]
    robot.wait(trials.HOLD_S)
    position, orientation = bodies.body_pose(sim.bullet, sim.client, hand.body)
    objects, palms, began = [], [], sim.time_s
    while sim.time_s - began < trials.SHAKE_S:
        offset = trials.shake_offset(sim.time_s - began)
        hand.set_palm_target(np.add(position, [0.0, 0.0, offset]), orientation)
        robot.wait(trials.POLL_S)
        objects.append(bodies.body_pose(sim.bullet, sim.client, body)[0])
        palms.append(bodies.body_pose(sim.bullet, sim.client, hand.body)[0])
    hand.set_palm_target(position, orientation)
    robot.wait(0.3)
    drop = float(bodies.body_pose(sim.bullet, sim.client, body)[0][2] - start)
    return trials.slip(np.array(objects), np.array(palms)), drop


FAILURES = ('no candidate', 'none reachable', 'collision', 'closing', 'drop', 'slip')


def trial(document: dict, config, mu: float, save: str | None, shake: bool = False,
          source: str = 'detector', nudge: tuple[float, float, float] = (0.0, 0.0, 0.0),
          tactile: bool = False, corrections: list | None = None
          ) -> tuple[bool, str, float, str | None]:
    """One object through render, detector, plan (``source``: the detector's triplets or a
    baseline of :mod:`grasp_executor.baselines`) and execution; returns success, what
    happened, the object's rise (m) and the failure's class (:data:`FAILURES`, None on
    success): no candidate (the detector published no grasp, or the baseline's geometry
    gave none), none reachable (the planner found no configuration), collision (approach or
    descent failed: a finger blocked or touching nothing where the object should be),
    closing, drop (lift or hold failed, or the object was not lifted 8 cm), slip (it left
    the hand or moved more than 1 cm in it in the shake). ``nudge`` (dx, dy m, dyaw rad)
    moves the object after the frame the plan came from, before the hand moves; ``tactile``
    executes with the tactile pads' corrections, each (kind, text) appended to
    ``corrections``."""
    spec = spec_from_document(document)
    sim = world.SimWorld()
    try:
        body = sim.add_object(spec)
        sim.step(0.3)
        camera = world.overhead_camera()
        image, _ = sim.render(camera)
        depth = camera.position[2] - spec.thickness_m
        found = detector.detect(image, PinholeCamera.from_k(camera.k),
                                dataclasses.replace(config, object_plane_depth_m=depth,
                                                    friction_coefficient=mu))
        arguments = (found.to_candidates(), camera.k, np.array(camera.position),
                     camera.optical_rotation(), MODEL, mu, 0.02)
        rejected = Counter()
        if source == 'detector':
            plan = direct.plan_direct(*arguments, rejected=rejected)
            if plan is None and not found.grasps:
                return False, 'detector: no grasp candidate', 0.0, 'no candidate'
        else:
            plan = baselines.plan_baseline(source, *arguments)
            if plan is None and not found.objects:
                return False, 'no object segmented', 0.0, 'no candidate'
        if save:
            _save(save, f"{document['name']}_{source}", image, found, plan)
        if plan is None:
            return False, (f'plan: none of {len(found.grasps)} triplets reachable ('
                           f'{direct.describe_rejections(rejected)})'), 0.0, 'none reachable'
        hand = hand_sim.SimHand(sim, MODEL, HOME,
                                sim.bullet.getQuaternionFromEuler([np.pi, 0, 0]))
        if any(nudge):
            bodies.nudge(sim.bullet, sim.client, body, *nudge)
        start = bodies.body_pose(sim.bullet, sim.client, body)[0][2]
        robot = hand_sim.InProcessRobot(hand, tactile_pads=tactile)
        touch = None if not tactile else direct.barrett_touch(
            MODEL, robot.tactile, mu,
            lambda kind, text: corrections.append((kind, text))
            if corrections is not None else None)
        ok, phase, message = executor.execute(
            robot, plan.phases, MODEL.proximal_joints,
            palm_height=lambda angles, tip: direct.palm_height(MODEL, angles, tip,
                                                                plan.configuration),
            distal_joints=MODEL.distal_joints, touch=touch)
        rise = float(bodies.body_pose(sim.bullet, sim.client, body)[0][2] - start)
        label = (f'{found.grasps[plan.rank].kind} {found.grasps[plan.rank].guarantee}'
                 if plan.source == 'detector' else plan.source)
        if plan.source == 'hand search':
            label += f' (tolerance {plan.tolerance_m * 1e3:.0f} mm, mu_min {plan.mu_min:.2f})'
        outcome = f'rank {plan.rank} {label} {phase}: {message}'
        if not ok:
            failure = {'approach': 'collision', 'descend': 'collision',
                       'close': 'closing'}.get(phase, 'drop')
            return False, outcome, rise, failure
        if rise < 0.08:
            return False, outcome, rise, 'drop'
        if not shake:
            return True, outcome, rise, None
        slip, change = shaken(sim, hand, body)
        held = slip < trials.MAX_SLIP_M and rise + change >= 0.08
        return held, f'{outcome}; shake: slip {slip:.3f} m, height {change:+.3f} m', rise, \
            None if held else 'slip'
    finally:
        sim.close()


def _save(folder: str, name: str, image, found, plan) -> None:
    canvas = drawing.annotate(image, found, None if plan is None or plan.rank < 0 else plan.rank)
    os.makedirs(folder, exist_ok=True)
    cv2.imwrite(os.path.join(folder, f'{name}.png'), cv2.cvtColor(canvas, cv2.COLOR_RGB2BGR))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--count', type=int, default=24)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--mu', type=float, default=0.5,
                        help='friction assumed by detector and planner (the sim has 0.6)')
    parser.add_argument('--kinds', default='', help='comma-separated kinds to keep (e.g. ring)')
    parser.add_argument('--save', default='', help='folder for the annotated frames')
    parser.add_argument('--shake', action='store_true',
                        help='also judge like run_trials: 2 s hold, then the shake')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='override a detector parameter of config/detector.yaml')
    arguments = parser.parse_args()
    config = load_params_file(os.path.join(ROOT, 'config', 'detector.yaml'))
    overrides = dict(item.split('=', 1) for item in arguments.set)
    config = config_from_mapping({**dataclasses.asdict(config),
                                  **{k: yaml.safe_load(v) for k, v in overrides.items()}})
    rng = np.random.default_rng(arguments.seed)
    kinds = {k for k in arguments.kinds.split(',') if k}
    results: dict[str, list[bool]] = {}
    started = time.monotonic()
    for k in range(arguments.count):
        document = library.random_lying(rng, k)
        kind = document['name'].rstrip('0123456789')
        if kinds and kind not in kinds:
            continue
        ok, message, rise, _ = trial(document, config, arguments.mu,
                                     arguments.save or None, arguments.shake)
        results.setdefault(kind, []).append(ok)
        print(f"{document['name']}: {'lifted' if ok else 'FAILED'} rise {rise:+.3f} m  {message}",
              flush=True)
    total = [ok for outcomes in results.values() for ok in outcomes]
    print(' '.join(f'{kind} {sum(v)}/{len(v)}' for kind, v in results.items()))
    print(f'lying: {sum(total)}/{len(total)} lifted, {time.monotonic() - started:.0f} s wall')


if __name__ == '__main__':
    main()
