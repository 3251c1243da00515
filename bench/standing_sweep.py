"""Paper B's capture on random upright prisms in PyBullet, from the known outline (no ROS).

    .venv/bin/python bench/standing_sweep.py [--count N] [--seed S]

Each prism (:func:`sim_bridge.library.random_standing_prism`, mu 0.3 or 0.5, psi above
2 atan mu) is planned by :func:`grasp_executor.standing.plan_standing` from its exact outline
with the object's own mass, and played on the simulated finger units by the same executor the
planner node uses; success: the centre of mass ends at least 0.08 m higher. This isolates the
capture itself from vision (``bench/planner_trials.py`` measures the whole loop).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

import numpy as np  # noqa: E402

from grasp_executor import executor, hands, standing  # noqa: E402
from sim_bridge import bodies, finger_units, hand_sim, library, plan_capture, world  # noqa: E402
from sim_bridge.objects import spec_from_document  # noqa: E402

UNITS = hands.load_finger_units(hands.default_hand_config('finger_units'))


def trial(document: dict) -> tuple[bool, str, float]:
    spec = spec_from_document(document)
    sim = world.SimWorld()
    try:
        body = sim.add_object(spec)
        units = finger_units.SimFingerUnits(sim, UNITS)
        sim.step(0.3)
        start = bodies.body_pose(sim.bullet, sim.client, body)[0][2]
        back = 0.5 * spec.thickness_m
        strategy, phases = standing.plan_standing(
            plan_capture.spec_triangle(spec), spec.mass_kg, spec.friction, UNITS.tip_radius, 0.0,
            standing.retract_y(back, UNITS.tip_radius), UNITS.max_effort)
        ok, phase, message = executor.execute_waypoints(hand_sim.InProcessRobot(units), UNITS,
                                                        phases)
        rise = float(bodies.body_pose(sim.bullet, sim.client, body)[0][2] - start)
        return ok and rise >= 0.08, f'{strategy} {phase}: {message}', rise
    finally:
        sim.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--count', type=int, default=40)
    parser.add_argument('--seed', type=int, default=1)
    arguments = parser.parse_args()
    rng = np.random.default_rng(arguments.seed)
    successes, started = 0, time.monotonic()
    for k in range(arguments.count):
        document = library.random_standing_prism(rng, k, mu=float(rng.choice([0.3, 0.5])))
        ok, message, rise = trial(document)
        successes += ok
        print(f"{document['name']}: mu {document['friction']} mass {document['mass_kg']:.2f} "
              f"-> {'lifted' if ok else 'FAILED'} ({message}, rise {rise:.3f} m)", flush=True)
    print(f'captured and lifted: {successes}/{arguments.count} '
          f'({100.0 * successes / arguments.count:.0f} %); '
          f'{(time.monotonic() - started) / arguments.count:.2f} s wall per prism')


if __name__ == '__main__':
    main()
