"""Object bodies in real PyBullet physics: holes are holes, mass properties are right."""
import numpy as np
import pytest

from grasp_executor.outline import point_in_polygon
from sim_bridge import bodies, objects

bullet = pytest.importorskip('pybullet')


@pytest.fixture()
def world():
    client = bullet.connect(bullet.DIRECT)
    bullet.setGravity(0, 0, -9.81, physicsClientId=client)
    bullet.setPhysicsEngineParameter(fixedTimeStep=1 / 240, numSolverIterations=50,
                                     physicsClientId=client)
    plane = bullet.createCollisionShape(bullet.GEOM_PLANE, physicsClientId=client)
    bullet.createMultiBody(0, plane, physicsClientId=client)
    yield client
    bullet.disconnect(client)


def circle(radius, count):
    angles = np.linspace(0, 2 * np.pi, count, endpoint=False)
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles)]).tolist()


def step(client, seconds):
    for _ in range(int(seconds * 240)):
        bullet.stepSimulation(physicsClientId=client)


def position(client, body):
    return bodies.body_pose(bullet, client, body)[0]


def test_a_ball_dropped_over_a_ring_falls_through_its_hole(world, tmp_path):
    ring = objects.spec_from_document({'name': 'ring', 'outer': circle(0.06, 48),
                                       'holes': [circle(0.035, 32)], 'thickness_m': 0.02})
    body = bodies.create_object(bullet, world, ring, [0, 0, 0.011], [0, 0, 0, 1],
                                str(tmp_path))
    ball = bullet.createMultiBody(0.01, bullet.createCollisionShape(
        bullet.GEOM_SPHERE, radius=0.01, physicsClientId=world), basePosition=[0, 0, 0.1],
        physicsClientId=world)
    step(world, 2.0)
    assert position(world, ball)[2] == pytest.approx(0.01, abs=0.002)  # on the table
    assert position(world, body)[2] == pytest.approx(0.01, abs=0.002)


def test_every_piece_of_a_ring_collides_and_its_hole_does_not(world, tmp_path):
    # A ring of 48 and 32 sides has far more than the 16 convex pieces a PyBullet compound of
    # a shape array keeps: rays straight down hit the body exactly over its material.
    outer, hole = circle(0.06, 48), circle(0.035, 32)
    ring = objects.spec_from_document({'name': 'ring', 'outer': outer, 'holes': [hole],
                                       'thickness_m': 0.02})
    assert len(objects.convex_pieces(*bodies.collision_outline(ring))) > 16
    body = bodies.create_object(bullet, world, ring, [0, 0, 0.01], [0, 0, 0, 1], str(tmp_path))
    grid = np.arange(-0.065, 0.0651, 0.0025)
    points = np.array([(x, y) for x in grid for y in grid])
    hits = np.array([hit[0] == body for hit in bullet.rayTestBatch(
        [[x, y, 0.1] for x, y in points], [[x, y, 0.001] for x, y in points],
        physicsClientId=world)])
    material = (point_in_polygon(points, np.array(outer))
                & ~point_in_polygon(points, np.array(hole)))
    # cells 2 mm or more from an edge (the collision outline is simplified to 0.5 mm and has
    # a margin of 0.5 mm round it)
    radius = np.hypot(points[:, 0], points[:, 1])
    clear = (np.abs(radius - 0.06) > 0.002) & (np.abs(radius - 0.035) > 0.002)
    assert material[clear].sum() > 300
    np.testing.assert_array_equal(hits[clear], material[clear])


def test_a_thin_l_shape_rests_flat_at_its_centroid(world, tmp_path):
    spec = objects.spec_from_document({
        'name': 'L', 'outer': [[0, 0], [0.12, 0], [0.12, 0.02], [0.02, 0.02], [0.02, 0.12],
                               [0, 0.12]], 'thickness_m': 0.005, 'mass_kg': 0.05})
    body = bodies.create_object(bullet, world, spec, [0.3, 0.1, 0.004], [0, 0, 0, 1],
                                str(tmp_path))
    step(world, 2.0)
    (x, y, z), orientation = bodies.body_pose(bullet, world, body)
    tilt = np.degrees(np.arccos(np.clip(bullet.getMatrixFromQuaternion(orientation)[8], -1, 1)))
    assert tilt < 1.0 and z == pytest.approx(0.0025, abs=0.0015)
    assert np.hypot(x - 0.3, y - 0.1) < 0.002


def test_mass_and_inertia_reach_the_body(world, tmp_path):
    spec = objects.spec_from_document({'name': 'plate', 'outer': [[0, 0], [0.1, 0], [0.1, 0.06],
                                                                  [0, 0.06]], 'mass_kg': 0.3})
    body = bodies.create_object(bullet, world, spec, [0, 0, 0.05], [0, 0, 0, 1], str(tmp_path))
    info = bullet.getDynamicsInfo(body, -1, physicsClientId=world)
    assert info[0] == pytest.approx(0.3)
    expected = np.sort(np.linalg.eigvalsh(spec.mass_properties().inertia))
    np.testing.assert_allclose(np.sort(info[2]), expected, rtol=1e-6)


def test_the_same_start_gives_the_same_result(world, tmp_path):
    spec = objects.spec_from_document({'name': 'L', 'outer': [
        [0, 0], [0.1, 0], [0.1, 0.03], [0.03, 0.03], [0.03, 0.1], [0, 0.1]]})
    runs = []
    for run in range(2):
        folder = tmp_path / str(run)
        folder.mkdir()
        body = bodies.create_object(bullet, world, spec, [0, 0, 0.05], [0.1, 0.05, 0, 0.99],
                                    str(folder))
        step(world, 1.0)
        runs.append(position(world, body))
        bullet.removeBody(body, physicsClientId=world)
    np.testing.assert_allclose(runs[0], runs[1], atol=1e-9)


def test_body_pose_is_the_placed_frame_not_the_inertial_one(world, tmp_path):
    spec = objects.spec_from_document({'name': 'L', 'outer': [
        [0, 0], [0.1, 0], [0.1, 0.03], [0.03, 0.03], [0.03, 0.1], [0, 0.1]]})
    quaternion = [0.0, 0.0, np.sin(0.35), np.cos(0.35)]
    body = bodies.create_object(bullet, world, spec, [0.2, -0.1, 0.3], quaternion,
                                str(tmp_path))
    placed, orientation = bodies.body_pose(bullet, world, body)
    np.testing.assert_allclose(placed, [0.2, -0.1, 0.3], atol=1e-6)
    assert abs(np.dot(orientation, quaternion)) == pytest.approx(1.0, abs=1e-6)
