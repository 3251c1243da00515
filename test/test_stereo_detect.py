"""The detector on a rectified pair rendered by PyBullet: the table and each object's height
measured, contacts and contours mapped onto the object's true top face in 3-D for any camera
tilt, flat segments dropped, and the measured geometry through the document and the message
both ways."""
import pathlib

import numpy as np
import pytest

pytest.importorskip('pybullet')
pytest.importorskip('grasp_vision_interfaces')

from std_msgs.msg import Header  # noqa: E402
from stereo_scenes import PLATE, render  # noqa: E402

from grasp_vision import candidates_msg, detector  # noqa: E402
from grasp_vision.candidates import Candidates  # noqa: E402
from grasp_vision.config import load_params_file  # noqa: E402
from sim_bridge import world  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def config():
    return load_params_file(str(ROOT / 'config' / 'detector.yaml'))


def to_world(camera: world.Camera, points: np.ndarray) -> np.ndarray:
    return np.asarray(points) @ camera.optical_rotation().T + np.asarray(camera.position)


def outline_distance(points: np.ndarray, rings: list[np.ndarray]) -> np.ndarray:
    """Horizontal distance (m) of points (N, 3) from the edges of closed rings (M, 3)."""
    a = np.vstack([ring[:, :2] for ring in rings])
    b = np.vstack([np.roll(ring, -1, axis=0)[:, :2] for ring in rings])
    p = points[:, None, :2]
    t = np.clip(((p - a) * (b - a)).sum(-1) / ((b - a) ** 2).sum(-1), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * (b - a)), axis=-1).min(axis=1)


@pytest.mark.parametrize('table_m, tilt, azimuth', [(0.0, 0.0, 0.0), (0.05, 0.3, 1.0),
                                                    (0.08, 0.35, -2.0)])
def test_contacts_land_on_the_true_top_face_for_any_tilt(config, table_m, tilt, azimuth):
    left, right, rig, camera, (top,) = render([PLATE], table_m, tilt, azimuth)
    found = detector.detect_stereo(left, right, rig, config)
    candidates = found.to_candidates()
    assert len(candidates.objects) == 1 and candidates.grasps
    # The table: its distance from the left camera, and the object's top above it.
    assert -candidates.table.offset_m == pytest.approx(camera.position[2] - table_m, abs=0.002)
    true_height = float(top[0][:, 2].mean() - table_m)
    assert candidates.objects[0].height_m == pytest.approx(true_height, abs=0.002)
    message = candidates_msg.candidates_to_message(candidates, Header(), rig.camera,
                                                   found.depth_m)
    assert message.table.measured and message.objects[0].height_measured
    contacts = np.array([[c.point.x, c.point.y, c.point.z] for g in message.grasps
                         for c in g.contacts])
    contour = np.array([[p.x, p.y, p.z] for p in message.objects[0].contours[0].points])
    # On the top face, and near its true outline: within a few millimetres where a wall the
    # camera sees is as dark as the table (the silhouette then follows neither edge; at 0.35
    # rad a 22 mm wall spans 8 mm) or a corner is smoothed.
    span = PLATE['thickness_m'] * np.tan(tilt) + 0.001  # a wall's width seen from the camera
    for points, bound, most in ((contacts, 0.005, 0.003), (contour, span, 0.004)):
        world_points = to_world(camera, points)
        assert np.abs(world_points[:, 2] - top[0][:, 2].mean()).max() < 0.002
        distances = outline_distance(world_points, top)
        assert distances.max() < max(bound, 0.003) and np.percentile(distances, 90) < most
    # Treated as fronto-parallel at the median depth instead, a tilted view's contours would
    # leave the top face by centimetres where the tilt takes them nearer or farther:
    if tilt > 0.0:
        flat = to_world(camera, rig.camera.back_project(
            candidates.objects[0].outer, found.depth_m))
        assert np.abs(flat[:, 2] - top[0][:, 2].mean()).max() > 0.004


def test_the_measured_geometry_survives_the_document_and_the_message(config):
    left, right, rig, _, _ = render([PLATE], 0.03, 0.2, 0.5)
    candidates = detector.detect_stereo(left, right, rig, config).to_candidates(
        (7, 5), 'left_optical')
    again = Candidates.from_document(candidates.to_document())
    np.testing.assert_array_equal(again.table.normal, candidates.table.normal)
    assert (again.table.offset_m, again.table.rms_m) == (candidates.table.offset_m,
                                                         candidates.table.rms_m)
    assert again.objects[0].height_m == candidates.objects[0].height_m
    message = candidates_msg.candidates_to_message(candidates, Header(), rig.camera, 0.55)
    back = candidates_msg.message_to_candidates(message)
    np.testing.assert_allclose(back.table.normal, candidates.table.normal)
    assert back.table.offset_m == candidates.table.offset_m
    assert back.objects[0].height_m == candidates.objects[0].height_m


def test_a_segment_that_does_not_stand_above_the_table_is_no_object(config):
    stain = {**PLATE, 'name': 'stain', 'thickness_m': 0.001, 'pose': [-0.08, 0.05, 0.0]}
    left, right, rig, _, _ = render([PLATE, stain], 0.0, 0.1, 0.0)
    found = detector.detect_stereo(left, right, rig, config)
    mono = detector.detect(left, rig.camera, config)
    assert len(mono.objects) == 2  # by colour both are objects
    assert len(found.objects) == 1 and found.objects[0].height.height_m > 0.015


def test_without_texture_nothing_is_measured_or_claimed(config):
    left, right, rig, _, _ = render([PLATE], 0.0, 0.0, 0.0, textures=False)
    found = detector.detect_stereo(left, right, rig, config)
    candidates = found.to_candidates()  # a plain table gives the matcher nothing to hold
    assert candidates.table is None and len(candidates.objects) == 1
    assert candidates.objects[0].height_m is None and candidates.grasps  # grasps, unmeasured
    assert found.depth_m == config.object_plane_depth_m  # at the configured depth


def test_a_sixteen_bit_pair_measures_as_its_eight_bit_one(config):
    left, right, rig, _, _ = render([PLATE], 0.02, 0.15, 2.0)
    grey = [np.dot(image.astype(float), [0.299, 0.587, 0.114]).round().astype(np.uint16)
            for image in (left, right)]
    grey[1][0, 0] = 255  # a hot pixel in the right image only
    wide = [image * 257 for image in grey]  # mono16 of the same scene
    narrow = detector.detect_stereo(grey[0].astype(np.uint8), grey[1].astype(np.uint8), rig,
                                    config).to_candidates()
    deep = detector.detect_stereo(wide[0], wide[1], rig, config).to_candidates()
    assert deep.objects[0].height_m == pytest.approx(narrow.objects[0].height_m, abs=3e-4)
    assert deep.table.offset_m == pytest.approx(narrow.table.offset_m, abs=3e-4)
