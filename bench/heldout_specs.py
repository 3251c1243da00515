"""Write random held-out object specs (SPEC 5) for ``run_trials --objects DIR/*.json``.

    .venv/bin/python bench/heldout_specs.py --out DIR [--lying 32] [--standing 16] [--seed S]
        [--psi both|above|below] [--standing-depth LO HI]

Lying objects come from :func:`sim_bridge.library.random_lying` (eight kinds, with and
without holes, 1.2-3 cm thick); upright triangle prisms from
:func:`sim_bridge.library.random_standing_prism` at mu 0.3, above 2 atan mu (paper B's
capture, psi from 2 degrees above the boundary to 85 degrees), below it (a direct pinch, psi
from 10 degrees to 2 degrees below the boundary) or alternately both. Prints the paths.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

import numpy as np  # noqa: E402

from sim_bridge import library  # noqa: E402

MU = 0.3
DIRECT_RANGE_DEG = (10.0, math.degrees(2.0 * math.atan(MU)) - 2.0)


def documents(lying: int, standing: int, seed: int, psi: str = 'both',
              standing_depth_m: tuple[float, float] = (0.03, 0.05)) -> list[dict]:
    """The lying specs, then the standing ones (``psi`` both: capture and direct
    alternately)."""
    rng = np.random.default_rng(seed)
    found = [library.random_lying(rng, k) for k in range(lying)]
    for k in range(standing):
        below = psi == 'below' or (psi == 'both' and k % 2 == 1)
        found.append(library.random_standing_prism(rng, k, MU,
                                                   DIRECT_RANGE_DEG if below else None,
                                                   standing_depth_m))
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True, help='folder for the spec files')
    parser.add_argument('--lying', type=int, default=32)
    parser.add_argument('--standing', type=int, default=16)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--psi', choices=('both', 'above', 'below'), default='both',
                        help='standing prisms above 2 atan mu, below it, or alternately')
    parser.add_argument('--standing-depth', type=float, nargs=2, default=(0.03, 0.05),
                        metavar=('LO', 'HI'), help="standing prisms' depth range (m)")
    arguments = parser.parse_args()
    low, high = arguments.standing_depth
    if not 0.005 <= low <= high <= 0.1:
        parser.error('--standing-depth needs 0.005 <= LO <= HI <= 0.1 (m)')
    os.makedirs(arguments.out, exist_ok=True)
    for document in documents(arguments.lying, arguments.standing, arguments.seed,
                              arguments.psi, (low, high)):
        path = os.path.join(arguments.out, f"{document['name']}.json")
        with open(path, 'w', encoding='utf-8') as stream:
            json.dump(document, stream, indent=1)
        print(path)


if __name__ == '__main__':
    main()
