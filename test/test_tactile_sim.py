"""The simulated tactile pads against hand-computed contact cases, and their messages."""
import math
import pathlib

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip('pybullet')

from builtin_interfaces.msg import Time  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from grasp_executor import hands, tactile_msg  # noqa: E402
from grasp_executor.tactile import PadReading  # noqa: E402
from sim_bridge import bodies, hand_sim, tactile, world  # noqa: E402

MODEL = hands.load_barrett(str(pathlib.Path(__file__).resolve().parents[1] / 'config'
                               / 'barrett_bh8_282.yaml'))
G = 9.81
PAD = (0.05, 0.02)  # the test pad's face (m): 4 rows along x, 3 columns along y
CUBE_KG = 0.1


@pytest.fixture()
def sim():
    running = world.SimWorld()
    yield running
    running.close()


def pad_and_cube(sim, tilt: float, offset=(0.012, 0.004), pad_first: bool = True):
    """A fixed slab whose top face is the pad (tilted by ``tilt`` about its y) with a 1 cm
    cube resting on it at ``offset`` (pad frame); created in either order (PyBullet's
    friction directions follow the bodies' ids, not the query's order)."""
    bullet, client = sim.bullet, sim.client
    orientation = bullet.getQuaternionFromEuler([0.0, tilt, 0.0])
    rotation = np.array(bullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
    centre = np.array([0.0, 0.0, 0.3])

    def slab():
        shape = bullet.createCollisionShape(bullet.GEOM_BOX, halfExtents=[PAD[0] / 2,
                                            PAD[1] / 2, 0.01], physicsClientId=client)
        return bullet.createMultiBody(0, shape, basePosition=centre.tolist(),
                                      baseOrientation=orientation, physicsClientId=client)

    def cube():
        shape = bullet.createCollisionShape(bullet.GEOM_BOX, halfExtents=[0.005] * 3,
                                            physicsClientId=client)
        at = centre + rotation @ np.array([offset[0], offset[1], 0.0155])
        return bullet.createMultiBody(CUBE_KG, shape, basePosition=at.tolist(),
                                      baseOrientation=orientation, physicsClientId=client)

    first, second = (slab, cube) if pad_first else (cube, slab)
    made = {first: first(), second: second()}
    for body in made.values():
        bullet.changeDynamics(body, -1, lateralFriction=1.0, physicsClientId=client)
    spec = tactile.PadSpec('pad', made[slab], -1, np.array([0.0, 0.0, 0.01]), np.eye(3),
                           *PAD, 0.02)
    return spec, made[cube]


def settled_reading(sim, spec) -> PadReading:
    sampler = tactile.PadSampler(sim.bullet, sim.client, [spec])
    sim.step(1.0)
    for _ in range(24):
        sim.step(sim.time_step)
        sampler.sample()
    return sampler.take(sim.time_s)[0]


def test_a_resting_cube_presses_its_weight_into_the_taxel_under_it(sim):
    spec, _ = pad_and_cube(sim, 0.0)
    reading = settled_reading(sim, spec)
    assert reading.normal_force_n == pytest.approx(CUBE_KG * G, rel=0.01)
    assert reading.in_contact and reading.touching
    # x = +12 mm is row 3 of 4 over 50 mm (12.5 to 25 mm); y = +4 mm is column 2 of 3 (3.3
    # to 10 mm): the cube's face (-5..+5 mm around it) spans rows 2-3 and columns 1-2.
    taxel_area = PAD[0] * PAD[1] / 12
    assert reading.pressures.sum() * taxel_area == pytest.approx(CUBE_KG * G, rel=0.01)
    assert reading.pressures[:2].sum() == 0.0 and reading.pressures[:, 0].sum() == 0.0
    np.testing.assert_allclose(reading.contact, [0.012, 0.004, 0.0], atol=0.0005)
    np.testing.assert_allclose(reading.shear_n, 0.0, atol=0.01)


@pytest.mark.parametrize('pad_first', [True, False])
def test_on_a_slope_friction_holds_the_cube_and_shears_the_pad_downhill(sim, pad_first):
    tilt = 0.3  # about y: the pad's +x points downhill
    spec, _ = pad_and_cube(sim, tilt, pad_first=pad_first)
    reading = settled_reading(sim, spec)
    assert reading.normal_force_n == pytest.approx(CUBE_KG * G * math.cos(tilt), rel=0.01)
    # the cube pushes the pad downhill with the friction that holds it: m g sin(tilt)
    np.testing.assert_allclose(reading.shear_n, [CUBE_KG * G * math.sin(tilt), 0.0, 0.0],
                               atol=0.005)


def test_a_touch_on_the_back_of_the_link_is_not_on_the_pad(sim):
    spec, _ = pad_and_cube(sim, 0.0)  # the cube on the slab's top face
    underneath = tactile.PadSpec('pad', spec.body, -1, np.array([0.0, 0.0, -0.01]),
                                 np.diag([1.0, -1.0, -1.0]), *PAD, 0.02)  # facing down
    reading = settled_reading(sim, underneath)
    assert reading.normal_force_n == 0.0 and not reading.in_contact
    assert reading.pressures.sum() == 0.0


def test_a_closing_barrett_finger_feels_the_box_on_its_own_pad(sim):
    box = {'name': 'box', 'outer': [[-0.02, -0.04], [0.02, -0.04], [0.02, 0.04],
                                    [-0.02, 0.04]],
           'thickness_m': 0.03, 'mass_kg': 0.2, 'friction': 0.6, 'pose': [0.0, 0.0, 0.0]}
    from sim_bridge.objects import spec_from_document
    sim.add_object(spec_from_document(box))
    sim.step(0.3)
    # F3's joint is 68 mm along +x from the palm's axis and it closes along -x: over the
    # box's centre it meets the face at x = 0.02 with its tip at about 17 mm, below the top;
    # F1 and F2 fold up out of the way.
    palm = (0.0, 0.0, 0.13, 0.0)
    hand = hand_sim.SimHand(sim, MODEL, (0.0, 0.0, 0.3), hands.palm_quaternion(palm))
    robot = hand_sim.InProcessRobot(hand, tactile_pads=True)
    hand.set_targets({'bh_j12_joint': 2.0, 'bh_j22_joint': 2.0})
    robot.wait(1.0)
    hand.set_palm_target(palm[:3], hands.palm_quaternion(palm))
    robot.wait(1.0)
    assert not any(r.in_contact for r in robot.tactile().values())  # free, over the box
    hand.set_targets({'bh_j32_joint': 1.2})
    touched = None
    for _ in range(100):
        robot.wait(0.02)
        readings = robot.tactile()
        if readings['bh_finger_3_pad'].touching:
            touched = readings
            break
    assert touched is not None, 'F3 never felt the box'
    assert not touched['bh_finger_1_pad'].in_contact
    assert not touched['bh_finger_2_pad'].in_contact
    # the box's face is at x = 0.02: the touch lies on the pad, along the finger's inner face
    pad = touched['bh_finger_3_pad']
    assert abs(pad.contact[1]) < MODEL.link_width / 2
    assert abs(pad.contact[0]) <= MODEL.distal / 2 + 1e-9


def test_a_reading_survives_the_message_both_ways():
    pressures = np.arange(12.0).reshape(4, 3) * 100.0
    reading = PadReading('bh_finger_2_pad', 'bh_finger_2_pad', pressures,
                         np.array([0.01, -0.002, 0.0]), 1.5, np.array([0.2, -0.1, 0.0]), True,
                         3.25)
    header = Header(stamp=Time(sec=3, nanosec=250_000_000))
    message = tactile_msg.readings_to_message([reading], header)
    back, problems = tactile_msg.message_to_readings(message)
    assert problems == []
    got = back['bh_finger_2_pad']
    np.testing.assert_allclose(got.pressures, pressures, rtol=1e-6)  # float32 on the wire
    np.testing.assert_allclose(got.contact, reading.contact)
    assert got.normal_force_n == 1.5 and got.in_contact and got.stamp_s == 3.25


def test_bad_pads_in_a_message_are_refused_each_with_its_reason():
    good = PadReading('a', 'a', np.zeros((4, 3)), np.zeros(3), 0.0, np.zeros(3), False)
    nan = PadReading('b', 'b', np.full((4, 3), np.nan), np.zeros(3), 0.0, np.zeros(3), False)
    message = tactile_msg.readings_to_message([good, nan, good], Header())
    message.pads[2].name = 'c'
    message.pads[2].rows = 5  # 12 pressures for 5 x 3 taxels
    readings, problems = tactile_msg.message_to_readings(message)
    assert list(readings) == ['a']
    assert sorted(key for key, _ in problems) == ['nan', 'size']


def test_a_nudge_moves_and_turns_the_object_about_its_centre(sim):
    from sim_bridge.objects import spec_from_document
    body = sim.add_object(spec_from_document({
        'name': 'slab', 'outer': [[-0.03, -0.02], [0.03, -0.02], [0.03, 0.02], [-0.03, 0.02]],
        'thickness_m': 0.02, 'mass_kg': 0.1, 'friction': 0.6, 'pose': [0.01, 0.0, 0.0]}))
    sim.step(0.3)
    before, start = sim.bullet.getBasePositionAndOrientation(body, physicsClientId=sim.client)
    bodies.nudge(sim.bullet, sim.client, body, 0.01, -0.005, 0.2)
    sim.step(0.3)
    after, end = sim.bullet.getBasePositionAndOrientation(body, physicsClientId=sim.client)
    np.testing.assert_allclose(np.subtract(after, before)[:2], [0.01, -0.005], atol=5e-4)
    turn = (Rotation.from_quat(end) * Rotation.from_quat(start).inv()).as_rotvec()
    np.testing.assert_allclose(turn, [0.0, 0.0, 0.2], atol=0.005)


L_SHAPE = {'name': 'ell', 'outer': [[-0.04, -0.03], [0.04, -0.03], [0.04, -0.005],
                                    [-0.015, -0.005], [-0.015, 0.03], [-0.04, 0.03]],
           'thickness_m': 0.02, 'mass_kg': 0.05, 'friction': 0.6, 'pose': [0.0, 0.0, 0.3]}


def closed_loop(nudge):
    """The L-shaped plate through the benches' loop (``bench/lying_sweep.trial``: render,
    detector, plan, execution with the tactile pads), moved by ``nudge`` (dx, dy m, dyaw
    rad) once planned; returns (success, the message, its corrections (kind, text), the
    plate's rise in m)."""
    import importlib.util

    from grasp_vision.config import load_params_file
    root = pathlib.Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location('lying_sweep', root / 'bench' / 'lying_sweep.py')
    sweep = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sweep)
    config = load_params_file(str(root / 'config' / 'detector.yaml'))
    corrections = []
    ok, message, rise, _ = sweep.trial(L_SHAPE, config, 0.6, None, nudge=nudge, tactile=True,
                                       corrections=corrections)
    return ok, message, corrections, rise


def test_touch_finds_a_plate_moved_15_mm_and_turned_once_planned_and_lifts_it():
    """Moved 15 mm in eight directions and turned 0.15 rad either way: the tactile bench
    lifts 82-95 % of such nudges, and which ones fail depends on the machine's floating
    point (one of these that lifted on one machine did not on another), so the test asks
    for six of eight, each lifted with the palm corrected by touch."""
    lifted = []
    for k in range(8):
        angle = 2.0 * math.pi * k / 8 + 0.3
        nudge = (0.015 * math.cos(angle), 0.015 * math.sin(angle), 0.15 if k % 2 else -0.15)
        ok, message, corrections, rise = closed_loop(nudge)
        if ok:
            assert rise > 0.08, message
            assert corrections and all('palm corrected' in text for kind, text in corrections
                                       if kind != 'slip'), corrections
            lifted.append(nudge)
    assert len(lifted) >= 6, lifted


def test_touches_where_the_plan_put_them_correct_nothing():
    ok, message, corrections, rise = closed_loop((0.0, 0.0, 0.0))
    assert ok and rise > 0.08, message
    assert [kind for kind, _ in corrections if kind != 'slip'] == [], corrections
