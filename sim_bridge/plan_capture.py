"""``plan_capture``: the planner's capture core on a known object spec (SPEC 5).

    plan_capture --object SPEC.json [--mu MU] [--hand-config FINGER_UNITS.yaml] [--json]

For a standing object (``standing: true``) it prints the strategy (``direct`` iff
psi <= 2 atan(mu)), the phases with the fingertip waypoints of the two-finger-unit hand
(world frame, the object placed at the spec's pose), their effort limits and every condition
checked, as one JSON document with ``--json`` or as text; ``within_reach`` says whether the
finger units can follow every waypoint (``reach_problems`` says where not). ``--mu`` is the
assumed friction coefficient (default: the spec's ``friction``). Lying objects are planned
from camera images by the planner node (SPEC 3.3); here they are refused with that reason
(exit 2).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

import numpy as np

from grasp_executor import capture, standing
from grasp_executor.hands import FingerUnitsModel, default_hand_config, load_finger_units
from sim_bridge.objects import ObjectSpec, load_spec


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


def spec_triangle(spec: ObjectSpec) -> capture.Triangle:
    """The triangle of a standing spec in the world x-z plane at the spec's pose (yaw 0)."""
    centroid = spec.mass_properties().centroid
    triangle = capture.triangle_of_outline(spec.outer, centroid)
    shift = np.array([spec.pose[0] - centroid[0], 0.0])
    return capture.Triangle(triangle.a + shift, triangle.left + shift, triangle.right + shift,
                            triangle.g + shift)


def plan_document(spec: ObjectSpec, mu: float, hand: FingerUnitsModel) -> dict:
    """The plan of a standing spec as a JSON-ready document."""
    triangle = spec_triangle(spec)
    contact_y = spec.pose[1]
    retract_y = standing.retract_y(contact_y + 0.5 * spec.thickness_m, hand.tip_radius)
    strategy, phases = standing.plan_standing(triangle, spec.mass_kg, mu, hand.tip_radius,
                                              contact_y, retract_y, hand.max_effort)
    problems = []
    for phase in phases:
        try:
            standing.joint_trajectory(hand, phase)
        except ValueError as error:
            problems.append(str(error))
    return _plain({'object': spec.name, 'mu': mu, 'strategy': strategy,
                   'within_reach': not problems, 'reach_problems': problems,
                   'top_angle_deg': math.degrees(triangle.top_angle),
                   'two_alpha_deg': math.degrees(2 * math.atan(mu)),
                   'phases': [{'name': p.name, 'targets': p.targets, 'conditions': p.conditions}
                              for p in phases]})


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='plan_capture', description=__doc__.splitlines()[0])
    parser.add_argument('--object', required=True, metavar='SPEC.json')
    parser.add_argument('--mu', type=float, help='assumed friction coefficient')
    parser.add_argument('--hand-config', default=default_hand_config('finger_units'),
                        metavar='FINGER_UNITS.yaml',
                        help='two-finger-unit hand description (default: %(default)s)')
    parser.add_argument('--json', action='store_true')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    arguments = build_parser().parse_args(argv)
    try:
        spec = load_spec(arguments.object)
        if not isinstance(spec, ObjectSpec) or not spec.standing:
            raise ValueError('only standing extruded objects are planned here; lying objects '
                             'are planned from camera images by the planner node (SPEC 3.3)')
        mu = spec.friction if arguments.mu is None else arguments.mu
        if not 0.0 < mu < 10.0:
            raise ValueError(f'mu must be in (0, 10), got {mu}')
        document = plan_document(spec, mu, load_finger_units(arguments.hand_config))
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
