"""The PyBullet world: cameras match their renderings, objects spawn and rest as specified."""
import pathlib

import cv2
import numpy as np
import pytest

pytest.importorskip('pybullet')

from grasp_executor import outline  # noqa: E402
from sim_bridge import bodies, objects, trials, world  # noqa: E402


@pytest.fixture()
def sim():
    running = world.SimWorld()
    yield running
    running.close()


def marker(sim, position, radius=0.01):
    bullet = sim.bullet
    return bullet.createMultiBody(
        0.0, bullet.createCollisionShape(bullet.GEOM_SPHERE, radius=radius),
        bullet.createVisualShape(bullet.GEOM_SPHERE, radius=radius, rgbaColor=[1, 1, 1, 1]),
        basePosition=list(position), physicsClientId=sim.client)


def ring_spec(pose):
    def circle(radius, count):
        angles = np.linspace(0, 2 * np.pi, count, endpoint=False)
        return np.column_stack([radius * np.cos(angles), radius * np.sin(angles)]).tolist()
    return objects.spec_from_document({'name': 'ring', 'outer': circle(0.06, 48),
                                       'holes': [circle(0.035, 32)], 'pose': pose})


@pytest.mark.parametrize('camera, point', [
    (world.overhead_camera(), (0.08, -0.05, 0.0)),
    (world.overhead_camera(), (-0.1, 0.07, 0.02)),
    (world.side_camera(), (0.05, 0.0, 0.05))])
def test_camera_intrinsics_match_the_rendering(sim, camera, point):
    body = marker(sim, point)
    _, mask = sim.render(camera)
    rows, cols = np.nonzero(mask == body)
    expected = camera.project(np.array([point]))[0]
    assert np.hypot(cols.mean() - expected[0], rows.mean() - expected[1]) < 1.0


def test_overhead_image_axes_follow_the_world():
    camera = world.overhead_camera()
    (u0, v0), (u1, v1) = camera.project(np.array([[0.0, 0.0, 0.0], [0.1, 0.1, 0.0]]))
    assert u1 > u0 and v1 < v0  # +x to the right, +y up in the image
    assert (u0, v0) == pytest.approx(((camera.width - 1) / 2, (camera.height - 1) / 2))


def test_a_spawned_ring_rests_where_its_pose_says_and_shows_its_hole(sim):
    spec = ring_spec([-0.08, 0.05, 0.3])
    body = sim.add_object(spec)
    sim.step(1.0)
    position, _ = bodies.body_pose(sim.bullet, sim.client, body)
    assert np.hypot(position[0] + 0.08, position[1] - 0.05) < 0.002
    assert position[2] == pytest.approx(0.01, abs=0.002)
    camera = world.overhead_camera()
    _, mask = sim.render(camera)
    centre = np.round(camera.project(np.array([position]))[0]).astype(int)
    wall = np.round(camera.project(np.array([position + [0.0475, 0, 0]]))[0]).astype(int)
    assert mask[centre[1], centre[0]] != body and mask[wall[1], wall[0]] == body


def test_a_standing_triangle_stands_on_its_lowest_edge(sim):
    spec = objects.spec_from_document({'name': 'prism', 'outer': [[-0.04, 0], [0.04, 0],
                                                                  [0, 0.09]],
                                       'thickness_m': 0.03, 'standing': True,
                                       'pose': [0.1, 0.1, 0.0]})
    body = sim.add_object(spec)
    sim.step(1.0)
    low, high = sim.bullet.getAABB(body, physicsClientId=sim.client)
    assert low[2] == pytest.approx(0.0, abs=0.003) and high[2] == pytest.approx(0.09, abs=0.004)
    assert high[1] - low[1] == pytest.approx(0.03, abs=0.004)  # extruded along world y


