"""Segmentation by height: the stereo detector on ray-cast pairs whose boxes wear the table's
own texture, side by side with segmentation by colour alone, and the stereo and
segmentation stages' times.

    .venv/bin/python bench/standing_bench.py [--pairs 40] [--thin 20] [--crowded 6]
                                             [--seed 4242] [--repeats 3]
                                             [--before DIR ...]

Pairs from :func:`grasp_vision.synthetic_stereo.random_pair` (640x480, f 600 px, baseline
6 cm, the camera tilted up to 0.35 rad, the table top 0-8 cm high, 1-3 boxes 3-10 cm wide
near the view's centre; 2 grey levels of noise): ``--pairs`` with boxes 8-60 mm thick and
``--thin`` 5-8 mm thick. Their tops and sides have the table's texture, so that only their
height tells them apart. ``--crowded`` pairs of twenty 9 cm boxes 15-45 mm tall on a grid
with 3 cm gaps (the table fills less than half of the view), the camera tilted up to 0.35
rad, every other box darker or brighter (shade 0.4-1.6) or the table's own. Seed
``--seed``; the tests and the development used seeds below 200.

Each pair goes through :func:`grasp_vision.detector.detect_stereo` twice: as built (by
height and colour) and ``by_height=False`` (colour segments measured, the code before), the
two alternating ``--repeats`` times and the least time of each kept. Printed per set and
mode: boxes found (an object whose centroid lies on the box's true top face and whose
height is within 2 mm of the truth; Wilson 95 % interval), boxes with a published grasp,
objects measured standing where there is no box, each published contact's distance to its
box's true top outline (px: median, 95th percentile, largest, share within 2 px), and the
``stereo`` and ``segmentation`` stages' times (median and 95th percentile, each stage the least
of its repeats; the detection scored is that of the least ``stereo`` time); for the boxes only
their height shows (the first two sets) the colour mode is expected to find almost nothing.
``--before DIR
...``: earlier checkouts (``git worktree add DIR REV``), each in a worker process of its
own set up as its detector node is, run by height on the same pairs within the same
alternation. Results go to ``out/standing_bench.json`` (in the working directory).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys

import cv2
import numpy as np

if '--worker' not in sys.argv:  # a worker imports its checkout's package (PYTHONPATH)
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from detector_bench import as_the_node  # noqa: E402

from grasp_vision import detector, stereo, synthetic_stereo  # noqa: E402
from grasp_vision.camera import PinholeCamera  # noqa: E402
from grasp_vision.config import DetectorConfig  # noqa: E402

TOLERANCE_M = 0.002
MODES = {'height and colour': True, 'colour alone': False}


def crowded(rng: np.random.Generator) -> synthetic_stereo.StereoScene:
    """A grid of twenty boxes covering most of the view (module docstring)."""
    rotation, centre = synthetic_stereo.camera_pose(float(rng.uniform(0.0, 0.35)),
                                                    float(rng.uniform(-math.pi, math.pi)),
                                                    0.68)
    boxes = []
    for x in np.arange(-0.24, 0.25, 0.12):
        for y in np.arange(-0.18, 0.19, 0.12):
            boxes.append(synthetic_stereo.Box(
                (float(x), float(y)), (0.09, 0.09), float(rng.uniform(-0.3, 0.3)),
                float(rng.uniform(0.015, 0.045)),
                float(rng.choice([1.0, rng.uniform(0.4, 0.7), rng.uniform(1.3, 1.6)]))))
    return synthetic_stereo.render_pair(PinholeCamera(600.0, 600.0, 319.5, 239.5), 0.06,
                                        rotation, centre, 0.0, tuple(boxes),
                                        seed=int(rng.integers(0, 2 ** 31)), noise=2.0)


def true_tops(scene) -> list[np.ndarray]:
    points, label = synthetic_stereo.ray_cast(scene.rig.camera, scene.rotation, scene.centre,
                                              scene.table_height, scene.boxes,
                                              scene.left.shape[1], scene.left.shape[0])
    return [(label == k) & (np.abs(points[..., 2] - box.top) < 1e-7)
            for k, box in enumerate(scene.boxes)]


def summary(detection) -> dict:
    """What :func:`score` reads of a detection, as JSON: each object's id, centroid (px)
    and height (m, or None), each grasp's object and contact points (px)."""
    return {'objects': [[obj.object_id, *map(float, obj.centroid),
                         None if obj.height is None else obj.height.height_m]
                        for obj in detection.objects],
            'grasps': [[grasp.object_id, [list(map(float, contact.point))
                                          for contact in grasp.contacts]]
                       for grasp in detection.grasps]}


