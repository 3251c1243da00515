"""Barrett finger configuration for contact triplets (SPEC 3.3): found when built from a
known configuration, refused when impossible."""
import math
import pathlib

import numpy as np
import pytest

from grasp_executor import configuration
from grasp_vision.force_closure import cross2
from sim_bridge import hands

MODEL = hands.load_barrett(str(pathlib.Path(__file__).resolve().parents[1] / 'config'
                               / 'barrett_bh8_282.yaml'))


def contacts_from(palm, spread, reach):
    """Contacts on each finger's closing line, pushing along it (a known configuration)."""
    starts, directions = configuration.closing_lines(MODEL, palm, spread)
    return starts + np.asarray(reach)[:, None] * directions, directions


@pytest.mark.parametrize('palm, spread, reach', [
    ((0.1, -0.05, 0.3), 0.0, (0.05, 0.05, 0.06)),
    ((0.0, 0.2, 2.0), math.pi / 3, (0.07, 0.07, 0.07)),
    ((-0.1, 0.0, -1.0), math.pi / 2, (0.04, 0.06, 0.05))])
def test_triplets_built_from_a_known_configuration_are_reachable(palm, spread, reach):
    points, normals = contacts_from(palm, spread, reach)
    order = [2, 0, 1]  # the search must also find which finger takes which contact
    found = configuration.find_configuration(MODEL, points[order], normals[order], mu=0.4)
    assert found is not None
    starts, directions = configuration.closing_lines(MODEL, found.palm, found.spread)
    for k, finger in enumerate(found.fingers):
        offset = points[order][k] - starts[finger]
        assert abs(cross2(directions[finger], offset)) < configuration.LINE_TOLERANCE_M


def test_contacts_out_of_reach_are_refused():
    points = np.array([[-0.5, 0.0], [0.5, 0.0], [0.0, 0.6]])
    normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, -1.0]])
    assert configuration.find_configuration(MODEL, points, normals, mu=0.4) is None


def test_forces_outside_the_closing_directions_are_refused():
    points, normals = contacts_from((0.0, 0.0, 0.0), 0.0, (0.05, 0.05, 0.06))
    tilted = np.array([[math.cos(a), math.sin(a)] for a in (1.2, -1.2, math.pi + 1.2)])
    assert configuration.find_configuration(MODEL, points, tilted, mu=0.4) is None


def test_where_lines_meet_segments():
    starts = np.array([[0.0, 0.0]] * 3)
    directions = np.array([[1.0, 0.0]] * 3)
    segments = np.array([[[0.05, -0.01], [0.05, 0.03]],  # crosses at (0.05, 0)
                         [[0.02, 0.004], [0.06, 0.003]],  # misses by 3 mm at its far end
                         [[0.03, 0.0], [0.03, 0.0]]])  # a point on the line
    points, distances = configuration._on_segments(starts, directions, segments)
    np.testing.assert_allclose(points, [[0.05, 0.0], [0.06, 0.003], [0.03, 0.0]], atol=1e-12)
    np.testing.assert_allclose(distances, [0.0, 0.003, 0.0], atol=1e-12)


def test_a_line_only_has_to_cross_the_contact_region():
    points, normals = contacts_from((0.0, 0.0, 0.3), 0.5, (0.05, 0.05, 0.06))
    sideways = np.column_stack([-normals[:, 1], normals[:, 0]])
    shifted = points + 0.006 * sideways  # 6 mm off every line: beyond the line tolerance
    segments = np.stack([shifted - 0.01 * sideways, shifted + 0.01 * sideways], axis=1)
    found = configuration.find_configuration(MODEL, shifted, normals, mu=0.4,
                                             segments=segments)
    assert found is not None
    starts, directions = configuration.closing_lines(MODEL, found.palm, found.spread)
    for k, finger in enumerate(found.fingers):
        offset = found.points[k] - starts[finger]
        assert abs(cross2(directions[finger], offset)) < 1e-9  # placed on the line
        along = np.dot(found.points[k] - segments[k, 0], sideways[k])
        assert -1e-9 <= along <= 0.02 + 1e-9  # and inside its region
