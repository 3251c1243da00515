"""Tactile correction of position errors (#11): lying objects nudged after the frame their
plan came from, executed with and without the tactile pads, side by side; no ROS.

    .venv/bin/python bench/tactile_bench.py [--split heldout] [--per-family N] [--seed S]
        [--errors 0:0,0.01:0.15,0.02:0.3] [--families convex,ring] [--jsonl FILE]

Each object of :func:`sim_bridge.population.population` goes through the loop of
``bench/lying_sweep.py`` (render, detector, plan, execution, the judge's hold and shake);
for every error level E:R (metres, radians) the object is shifted by E in a direction drawn
from the seed and turned by +-R (the sign drawn too), the same draw with and without
tactile correction. Prints success per level with Wilson 95 % intervals, the failure classes,
and the corrections made.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

import numpy as np  # noqa: E402
import yaml  # noqa: E402
from lying_sweep import FAILURES, ROOT, trial  # noqa: E402
from population_bench import wilson  # noqa: E402

from grasp_executor import executor, tactile  # noqa: E402
from grasp_vision.config import load_params_file  # noqa: E402
from sim_bridge import population, trials  # noqa: E402


def parse_errors(text: str) -> list[tuple[float, float]]:
    """'E:R,E:R' as [(metres, radians), ...]."""
    levels = []
    for item in text.split(','):
        shift, _, turn = item.partition(':')
        levels.append((float(shift), float(turn or 0.0)))
    return levels


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--split', choices=population.SPLITS, default='heldout')
    parser.add_argument('--per-family', type=int, default=2)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--families', default=','.join(population.FAMILIES))
    parser.add_argument('--errors', default='0:0,0.01:0.15,0.02:0.3')
    parser.add_argument('--mu', type=float, default=0.6)
    parser.add_argument('--modes', default='tactile,none',
                        help='tactile (corrections on), none (effort sensing only)')
    parser.add_argument('--jsonl', default='')
    parser.add_argument('--set', action='append', default=[], metavar='MODULE.NAME=VALUE',
                        help='override a constant of grasp_executor.executor or .tactile '
                        '(e.g. executor.REGRASPS=0), to compare variants')
    arguments = parser.parse_args()
    for item in arguments.set:
        target, _, value = item.partition('=')
        module, _, name = target.partition('.')
        owner = {'executor': executor, 'tactile': tactile}[module]
        if not hasattr(owner, name):
            parser.error(f'--set: {module} has no {name}')
        setattr(owner, name, yaml.safe_load(value))
    documents = population.population(arguments.split, arguments.per_family, arguments.seed,
                                      tuple(f for f in arguments.families.split(',') if f))
    config = load_params_file(os.path.join(ROOT, 'config', 'detector.yaml'))
    levels = parse_errors(arguments.errors)
    modes = [m for m in arguments.modes.split(',') if m]
    rng = np.random.default_rng(arguments.seed)
    rows = []
    sink = open(arguments.jsonl, 'w', encoding='utf-8') if arguments.jsonl else None
    started = time.monotonic()
    for document in documents:
        for shift, turn in levels:
            nudge = trials.draw_nudge(rng, shift, turn)
            for mode in modes:
                corrections: list = []
                ok, message, _, failure = trial(document, config, arguments.mu, None, True,
                                                'detector', nudge, mode == 'tactile',
                                                corrections)
                row = {'object': document['name'], 'family': document['family'],
                       'pose_error_m': shift, 'yaw_error_rad': turn, 'mode': mode,
                       'nudge': [round(v, 4) for v in nudge], 'success': ok,
                       'failure': failure, 'corrections': len(corrections),
                       'correction_kinds': [kind for kind, _ in corrections],
                       'message': message}
                rows.append(row)
                if sink:
                    sink.write(json.dumps(row) + '\n')
                    sink.flush()
                print(f"{document['name']:<22} {shift * 1e3:4.0f} mm {turn:4.2f} rad {mode:<8}"
                      f"{'lifted' if ok else 'FAILED':<7} {failure or '':<15} "
                      f"{len(corrections)} corr  {message}", flush=True)
    if sink:
        sink.close()
    print(f"{'error':<16}" + ''.join(f'{m:>40}' for m in modes))
    for shift, turn in levels:
        cells = []
        for mode in modes:
            mine = [r for r in rows if r['mode'] == mode and r['pose_error_m'] == shift
                    and r['yaw_error_rad'] == turn]
            ok = sum(r['success'] for r in mine)
            low, high = wilson(ok, len(mine))
            fails = ' '.join(f'{c.split()[-1][:5]}{n}' for c in FAILURES
                             if (n := sum(r['failure'] == c for r in mine)))
            cells.append(f'{ok:>3}/{len(mine):<3} [{low:4.0%},{high:4.0%}] {fails}'[:39])
        print(f'{shift * 1e3:4.0f} mm {turn:4.2f} rad ' + ''.join(f'{c:>40}' for c in cells))
    print(f'{len(documents)} objects ({arguments.split}, seed {arguments.seed}), '
          f'{time.monotonic() - started:.0f} s wall')


if __name__ == '__main__':
    main()
