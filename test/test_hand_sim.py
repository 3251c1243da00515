"""The Barrett-type hand in PyBullet: joint following, coupling, a scripted grasp and lift."""
import pathlib

import numpy as np
import pytest

pytest.importorskip('pybullet')

from grasp_executor import hands  # noqa: E402
from grasp_executor.configuration import tip_offsets  # noqa: E402
from sim_bridge import bodies, hand_sim, hand_urdf, library, objects, world  # noqa: E402

MODEL = hands.load_barrett(str(pathlib.Path(__file__).resolve().parents[1] / 'config'
                               / 'barrett_bh8_282.yaml'))
BOX = {'name': 'box', 'outer': [[-0.045, -0.025], [0.045, -0.025], [0.045, 0.025],
                                [-0.045, 0.025]],
       'thickness_m': 0.02, 'mass_kg': 0.1, 'friction': 0.6, 'pose': [-0.0034, 0.0, 0.0]}
TRIPOD_CENTRE_X = -0.0106  # where the closing lines meet at spread pi/3 (see the YAML)


@pytest.fixture()
def sim():
    running = world.SimWorld()
    yield running
    running.close()


def palm_down(sim):
    return sim.bullet.getQuaternionFromEuler([np.pi, 0.0, 0.0])


def test_urdf_has_the_configured_joints_and_the_shipped_file_is_current():
    text = hand_urdf.barrett_urdf(MODEL)
    for name in MODEL.joint_names:
        assert f'name="{name}"' in text
    shipped = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / 'barrett_bh8_282.urdf'
    assert shipped.read_text() == text  # regenerate: python -m sim_bridge.hand_urdf config/...


def test_hand_follows_joint_targets_with_coupled_distal_joints(sim):
    hand = hand_sim.SimHand(sim, MODEL, [0.0, 0.0, 0.4], palm_down(sim))
    targets = {'bh_j11_joint': 0.6, 'bh_j21_joint': 0.6, 'bh_j12_joint': 1.0,
               'bh_j22_joint': 0.8, 'bh_j32_joint': 1.2}
    hand.set_targets(targets)
    hand.step(1.5)
    names, positions, _, _ = hand.joint_states()
    state = dict(zip(names, positions, strict=True))
    for name, value in targets.items():
        assert state[name] == pytest.approx(value, abs=0.01)
    assert state['bh_j33_joint'] == pytest.approx(MODEL.distal_coupling * 1.2, abs=0.01)
    palm, _ = bodies.body_pose(sim.bullet, sim.client, hand.body)
    np.testing.assert_allclose(palm, [0.0, 0.0, 0.4], atol=0.001)  # the palm holds its target
    with pytest.raises(ValueError, match='bh_j13_joint'):
        hand.set_targets({'bh_j13_joint': 0.2})


def test_a_tilted_palm_holds_its_fingertips_where_the_planner_model_puts_them(sim):
    palm, spread, angles = (0.02, -0.01, 0.3, 0.4, 0.12, -0.18), 0.5, (0.3, 0.6, 0.9)
    hand = hand_sim.SimHand(sim, MODEL, palm[:3], hands.palm_quaternion(palm))
    hand.set_targets({**dict(zip(MODEL.proximal_joints, angles, strict=True)),
                      **{name: spread for name in MODEL.spread_joints}})
    hand.step(1.5)
    tips = []
    for name in MODEL.distal_joints:
        state = sim.bullet.getLinkState(hand.body, hand.joints[name],
                                        computeForwardKinematics=True,
                                        physicsClientId=sim.client)
        axis = np.array(sim.bullet.getMatrixFromQuaternion(state[5])).reshape(3, 3)[:, 2]
        tips.append(np.array(state[4]) + (MODEL.distal - MODEL.link_width / 2) * axis)
    expected = np.array(palm[:3]) + tip_offsets(MODEL, angles, spread, palm[3], palm[4:])
    np.testing.assert_allclose(tips, expected, atol=0.002)