def test_random_outlines_spawn_rest_and_appear_where_their_pose_says(sim):
    from grasp_vision import synthetic

    rng = np.random.default_rng(8)
    camera = world.overhead_camera()
    for _ in range(6):
        shape = synthetic.random_shape(rng)
        metres = 0.5 / 600.0  # the library's pixel sizes at fx = 600 px, 0.5 m
        spec = objects.spec_from_document({
            'name': shape.name, 'outer': (shape.outer * metres).tolist(),
            'holes': [(h * metres).tolist() for h in shape.holes], 'thickness_m': 0.01,
            'pose': [float(rng.uniform(-0.05, 0.05)), float(rng.uniform(-0.05, 0.05)),
                     float(rng.uniform(0, 6.28))]})
        sim.reset()
        body = sim.add_object(spec)
        sim.step(1.0)
        velocity = np.linalg.norm(sim.bullet.getBaseVelocity(body, physicsClientId=sim.client)[0])
        assert velocity < 1e-3  # at rest
        position, _ = bodies.body_pose(sim.bullet, sim.client, body)
        _, mask = sim.render(camera)
        rows, cols = np.nonzero(mask == body)
        top = camera.project(np.array([position + [0.0, 0.0, 0.005]]))[0]
        assert np.hypot(cols.mean() - top[0], rows.mean() - top[1]) < 3.0
        centroid = spec.mass_properties().centroid
        rotation = np.array(sim.bullet.getMatrixFromQuaternion(
            bodies.body_pose(sim.bullet, sim.client, body)[1])).reshape(3, 3)
        for hole in spec.holes:  # a hole shows the table through it
            middle = hole.mean(axis=0)
            if not outline.point_in_polygon(middle[None], hole)[0]:
                continue
            world_point = position + rotation @ np.append(middle - centroid, 0.0)
            u, v = np.round(camera.project(world_point[None])[0]).astype(int)
            assert mask[v, u] != body


def test_a_urdf_object_spawns_on_the_table(sim, tmp_path):
    import json

    import pybullet_data
    urdf = pathlib.Path(pybullet_data.getDataPath()) / 'cube_small.urdf'
    spec_path = tmp_path / 'cube.json'
    spec_path.write_text(json.dumps({'name': 'cube', 'urdf': str(urdf), 'scale': 2.0,
                                     'pose': [0.05, 0.0, 0.3]}))
    spec = objects.load_spec(str(spec_path))
    body = sim.add_object(spec)
    sim.step(1.0)
    low, high = sim.bullet.getAABB(body, physicsClientId=sim.client)
    assert low[2] == pytest.approx(0.0, abs=0.003) and high[2] - low[2] == pytest.approx(
        0.1, abs=0.01)  # cube_small is 5 cm, scaled by 2
    with pytest.raises(ValueError, match='not found'):
        objects.spec_from_document({'name': 'ghost', 'urdf': 'no/such.urdf'})


def test_stereo_cameras_are_a_baseline_apart_along_the_image_x_axis():
    left, right = world.stereo_pair(world.overhead_camera(), 0.06)
    point = np.array([[0.02, 0.01, 0.0]])
    (ul, vl), (ur, vr) = left.project(point)[0], right.project(point)[0]
    assert vl == pytest.approx(vr) and ul - ur == pytest.approx(left.focal_px * 0.06 / 0.6)


@pytest.mark.parametrize('tilt, azimuth', [(0.0, 0.0), (0.0, 2.0), (0.3, 1.0), (0.35, -2.5)])
def test_a_tilted_camera_looks_at_its_target_from_its_distance(tilt, azimuth):
    camera = world.tilted_camera(tilt, azimuth, 0.6, (0.01, -0.02, 0.05))
    assert np.linalg.norm(np.subtract(camera.position, (0.01, -0.02, 0.05))) == pytest.approx(0.6)
    axis = camera.optical_rotation()[:, 2]
    assert np.degrees(np.arccos(-axis[2])) == pytest.approx(np.degrees(tilt), abs=1e-6)
    np.testing.assert_allclose(camera.project(np.array([[0.01, -0.02, 0.05]]))[0],
                               [319.5, 239.5], atol=1e-6)  # the target at the image centre
    if tilt == 0.0:  # straight down it is the overhead camera
        overhead = world.overhead_camera()
        np.testing.assert_allclose(camera.optical_rotation(), overhead.optical_rotation(),
                                   atol=1e-12)
    else:  # the camera stands off from above the target towards the azimuth
        offset = np.subtract(camera.position, (0.01, -0.02, 0.05))[:2]
        assert np.arctan2(offset[1], offset[0]) == pytest.approx(azimuth)


