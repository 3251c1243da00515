"""The candidates document and the typed GraspCandidates message convert both ways, and an
inconsistent message is refused with the reason."""
import copy
import math
import re

import numpy as np
import pytest

pytest.importorskip('grasp_vision_interfaces')

from std_msgs.msg import Header  # noqa: E402

from grasp_vision import detector, synthetic  # noqa: E402
from grasp_vision.camera import PinholeCamera  # noqa: E402
from grasp_vision.candidates_msg import (  # noqa: E402
    CandidatesError,
    document_to_message,
    message_to_document,
)
from grasp_vision.config import DetectorConfig  # noqa: E402

CAMERA = PinholeCamera(600.0, 600.0, 319.5, 239.5)
DEPTH = 0.5


@pytest.fixture(scope='module')
def document():
    image = synthetic.render([synthetic.shape_library()['ring']], seed=3)
    found = detector.detect(image, CAMERA, DetectorConfig()).to_document(None)
    assert found['grasps'] and found['objects']
    found['stamp'] = {'sec': 12, 'nanosec': 345}
    found['frame_id'] = 'camera_optical'
    return found


def message_of(document):
    header = Header(frame_id=document['frame_id'])
    header.stamp.sec, header.stamp.nanosec = 12, 345
    return document_to_message(document, header, CAMERA, DEPTH)


def test_document_message_document_keeps_every_field(document):
    back = message_to_document(message_of(document))
    expected = {**document, 'timing_ms': {'total': document['timing_ms']['total']}}
    assert back.keys() == expected.keys()
    for key in ('schema', 'width', 'height', 'stamp', 'frame_id', 'timing_ms'):
        assert back[key] == expected[key]
    assert len(back['objects']) == len(document['objects'])
    for mine, theirs in zip(back['objects'], document['objects'], strict=True):
        assert mine['id'] == theirs['id'] and mine['touches_border'] == theirs['touches_border']
        assert [c['kind'] for c in mine['contours']] == [c['kind'] for c in theirs['contours']]
        for a, b in zip(mine['contours'], theirs['contours'], strict=True):
            np.testing.assert_allclose(a['points_px'], b['points_px'])
    for mine, theirs in zip(back['grasps'], document['grasps'], strict=True):
        assert {k: mine[k] for k in ('rank', 'object_id', 'kind', 'guarantee')} == {
            k: theirs[k] for k in ('rank', 'object_id', 'kind', 'guarantee')}
        assert mine['mu_min'] == pytest.approx(theirs['mu_min'])
        for a, b in zip(mine['contacts'], theirs['contacts'], strict=True):
            np.testing.assert_allclose(a['point_px'], b['point_px'])
            np.testing.assert_allclose(a['region_px'], b['region_px'])
            assert a['tolerance_m'] == pytest.approx(b['tolerance_m'])


def test_metric_points_lie_on_the_object_plane_under_their_pixels(document):
    message = message_of(document)
    contact = message.grasps[0].contacts[0]
    u, v = contact.point_px
    assert contact.point.z == pytest.approx(DEPTH)
    assert contact.point.x == pytest.approx((u - CAMERA.cx) / CAMERA.fx * DEPTH)
    assert contact.point.y == pytest.approx((v - CAMERA.cy) / CAMERA.fy * DEPTH)
    outer = message.objects[0].contours[0]
    assert len(outer.points) * 2 == len(outer.points_px)
    assert message.table.normal.z == -1.0 and message.table.offset_m == pytest.approx(-DEPTH)
    assert not message.table.measured and not message.objects[0].height_measured
    assert math.isnan(message.objects[0].height_m)


def test_without_a_camera_there_are_no_metric_points(document):
    message = document_to_message(document, Header(), None, DEPTH)
    assert message.objects[0].contours[0].points == []
    assert message_to_document(message)['grasps']


def broken(document, change):
    message = message_of(copy.deepcopy(document))
    change(message)
    return message


def odd_contour(message):
    message.objects[0].contours[0].points_px = list(message.objects[0].contours[0].points_px[:-1])


def fewer_metric_points(message):
    message.objects[0].contours[0].points = message.objects[0].contours[0].points[:-1]


def missing_object(message):
    message.grasps[0].object_id = 99


def nan_score(message):
    message.grasps[0].score = float('nan')


def unknown_kind(message):
    message.grasps[0].kind = 'grab'


def negative_tolerance(message):
    message.grasps[0].contacts[1].tolerance_m = -0.001


def hole_first(message):
    message.objects[0].contours[0].kind = 'hole'


def twin_objects(message):
    message.objects = [message.objects[0], message.objects[0]]


def odd_region(message):
    message.grasps[0].contacts[0].region_px = [1.0, 2.0, 3.0, float('inf')]


@pytest.mark.parametrize('change, words', [
    (odd_contour, 'not (u, v) pairs'), (fewer_metric_points, 'metric points'),
    (missing_object, 'not there'), (nan_score, 'non-finite'), (unknown_kind, 'unknown'),
    (negative_tolerance, 'negative tolerance'), (hole_first, 'outer contour'),
    (twin_objects, 'share an id'), (odd_region, 'non-finite')])
def test_an_inconsistent_message_is_refused_with_the_reason(document, change, words):
    with pytest.raises(CandidatesError, match=re.escape(words)):
        message_to_document(broken(document, change))


def test_a_measured_face_depth_goes_through_the_message(document):
    """The stereo face depth of an object survives document -> message -> document; an
    object without one says so (NaN, not measured)."""
    measured = copy.deepcopy(document)
    measured['objects'][0].update(face_depth_m=0.5812, face_depth_sigma_m=0.0003)
    message = message_of(measured)
    obj = message.objects[0]
    assert obj.face_depth_measured and obj.face_depth_m == pytest.approx(0.5812)
    assert obj.face_depth_sigma_m == pytest.approx(0.0003)
    back = message_to_document(message)['objects'][0]
    assert back['face_depth_m'] == pytest.approx(0.5812)
    plain = message_of(document).objects[0]
    assert not plain.face_depth_measured and math.isnan(plain.face_depth_m)
    assert 'face_depth_m' not in message_to_document(message_of(document))['objects'][0]


def test_a_face_depth_that_is_not_positive_is_refused(document):
    message = message_of(document)
    message.objects[0].face_depth_measured = True
    message.objects[0].face_depth_m, message.objects[0].face_depth_sigma_m = -0.2, 0.001
    with pytest.raises(CandidatesError, match='face_depth_m must be positive'):
        message_to_document(message)
