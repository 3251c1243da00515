"""The benchmark's baseline grasps on outlines with known answers (issue 5)."""
import math
import pathlib

import numpy as np
import pytest

from grasp_executor import baselines, configuration, hands
from grasp_executor import outline as outline_ops

MODEL = hands.load_barrett(str(pathlib.Path(__file__).resolve().parents[1] / 'config'
                               / 'barrett_bh8_282.yaml'))


def box(width, height, centre=(0.0, 0.0)):
    w, h = width / 2, height / 2
    return np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) + centre


def test_area_centroid_of_an_l_shape():
    outline = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    # squares of area 1 at (0.5, 0.5), (1.5, 0.5), (0.5, 1.5)
    np.testing.assert_allclose(outline_ops.area_centroid(outline), [5 / 6, 5 / 6])


def test_tripod_meets_at_the_centroid_and_touches_the_outline():
    outline = box(0.08, 0.08, (0.02, -0.01))
    found = baselines.centroid_tripod(MODEL, outline)
    assert found is not None and found.spread == pytest.approx(math.pi / 3)
    starts, directions = configuration.closing_lines(MODEL, found.palm, found.spread)
    normals = np.column_stack([-directions[:, 1], directions[:, 0]])
    # the centroid lies on all three closing lines
    np.testing.assert_allclose((normals * ([0.02, -0.01] - starts)).sum(axis=1), 0.0,
                               atol=1e-9)
    # each contact is on the square's boundary, ahead of its finger's joint
    local = np.abs(found.points - [0.02, -0.01])
    assert np.allclose(local.max(axis=1), 0.04, atol=1e-9)
    assert min(found.reach) > 0


def test_antipodal_pair_of_a_rectangle_is_across_its_width():
    points, normals, worst = baselines.antipodal_pair(box(0.12, 0.06))
    assert worst == pytest.approx(0.0, abs=1e-6)
    assert np.linalg.norm(points[0] - points[1]) == pytest.approx(0.06, abs=0.005)
    np.testing.assert_allclose(normals[0], -normals[1], atol=1e-9)


def test_a_square_wider_than_the_span_leaves_only_pairs_across_a_corner():
    _, _, worst = baselines.antipodal_pair(box(0.2, 0.2), max_span=0.11)
    assert worst == pytest.approx(math.pi / 4, abs=0.05)
    assert baselines.antipodal_pair(box(0.2, 0.2), max_span=0.005) is None


def test_the_antipodal_pinch_is_reachable_on_a_box():
    found = baselines.antipodal_pinch(MODEL, box(0.1, 0.06), 0.6)
    assert found is not None and sorted(found.fingers) == [0, 1, 2]
