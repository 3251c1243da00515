"""Object specs: validation, convex decomposition and mass properties (pure geometry)."""
import json

import numpy as np
import pytest

from grasp_executor import outline
from sim_bridge import objects

PLATE = {'name': 'plate', 'outer': [[0, 0], [0.1, 0], [0.1, 0.06], [0, 0.06]],
         'holes': [[[0.02, 0.02], [0.04, 0.02], [0.04, 0.04], [0.02, 0.04]]],
         'thickness_m': 0.01, 'mass_kg': 0.2, 'friction': 0.5, 'pose': [0.1, 0.2, 0.3]}
L_SHAPE = {'name': 'L', 'outer': [[0, 0], [0.1, 0], [0.1, 0.02], [0.02, 0.02], [0.02, 0.1],
                                  [0, 0.1]]}
COMB = {'name': 'comb', 'outer': [[0.1, 0], [0.1, 0.03], *[
    [0.1 - x, y] for k in range(20) for x, y in ((0.005 * k, 0.06), (0.005 * k + 0.0025, 0.03))],
    [0, 0.06], [0, 0]]}  # 20 teeth on a bar
PERFORATED = {'name': 'perforated', 'outer': [[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]],
              'holes': [[[0.01 + 0.02 * i, 0.01 + 0.02 * j], [0.02 + 0.02 * i, 0.01 + 0.02 * j],
                         [0.01 + 0.02 * i, 0.02 + 0.02 * j]] for i in range(4) for j in range(4)]}


def square(centre, half):
    (x, y), h = centre, half
    return [[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]]


def union_area(pieces):
    return sum(outline.signed_area(p) for p in pieces)


def test_spec_fields_and_orientation():
    clockwise = dict(PLATE, outer=PLATE['outer'][::-1])
    spec = objects.spec_from_document(clockwise)
    assert outline.signed_area(spec.outer) > 0 and outline.signed_area(spec.holes[0]) < 0
    assert (spec.thickness_m, spec.mass_kg, spec.friction) == (0.01, 0.2, 0.5)
    assert spec.pose == (0.1, 0.2, 0.3) and not spec.standing


@pytest.mark.parametrize('document, message', [
    ({'name': 'bow', 'outer': [[0, 0], [1, 1], [1, 0], [0, 1]]}, 'simple'),
    ({'name': 'flat', 'outer': [[0, 0], [1, 0], [2, 0]]}, 'simple'),
    (dict(PLATE, holes=[[[0.2, 0.2], [0.3, 0.2], [0.3, 0.3]]]), 'not inside'),
    (dict(PLATE, holes=[[[0.05, 0.03], [0.15, 0.03], [0.15, 0.05]]]), 'not inside'),
    (dict(PLATE, holes=PLATE['holes'] * 2), 'overlap'),
    (dict(PLATE, holes=[square((0.08, 0.03), 0.01), square((0.03, 0.03), 0.02),
                        square((0.03, 0.03), 0.005)]), 'holes 1 and 2 overlap'),  # 2 in 1
    (dict(PLATE, holes=[square((0.08, 0.03), 0.01), square((0.03, 0.03), 0.005),
                        square((0.03, 0.03), 0.02)]), 'holes 1 and 2 overlap'),  # 1 in 2
    (dict(PLATE, holes=[square((0.02, 0.03), 0.01), square((0.08, 0.03), 0.01),
                        square((0.05, 0.03), 0.02)]), 'holes 0 and 2 overlap'),  # crossing
    ({'outer': [[0.03 * np.cos(k * np.pi / 500), 0.03 * np.sin(k * np.pi / 500)]
                for k in range(1000)], 'holes': [square((0, 0), 0.01)]}, '1004 vertices'),
    (dict(PLATE, thickness_m=0.0), 'thickness_m'),
    (dict(PLATE, mass_kg=-1), 'mass_kg'),
    (dict(PLATE, pose=[0, 0]), 'pose'),
    ({'name': 'none'}, 'outer'),
    ({'outer': [[0, 0], [1, 0], [float('nan'), 1]]}, 'finite')])
def test_invalid_specs_are_refused_with_a_reason(document, message):
    with pytest.raises(ValueError, match=message):
        objects.spec_from_document(document)


def test_load_spec_reads_json(tmp_path):
    path = tmp_path / 'plate.json'
    path.write_text(json.dumps(PLATE))
    assert objects.load_spec(str(path)).name == 'plate'
    path.write_text('{not json')
    with pytest.raises(ValueError, match='not JSON'):
        objects.load_spec(str(path))


def test_holes_clear_of_each_other_are_taken():
    spec = objects.spec_from_document(PERFORATED)
    assert len(spec.holes) == 16 and all(outline.signed_area(h) < 0 for h in spec.holes)


@pytest.mark.parametrize('document', [PLATE, L_SHAPE, COMB, PERFORATED])
def test_convex_pieces_cover_the_polygon_exactly(document):
    spec = objects.spec_from_document(document)
    pieces = objects.convex_pieces(spec.outer, spec.holes)
    assert all(objects._is_convex(p) for p in pieces)
    assert union_area(pieces) == pytest.approx(spec.mass_properties().area)
    assert len(pieces) < len(objects.triangulate(spec.outer, spec.holes))
    rng = np.random.default_rng(0)
    samples = rng.uniform(spec.outer.min(axis=0), spec.outer.max(axis=0), (400, 2))
    inside = outline.point_in_polygon(samples, spec.outer)
    for hole in spec.holes:
        inside &= ~outline.point_in_polygon(samples, hole)
    covered = np.zeros(len(samples), bool)
    for piece in pieces:
        covered |= outline.point_in_polygon(samples, piece)
    assert (covered == inside).mean() > 0.99  # boundary points may differ


def test_mass_properties_of_a_plate_with_a_hole():
    props = objects.spec_from_document(PLATE).mass_properties()
    assert props.area == pytest.approx(0.006 - 0.0004)
    np.testing.assert_allclose(props.centroid, [(0.006 * 0.05 - 0.0004 * 0.03) / 0.0056, 0.03])
    density = 0.2 / 0.0056
    ixx = density * (0.1 * 0.06 ** 3 / 12 - 0.02 ** 4 / 12) + 0.2 * 0.01 ** 2 / 12
    assert props.inertia[0, 0] == pytest.approx(ixx)
    assert props.inertia[0, 1] == pytest.approx(0.0, abs=1e-12)


def test_l_shape_centroid_and_product_of_inertia():
    props = objects.spec_from_document(L_SHAPE).mass_properties()
    np.testing.assert_allclose(props.centroid, [0.116 / 3.6, 0.116 / 3.6], rtol=1e-9)
    assert props.inertia[0, 1] > 0  # arms along +x and +y: the integral of x y dm is negative
