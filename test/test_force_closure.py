"""Hand-derived force-closure cases of SPEC 3.2 for the exact wrench test."""
import numpy as np
import pytest

from grasp_vision.force_closure import (
    Contacts,
    closure_angle,
    edge_wrenches,
    is_force_closure,
    positively_spans,
)

MU = 0.4
ALPHA = np.arctan(MU)


def antipodal(width, offset):
    points = np.array([[0.0, 0.0], [offset, width]])
    directions = np.array([[0.0, 1.0], [0.0, -1.0]])
    return points, directions


@pytest.mark.parametrize('width', [0.02, 1.0, 37.0])
@pytest.mark.parametrize('ratio', [0.0, 0.2, 0.39, 0.41, 0.7])
def test_antipodal_pair_is_force_closure_iff_offset_angle_below_alpha(width, ratio):
    points, directions = antipodal(width, ratio * width)
    assert bool(is_force_closure(points, directions, MU)) == (np.arctan(ratio) < ALPHA)


def wedge(apex_angle):
    """Contacts on both flanks of a wedge with its apex at the origin, opening along -y."""
    half = apex_angle / 2.0
    flank_a = np.array([np.sin(half), -np.cos(half)])
    flank_b = np.array([-np.sin(half), -np.cos(half)])
    points = np.array([0.5 * flank_a, 0.5 * flank_b])
    directions = np.array([[-np.cos(half), -np.sin(half)], [np.cos(half), -np.sin(half)]])
    return points, directions


@pytest.mark.parametrize('apex_degrees', [10, 30, 43, 44, 60, 89])
def test_wedge_flanks_are_force_closure_iff_apex_below_two_alpha(apex_degrees):
    points, directions = wedge(np.radians(apex_degrees))
    expected = np.radians(apex_degrees) < 2 * ALPHA
    assert bool(is_force_closure(points, directions, MU)) == expected


def triangle_midpoints():
    angles = np.radians([90.0, 210.0, 330.0])
    points = 0.5 * np.column_stack([np.cos(angles), np.sin(angles)])
    return points, -points / np.linalg.norm(points, axis=1, keepdims=True)


def test_equilateral_midpoints_need_some_friction():
    points, directions = triangle_midpoints()
    assert not is_force_closure(points, directions, 0.0)
    for mu in (1e-3, 0.05, 0.4, 2.0):
        assert is_force_closure(points, directions, mu)


def test_three_contact_closed_form_on_hand_checkable_cases():
    """Contacts.closes (the search's closed form) on the cases above with three fingers."""
    points, directions = triangle_midpoints()
    contacts = Contacts(points[None], directions[None])
    assert not contacts.closes(0.0)[0]
    assert contacts.closes(np.array([1e-3])).all()
    # Two fingers pinching a bar at offset 0.3 and a third beside them: friction decides.
    pinch = np.array([[0.0, 0.0], [0.3, 1.0], [2.0, 0.5]])
    pushes = np.array([[0.0, 1.0], [0.0, -1.0], [-1.0, 0.0]])
    closes = Contacts(np.repeat(pinch[None], 2, 0), np.repeat(pushes[None], 2, 0)).closes(
        np.array([0.25, 0.35]))
    assert closes.tolist() == [False, True]  # atan 0.3 sits between them


def degenerate_batches(rng, count):
    """Random contact triplets and ones with exact degeneracies: antiparallel normals,
    collinear contacts, and contacts and normals on a coarse lattice."""
    points = rng.normal(size=(4, count, 3, 2))
    directions = rng.normal(size=(4, count, 3, 2))
    directions[1, :, 1] = -directions[1, :, 0]
    points[2, :, 2] = points[2, :, 0] + rng.uniform(-2, 2, (count, 1)) * (
        points[2, :, 1] - points[2, :, 0])
    points[3], directions[3] = np.round(points[3] * 2) / 2, np.round(directions[3])
    directions[3][np.all(directions[3] == 0, axis=-1)] = [1.0, 0.0]
    return points, directions


