"""Clearing a table of several unseen objects, in one process, with the centroid baseline.

    .venv/bin/python bench/clear_table_bench.py [--objects 4] [--scenes 8] [--seed S]
        [--split heldout|dev] [--sources detector,centroid] [--no-tactile] [--no-push]
        [--save DIR] [--jsonl FILE]

Each scene puts ``--objects`` lying objects of :func:`sim_bridge.population.population`
(drawn at random across its families) on the table at once, laid out by
:func:`sim_bridge.scenes.layout` (gaps of 1-5 cm). Then, until the table is empty, a pick
finds no plan, or 2N attempts: the overhead camera's frame goes through the detector's core
(``config/detector.yaml``, the object-plane depth of the objects' mean thickness: one camera,
one configured depth, as the mono planner has), the planner's core plans a pick
(``detector``: :func:`grasp_executor.direct.plan_direct`, fingers clear of the neighbours;
``centroid``: three fingers at 120 degrees round the largest object's centroid) and the
executor plays it on a fresh simulated Barrett hand, correcting by touch. A failed pick
sends its object to the back of the order until a pick succeeds, as the planner node does
(:func:`grasp_executor.direct.pickable_objects`). The judge is
``run_trials``' one (lifted 8 cm, a 2 s hold, a +-2 cm shake at 2 Hz with slip under 1 cm);
a lifted object that passes it is taken off the table. A neighbour moved more than 2 cm
(top view) by a pick is counted as disturbed. The sources run scene by scene on the same
scenes.

Prints one line per attempt and per scene, then per source: objects cleared (Wilson 95 %
interval), attempts per object, disturbed neighbours, and why scenes stopped.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from collections import Counter

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402
from lying_sweep import HOME, MODEL, ROOT, _save, shaken  # noqa: E402
from population_bench import wilson  # noqa: E402

from grasp_executor import baselines, direct, executor, push  # noqa: E402
from grasp_vision import detector  # noqa: E402
from grasp_vision.camera import PinholeCamera  # noqa: E402
from grasp_vision.config import load_params_file  # noqa: E402
from sim_bridge import bodies, hand_sim, population, scenes, trials, world  # noqa: E402
from sim_bridge.objects import spec_from_document  # noqa: E402

DISTURBED_M = 0.02  # a neighbour moved farther than this by a pick (top view) was disturbed
LIFTED_M = 0.05  # an object this far above where it rested is the one a pick took


def draw_scenes(split: str, count: int, per_scene: int, seed: int) -> list[list[dict]]:
    """``count`` scenes of ``per_scene`` objects each, laid out (module docstring; a draw
    that does not fit on the table is drawn again)."""
    pool = population.population(split, max(2, count * per_scene // len(population.FAMILIES)
                                            + 1), seed)
    return scenes.draw(pool, count, per_scene, np.random.default_rng(seed))


def attempt(sim, rests, height, config, mu, source, tactile, save, tag, failed, pushes=True):
    """One pick on the scene as it is (``rests``: each body's resting position; ``height``:
    the configured object height; ``failed``: the centroids of objects whose picks failed,
    appended to on failure): (outcome, message, picked body or None). With ``pushes``,
    the detector's planner pushes an object to make room when no grasp is reachable
    (:mod:`grasp_executor.push`): outcome 'pushed'."""
    camera = world.overhead_camera()
    image, _ = sim.render(camera)
    found = detector.detect(image, PinholeCamera.from_k(camera.k), config)
    candidates = found.to_candidates()
    arguments = (candidates, camera.k, np.array(camera.position), camera.optical_rotation(),
                 MODEL, mu, height)
    centroids = direct.centroids_on_plane(candidates, camera.k, np.array(camera.position),
                                          camera.optical_rotation(), height)
    ids = direct.pickable_objects(centroids, failed)
    if source == 'detector':
        plan = direct.plan_direct(*arguments, pickable=ids)
    else:
        largest = max((o for o in candidates.objects if ids is None or o.id in ids),
                      default=None, key=lambda o: o.area_px)
        plan = None if largest is None else baselines.plan_baseline(
            source, *arguments, object_id=largest.id)
    if save:
        _save(save, tag, image, found, plan)
    if plan is None and source == 'detector' and pushes:
        planned = push.plan_push(*arguments, pickable=ids)
        if planned is not None:
            failed.clear()  # the table changes
            return _pushed(sim, planned)
    if plan is None:
        return 'no plan', f'{len(found.objects)} objects, {len(found.grasps)} grasps', None
    centroid = centroids.get(plan.object_id)
    outcome = _played(sim, rests, mu, plan, tactile)
    if outcome[0] != 'picked' and centroid is not None:
        failed.append(centroid)
    return outcome


def _pushed(sim, planned):
    """A push played on a fresh hand: ('pushed', what it did, None)."""
    hand = hand_sim.SimHand(sim, MODEL, HOME, sim.bullet.getQuaternionFromEuler([np.pi, 0, 0]))
    try:
        ok, phase, message = executor.execute(hand_sim.InProcessRobot(hand), planned.phases,
                                              MODEL.proximal_joints,
                                              distal_joints=MODEL.distal_joints)
        return ('pushed' if ok else 'failed'), (
            planned.describe() if ok else f'push: {phase}: {message}'), None
    finally:
        sim.bullet.removeBody(hand.body, physicsClientId=sim.client)
        sim.step(0.5)


def _played(sim, rests, mu, plan, tactile):
    """A plan played on a fresh hand and judged: (outcome, message, picked body or None)."""
    hand = hand_sim.SimHand(sim, MODEL, HOME, sim.bullet.getQuaternionFromEuler([np.pi, 0, 0]))
    try:
        robot = hand_sim.InProcessRobot(hand, tactile_pads=tactile)
        touch = direct.barrett_touch(MODEL, robot.tactile, mu) if tactile else None
        ok, phase, message = executor.execute(
            robot, plan.phases, MODEL.proximal_joints,
            palm_height=lambda angles, tip: direct.palm_height(MODEL, angles, tip,
                                                                plan.configuration),
            distal_joints=MODEL.distal_joints, touch=touch)
        risen = [b for b in rests if bodies.body_pose(sim.bullet, sim.client, b)[0][2]
                 - rests[b][2] > LIFTED_M]
        if not ok or len(risen) != 1:
            return 'failed', f'{phase}: {message} ({len(risen)} objects up)', None
        slip, change = shaken(sim, hand, risen[0])
        lifted = bodies.body_pose(sim.bullet, sim.client, risen[0])[0][2] - rests[risen[0]][2]
        if slip >= trials.MAX_SLIP_M or lifted < trials.MIN_LIFT_M:
            return 'failed', f'shake: slip {slip:.3f} m, height {lifted:+.3f} m', None
        return 'picked', f'{phase}: {message}', risen[0]
    finally:
        sim.bullet.removeBody(hand.body, physicsClientId=sim.client)
        sim.step(0.5)  # whatever dropped settles


def clear(documents, config, mu, source, tactile, save, label='', pushes=True) -> dict:
    """Pick until the table is empty, a pick finds no plan, or 2N attempts (``label``
    begins the saved frames' names; ``pushes`` as :func:`attempt`)."""
    sim = world.SimWorld()
    try:
        placed = {sim.add_object(spec_from_document(d)): d['name'] for d in documents}
        sim.step(0.5)
        thickness = float(np.mean([d['thickness_m'] for d in documents]))
        config = dataclasses.replace(config, object_plane_depth_m=0.6 - thickness,
                                     friction_coefficient=mu)
        attempts, disturbed, picked, stop, failed = 0, 0, [], 'cleared', []
        while placed and attempts < 2 * len(documents):
            rests = {b: bodies.body_pose(sim.bullet, sim.client, b)[0] for b in placed}
            attempts += 1
            outcome, message, body = attempt(sim, rests, thickness, config, mu, source,
                                             tactile, save,
                                             f'{label}{source}_{attempts}',
                                             failed, pushes)
            shifts = {b: float(np.hypot(*(bodies.body_pose(sim.bullet, sim.client, b)[0][:2]
                                          - rests[b][:2]))) for b in placed}
            if outcome == 'pushed':  # the pushed object is the one it moved most, not a
                body = max(shifts, key=shifts.get)  # neighbour; it stays on the table
                message += f' ({placed[body]} moved {shifts[body] * 100:.1f} cm)'
            moved = [b for b in placed if b != body and shifts[b] > DISTURBED_M]
            disturbed += len(moved)
            if outcome == 'pushed':
                body = None
            print(f"  {source:<9} attempt {attempts}: {outcome:<7} "
                  f"{placed[body] if body is not None else '':<22} {message}"
                  + (f'; disturbed {[placed[b] for b in moved]}' if moved else ''), flush=True)
            if outcome == 'no plan':
                stop = 'no plan'
                break
            if body is not None:
                failed.clear()  # the table changed: every object may be tried again
                picked.append(placed.pop(body))
                sim.bullet.removeBody(body, physicsClientId=sim.client)
        if placed and stop == 'cleared':
            stop = 'attempts'
        return {'objects': len(documents), 'cleared': len(picked), 'attempts': attempts,
                'disturbed': disturbed, 'stop': stop, 'left': sorted(placed.values())}
    finally:
        sim.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--objects', type=int, default=4)
    parser.add_argument('--scenes', type=int, default=8)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--split', choices=population.SPLITS, default='heldout')
    parser.add_argument('--sources', default='detector,centroid')
    parser.add_argument('--mu', type=float, default=0.6)
    parser.add_argument('--no-tactile', action='store_true')
    parser.add_argument('--no-push', action='store_true',
                        help='no pushes that make room (grasp_executor/push.py)')
    parser.add_argument('--save', default='', help='folder for annotated frames')
    parser.add_argument('--jsonl', default='', help='file for one JSON line per scene')
    arguments = parser.parse_args()
    config = load_params_file(os.path.join(ROOT, 'config', 'detector.yaml'))
    sources = [s for s in arguments.sources.split(',') if s]
    rows: list[dict] = []
    started = time.monotonic()
    sink = open(arguments.jsonl, 'w', encoding='utf-8') if arguments.jsonl else None
    for k, documents in enumerate(draw_scenes(arguments.split, arguments.scenes,
                                              arguments.objects, arguments.seed)):
        print(f"scene {k}: {', '.join(d['name'] for d in documents)}", flush=True)
        for source in sources:
            row = {'scene': k, 'source': source, **clear(
                documents, config, arguments.mu, source, not arguments.no_tactile,
                arguments.save or None, f's{k}_', not arguments.no_push)}
            rows.append(row)
            print(f"scene {k} {source:<9} cleared {row['cleared']}/{row['objects']} in "
                  f"{row['attempts']} attempts, {row['disturbed']} disturbed, stop: "
                  f"{row['stop']}", flush=True)
            if sink:
                sink.write(json.dumps(row) + '\n')
                sink.flush()
    if sink:
        sink.close()
    for source in sources:
        mine = [r for r in rows if r['source'] == source]
        objects = sum(r['objects'] for r in mine)
        cleared = sum(r['cleared'] for r in mine)
        low, high = wilson(cleared, objects)
        stops = Counter(r['stop'] for r in mine)
        print(f'{source:<9} cleared {cleared}/{objects} ({cleared / max(objects, 1):.0%}, '
              f'[{low:.0%}, {high:.0%}]), {sum(r["attempts"] for r in mine) / max(objects, 1):.2f}'
              f' attempts per object, {sum(r["disturbed"] for r in mine)} neighbours disturbed;'
              f' scenes stopped: {dict(stops)}')
    print(f'{arguments.scenes} scenes of {arguments.objects} ({arguments.split}, seed '
          f'{arguments.seed}), {time.monotonic() - started:.0f} s wall')


if __name__ == '__main__':
    main()
