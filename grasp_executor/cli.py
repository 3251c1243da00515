"""``plan_capture``: the planner's capture core on a known object spec (SPEC 5).

    plan_capture --object SPEC.json [--mu MU] [--json]

For a standing object (``standing: true``) it prints the strategy (``direct`` iff
psi <= 2 atan(mu)), the phases with their finger targets and every condition checked, as one
JSON document with ``--json`` or as text. ``--mu`` is the assumed friction coefficient
(default: the spec's ``friction``). Lying objects need the Barrett finger configuration of
SPEC 3.3, which this tool does not plan yet: they are refused with that reason (exit 2).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

import numpy as np

from grasp_executor import capture
from sim_bridge.objects import ObjectSpec, load_spec, mass_properties


def _plain(value):
    if isinstance(value, (np.floating, float)):
        return round(float(value), 6)
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.ndarray, list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {key: _plain(v) for key, v in value.items()}
    return value


def plan_document(spec: ObjectSpec, mu: float) -> dict:
    """The plan of a standing spec as a JSON-ready document."""
    triangle = capture.triangle_of_outline(spec.outer, mass_properties(spec).centroid)
    strategy, phases = capture.plan(triangle, spec.mass_kg, mu)
    return _plain({'object': spec.name, 'mu': mu, 'strategy': strategy,
                   'top_angle_deg': math.degrees(triangle.top_angle),
                   'two_alpha_deg': math.degrees(2 * math.atan(mu)),
                   'phases': [{'name': p.name, 'targets': p.targets, 'conditions': p.conditions}
                              for p in phases]})


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='plan_capture', description=__doc__.splitlines()[0])
    parser.add_argument('--object', required=True, metavar='SPEC.json')
    parser.add_argument('--mu', type=float, help='assumed friction coefficient')
    parser.add_argument('--json', action='store_true')
    arguments = parser.parse_args(argv)
    try:
        spec = load_spec(arguments.object)
        if not isinstance(spec, ObjectSpec) or not spec.standing:
            raise ValueError('only standing extruded objects are planned here so far; lying '
                             'objects need the Barrett finger configuration (SPEC 3.3)')
        mu = spec.friction if arguments.mu is None else arguments.mu
        if not 0.0 < mu < 10.0:
            raise ValueError(f'mu must be in (0, 10), got {mu}')
        document = plan_document(spec, mu)
    except (ValueError, OSError) as error:
        print(f'plan_capture: {error}', file=sys.stderr)
        return 2
    if arguments.json:
        print(json.dumps(document))
        return 0
    print(f"{document['object']}: {document['strategy']} (psi {document['top_angle_deg']:.1f} "
          f"deg, 2 alpha {document['two_alpha_deg']:.1f} deg at mu {mu})")
    for phase in document['phases']:
        print(f"  {phase['name']}: targets {phase['targets']}; checked {phase['conditions']}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
