"""Wall time of closed-loop trials, this checkout beside earlier ones, on the same objects.

    .venv/bin/python bench/trial_time_bench.py [--before DIR ...] [--per-family 1]
        [--split heldout] [--seed 9] [--repeats 2] [--run-trials-args "..."]

``run_trials`` (three node processes, the judge: lift, hold, shake) on lying objects of
:mod:`sim_bridge.population` (``--per-family`` of each family of ``--split``; held-out by
default, never tuned on), once per version per repeat, the versions alternating within
each repeat (the machine's load drifts by 20-40 % from one minute to the next). An earlier
version is a checkout (``git worktree add DIR REV``) run with this venv and ``PYTHONPATH``
set to it, so its nodes, config and runner are its own. Per version: trials lifted and the
median over objects of each object's least ``time_s`` over the repeats (run_trials' wall
time from the goal's start to the judge's verdict), and the median of all its trials.
The failed trials are listed (object, phase reached, error). Results go to
``out/trial_time_bench.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
sys.path.insert(0, ROOT)
RUN_TRIALS = os.path.join(sys.prefix, 'lib', 'grasp_vision', 'run_trials')

from sim_bridge import population  # noqa: E402


def write_specs(folder: str, split: str, per_family: int, seed: int) -> list[str]:
    paths = []
    for document in population.population(split, per_family, seed):
        path = os.path.join(folder, f"{document['name']}.json")
        with open(path, 'w', encoding='utf-8') as stream:
            json.dump(document, stream)
        paths.append(path)
    return paths


def run(root: str, paths: list[str], seed: int, extra: list[str]) -> list[dict]:
    """One run_trials of ``root``'s code on ``paths``: its trial lines."""
    env = dict(os.environ, PYTHONPATH=os.path.abspath(root))
    command = [RUN_TRIALS, '--json', '--seed', str(seed), '--log-dir',
               tempfile.mkdtemp(prefix='trial_time_bench_'), *extra, '--objects', *paths]
    done = subprocess.run(command, capture_output=True, text=True, timeout=7200, env=env,
                          cwd=root)
    lines = [json.loads(line) for line in done.stdout.splitlines() if line.startswith('{')]
    trials = [line for line in lines if not line.get('summary')]
    if not trials:
        raise RuntimeError(f'run_trials of {root} gave no trial: {done.stderr[-2000:]}')
    return trials


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--before', nargs='*', default=[], help='earlier checkouts')
    parser.add_argument('--split', choices=population.SPLITS, default='heldout')
    parser.add_argument('--per-family', type=int, default=1)
    parser.add_argument('--seed', type=int, default=9)
    parser.add_argument('--repeats', type=int, default=2)
    parser.add_argument('--run-trials-args', default='',
                        help='more run_trials arguments for every version, space-separated')
    arguments = parser.parse_args()
    folder = tempfile.mkdtemp(prefix='trial_time_specs_')
    paths = write_specs(folder, arguments.split, arguments.per_family, arguments.seed)
    versions = {'this checkout': ROOT}
    for before in arguments.before:
        versions[f'before ({os.path.basename(before.rstrip("/"))})'] = before
    extra = arguments.run_trials_args.split()
    runs: dict[str, list[list[dict]]] = {label: [] for label in versions}
    for repeat in range(arguments.repeats):
        order = list(versions) if repeat % 2 == 0 else list(reversed(versions))
        for label in order:
            runs[label].append(run(versions[label], paths, arguments.seed, extra))
            times = [t['time_s'] for t in runs[label][-1]]
            print(f'repeat {repeat}  {label:<24} median {statistics.median(times):5.1f} s',
                  flush=True)
    summary = {'objects': len(paths), 'split': arguments.split, 'seed': arguments.seed,
               'repeats': arguments.repeats, 'versions': {}}
    print(f'\n{len(paths)} objects ({arguments.split}, seed {arguments.seed}), '
          f'{arguments.repeats} repeats')
    print(f"{'version':<26}{'lifted':>12}{'median least s':>16}{'median all s':>14}")
    for label, repeats in runs.items():
        least = {}
        for trials in repeats:
            for trial in trials:
                least[trial['object']] = min(least.get(trial['object'], 1e9), trial['time_s'])
        every = [trial for trials in repeats for trial in trials]
        lifted = sum(trial['success'] for trial in every)
        row = {'lifted': lifted, 'trials': len(every),
               'median_least_s': statistics.median(least.values()),
               'median_all_s': statistics.median(t['time_s'] for t in every),
               'failures': [{key: trial.get(key) for key in ('object', 'phase_reached',
                                                             'time_s', 'error')}
                            for trial in every if not trial['success']]}
        summary['versions'][label] = row
        print(f"{label:<26}{f'{lifted}/{len(every)}':>12}{row['median_least_s']:>16.1f}"
              f"{row['median_all_s']:>14.1f}")
        for failure in row['failures']:
            print(f"    failed: {failure['object']} ({failure['phase_reached']}) "
                  f"{failure['error']}")
    os.makedirs(os.path.join(ROOT, 'out'), exist_ok=True)
    with open(os.path.join(ROOT, 'out', 'trial_time_bench.json'), 'w',
              encoding='utf-8') as stream:
        json.dump(summary, stream, indent=1)


if __name__ == '__main__':
    main()
