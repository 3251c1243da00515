"""Closed-loop success on the built-in lying objects: this system against two baselines.

    .venv/bin/python bench/trials_bench.py [--seed N]

Runs ``run_trials`` (three node processes, the same sim and judge: lift, hold, shake) on
every lying spec of ``config/objects/`` three times: with the detector's robust triplets,
with baseline (a) ``centroid`` -- the Barrett's three fingers at 120 degrees round the
silhouette's centroid, no region analysis -- and baseline (b) ``antipodal`` -- the best
antipodal pinch of the same contours (F3 against F1 and F2 side by side). Upright prisms are
left out: the baselines change only the lying objects' grasp. Prints the success rate and the
median wall time per trial side by side, and each object's outcome.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
RUN_TRIALS = os.path.join(sys.prefix, 'lib', 'grasp_vision', 'run_trials')
SOURCES = (('this system', None), ('(a) centroid 120 deg', 'centroid'),
           ('(b) antipodal pinch', 'antipodal'))


def lying_specs() -> list[str]:
    paths = []
    for path in sorted(glob.glob(os.path.join(ROOT, 'config', 'objects', '*.json'))):
        with open(path, encoding='utf-8') as stream:
            if not json.load(stream).get('standing', False):
                paths.append(path)
    return paths


def run(paths: list[str], baseline: str | None, seed: int) -> list[dict]:
    command = [RUN_TRIALS, '--json', '--seed', str(seed), '--log-dir',
               tempfile.mkdtemp(prefix='trials_bench_'), '--objects', *paths]
    if baseline:
        command += ['--baseline', baseline]
    done = subprocess.run(command, capture_output=True, text=True, timeout=3600)
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith('{')]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=0)
    arguments = parser.parse_args()
    paths = lying_specs()
    outcomes = {}
    print(f'{"grasps from":<22} {"success":>12} {"median s/trial":>15}')
    for label, baseline in SOURCES:
        lines = run(paths, baseline, arguments.seed)
        trials = [line for line in lines if not line.get('summary')]
        summary = next((line for line in lines if line.get('summary')), {})
        outcomes[label] = {t['object']: t['success'] for t in trials}
        wins = sum(t['success'] for t in trials)
        print(f'{label:<22} {wins:>5}/{len(trials):<3} ({100 * wins / max(len(trials), 1):3.0f} %)'
              f' {summary.get("median_time_s", 0.0):>12.1f}', flush=True)
    print('\nper object (1 = lifted, held and shaken):')
    print(f'{"object":<18} ' + ' '.join(f'{label[:12]:>12}' for label, _ in SOURCES))
    for path in paths:
        name = os.path.splitext(os.path.basename(path))[0]
        print(f'{name:<18} ' + ' '.join(f'{int(outcomes[label].get(name, False)):>12}'
                                        for label, _ in SOURCES))


if __name__ == '__main__':
    main()