def lift_palm(hand, down, height, lift=0.1):
    """Raise the palm by ``lift`` in 1 s, then hold 2 s."""
    for k in range(50):
        hand.set_palm_target([0.0, 0.0, height + lift * (k + 1) / 50], down)
        hand.step(0.02)
    hand.step(2.0)


def grasp_and_lift(sim):
    box = sim.add_object(objects.spec_from_document(BOX))
    sim.step(0.3)
    down, height = palm_down(sim), 0.12
    hand = hand_sim.SimHand(sim, MODEL, [0.0, 0.0, height + 0.05], down)
    hand.step(0.3)
    hand.set_palm_target([0.0, 0.0, height], down)
    hand.step(0.7)
    for k in range(30):
        angle = 1.2 * (k + 1) / 30
        hand.set_targets({name: angle for name in MODEL.proximal_joints})
        hand.step(0.03)
    hand.step(0.5)
    start = bodies.body_pose(sim.bullet, sim.client, box)[0]
    lift_palm(hand, down, height)
    return start, bodies.body_pose(sim.bullet, sim.client, box)[0], hand.joint_states()[3]


def test_a_scripted_grasp_lifts_and_holds_a_box(sim):
    start, end, efforts = grasp_and_lift(sim)
    assert end[2] - start[2] == pytest.approx(0.1, abs=0.01)
    assert np.hypot(*(end[:2] - start[:2])) < 0.01
    assert (np.abs(efforts[2:5]) > 1.0).all()  # the fingers press: contact shows as effort


def test_a_move_caps_the_efforts_it_names_and_restores_the_others(sim):
    sim.add_object(objects.spec_from_document(BOX))
    sim.step(0.3)
    down = palm_down(sim)
    hand = hand_sim.SimHand(sim, MODEL, [0.0, 0.0, 0.12], down)
    robot = hand_sim.InProcessRobot(hand)
    closed = {name: 1.2 for name in MODEL.proximal_joints}
    f3 = MODEL.proximal_joints[2]
    robot.move((0.0, 0.0, 0.12, 0.0), closed, {f3: 0.8})
    robot.wait(1.0)
    assert abs(robot.joints()[1][f3]) == pytest.approx(0.8, abs=0.02)  # pressing, capped
    robot.move((0.0, 0.0, 0.12, 0.0), closed)
    robot.wait(0.5)
    assert abs(robot.joints()[1][f3]) > 1.2


def test_the_same_script_gives_the_same_result():
    results = []
    for _ in range(2):
        running = world.SimWorld()
        try:
            results.append(grasp_and_lift(running)[1])
        finally:
            running.close()
    np.testing.assert_allclose(results[0], results[1], atol=1e-9)


def test_fingers_inside_a_washer_hole_pushing_outward_lift_it(sim):
    ring = library.resolve('ring')
    washer = sim.add_object(objects.ObjectSpec(**{**ring.__dict__,
                                                   'pose': (TRIPOD_CENTRE_X, 0.0, 0.0)}))
    sim.step(0.3)
    down, height, tripod = palm_down(sim), 0.123, np.pi / 3
    hand = hand_sim.SimHand(sim, MODEL, [0.0, 0.0, height + 0.08], down)
    inside = {name: 0.6 for name in MODEL.proximal_joints}
    hand.set_targets({**inside, 'bh_j11_joint': tripod, 'bh_j21_joint': tripod})
    hand.step(1.0)
    hand.set_palm_target([0.0, 0.0, height], down)
    hand.step(1.0)
    for k in range(20):  # open the fingers: the tips press outwards on the hole's wall
        hand.set_targets({name: 0.6 * (1 - (k + 1) / 20) for name in MODEL.proximal_joints})
        hand.step(0.03)
    hand.step(0.5)
    start = bodies.body_pose(sim.bullet, sim.client, washer)[0]
    lift_palm(hand, down, height)
    end = bodies.body_pose(sim.bullet, sim.client, washer)[0]
    assert end[2] - start[2] == pytest.approx(0.1, abs=0.01)
    assert (hand.joint_states()[3][2:5] < -1.0).all()  # all three push outwards
