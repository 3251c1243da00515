"""Standing prisms in PyBullet with the two-finger-unit hand: paper B's capture lifts what a
direct pinch cannot (SPEC 3.4), and the pinch holds narrow wedges."""
import math

import pytest

pytest.importorskip('pybullet')

from grasp_executor import capture, cli, executor, standing  # noqa: E402
from sim_bridge import finger_units, hand_sim, hands, world  # noqa: E402
from sim_bridge.objects import spec_from_document  # noqa: E402

UNITS = finger_units.load_finger_units(hands.default_hand_config('finger_units'))


def prism(top_deg: float, height: float = 0.07, apex_shift: float = 0.0, mass: float = 0.1):
    half = height * math.tan(math.radians(top_deg) / 2)
    return spec_from_document({'name': f'prism{top_deg}', 'outer': [
        [-half, 0.0], [half, 0.0], [apex_shift * half, height]], 'thickness_m': 0.04,
        'mass_kg': mass, 'friction': 0.3, 'standing': True})


def run(spec, strategy=None) -> tuple[str, float]:
    """Plan from the known spec, play every phase; returns the strategy and the object's
    lowest point above the table (m) at the end."""
    sim = world.SimWorld()
    try:
        body = sim.add_object(spec)
        units = finger_units.SimFingerUnits(sim, UNITS)
        sim.step(0.3)
        triangle = cli.spec_triangle(spec)
        retract = standing.retract_y(0.5 * spec.thickness_m, UNITS.tip_radius)
        if strategy == 'direct':
            chosen = 'direct'
            phases = standing.pinch_phases(triangle, spec.mass_kg, spec.friction,
                                           UNITS.tip_radius, 0.0, retract, UNITS.max_effort)
        else:
            chosen, phases = standing.plan_standing(triangle, spec.mass_kg, spec.friction,
                                                    UNITS.tip_radius, 0.0, retract,
                                                    UNITS.max_effort)
        ok, phase, message = executor.execute_waypoints(hand_sim.InProcessRobot(units), UNITS,
                                                        phases)
        assert ok, f'{phase}: {message}'
        return chosen, sim.bullet.getAABB(body, physicsClientId=sim.client)[0][2]
    finally:
        sim.close()


def test_capture_lifts_an_equilateral_prism_that_a_direct_pinch_drops():
    equilateral = prism(60.0, 0.08 * math.sqrt(3) / 2)
    assert capture.choose_strategy(math.radians(60), 0.3) == 'capture'
    strategy, lowest = run(equilateral)
    assert strategy == 'capture' and lowest > 0.08
    _, lowest = run(equilateral, 'direct')  # the same sim, at the hand's largest squeeze
    assert lowest < 0.01


@pytest.mark.parametrize('top_deg, apex_shift, mass', [(45, 0.3, 0.2), (75, -0.3, 0.05)])
def test_capture_lifts_scalene_prisms_either_side(top_deg, apex_shift, mass):
    strategy, lowest = run(prism(top_deg, 0.06, apex_shift, mass))
    assert strategy == 'capture' and lowest > 0.08


def test_a_narrow_wedge_is_pinched_directly():
    strategy, lowest = run(prism(25.0, 0.08))
    assert strategy == 'direct' and lowest > 0.08


def test_capture_tips_a_wide_prism_whose_push_arc_grazes_its_flank():
    strategy, lowest = run(prism(83.0, 0.06, 0.0, 0.15))
    assert strategy == 'capture' and lowest > 0.08
