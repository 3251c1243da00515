"""Detector core speed on synthetic 640x480 scenes, against a naive exhaustive baseline.

    .venv/bin/python bench/detector_bench.py [--scenes 40] [--repeats 3] [--baseline 4]

For each scene the core runs ``--repeats`` times; the per-scene time is the median of its
runs (``timing_ms.total``), and the median and 95th percentile over scenes are printed, with
the process's own wall time per image for comparison. The baseline takes the contour points
inside the same grasp regions every ``BASELINE_SPACING_PX`` and tests every triplet of them
one by one with the exact wrench test at the contacts (no regions, no culling, no
vectorisation across triplets); it runs on the first ``--baseline`` scenes only, and the
ratio is taken on those scenes. Results also go to ``out/detector_bench.json``.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import time

import numpy as np

from grasp_vision import detector, force_closure, synthetic
from grasp_vision.camera import PinholeCamera
from grasp_vision.config import DetectorConfig

BASELINE_SPACING_PX = 12


def naive_exhaustive(result: detector.Detection, mu: float) -> tuple[int, int]:
    """Test every triplet of region points of every object one at a time: (tested, passed)."""
    tested = passed = 0
    for obj in result.objects:
        points, normals = [], []
        for region in obj.regions:
            contour = obj.contours[region.contour]
            index = (region.start + np.arange(0, region.length, BASELINE_SPACING_PX)) % len(
                contour.points)
            points.extend(contour.points[index])
            normals.extend(contour.normals[index])
        for a, b, c in itertools.combinations(range(len(points)), 3):
            tested += 1
            contacts = np.array([points[a], points[b], points[c]])
            directions = np.array([normals[a], normals[b], normals[c]])
            passed += bool(force_closure.is_force_closure(contacts, directions, mu))
    return tested, passed


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenes', type=int, default=40)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--baseline', type=int, default=3)
    parser.add_argument('--seed', type=int, default=2024)
    arguments = parser.parse_args()
    if arguments.baseline < 1:
        parser.error('--baseline needs at least one scene (the speed-up is taken on them)')
    rng = np.random.default_rng(arguments.seed)
    scenes = [synthetic.random_scene(rng)[0] for _ in range(arguments.scenes)]
    camera = PinholeCamera.default_for(640, 480)
    config = DetectorConfig()
    detector.detect(scenes[0], camera, config)  # warm caches and lazy imports
    per_scene, wall, results = [], [], []
    for image in scenes:
        runs = []
        for _ in range(arguments.repeats):
            started = time.perf_counter()
            result = detector.detect(image, camera, config)
            wall.append((time.perf_counter() - started) * 1e3)
            runs.append(result.timing_ms['total'])
        per_scene.append(statistics.median(runs))
        results.append(result)
    baseline_ms, baseline_tested = [], 0
    for result in results[:arguments.baseline]:
        started = time.perf_counter()
        tested, _ = naive_exhaustive(result, config.friction_coefficient)
        baseline_ms.append((time.perf_counter() - started) * 1e3)
        baseline_tested += tested
    core_on_baseline = per_scene[:arguments.baseline]
    summary = {
        'scenes': arguments.scenes, 'repeats': arguments.repeats,
        'core_ms': {'median': statistics.median(per_scene), 'p95': percentile(per_scene, 95)},
        'wall_ms_per_image': statistics.median(wall),
        'grasps_per_scene': statistics.mean(len(r.grasps) for r in results),
        'baseline_scenes': len(baseline_ms),
        'baseline_ms': {'median': statistics.median(baseline_ms),
                        'p95': percentile(baseline_ms, 95)},
        'baseline_triplets_per_scene': baseline_tested / max(len(baseline_ms), 1),
        'speedup_median': statistics.median(baseline_ms) / statistics.median(core_on_baseline),
    }
    print(f'detector core, {arguments.scenes} synthetic 640x480 scenes x {arguments.repeats}:')
    print(f'  timing_ms.total  median {summary["core_ms"]["median"]:7.1f} ms   '
          f'p95 {summary["core_ms"]["p95"]:7.1f} ms   (wall per image '
          f'{summary["wall_ms_per_image"]:.1f} ms, {summary["grasps_per_scene"]:.1f} grasps)')
    print(f'naive exhaustive baseline, first {len(baseline_ms)} scenes '
          f'({summary["baseline_triplets_per_scene"]:.0f} point triplets each):')
    print(f'  median {summary["baseline_ms"]["median"]:9.1f} ms   p95 '
          f'{summary["baseline_ms"]["p95"]:9.1f} ms')
    print(f'  core median on the same scenes {statistics.median(core_on_baseline):.1f} ms: '
          f'{summary["speedup_median"]:.0f}x faster')
    os.makedirs('out', exist_ok=True)
    with open(os.path.join('out', 'detector_bench.json'), 'w', encoding='utf-8') as stream:
        json.dump(summary, stream, indent=1)


if __name__ == '__main__':
    main()