def test_surface_texture_coordinates_follow_faces():
    vertices = np.array([[0.1, 0.2, 0.0], [0.1, 0.2, 0.03], [0.1, 0.2, 0.03]])
    normals = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    period = world.TEXTURE_PERIOD_M
    np.testing.assert_allclose(world.surface_uvs(vertices, normals),
                               [[0.1 / period, 0.2 / period],  # a cap: (x, y)
                                [-0.2 / period, 0.03 / period],  # a wall facing +x: (-y, z)
                                [-0.1 / period, 0.03 / period]])  # facing -y: (-x, z)


def test_textures_tile_seamlessly_within_their_brightness(tmp_path):
    path = str(tmp_path / 'texture.png')
    world.write_texture(path, 4)
    grey = cv2.imread(path, cv2.IMREAD_GRAYSCALE).astype(float)
    assert grey.shape == (world.TEXTURE_PIXELS, world.TEXTURE_PIXELS)
    low, high = world.TEXTURE_BRIGHTNESS
    assert grey.min() >= np.floor(255 * low) and grey.max() <= np.ceil(255 * high)
    assert grey.std() > 10  # texture, not a flat grey
    steps = np.abs(np.diff(grey, axis=1)).max()
    assert np.abs(grey[:, 0] - grey[:, -1]).max() <= steps + 1  # no seam where tiles meet


def test_a_raised_textured_table_carries_the_object(sim):
    sim.reset(texture_seed=3, table_height_m=0.05)
    spec = objects.spec_from_document({'name': 'slab', 'outer': [[-0.03, -0.02], [0.03, -0.02],
                                                                 [0.03, 0.02], [-0.03, 0.02]],
                                       'thickness_m': 0.02})
    body = sim.add_object(spec)
    sim.step(0.5)
    position, _ = bodies.body_pose(sim.bullet, sim.client, body)
    assert position[2] == pytest.approx(0.05 + 0.01, abs=0.002)
    rgb, ids = sim.render(world.overhead_camera())
    table = rgb[ids == sim.table].mean(axis=1)
    assert table.std() > 5  # textured
    with pytest.raises(ValueError, match='table height'):
        sim.reset(table_height_m=-0.01)


@pytest.mark.parametrize('apex_deg', [30.0, 60.0, 85.0])
def test_upright_triangles_stand_where_their_pose_says(sim, apex_deg):
    height = 0.09
    half_base = height * np.tan(np.radians(apex_deg) / 2)
    spec = objects.spec_from_document({
        'name': 'prism', 'outer': [[-half_base, 0.0], [half_base, 0.0], [0.0, height]],
        'thickness_m': 0.04, 'standing': True, 'pose': [0.03, 0.0, 0.0]})
    body = sim.add_object(spec)
    sim.step(1.0)
    position, orientation = bodies.body_pose(sim.bullet, sim.client, body)
    assert np.linalg.norm(sim.bullet.getBaseVelocity(body, physicsClientId=sim.client)[0]) < 1e-3
    rotation = np.array(sim.bullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
    front = position + rotation @ [0.0, 0.0, spec.thickness_m / 2]
    assert front[1] == pytest.approx(-0.02, abs=0.002)  # the face towards the side camera
    camera = world.side_camera()
    _, mask = sim.render(camera)
    rows, cols = np.nonzero(mask == body)
    expected = camera.project(front[None])[0]
    assert np.hypot(cols.mean() - expected[0], rows.mean() - expected[1]) < 3.0


def test_resets_free_the_objects_and_their_files(sim):
    """PyBullet kept ~70 kB per object across resets (in-memory visual meshes, file cache);
    200 trials then grew the bridge by 7 %. A new random object per reset now costs < 5 kB."""
    from sim_bridge import library
    rng = np.random.default_rng(4)

    def new_scene(index):
        sim.reset()
        sim.add_object(objects.spec_from_document(library.random_lying(rng, index)))

    for index in range(30):
        new_scene(index)
    start = trials.memory_kb()['VmRSS']
    for index in range(30, 130):
        new_scene(index)
    assert (trials.memory_kb()['VmRSS'] - start) / 100 < 5.0
    assert len(list(pathlib.Path(sim.folder).iterdir())) == 1  # the last object's files only
