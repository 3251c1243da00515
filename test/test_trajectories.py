"""Hand trajectory validation and interpolation (pure)."""
import numpy as np
import pytest

from sim_bridge.trajectories import PalmPath, Trajectory, validate, validate_palm_path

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


def test_a_palm_path_starts_from_the_target_then_runs_linear_and_holds_the_last():
    """From the palm's target at start (z 0.2, facing down) to z 0.3 at 1 s and back to 0.25
    at 2 s, turning by a quarter about z on the way; quaternions nlerp'd the shorter way
    (the second point is given as the negated quaternion)."""
    down = np.array([1.0, 0.0, 0.0, 0.0])  # about x by pi
    quarter = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])  # then about z
    path = PalmPath(np.array([[0.0, 0.0, 0.3], [0.0, 0.0, 0.25]]),
                    np.array([down, -quarter]), np.array([1.0, 2.0]), start_s=5.0,
                    start_position=np.array([0.0, 0.0, 0.2]), start_orientation=down)
    position, orientation = path.at(5.0)
    assert position == pytest.approx([0.0, 0.0, 0.2]) and orientation == pytest.approx(down)
    assert path.at(5.5)[0] == pytest.approx([0.0, 0.0, 0.25])
    position, orientation = path.at(6.5)
    assert position == pytest.approx([0.0, 0.0, 0.275])
    middle = (down + quarter) / np.linalg.norm(down + quarter)  # an eighth turn
    assert orientation == pytest.approx(middle)
    assert path.at(99.0)[0] == pytest.approx([0.0, 0.0, 0.25])
    assert np.abs(np.dot(path.at(99.0)[1], quarter)) == pytest.approx(1.0)


WORKSPACE = ((-1.0, 1.0), (-1.0, 1.0), (0.0, 1.0))
DOWN = [1.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize('positions, orientations, times, key', [
    ([], [], [], 'no_points'),
    ([[0.0, 0.0, 0.3], [0.0, 0.0, 0.2]], [DOWN, DOWN], [1.0, 1.0], 'times'),
    ([[0.0, 0.0, 0.3]], [DOWN], [-0.1], 'times'),
    ([[0.0, float('nan'), 0.3]], [DOWN], [1.0], 'non_finite'),
    ([[0.0, 0.0, 0.3]], [[0.5, 0.0, 0.0, 0.0]], [1.0], 'quaternion'),
    ([[0.0, 0.0, 0.3], [0.0, 0.0, -0.1]], [DOWN, DOWN], [0.5, 1.0], 'workspace')])
def test_bad_palm_paths_are_refused_with_a_reason(positions, orientations, times, key):
    assert validate_palm_path(positions, orientations, times, WORKSPACE)[0] == key


def test_a_good_palm_path_passes():
    assert validate_palm_path([[0.0, 0.0, 0.3], [0.1, 0.0, 0.2]], [DOWN, DOWN], [0.0, 1.0],
                              WORKSPACE) is None
