"""The two-finger-unit hand in PyBullet: tips go where commanded, and stop on contact."""
import pathlib

import numpy as np
import pytest

pytest.importorskip('pybullet')

from grasp_executor import hands  # noqa: E402
from sim_bridge import finger_units, world  # noqa: E402

MODEL = hands.load_finger_units(str(pathlib.Path(__file__).resolve().parents[1]
                                           / 'config' / 'finger_units.yaml'))


@pytest.fixture()
def sim():
    running = world.SimWorld()
    yield running
    running.close()


def test_tips_go_where_commanded_in_free_space(sim):
    units = finger_units.SimFingerUnits(sim, MODEL)
    np.testing.assert_allclose(units.tip_positions(), MODEL.homes, atol=1e-3)
    units.set_targets({'fu1_x_joint': 0.05, 'fu1_z_joint': -0.02, 'fu1_y_joint': -0.03,
                       'fu2_x_joint': -0.04, 'fu2_z_joint': 0.05})
    units.step(1.5)
    expected = np.array(MODEL.homes) + [[0.05, -0.03, -0.02], [-0.04, 0.0, 0.05]]
    np.testing.assert_allclose(units.tip_positions(), expected, atol=1e-3)
    with pytest.raises(ValueError, match='bh_j12_joint'):
        units.set_targets({'bh_j12_joint': 0.1})


def test_a_tip_pushed_into_a_wall_stops_at_it_with_the_effort_limit(sim):
    bullet = sim.bullet
    wall_x = MODEL.homes[0][0] + 0.03
    wall = bullet.createCollisionShape(bullet.GEOM_BOX, halfExtents=[0.01, 0.05, 0.05])
    bullet.createMultiBody(0.0, wall, basePosition=[wall_x + 0.01, MODEL.homes[0][1],
                                                    MODEL.homes[0][2]])
    units = finger_units.SimFingerUnits(sim, MODEL)
    units.set_targets({'fu1_x_joint': 0.05})  # 2 cm into the wall
    units.step(1.5)
    tip = units.tip_positions()[0]
    assert tip[0] + MODEL.tip_radius == pytest.approx(wall_x, abs=1e-3)
    names, _, _, efforts = units.joint_states()
    assert abs(efforts[names.index('fu1_x_joint')]) == pytest.approx(MODEL.max_effort, rel=0.05)


def test_a_trajectory_is_followed_between_its_points_at_every_physics_step(sim):
    """A servo controller interpolates at its own rate: the tip moves smoothly however long
    the caller's steps are (targets held for a caller's 20 ms step made the judge's shake a
    series of jerks that shook pinched wedges loose)."""
    units = finger_units.SimFingerUnits(sim, MODEL)
    units.start_trajectory(['fu1_z_joint'], [[0.04]], [2.0])
    heights = []
    for _ in range(25):
        units.step(0.02)
        heights.append(units.tip_positions()[0][2])
    last_step_s = sim.time_s - sim.time_step  # the last physics step's targets, not the call's
    assert units.targets['fu1_z_joint'] == pytest.approx(0.04 * last_step_s / 2.0, abs=1e-6)
    np.testing.assert_allclose(np.diff(heights)[5:] / 0.02, 0.02, atol=0.002)
    units.set_targets({'fu1_z_joint': 0.0})
    assert units.trajectory is None
