"""run_trials' judge: pure parts (hand-checked)."""
import numpy as np
import pytest

from grasp_executor import hands
from grasp_executor.configuration import tip_offsets
from sim_bridge import trials

MODEL = hands.load_barrett(hands.default_hand_config('barrett'))


def test_barrett_tips_follow_the_palm_tilt():
    """The plotted fingertips of a tilted hand are where the planner's model puts them (the
    level-palm formula, used before, misplaced them by up to 1.7 cm at this 0.22 rad tilt)."""
    palm = (0.01, -0.02, 0.1, 0.4, 0.12, -0.18)
    angles = {name: a for name, a in zip(MODEL.proximal_joints, (0.5, 0.7, 0.9), strict=True)}
    joints = {**angles, MODEL.spread_joints[0]: 0.8}
    found = trials.barrett_tips(MODEL, palm[:3], hands.palm_quaternion(palm), joints)
    expected = np.array(palm[:3]) + tip_offsets(MODEL, list(angles.values()), 0.8, 0.4,
                                                palm[4:])
    np.testing.assert_allclose(found, expected, atol=1e-12)


def test_slip_is_the_largest_move_relative_to_the_palm():
    palm = np.array([[0.0, 0.0, z] for z in (0.1, 0.12, 0.08, 0.1)])
    assert trials.slip(palm + [0.01, 0.0, 0.0], palm) == 0.0
    lagging = palm + [[0.0, 0.0, 0.0], [0.0, 0.0, -0.004], [0.0, 0.0, 0.003], [0.0, 0.0, 0.0]]
    assert trials.slip(lagging, palm) == pytest.approx(0.004)


def test_status_values_are_typed_for_the_trial_files():
    assert trials.typed_values({'rank': '3', 'palm_tilt_rad': '0.25', 'source': 'detector',
                                'ok': 'True', 'candidates_stamp': '2.500000000'}) == {
        'rank': 3, 'palm_tilt_rad': 0.25, 'source': 'detector', 'ok': True,
        'candidates_stamp': '2.500000000'}