@pytest.mark.parametrize('mu', [0.0, 1e-3, 0.1, MU, 1.0, 5.0])
def test_three_contact_closed_form_agrees_with_the_reference(mu):
    rng = np.random.default_rng(int(mu * 1000) + 1)
    closing = 0
    for points, directions in zip(*degenerate_batches(rng, 1500), strict=True):
        reference = is_force_closure(points, directions, mu)
        closing += reference.sum()
        contacts = Contacts(points, directions)
        assert (contacts.closes(mu) == reference).all()
        index = rng.permutation(len(points))[:500]
        frictions = rng.uniform(0.5, 1.5, len(index)) * max(mu, 1e-3)
        assert (contacts.closes(frictions, index)
                == is_force_closure(points[index], directions[index], frictions)).all()
    assert (closing == 0) if mu == 0.0 else (0 < closing < 4 * 1500)
    grid = Contacts(points.reshape(30, 50, 3, 2), directions.reshape(30, 50, 3, 2))
    assert (grid.closes(mu) == is_force_closure(points, directions, mu).reshape(30, 50)).all()


def test_batched_evaluation_matches_single():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(64, 3, 2))
    directions = rng.normal(size=(64, 3, 2))
    batch = is_force_closure(points, directions, MU)
    single = [bool(is_force_closure(p, d, MU)) for p, d in zip(points, directions, strict=True)]
    assert batch.tolist() == single
    assert 0 < batch.sum() < 64


def test_force_closure_is_invariant_to_rigid_motion_and_scale():
    points, directions = triangle_midpoints()
    rotation = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    moved = 250.0 * points @ rotation.T + [320.0, 240.0]
    assert is_force_closure(moved, directions @ rotation.T, 0.1)


def test_positive_span_needs_rank_three():
    planar = np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])
    assert not positively_spans(planar)
    assert positively_spans(np.vstack([planar[:3], [[0, -1, 1], [0, -1, -1]]]))


@pytest.mark.parametrize('count', [3, 4, 5, 6, 7])
def test_positive_span_agrees_with_a_linear_program(count):
    """Vectors positively span R^3 iff they have rank 3 and some combination with all
    weights >= 1 is zero (the LP). Small integers give many coplanar, parallel and zero
    vectors, and no case near the test's tolerance."""
    from scipy.optimize import linprog
    vectors = np.random.default_rng(count).integers(-2, 3, size=(300, count, 3)).astype(float)

    def oracle(v):
        balanced = linprog(np.zeros(count), A_eq=v.T, b_eq=np.zeros(3),
                           bounds=[(1, None)] * count, method='highs').status == 0
        return bool(balanced and np.linalg.matrix_rank(v) == 3)

    expected = [oracle(v) for v in vectors]
    assert positively_spans(vectors).tolist() == expected
    assert count < 4 or 0 < sum(expected) < len(expected)


def test_edge_wrenches_lie_on_the_cone_edges():
    wrenches = edge_wrenches(np.array([[0.0, 0.0], [1.0, 0.0]]),
                             np.array([[0.0, 1.0], [0.0, 1.0]]), MU)
    angles = np.degrees(np.arctan2(wrenches[:, 1], wrenches[:, 0]))
    assert sorted(np.round(angles, 6)) == sorted(np.round([90 - np.degrees(ALPHA)] * 2
                                                          + [90 + np.degrees(ALPHA)] * 2, 6))


def test_closure_angle_of_hand_checkable_cases():
    resolution = np.pi / 2 ** 11  # pi/2 over 2 ** 10 bisection steps
    width, offset = 40.0, 12.0  # antipodal pair: force-closure iff atan(d / w) < alpha
    pair = closure_angle(np.array([[0.0, 0.0], [width, offset]]),
                         np.array([[1.0, 0.0], [-1.0, 0.0]]))
    assert abs(pair - np.arctan(offset / width)) < 2 * resolution
    apex = np.radians(50.0)  # wedge flanks: force-closure iff psi < 2 alpha
    flanks = np.array([[-np.sin(apex / 2), -np.cos(apex / 2)],
                       [np.sin(apex / 2), -np.cos(apex / 2)]])
    normals = np.array([[np.cos(apex / 2), -np.sin(apex / 2)],
                        [-np.cos(apex / 2), -np.sin(apex / 2)]])
    assert abs(closure_angle(flanks, normals) - apex / 2) < 2 * resolution
    same_way = closure_angle(np.array([[0.0, 0.0], [10.0, 0.0]]),
                             np.array([[0.0, 1.0], [0.0, 1.0]]))
    assert same_way == np.pi / 2  # two fingers pushing the same way: never force-closure
