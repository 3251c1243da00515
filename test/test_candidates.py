"""Typed candidates (ROS-free): the document converts both ways, and what is inconsistent is
refused with the reason."""
import copy
import re

import numpy as np
import pytest

from grasp_vision import detector, synthetic
from grasp_vision.camera import PinholeCamera
from grasp_vision.candidates import (
    CandidateContact,
    Candidates,
    CandidatesError,
    grasp_from_document,
)
from grasp_vision.config import DetectorConfig


@pytest.fixture(scope='module')
def document():
    library = synthetic.shape_library()
    image = synthetic.render([library['ring'].moved(np.array([200.0, 240.0])),
                              library['square'].moved(np.array([480.0, 240.0]))], seed=3)
    camera = PinholeCamera(600.0, 600.0, 319.5, 239.5)
    found = detector.detect(image, camera, DetectorConfig(object_plane_depth_m=0.5))
    assert len(found.objects) == 2 and found.grasps
    return {**found.to_document(), 'stamp': {'sec': 4, 'nanosec': 7}, 'frame_id': 'optical'}


def test_the_document_survives_typing_unchanged(document):
    candidates = Candidates.from_document(document)
    assert candidates.to_document() == document
    assert candidates.stamp_text == '4.000000007' and candidates.frame_id == 'optical'
    assert [g.rank for g in candidates.grasps] == list(range(len(document['grasps'])))
    first = candidates.grasps[0]
    assert first.contacts[0].point_px.tolist() == document['grasps'][0]['contacts'][0][
        'point_px']
    assert first.tolerance_m == min(c['tolerance_m']
                                    for c in document['grasps'][0]['contacts'])
    with pytest.raises(ValueError):  # typed data is read-only
        first.contacts[0].point_px[0] = 1.0


def test_helpers_name_the_largest_object_and_keep_one_rank(document):
    candidates = Candidates.from_document(document)
    largest = max(document['objects'], key=lambda o: o['area_px'])
    assert candidates.largest().id == largest['id']
    assert candidates.object(largest['id']).outer.tolist() == \
        largest['contours'][0]['points_px']
    assert candidates.object(99) is None
    last = len(document['grasps']) - 1
    assert [g.rank for g in candidates.only_rank(last).grasps] == [last]
    assert candidates.only_rank(last + 1).grasps == ()
    assert Candidates().largest() is None and Candidates().stamp_text is None


def test_the_nearest_object_is_the_one_under_the_point_or_the_closest_edge():
    square = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
    far = [[30.0, 0.0], [130.0, 0.0], [130.0, 10.0], [30.0, 10.0]]  # long: centre far out
    candidates = Candidates.from_document({'objects': [
        {'id': 3, 'contours': [{'kind': 'outer', 'points_px': square}]},
        {'id': 5, 'contours': [{'kind': 'outer', 'points_px': far}]}], 'grasps': []})
    assert candidates.nearest((5.0, 5.0)).id == 3  # inside
    assert candidates.nearest((19.0, 5.0)).id == 3  # 9 px from its edge, 11 from the other
    assert candidates.nearest((21.0, 5.0)).id == 5
    assert candidates.nearest((26.0, 5.0)).id == 5  # nearest edge (4 px), not centre (54 px)
    assert Candidates().nearest((0.0, 0.0)) is None


def test_the_detection_types_as_its_document():
    image = synthetic.render([synthetic.shape_library()['ring'].moved(np.array([320.0, 240.0]))],
                             seed=3)
    found = detector.detect(image, PinholeCamera(600.0, 600.0, 319.5, 239.5),
                            DetectorConfig(object_plane_depth_m=0.5))
    typed = found.to_candidates((4, 7), 'optical')
    assert typed.to_document() == {**found.to_document(), 'stamp': {'sec': 4, 'nanosec': 7},
                                   'frame_id': 'optical'}


def changed(document, path, value):
    broken = copy.deepcopy(document)
    target = broken
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return broken


NAN = float('nan')


@pytest.mark.parametrize('path, value, words', [
    (('grasps', 0, 'contacts', 0, 'point_px'), [NAN, 1.0], 'non-finite'),
    (('grasps', 0, 'contacts', 0, 'point_px'), [1.0, 2.0, 3.0], 'shape'),
    (('grasps', 0, 'contacts', 0, 'direction'), [0.0, 0.0], 'direction is zero'),
    (('grasps', 0, 'contacts', 1, 'tolerance_m'), -0.001, 'negative tolerance'),
    (('grasps', 0, 'contacts', 2, 'region_px'), [[1.0, 2.0]], 'shape'),
    (('grasps', 0, 'contacts'), [], 'not 3'),
    (('grasps', 0, 'kind'), 'grab', 'unknown'),
    (('grasps', 0, 'guarantee'), 'total', 'unknown'),
    (('grasps', 0, 'mu_min'), 'low', 'not a number'),
    (('grasps', 0, 'score'), 1e400, 'non-finite'),
    (('grasps', 0, 'rank'), True, 'not an integer'),
    (('grasps', 0, 'object_id'), 99, 'not there'),
    (('grasps', 0, 'contacts'), KeyError, 'lacks or garbles'),
    (('objects', 0, 'contours', 0, 'kind'), 'hole', 'outer contour first'),
    (('objects', 0, 'contours', 0, 'points_px'), [[0.0, 0.0], [1.0, 1.0]], 'fewer than 3'),
    (('objects', 0, 'contours'), 'none', 'lacks or garbles'),
    (('objects', 1, 'id'), 0, 'share an id'),
    (('objects', 0, 'centroid_px'), [NAN, NAN], 'non-finite'),
    (('objects', 0, 'area_px'), 'big', 'not a number'),
    (('stamp', 'nanosec'), 2_000_000_000, 'nanosec'),
    (('timing_ms',), 'xy', 'lacks or garbles'),
    (('objects',), 7, 'lacks or garbles'),
])
def test_inconsistent_documents_are_refused_with_the_reason(document, path, value, words):
    with pytest.raises(CandidatesError, match=re.escape(words)):
        Candidates.from_document(changed(document, path, value))


def test_what_is_not_a_document_is_refused():
    for junk in (None, [], 'candidates', 7):
        with pytest.raises(CandidatesError):
            Candidates.from_document(junk)
    assert Candidates.from_document({}) == Candidates()


def test_a_grasp_and_a_contact_built_in_code_check_themselves():
    contact = CandidateContact([1.0, 2.0], [0.0, 1.0], [[0.0, 2.0], [2.0, 2.0]], 0.004)
    grasp = grasp_from_document({'rank': 0, 'object_id': 1, 'kind': 'expand', 'mu_min': 0.2,
                                 'score': 0.5, 'contacts': [
                                     {'point_px': [1, 2], 'direction': [0, 1],
                                      'region_px': [[0, 2], [2, 2]], 'tolerance_m': 0.004}] * 3})
    assert np.array_equal(grasp.contacts[0].region_px, contact.region_px)
    assert grasp.guarantee == 'region' and grasp.focus_px is None
    with pytest.raises(CandidatesError, match='not 3'):
        grasp_from_document({'rank': 0, 'object_id': 1, 'kind': 'expand', 'mu_min': 0.2,
                             'score': 0.5, 'contacts': []})
