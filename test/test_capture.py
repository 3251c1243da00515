"""Paper B's capture core: decision, m_b, gamma, and plan_capture (hand-derived values)."""
import json
import math

import numpy as np
import pytest

from grasp_executor import capture, cli

SCALENE = capture.Triangle(np.array([0.03, 0.09]), np.array([0.0, 0.0]), np.array([0.1, 0.0]),
                           np.array([0.13 / 3, 0.03]))


def isosceles(top_deg, height=0.08):
    half = height * math.tan(math.radians(top_deg) / 2)
    return capture.Triangle(np.array([0.0, height]), np.array([-half, 0.0]),
                            np.array([half, 0.0]), np.array([0.0, height / 3]))


@pytest.mark.parametrize('mu', [0.1, 0.3, 0.5, 0.8])
@pytest.mark.parametrize('top_deg', [10, 20, 30, 40, 50, 60, 70, 80, 89])
def test_direct_exactly_when_the_top_angle_is_within_twice_the_friction_angle(mu, top_deg):
    expected = 'direct' if math.radians(top_deg) <= 2 * math.atan(mu) else 'capture'
    assert capture.choose_strategy(isosceles(top_deg).top_angle, mu) == expected
    assert capture.plan(isosceles(top_deg), 0.1, mu)[0] == expected


def test_top_angle_and_pivot_of_a_scalene_triangle():
    # a = (0.03, 0.09), b = (0, 0), c = (0.1, 0): cos psi = 0.006 / (0.09487 * 0.11402)
    assert math.degrees(SCALENE.top_angle) == pytest.approx(56.31, abs=0.01)
    assert SCALENE.pivot_is_left  # g at x = 0.0433, left of the base midpoint 0.05


def test_m_b_and_gamma_against_hand_computed_values():
    # gamma = atan2(0.0433, 0.03); m_b = 0.09 F - 0.0433 m g for a horizontal push -F at a
    assert math.degrees(capture.span_margin(SCALENE.left, SCALENE.g, True)) == pytest.approx(
        55.30, abs=0.01)
    m_b = capture.moment_about_pivot(SCALENE.a, SCALENE.left, SCALENE.g, np.array([-1.0, 0.0]),
                                     0.1)
    assert m_b == pytest.approx(0.09 - 0.13 / 3 * 0.1 * 9.81, abs=1e-9)
    threshold = 0.13 / 3 * 0.1 * 9.81 / 0.09  # F at which m_b changes sign
    for force, sign in ((threshold * 0.99, -1), (threshold * 1.01, 1)):
        value = capture.moment_about_pivot(SCALENE.a, SCALENE.left, SCALENE.g,
                                           np.array([-force, 0.0]), 0.1)
        assert np.sign(value) == sign


def test_capture_plan_checks_paper_b_conditions():
    strategy, phases = capture.plan(SCALENE, 0.1, 0.3)
    assert strategy == 'capture' and [p.name for p in phases] == [
        'tip', 'reposition', 'lean', 'place_f2', 'lift']
    tip = phases[0].conditions
    assert tip['m_b_positive'] and tip['gamma_positive'] and tip['epsilon_below_alpha']
    assert tip['gamma_min'] == pytest.approx(tip['epsilon'])
    assert phases[0].targets['rotate_rad'] == pytest.approx(tip['gamma_start'] - tip['epsilon'])
    assert phases[2].conditions['epsilon_gt_abs_gamma_3']


def test_direct_pinch_force_matches_the_probe():
    # SPEC 3.4: psi 25 deg at mu 0.3 needs (m g / 2)(1 + mu t)/(mu - t) = 8.0 N (m = 0.12 kg)
    force = capture.direct_pinch_force(0.1198, math.radians(25), 0.3)
    assert force == pytest.approx(8.0, abs=0.05)
    assert capture.direct_pinch_force(0.1, math.radians(60), 0.3) == math.inf


def test_the_pivot_follows_the_centre_of_gravity():
    mirrored = capture.Triangle(np.array([0.07, 0.09]), np.array([0.0, 0.0]),
                                np.array([0.1, 0.0]), np.array([0.17 / 3, 0.03]))
    assert not mirrored.pivot_is_left
    assert capture.plan(mirrored, 0.1, 0.3)[1][0].targets['pivot'] == 'right'


def test_outline_must_stand_on_an_edge_with_a_sharp_top():
    with pytest.raises(ValueError, match='edge'):
        capture.triangle_of_outline(np.array([[0, 0], [0.1, 0.01], [0.05, 0.08]]),
                                    np.array([0.05, 0.03]))
    with pytest.raises(ValueError, match='90'):
        capture.triangle_of_outline(np.array([[0, 0], [0.2, 0], [0.1, 0.03]]),
                                    np.array([0.1, 0.01]))


def test_plan_capture_cli(tmp_path, capsys):
    spec = tmp_path / 'prism.json'
    spec.write_text(json.dumps({'name': 'equilateral', 'outer': [[-0.04, 0], [0.04, 0],
                                                                  [0, 0.0693]],
                                'mass_kg': 0.1, 'friction': 0.3, 'standing': True}))
    assert cli.main(['--object', str(spec), '--json']) == 0
    document = json.loads(capsys.readouterr().out)
    assert document['strategy'] == 'capture' and document['top_angle_deg'] == pytest.approx(
        60.0, abs=0.1)
    assert cli.main(['--object', str(spec), '--mu', '0.7', '--json']) == 0
    assert json.loads(capsys.readouterr().out)['strategy'] == 'direct'
    lying = tmp_path / 'box.json'
    lying.write_text(json.dumps({'name': 'box', 'outer': [[0, 0], [0.1, 0], [0.1, 0.05],
                                                          [0, 0.05]]}))
    assert cli.main(['--object', str(lying)]) == 2
    assert 'lying' in capsys.readouterr().err
