"""The stereo core's table height, object thickness and time on ray-cast textured pairs.

    .venv/bin/python bench/stereo_bench.py [--pairs 40] [--thin 20] [--seed 31] [--repeats 3]

Pairs from :func:`grasp_vision.synthetic_stereo.random_pair` (640x480, f 600 px, baseline
6 cm, camera 0.68 m above the floor and tilted up to 0.35 rad, the table top 0-8 cm high,
1-3 boxes; 2 grey levels of sensor noise): ``--pairs`` with boxes 8-60 mm thick and
``--thin`` with boxes 5-8 mm thick, seed ``--seed``. Each goes through
:func:`grasp_vision.stereo.measure` with the boxes' true masks (the stereo geometry alone,
not the segmentation). Printed: the share of pairs whose table height (the camera's height
above the table, against the truth) is within 2 mm, the share of boxes whose thickness is
within 2 mm, the largest errors, and ``measure``'s time per pair (median and 95th percentile
over the pairs of the least of ``--repeats`` runs each; the machine's load only adds time).
Results go to ``out/stereo_bench.json`` (in the working directory).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from detector_bench import as_the_node  # noqa: E402

from grasp_vision import stereo, synthetic_stereo  # noqa: E402

TOLERANCE_M = 0.002


def run(pairs: int, thin: int, seed: int, repeats: int) -> dict:
    rng = np.random.default_rng(seed)
    sets = {'8-60 mm': [synthetic_stereo.random_pair(rng) for _ in range(pairs)],
            '5-8 mm': [synthetic_stereo.random_pair(rng, thickness_range=(0.005, 0.008))
                       for _ in range(thin)]}
    report = {}
    for name, scenes in sets.items():
        table_errors, thickness_errors, unmeasured, times = [], [], 0, []
        for scene in scenes:
            best = np.inf
            for _ in range(repeats):
                started = time.perf_counter()
                found = stereo.measure(scene.left, scene.right, scene.rig, list(scene.masks))
                best = min(best, time.perf_counter() - started)
            times.append(best * 1e3)
            if found.plane is None:
                unmeasured += 1 + len(scene.boxes)
                continue
            table_errors.append(found.plane.offset - scene.camera_height)
            for box, height in zip(scene.boxes, found.heights, strict=True):
                if height is None:
                    unmeasured += 1
                    continue
                thickness_errors.append(height.height_m - (box.top - scene.table_height))
        table_errors, thickness_errors = np.abs(table_errors), np.abs(thickness_errors)
        boxes = sum(len(scene.boxes) for scene in scenes)
        report[name] = {
            'pairs': len(scenes), 'boxes': boxes, 'unmeasured': unmeasured,
            'table_within_2mm': float(np.mean(table_errors <= TOLERANCE_M)) if len(
                table_errors) else 0.0,
            'thickness_within_2mm': float(np.sum(thickness_errors <= TOLERANCE_M) / boxes),
            'table_error_max_mm': float(table_errors.max() * 1e3) if len(table_errors) else None,
            'thickness_error_max_mm': float(thickness_errors.max() * 1e3) if len(
                thickness_errors) else None,
            'thickness_error_median_mm': float(np.median(thickness_errors) * 1e3) if len(
                thickness_errors) else None,
            'time_ms_median': statistics.median(times),
            'time_ms_p95': float(np.percentile(times, 95)),
        }
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--pairs', type=int, default=40)
    parser.add_argument('--thin', type=int, default=20)
    parser.add_argument('--seed', type=int, default=31)
    parser.add_argument('--repeats', type=int, default=3)
    arguments = parser.parse_args()
    as_the_node()
    report = run(arguments.pairs, arguments.thin, arguments.seed, arguments.repeats)
    for name, row in report.items():
        print(f"{name}: {row['pairs']} pairs, {row['boxes']} boxes ({row['unmeasured']} "
              f"unmeasured): table within 2 mm {row['table_within_2mm']:.0%} (max "
              f"{row['table_error_max_mm']:.2f} mm), thickness within 2 mm "
              f"{row['thickness_within_2mm']:.0%} (median {row['thickness_error_median_mm']:.2f}"
              f", max {row['thickness_error_max_mm']:.2f} mm); measure "
              f"{row['time_ms_median']:.1f} ms median, {row['time_ms_p95']:.1f} ms p95")
    os.makedirs('out', exist_ok=True)
    with open(os.path.join('out', 'stereo_bench.json'), 'w', encoding='utf-8') as stream:
        json.dump({'arguments': vars(arguments), 'report': report}, stream, indent=1)


if __name__ == '__main__':
    main()
