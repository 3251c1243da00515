"""Closed-loop success on a broad population of unseen lying objects, with two baselines.

    .venv/bin/python bench/population_bench.py [--split heldout|dev] [--per-family N]
        [--seed S] [--families convex,ring,...] [--sources detector,centroid,antipodal]
        [--mu MU] [--no-shake] [--no-tactile] [--save DIR] [--jsonl FILE] [--write-specs DIR]

The objects are :func:`sim_bridge.population.population` (eleven families, 4-12 cm across,
1.5-3 cm thick, pybullet_data ``random_urdfs`` silhouettes among them; tune on ``dev``,
report ``heldout``). Each object is rendered by the overhead camera, detected by the
detector's core (``config/detector.yaml``, the true object-plane depth, ``--mu``, default
0.6 as in ``config/trials.yaml``), planned by the planner's core from the detector's
triplets or by a baseline (``centroid``: three fingers at 120 degrees round the
silhouette's centroid; ``antipodal``: the outline's best antipodal pinch) and played on the
simulated Barrett hand by the planner's executor, in this process (the loop of
``run_trials`` without the middleware; ``--write-specs`` writes the objects as spec files
for ``run_trials --objects``). The judge is ``run_trials``' one: lifted at least 8 cm, then a
2 s hold and a +-2 cm shake at 2 Hz for 2 s with slip under 1 cm (``--no-shake``: the lift
only). Execution corrects by touch, as the planner node does by default
(``tactile_correction``; ``--no-tactile``: by effort alone). The sources run object by
object, interleaved.

Prints one line per trial, then per family and source the success count with its Wilson
95 % interval and the failures by class (no candidate, none reachable, collision, closing,
drop, slip).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from lying_sweep import FAILURES, ROOT, trial  # noqa: E402

from grasp_vision.config import load_params_file  # noqa: E402
from sim_bridge import population  # noqa: E402


def wilson(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (95 % by default) of a success rate."""
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    centre = p + z * z / (2 * trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials))
    scale = 1 + z * z / trials
    return (centre - half) / scale, (centre + half) / scale


def summary(rows: list[dict], sources: list[str]) -> str:
    """The per-family table: successes, Wilson interval and failure classes per source."""
    families = list(dict.fromkeys(r['family'] for r in rows))
    lines = [f"{'family':<13}" + ''.join(f'{s:>44}' for s in sources)]
    for family in families + ['ALL']:
        cells = []
        for source in sources:
            mine = [r for r in rows if r['source'] == source
                    and (family == 'ALL' or r['family'] == family)]
            ok = sum(r['success'] for r in mine)
            low, high = wilson(ok, len(mine))
            fails = {c: sum(r['failure'] == c for r in mine) for c in FAILURES}
            text = ' '.join(f'{c.split()[-1][:5]}{n}' for c, n in fails.items() if n)
            cells.append(f'{ok:>3}/{len(mine):<3} [{low:4.0%},{high:4.0%}] {text:<22}'[:43])
        lines.append(f'{family:<13}' + ''.join(f'{c:>44}' for c in cells))
    return '\n'.join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--split', choices=population.SPLITS, default='heldout')
    parser.add_argument('--per-family', type=int, default=19)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--families', default=','.join(population.FAMILIES))
    parser.add_argument('--sources', default='detector,centroid,antipodal')
    parser.add_argument('--mu', type=float, default=0.6)
    parser.add_argument('--no-shake', action='store_true')
    parser.add_argument('--no-tactile', action='store_true',
                        help='close by effort alone, without the corrections by touch')
    parser.add_argument('--save', default='', help='folder for annotated frames')
    parser.add_argument('--jsonl', default='', help='file for one JSON line per trial')
    parser.add_argument('--write-specs', default='',
                        help='write the objects as spec files here and exit')
    arguments = parser.parse_args()
    documents = population.population(arguments.split, arguments.per_family, arguments.seed,
                                      tuple(f for f in arguments.families.split(',') if f))
    if arguments.write_specs:
        os.makedirs(arguments.write_specs, exist_ok=True)
        for document in documents:
            path = os.path.join(arguments.write_specs, f"{document['name']}.json")
            with open(path, 'w', encoding='utf-8') as stream:
                json.dump(document, stream)
            print(path)
        return
    config = load_params_file(os.path.join(ROOT, 'config', 'detector.yaml'))
    sources = [s for s in arguments.sources.split(',') if s]
    rows: list[dict] = []
    started = time.monotonic()
    sink = open(arguments.jsonl, 'w', encoding='utf-8') if arguments.jsonl else None
    for document in documents:
        for source in sources:
            began = time.monotonic()
            ok, message, rise, failure = trial(document, config, arguments.mu,
                                               arguments.save or None,
                                               not arguments.no_shake, source,
                                               tactile=not arguments.no_tactile)
            row = {'object': document['name'], 'family': document['family'],
                   'source': source, 'success': ok, 'failure': failure,
                   'rise_m': round(rise, 4), 'message': message,
                   'wall_s': round(time.monotonic() - began, 2)}
            rows.append(row)
            if sink:
                sink.write(json.dumps(row) + '\n')
                sink.flush()
            print(f"{document['name']:<22} {source:<9} {'lifted' if ok else 'FAILED':<7}"
                  f"{failure or '':<15} {message}", flush=True)
    if sink:
        sink.close()
    print(summary(rows, sources))
    print(f'{len(documents)} objects ({arguments.split}, seed {arguments.seed}), '
          f'{time.monotonic() - started:.0f} s wall')


if __name__ == '__main__':
    main()
