"""Debug pictures: grasps numbered per object from 1, a legend, a caption."""
import numpy as np

from grasp_vision import drawing
from grasp_vision.candidates import Candidates


def test_grasps_are_numbered_within_their_object_from_one():
    assert drawing._numbers([4, 4, 7, 4, 7]) == [1, 2, 1, 3, 2]


def test_a_candidates_picture_has_its_legend_the_chosen_grasp_and_the_caption():
    contact = {'point_px': [60.0, 100.0], 'direction': [1.0, 0.0],
               'region_px': [[60.0, 90.0], [60.0, 110.0]]}
    candidates = Candidates.from_document({
        'objects': [{'id': 0, 'area_px': 6400.0, 'centroid_px': [100.0, 100.0],
                     'contours': [{'kind': 'outer', 'points_px': [
                         [60, 60], [140, 60], [140, 140], [60, 140]]}]}],
        'grasps': [{'rank': 0, 'object_id': 0, 'kind': 'squeeze', 'guarantee': 'point',
                    'mu_min': 0.3, 'score': 1.0, 'focus_px': [100.0, 100.0],
                    'contacts': [contact] * 3}]})
    blank = np.full((200, 320, 3), 90, np.uint8)
    plain = drawing.annotate_candidates(blank, candidates, None)
    shown = drawing.annotate_candidates(blank, candidates, 0, 'FAILED in lift: dropped')
    assert (plain[5:100, 5:150] != 90).any()  # the legend
    assert (shown[185:200] != plain[185:200]).any()  # the caption along the bottom

    def magenta(picture):
        near = picture[85:115, 55:65]  # the contacts' region
        return ((near[..., 0] == 230) & (near[..., 1] == 0) & (near[..., 2] == 230)).any()

    assert magenta(shown) and not magenta(plain)  # only the chosen grasp is drawn magenta