def score(scene, result: dict) -> dict:
    """Boxes found and grasped, objects where there is no box, contact distances (px), of a
    detection's :func:`summary`."""
    tops = true_tops(scene)
    edges = []
    for top in tops:
        found, _ = cv2.findContours(top.astype(np.uint8), cv2.RETR_EXTERNAL,
                                    cv2.CHAIN_APPROX_NONE)
        edges.append(np.vstack([c.reshape(-1, 2) for c in found]).astype(float) if found
                     else np.zeros((0, 2)))
    owner, extra = {}, 0
    height, width = tops[0].shape if tops else (0, 0)
    for object_id, u, v, measured in result['objects']:
        u, v = int(round(u)), int(round(v))
        box = next((k for k, top in enumerate(tops)
                    if 0 <= v < height and 0 <= u < width and top[v, u]), None)
        if box is None:
            extra += measured is not None
            continue
        true = scene.boxes[box].top - scene.table_height
        if measured is not None and abs(measured - true) <= TOLERANCE_M:
            owner[object_id] = box
    grasped, distances = set(), []
    for object_id, contacts in result['grasps']:
        box = owner.get(object_id)
        if box is None:
            continue
        grasped.add(box)
        distances.extend(float(np.hypot(*(edges[box] - np.array(point)).T).min())
                         for point in contacts if len(edges[box]))
    seen = [k for k, top in enumerate(tops) if top.sum() >= 300 and not (
        top[:2].any() or top[-2:].any() or top[:, :2].any() or top[:, -2:].any())]
    return {'boxes': len(seen), 'found': len(set(owner.values()) & set(seen)),
            'grasped': len(grasped & set(seen)), 'extra': extra, 'distances': distances}


def timed(left, right, rig, by_height: bool = True) -> tuple[dict, dict]:
    """The :data:`STAGES` times (ms) of one run of the detector on a pair, and the
    detection's :func:`summary`."""
    found = detector.detect_stereo(left, right, rig, DetectorConfig(), by_height=by_height)
    return stage_times(found), summary(found)


STAGES = ('stereo', 'segmentation')  # timed stages, the first deciding which run is kept


def stage_times(found) -> dict:
    return {stage: found.timing_ms.get(stage, math.nan) for stage in STAGES}


def worker(pairs_path: str) -> None:
    """An earlier checkout's detector (this process's ``grasp_vision``) on the saved pairs:
    ``index`` on stdin -> one JSON line (ms, summary) per run."""
    as_the_node(os.getcwd())
    print(json.dumps(os.path.dirname(os.path.abspath(detector.__file__))), flush=True)
    pairs = np.load(pairs_path)
    rig = stereo.StereoRig(PinholeCamera(*pairs['camera']), float(pairs['baseline']))
    for line in sys.stdin:
        index = int(line)
        left, right = pairs[f'left{index}'], pairs[f'right{index}']
        found = detector.detect_stereo(left, right, rig, DetectorConfig())
        print(json.dumps([stage_times(found), summary(found)]), flush=True)


class Earlier:
    """A worker process running an earlier checkout (``root``) on the saved pairs."""

    def __init__(self, root: str, pairs_path: str) -> None:
        self.process = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), '--worker', pairs_path],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=root,
            env=dict(os.environ, PYTHONPATH=root))
        package = json.loads(self.process.stdout.readline() or 'null')
        if package != os.path.join(root, 'grasp_vision'):
            raise RuntimeError(f'the worker for {root} imported grasp_vision from {package}')

    def time(self, index: int) -> tuple[float, dict]:
        self.process.stdin.write(f'{index}\n')
        self.process.stdin.flush()
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError("an earlier checkout's worker ended early")
        return tuple(json.loads(line))

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait(timeout=60)


