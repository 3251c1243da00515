"""The stereo core's table height and object heights on PyBullet's renders of unseen objects.

    .venv/bin/python bench/sim_stereo_bench.py [--split heldout|dev] [--per-family 4]
        [--thin-per-family 2] [--seed 7] [--save DIR]

Objects: :func:`sim_bridge.population.population` of ``--split`` (eleven families, 4-12 cm
across; tune on ``dev``, report ``heldout``), each given a thickness drawn from 8-60 mm
(``--per-family`` objects per family) or 5-8 mm (``--thin-per-family``), laid on a textured
table (:func:`sim_bridge.world.write_texture`) whose top is 0-8 cm high, and seen by a stereo
pair (baseline 6 cm, 640x480, the sim's intrinsics) 0.6 m from the object, its axis tilted
0-0.35 rad off the vertical towards a random azimuth. The object settles for 0.3 s first,
so an object that topples is measured as it lies. The pair goes through
:func:`grasp_vision.stereo.measure` with the object's true mask (the renderer's body ids:
the stereo geometry alone, not the segmentation). The truth: the table's distance from the
left camera, and the object's top above the table from its bounding box in the world.

Prints per family the share of objects whose table height and top height are within 2 mm,
with Wilson 95 % intervals, the unmeasured ones, the largest errors and ``measure``'s time
(single runs: this bench is about accuracy; ``bench/stereo_bench.py`` times). ``--save DIR``
writes each pair as a PNG. Results go to ``out/sim_stereo_bench.json`` (working directory).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from population_bench import wilson  # noqa: E402

from grasp_vision import stereo  # noqa: E402
from sim_bridge import bodies, population, world  # noqa: E402
from sim_bridge.objects import spec_from_document  # noqa: E402

TOLERANCE_M = 0.002
BASELINE_M = 0.06
DISTANCE_M = 0.6
SETS = {'8-60 mm': (0.008, 0.060), '5-8 mm': (0.005, 0.008)}


def true_top(sim: world.SimWorld, body: int, spec) -> float:
    """The highest point (world z, m) of an extruded body's outline as it lies (either cap:
    a toppled body may lie on its top)."""
    return max(float(bodies.cap_outline(sim.bullet, sim.client, body, spec, cap)[0][:, 2].max())
               for cap in (1.0, -1.0))


def trial(sim: world.SimWorld, document: dict, thickness: float, rng: np.random.Generator,
          index: int, save: str | None) -> dict:
    table = float(rng.uniform(0.0, 0.08))
    tilt, azimuth = float(rng.uniform(0.0, 0.35)), float(rng.uniform(0.0, 2 * np.pi))
    sim.reset(texture_seed=index, table_height_m=table)
    spec = spec_from_document({**document, 'thickness_m': thickness})
    body = sim.add_object(spec)
    sim.step(0.3)
    position, _ = sim.bullet.getBasePositionAndOrientation(body, physicsClientId=sim.client)
    camera = world.tilted_camera(tilt, azimuth, DISTANCE_M, (position[0], position[1], table))
    left_camera, right_camera = world.stereo_pair(camera, BASELINE_M)
    left, ids = sim.render(left_camera)
    right, _ = sim.render(right_camera)
    if save:
        cv2.imwrite(os.path.join(save, f"{document['name']}.png"),
                    np.hstack([left, right])[..., ::-1])
    grey = [cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) for image in (left, right)]
    started = time.perf_counter()
    rig = stereo.StereoRig.from_projections(*world.stereo_projections(left_camera,
                                                                       BASELINE_M))
    found = stereo.measure(grey[0], grey[1], rig, [ids == body])
    elapsed = time.perf_counter() - started
    top = true_top(sim, body, spec) - table
    row = {'name': document['name'], 'table_m': table, 'tilt_rad': tilt, 'top_true_m': top,
           'time_ms': elapsed * 1e3,
           'table_error_m': None, 'top_error_m': None}
    if found.plane is not None:
        row['table_error_m'] = found.plane.offset - (left_camera.position[2] - table)
    if found.heights[0] is not None:
        row['top_error_m'] = found.heights[0].height_m - top
    return row


def summarise(rows: list[dict]) -> dict:
    measured = [r for r in rows if r['table_error_m'] is not None and r['top_error_m'] is not None]
    table_ok = sum(bool(abs(r['table_error_m']) <= TOLERANCE_M) for r in measured)
    top_ok = sum(bool(abs(r['top_error_m']) <= TOLERANCE_M) for r in measured)
    return {'objects': len(rows), 'unmeasured': len(rows) - len(measured),
            'table_within_2mm': table_ok, 'table_interval': wilson(table_ok, len(rows)),
            'top_within_2mm': top_ok, 'top_interval': wilson(top_ok, len(rows)),
            'table_error_max_mm': max((abs(r['table_error_m']) * 1e3 for r in measured),
                                      default=None),
            'top_error_max_mm': max((abs(r['top_error_m']) * 1e3 for r in measured),
                                    default=None),
            'time_ms_median': statistics.median(r['time_ms'] for r in rows)}


def run(split: str, per_family: int, thin_per_family: int, seed: int,
        save: str | None) -> dict:
    rng = np.random.default_rng(seed)
    sim = world.SimWorld()
    report = {}
    try:
        for name, count in (('8-60 mm', per_family), ('5-8 mm', thin_per_family)):
            if count <= 0:
                continue
            documents = population.population(split, count, seed=seed + len(report))
            rows = []
            for index, document in enumerate(documents):
                row = trial(sim, document, float(rng.uniform(*SETS[name])), rng, index, save)
                rows.append({**row, 'family': document['name'].split(f'_{split}_')[0]})
            families = sorted({r['family'] for r in rows})
            report[name] = {'all': summarise(rows),
                            'families': {f: summarise([r for r in rows if r['family'] == f])
                                         for f in families},
                            'trials': rows}
    finally:
        sim.close()
    return report


def _line(label: str, row: dict) -> str:
    def share(key):
        low, high = row[key.replace('within_2mm', 'interval')]
        return f"{row[key]}/{row['objects']} [{low:.0%}, {high:.0%}]"
    worst = ('' if row['top_error_max_mm'] is None else
             f"; max errors table {row['table_error_max_mm']:.2f} mm, top "
             f"{row['top_error_max_mm']:.2f} mm")
    return (f"{label:>14}: table within 2 mm {share('table_within_2mm')}, top within 2 mm "
            f"{share('top_within_2mm')}, {row['unmeasured']} unmeasured{worst}, measure "
            f"{row['time_ms_median']:.1f} ms median")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--split', choices=population.SPLITS, default='heldout')
    parser.add_argument('--per-family', type=int, default=4)
    parser.add_argument('--thin-per-family', type=int, default=2)
    parser.add_argument('--seed', type=int, default=7)
    parser.add_argument('--save', default=None)
    arguments = parser.parse_args()
    if arguments.save:
        os.makedirs(arguments.save, exist_ok=True)
    report = run(arguments.split, arguments.per_family, arguments.thin_per_family,
                 arguments.seed, arguments.save)
    for name, section in report.items():
        print(f'objects {name} thick ({arguments.split}):')
        print(_line('all', section['all']))
        for family, row in section['families'].items():
            print(_line(family, row))
    os.makedirs('out', exist_ok=True)
    with open(os.path.join('out', 'sim_stereo_bench.json'), 'w', encoding='utf-8') as stream:
        json.dump({'arguments': vars(arguments), 'report': report}, stream, indent=1)


if __name__ == '__main__':
    main()
