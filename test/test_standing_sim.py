"""Standing prisms in PyBullet with the two-finger-unit hand: paper B's capture lifts what a
direct pinch cannot (SPEC 3.4), and the pinch holds narrow wedges."""
import math

import numpy as np
import pytest

pytest.importorskip('pybullet')

from grasp_executor import capture, executor, hands, standing  # noqa: E402
from sim_bridge import finger_units, hand_sim, plan_capture, trials, world  # noqa: E402
from sim_bridge.objects import spec_from_document  # noqa: E402

UNITS = hands.load_finger_units(hands.default_hand_config('finger_units'))


def prism(top_deg: float, height: float = 0.07, apex_shift: float = 0.0, mass: float = 0.1):
    half = height * math.tan(math.radians(top_deg) / 2)
    return spec_from_document({'name': f'prism{top_deg}', 'outer': [
        [-half, 0.0], [half, 0.0], [apex_shift * half, height]], 'thickness_m': 0.04,
        'mass_kg': mass, 'friction': 0.3, 'standing': True})


def run(spec, strategy=None, shake=False, outcome=None) -> tuple[str, float]:
    """Plan from the known spec, play every phase; returns the strategy and the object's
    lowest point above the table (m) at the end; with ``shake``, then the object's largest
    slip relative to the tips in the judge's shake (m) instead. The executor must succeed,
    or, with ``outcome`` (a list), its (success, phase, message) is appended there."""
    sim = world.SimWorld()
    try:
        body = sim.add_object(spec)
        units = finger_units.SimFingerUnits(sim, UNITS)
        sim.step(0.3)
        triangle = plan_capture.spec_triangle(spec)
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
        if outcome is None:
            assert ok, f'{phase}: {message}'
        else:
            outcome.append((ok, phase, message))
        if shake:
            return chosen, shake_slip(sim, units, body)
        return chosen, sim.bullet.getAABB(body, physicsClientId=sim.client)[0][2]
    finally:
        sim.close()


def shake_slip(sim, units, body) -> float:
    """The judge's shake (``run_trials``) of the finger units' last targets, as one
    trajectory of their z joints; the object's largest slip relative to the tips (m)."""
    final = dict(zip(units.trajectory.names, units.trajectory.positions[-1], strict=True))
    efforts = units.trajectory.efforts[-1]
    times = np.arange(101) * trials.SHAKE_STEP_S + trials.SHAKE_LEAD_S
    z_joints = {unit[1] for unit in UNITS.joints}
    units.start_trajectory(list(final), [[value + (trials.shake_offset(t - times[0])
                                                   if name in z_joints else 0.0)
                                          for name, value in final.items()] for t in times],
                           times, np.repeat(efforts[None], len(times), axis=0))
    objects, tips = [], []
    for _ in range(int(trials.SHAKE_S / 0.02)):
        units.step(0.02)
        objects.append(sim.bullet.getBasePositionAndOrientation(body,
                                                                physicsClientId=sim.client)[0])
        tips.append(units.tip_positions().mean(axis=0))
    return trials.slip(np.array(objects), np.array(tips))


def test_capture_lifts_an_equilateral_prism_that_a_direct_pinch_drops():
    equilateral = prism(60.0, 0.08 * math.sqrt(3) / 2)
    assert capture.choose_strategy(math.radians(60), 0.3) == 'capture'
    strategy, lowest = run(equilateral)
    assert strategy == 'capture' and lowest > 0.08
    outcome = []
    _, lowest = run(equilateral, 'direct', outcome=outcome)  # at the largest squeeze
    assert lowest < 0.01
    ok, phase, message = outcome[0]  # and the executor says so
    assert not ok and phase == 'lift' and 'no longer held' in message, outcome


@pytest.mark.parametrize('top_deg, apex_shift, mass', [(45, 0.3, 0.2), (75, -0.3, 0.05)])
def test_capture_lifts_scalene_prisms_either_side(top_deg, apex_shift, mass):
    strategy, lowest = run(prism(top_deg, 0.06, apex_shift, mass))
    assert strategy == 'capture' and lowest > 0.08


def test_a_narrow_wedge_is_pinched_directly():
    strategy, lowest = run(prism(25.0, 0.08))
    assert strategy == 'direct' and lowest > 0.08


@pytest.mark.parametrize('right_deg, left_deg, mass', [(16.0, 8.0, 0.25), (15.0, 15.0, 0.2)])
def test_a_pinched_wedge_near_the_boundary_survives_the_judges_shake(right_deg, left_deg, mass):
    """Flanks this far from the vertical (psi 24 and 30 < 2 atan 0.3 = 33.4 degrees): the
    scalene one dropped in the shake while the hand's targets stepped every 20 ms; the other
    slid out sideways while both tips squeezed at the same saturated force, no tip holding
    its place."""
    height = 0.07
    right, left = math.tan(math.radians(right_deg)), math.tan(math.radians(left_deg))
    shift = 0.5 * height * (right - left)
    spec = spec_from_document({'name': 'wedge', 'outer': [
        [-height * left - shift, 0.0], [height * right - shift, 0.0], [-shift, height]],
        'thickness_m': 0.04, 'mass_kg': mass, 'friction': 0.3, 'standing': True})
    strategy, slip = run(spec, shake=True)
    assert strategy == 'direct' and slip < trials.MAX_SLIP_M


def test_capture_tips_a_wide_prism_whose_push_arc_grazes_its_flank():
    strategy, lowest = run(prism(83.0, 0.06, 0.0, 0.15))
    assert strategy == 'capture' and lowest > 0.08