def run(sets: dict, repeats: int, earlier: dict) -> dict:
    """Per set and mode (and earlier checkout), what :func:`score` counts and the times;
    ``earlier``: label -> :class:`Earlier`, each pair indexed in set order."""
    from population_bench import wilson  # (imports this checkout's packages)
    report, index = {}, 0
    modes = dict(MODES)
    modes.update(earlier)
    for name, scenes in sets.items():
        if not scenes:
            continue
        rows = {mode: {'boxes': 0, 'found': 0, 'grasped': 0, 'extra': 0, 'distances': [],
                       **{stage: [] for stage in STAGES}} for mode in modes}
        for scene in scenes:
            best = {mode: ({stage: math.inf for stage in STAGES}, None) for mode in modes}
            for _ in range(repeats):
                for mode, how in modes.items():
                    times, found = (timed(scene.left, scene.right, scene.rig, how)
                                    if isinstance(how, bool) else how.time(index))
                    least = {stage: min(times[stage], best[mode][0][stage])
                             for stage in STAGES}
                    keep = times[STAGES[0]] < best[mode][0][STAGES[0]]
                    best[mode] = (least, found if keep else best[mode][1])
            index += 1
            for mode, (times, found) in best.items():
                row = rows[mode]
                scored = score(scene, found)
                for key in ('boxes', 'found', 'grasped', 'extra'):
                    row[key] += scored[key]
                row['distances'] += scored['distances']
                for stage in STAGES:
                    row[stage].append(times[stage])
        report[name] = {}
        for mode, row in rows.items():
            distances = np.array(row['distances'])
            report[name][mode] = {
                'pairs': len(scenes), 'boxes': row['boxes'], 'found': row['found'],
                'found_wilson95': wilson(row['found'], row['boxes']),
                'grasped': row['grasped'], 'extra': row['extra'],
                'contacts': len(distances),
                'contact_px_median': float(np.median(distances)) if len(distances) else None,
                'contact_px_p95': float(np.percentile(distances, 95)) if len(
                    distances) else None,
                'contact_px_max': float(distances.max()) if len(distances) else None,
                'contacts_within_2px': float(np.mean(distances <= 2.0)) if len(
                    distances) else None,
                **{f'{stage}_ms_median': statistics.median(row[stage]) for stage in STAGES},
                **{f'{stage}_ms_p95': float(np.percentile(row[stage], 95))
                   for stage in STAGES},
            }
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--pairs', type=int, default=40)
    parser.add_argument('--thin', type=int, default=20)
    parser.add_argument('--crowded', type=int, default=6)
    parser.add_argument('--seed', type=int, default=4242)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--before', nargs='+', default=[],
                        help='checkouts of earlier code to time beside (git worktree add)')
    parser.add_argument('--worker', help=argparse.SUPPRESS)
    arguments = parser.parse_args()
    if arguments.worker:
        worker(arguments.worker)
        return
    as_the_node()
    rng = np.random.default_rng(arguments.seed)
    sets = {'8-60 mm': [synthetic_stereo.random_pair(rng) for _ in range(arguments.pairs)],
            '5-8 mm': [synthetic_stereo.random_pair(rng, thickness_range=(0.005, 0.008))
                       for _ in range(arguments.thin)],
            'crowded': [crowded(rng) for _ in range(arguments.crowded)]}
    os.makedirs('out', exist_ok=True)
    pairs_path = os.path.abspath(os.path.join('out', 'standing_bench_pairs.npz'))
    scenes = [scene for group in sets.values() for scene in group]
    camera = scenes[0].rig.camera if scenes else PinholeCamera(600.0, 600.0, 319.5, 239.5)
    np.savez(pairs_path, camera=[camera.fx, camera.fy, camera.cx, camera.cy],
             baseline=scenes[0].rig.baseline_m if scenes else 0.06,
             **{f'{side}{k}': getattr(scene, side) for k, scene in enumerate(scenes)
                for side in ('left', 'right')})
    earlier = {f'before ({os.path.basename(root.rstrip("/"))})': Earlier(os.path.abspath(root),
                                                                          pairs_path)
               for root in arguments.before}
    try:
        report = run(sets, arguments.repeats, earlier)
    finally:
        for process in earlier.values():
            process.close()
    for name, modes in report.items():
        for mode, row in modes.items():
            low, high = row['found_wilson95']
            contacts = ('no contacts' if not row['contacts'] else
                        f"{row['contacts']} contacts at {row['contact_px_median']:.2f} px "
                        f"median, {row['contact_px_p95']:.2f} p95, {row['contact_px_max']:.2f}"
                        f" max, {row['contacts_within_2px']:.0%} within 2 px")
            print(f"{name}, {mode}: {row['found']}/{row['boxes']} boxes found "
                  f"([{low:.0%}, {high:.0%}]), {row['grasped']} grasped, {row['extra']} "
                  f"standing where no box is; {contacts}; stereo {row['stereo_ms_median']:.1f}"
                  f" ms median, {row['stereo_ms_p95']:.1f} p95; segmentation "
                  f"{row['segmentation_ms_median']:.1f}, {row['segmentation_ms_p95']:.1f}")
    with open(os.path.join('out', 'standing_bench.json'), 'w', encoding='utf-8') as stream:
        json.dump({'arguments': vars(arguments), 'report': report}, stream, indent=1)


if __name__ == '__main__':
    main()
