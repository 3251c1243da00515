"""The benchmark population (sim_bridge.population): reproducible, within its stated ranges,
valid specs, and dev and heldout disjoint (mesh ids from their own halves of 000-499)."""
import numpy as np
import pytest

from sim_bridge import population
from sim_bridge.objects import spec_from_document

PER_FAMILY = 2


@pytest.fixture(scope='module')
def objects():
    return {split: population.population(split, PER_FAMILY, seed=3)
            for split in population.SPLITS}


def test_the_same_arguments_give_the_same_objects(objects):
    again = population.population('dev', PER_FAMILY, seed=3)
    assert again == objects['dev']
    assert population.population('dev', PER_FAMILY, seed=4) != objects['dev']


def test_every_family_is_drawn_and_named(objects):
    for split, documents in objects.items():
        assert len(documents) == PER_FAMILY * len(population.FAMILIES)
        assert {d['family'] for d in documents} == set(population.FAMILIES)
        assert all(d['name'].startswith(f"{d['family']}_{split}_") for d in documents)


def test_objects_are_valid_specs_within_the_stated_ranges(objects):
    low, high = population.SIZE_RANGE_M
    for document in objects['dev'] + objects['heldout']:
        spec = spec_from_document(document)
        outer = np.array(document['outer'])
        extent = float(np.ptp(outer, axis=0).max())
        assert low * 0.9 <= extent <= high * 1.1, document['name']
        assert population.THICKNESS_RANGE_M[0] <= spec.thickness_m \
            <= population.THICKNESS_RANGE_M[1]
        assert population.MASS_RANGE_KG[0] <= document['mass_kg'] \
            <= population.MASS_RANGE_KG[1]
        assert population.least_width(outer) <= extent


def test_holes_where_the_family_has_them(objects):
    for document in objects['dev']:
        if document['family'] in ('ring', 'frame', 'plate_holes'):
            assert document['holes'], document['name']
        if document['family'] in ('convex', 'cross', 'letter', 'blob'):
            assert not document['holes'], document['name']


def test_splits_are_disjoint_and_meshes_come_from_their_halves(objects):
    outlines = {split: {tuple(map(tuple, d['outer'])) for d in documents}
                for split, documents in objects.items()}
    assert not outlines['dev'] & outlines['heldout']
    for split, documents in objects.items():
        low, high = population.MESH_IDS[split]
        for document in documents:
            if document['family'] == 'mesh':
                mesh_id = int(document['source'].split('/')[1])
                assert low <= mesh_id < high <= 500


def test_least_width_of_a_rectangle_and_a_rotated_one():
    rectangle = np.array([[0.0, 0.0], [0.08, 0.0], [0.08, 0.03], [0.0, 0.03]])
    assert population.least_width(rectangle) == pytest.approx(0.03, abs=1e-6)
    c, s = np.cos(0.7), np.sin(0.7)
    assert population.least_width(rectangle @ [[c, s], [-s, c]]) == pytest.approx(0.03,
                                                                                  abs=1e-6)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match='split'):
        population.population('test', 1)
    with pytest.raises(ValueError, match='unknown families'):
        population.population('dev', 1, families=('teapot',))
