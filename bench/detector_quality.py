"""Acceptance-style check of the detector on seeded random scenes, through the real CLI.

    .venv/bin/python bench/detector_quality.py [--images 60] [--seed 77]

Writes varied synthetic 640x480 scenes (convex and concave polygons, ellipses, plates and
rings with off-centre holes, frames, letters; textured tables, gradients, shadows, blur,
noise) with the issue's parameters (mu 0.4, finger 0.02 m, tolerance 0.004 m, curvature
threshold 25 1/m, fx = fy = 600 px at 0.5 m) as files under ``out/quality/``, runs
``detect_image --json`` on all of them in one process, and judges every reported grasp
against the true outlines with :mod:`grasp_vision.groundtruth`. Prints the share of images
with at least one valid grasp, the share of valid grasps, the share of holed objects with an
expanding grasp on the hole, and ``timing_ms.total`` (median, p95) next to the process's wall
time per image.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

from grasp_vision import cli, groundtruth, synthetic
from grasp_vision.camera import PinholeCamera, write_camera_yaml

PARAMS = """/**:
  ros__parameters:
    friction_coefficient: 0.4
    finger_width_m: 0.02
    position_tolerance_m: 0.004
    curvature_threshold: 25.0
    object_plane_depth_m: 0.5
"""
FINGER_PX = 0.02 / (0.5 / 600.0)


def write_scenes(folder: str, count: int, seed: int) -> dict[str, list[synthetic.Shape]]:
    os.makedirs(folder, exist_ok=True)
    rng = np.random.default_rng(seed)
    truth = {}
    for index in range(count):
        image, shapes = synthetic.random_scene(rng, varied=True)
        path = os.path.join(folder, f'scene{index:03d}.png')
        cli.write_rgb(path, image)
        truth[path] = shapes
    write_camera_yaml(os.path.join(folder, 'camera.yaml'),
                      PinholeCamera(600.0, 600.0, 319.5, 239.5), 640, 480)
    with open(os.path.join(folder, 'params.yaml'), 'w', encoding='utf-8') as stream:
        stream.write(PARAMS)
    return truth


def expands_on_hole(document: dict, hole: np.ndarray) -> bool:
    boundary = groundtruth.Boundary.of([synthetic.Shape('hole', hole)])
    return any(grasp['kind'] == 'expand' and (boundary.nearest(np.array(
        [c['point_px'] for c in grasp['contacts']]))[0] < 2.5).all()
        for grasp in document['grasps'])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--images', type=int, default=60)
    parser.add_argument('--seed', type=int, default=77)
    arguments = parser.parse_args()
    folder = os.path.join('out', 'quality')
    truth = write_scenes(folder, arguments.images, arguments.seed)
    command = [sys.executable, '-m', 'grasp_vision.cli', '--json',
               '--camera-info', os.path.join(folder, 'camera.yaml'),
               '--params-file', os.path.join(folder, 'params.yaml'), *truth]
    started = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=True)
    wall_ms = (time.perf_counter() - started) * 1e3 / arguments.images
    documents = [json.loads(line) for line in done.stdout.splitlines()]
    with_valid = valid = reported = holes = holes_expanded = 0
    for document in documents:
        shapes = truth[document['image']]
        boundary = groundtruth.Boundary.of(shapes)
        good = [not groundtruth.grasp_problems(g, boundary, 0.4, FINGER_PX)
                for g in document['grasps']]
        with_valid += any(good)
        valid += sum(good)
        reported += len(good)
        for shape in shapes:
            if shape.holes:
                holes += 1
                holes_expanded += expands_on_hole(document, shape.holes[0])
    timing = [d['timing_ms']['total'] for d in documents]
    print(f'{len(documents)} images: {with_valid / len(documents):.0%} with a valid grasp; '
          f'{valid}/{reported} grasps valid ({valid / max(reported, 1):.1%}); '
          f'{holes_expanded}/{holes} holed objects with an expanding grasp on the hole')
    print(f'timing_ms.total median {np.median(timing):.1f} ms, p95 '
          f'{np.percentile(timing, 95):.1f} ms; process wall time {wall_ms:.1f} ms per image '
          '(start-up, image reading and JSON included)')


if __name__ == '__main__':
    main()
