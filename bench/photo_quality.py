"""The detector on photographs: a real one with traced outlines and photograph-like renders.

    .venv/bin/python bench/photo_quality.py [--renders 8] [--seed 5] [--mesh-cells 0 12]
                                            [--before DIR]

Images: ``test/data/coins.png`` (a real photograph of 24 coins on cloth under uneven light;
outlines traced independently of the detector, see ``test/data/coins_truth.json``) and
``--renders`` frames of :func:`grasp_vision.synthetic.tabletop_photo` (24 small objects each:
embossed relief, highlights, vignetting, uneven light, touching neighbours; exact truth).
They are written under ``out/photo/`` and run through ``detect_image --json`` once per
``--mesh-cells`` value (the ``background_mesh_cells`` parameter), and, with ``--before DIR``
(a checkout of earlier code), through that code's CLI on the same files, in the same run.

Per configuration and image set it prints: the published grasps; the share *on the true
outline* (every contact within 2 px of it); the share *valid* (on the outline, directions
and regions right, force-closure for every choice in the regions and at ``mu_min``:
:func:`grasp_vision.groundtruth.grasp_problems` at 2 px); the objects with at least one valid
grasp; and ``timing_ms.total`` per object (median over images).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

from grasp_vision import cli, groundtruth, synthetic
from grasp_vision.camera import PinholeCamera, write_camera_yaml
from grasp_vision.config import DetectorConfig

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test', 'data')
MAX_DISTANCE_PX = 2.0
FOCAL_PX = 600.0




def write_images(folder: str, renders: int, seed: int) -> dict[str, list[synthetic.Shape]]:
    os.makedirs(folder, exist_ok=True)
    coins = os.path.join(folder, 'coins.png')
    cli.write_rgb(coins, cli.read_image(os.path.join(DATA, 'coins.png'))[..., None].repeat(3, 2))
    truth = {coins: groundtruth.load_outlines(os.path.join(DATA, 'coins_truth.json'))}
    rng = np.random.default_rng(seed)
    for index in range(renders):
        image, shapes = synthetic.tabletop_photo(rng)
        path = os.path.join(folder, f'render{index:02d}.png')
        cli.write_rgb(path, image if image.ndim == 3 else image[..., None].repeat(3, 2))
        truth[path] = shapes
    return truth


def write_setup(folder: str, mesh_cells: int, width: int, height: int) -> tuple[str, str]:
    camera = os.path.join(folder, f'camera_{width}x{height}.yaml')
    write_camera_yaml(camera, PinholeCamera(FOCAL_PX, FOCAL_PX, (width - 1) / 2,
                                            (height - 1) / 2), width, height)
    params = os.path.join(folder, f'params_{mesh_cells}.yaml')
    lines = ['/**:', '  ros__parameters:']
    if mesh_cells:
        lines.append(f'    background_mesh_cells: {mesh_cells}')
    with open(params, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
    return camera, params


def run_cli(root: str, images: list[str], camera: str, params: str) -> list[dict]:
    environment = dict(os.environ, PYTHONPATH=root)
    done = subprocess.run([sys.executable, '-m', 'grasp_vision.cli', '--json', '--camera-info',
                           os.path.abspath(camera), '--params-file', os.path.abspath(params),
                           *map(os.path.abspath, images)],
                          capture_output=True, text=True, env=environment, cwd=root,
                          check=False)
    documents = [json.loads(line) for line in done.stdout.splitlines() if line.strip()]
    if len(documents) != len(images):
        raise RuntimeError(f'detect_image gave {len(documents)} documents for {len(images)} '
                           f'images: {done.stderr[-2000:]}')
    return documents


def judge(document: dict, shapes: list[synthetic.Shape], mu: float, finger_px: float
          ) -> dict:
    """Counts for one image: grasps, on the outline, valid; objects with a valid grasp."""
    tally = groundtruth.tally_objects(document, shapes, mu, finger_px, MAX_DISTANCE_PX)
    objects = max(len(document['objects']), 1)
    return {'grasps': len(document['grasps']), 'on_outline': tally.on_any_outline,
            'valid': tally.valid, 'objects_held': tally.objects_held, 'objects': len(shapes),
            'ms_per_object': document['timing_ms']['total'] / objects}


def report(label: str, rows: list[dict]) -> None:
    total = {key: sum(row[key] for row in rows) for key in
             ('grasps', 'on_outline', 'valid', 'objects_held', 'objects')}
    grasps = max(total['grasps'], 1)
    print(f'  {label:26s} {total["grasps"]:5d} grasps, {total["on_outline"] / grasps:6.1%} on '
          f'the outline, {total["valid"] / grasps:6.1%} valid; objects with a valid grasp '
          f'{total["objects_held"]:3d}/{total["objects"]:3d}; '
          f'{np.median([row["ms_per_object"] for row in rows]):5.2f} ms/object')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--renders', type=int, default=8)
    parser.add_argument('--seed', type=int, default=5)
    parser.add_argument('--mesh-cells', type=int, nargs='+', default=[0, 12])
    parser.add_argument('--before', help='a checkout of earlier code to run beside')
    arguments = parser.parse_args()
    folder = os.path.join('out', 'photo')
    truth = write_images(folder, arguments.renders, arguments.seed)
    config = DetectorConfig()
    finger_px = config.finger_width_m / (config.object_plane_depth_m / FOCAL_PX)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    runs = [(f'mesh cells {cells}', here, cells) for cells in arguments.mesh_cells]
    if arguments.before:
        runs.insert(0, ('before (' + os.path.basename(arguments.before.rstrip('/')) + ')',
                        arguments.before, 0))
    by_size: dict[tuple[int, int], list[str]] = {}
    for path in truth:
        height, width = cli.read_image(path).shape[:2]
        by_size.setdefault((width, height), []).append(path)
    for label, root, cells in runs:
        rows: dict[str, dict] = {}
        for (width, height), images in by_size.items():
            camera, params = write_setup(folder, cells, width, height)
            for path, document in zip(images, run_cli(root, images, camera, params),
                                      strict=True):
                rows[path] = judge(document, truth[path], config.friction_coefficient,
                                   finger_px)
        print(label)
        coins = [row for path, row in rows.items() if path.endswith('coins.png')]
        renders = [row for path, row in rows.items() if not path.endswith('coins.png')]
        report('real photograph (coins)', coins)
        report(f'renders ({len(renders)})', renders)


if __name__ == '__main__':
    main()
