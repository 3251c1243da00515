"""Hand trajectory validation and interpolation (pure)."""
import numpy as np
import pytest

from sim_bridge.trajectories import Trajectory, validate

LIMITS = {'a': (0.0, 2.0), 'b': (-1.0, 1.0)}


def test_interpolation_starts_from_the_current_positions_and_holds_the_last():
    trajectory = Trajectory(('a', 'b'), np.array([[1.0, 0.5], [2.0, -0.5]]),
                            np.array([1.0, 3.0]), start_s=10.0,
                            start_positions=np.array([0.0, 0.0]))
    assert trajectory.at(10.0) == {'a': 0.0, 'b': 0.0}
    assert trajectory.at(10.5) == pytest.approx({'a': 0.5, 'b': 0.25})
    assert trajectory.at(12.0) == pytest.approx({'a': 1.5, 'b': 0.0})
    assert trajectory.at(99.0) == pytest.approx({'a': 2.0, 'b': -0.5})


@pytest.mark.parametrize('names, positions, times, key, message', [
    (['a', 'c'], [[0.0, 0.0]], [1.0], 'unknown_joint', 'unknown'),
    ([], [], [], 'no_joints', 'no joints'),
    (['a', 'a'], [[0.0, 0.0]], [1.0], 'duplicate_joint', 'twice'),
    (['a'], [], [], 'no_points', 'no points'),
    (['a'], [[0.1], [0.2]], [1.0, 1.0], 'times', 'increasing'),
    (['a'], [[0.1], [0.2]], [2.0, 1.0], 'times', 'increasing'),
    (['a'], [[float('nan')]], [1.0], 'non_finite', 'NaN'),
    (['a'], [[2.5]], [1.0], 'limits', 'limits'),
    (['a', 'b'], [[0.5]], [1.0], 'shape', 'positions')])
def test_bad_trajectories_are_refused_with_a_reason(names, positions, times, key, message):
    refused_key, reason = validate(names, positions, times, LIMITS)
    assert refused_key == key and message in reason


def test_a_good_trajectory_passes():
    assert validate(['b', 'a'], [[0.5, 1.0], [-0.5, 2.0]], [0.5, 1.5], LIMITS) is None
