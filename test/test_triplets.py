"""The robust triplet search on hand-made windows with known answers (SPEC 3.2)."""
import numpy as np

from grasp_vision import force_closure, triplets
from grasp_vision.regions import SAMPLES_PER_WINDOW, Windows


def straight_window(centre, normal, length):
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    tangent = np.array([-normal[1], normal[0]])
    offsets = np.linspace(-length / 2, length / 2, SAMPLES_PER_WINDOW)
    points = np.asarray(centre, float) + offsets[:, None] * tangent
    return points, np.tile(normal, (SAMPLES_PER_WINDOW, 1))


def windows_of(specs, length):
    points, normals = zip(*(straight_window(c, n, length) for c, n in specs), strict=True)
    count = len(specs)
    return Windows(points=np.array(points), normals=np.array(normals),
                   turning=np.zeros(count), contour=np.arange(count),
                   start=np.zeros(count, int), length=np.full(count, int(length)),
                   contour_lengths=np.full(count, 1000))


def triangle_windows(length, expanding=False):
    """Three windows at the edge midpoints of an equilateral triangle of inradius 100."""
    specs = []
    for angle in np.radians([90.0, 210.0, 330.0]):
        outward = np.array([np.cos(angle), np.sin(angle)])
        specs.append((100.0 * outward, outward if expanding else -outward))
    return windows_of(specs, length)


def search(windows, mu=0.4):
    return triplets.search(windows, mu, 0.035, np.zeros(2), 100.0, 30.0, 10)


def test_short_windows_on_a_triangle_squeeze_with_little_friction():
    (found,) = search(triangle_windows(4.0))
    assert found.kind == 'squeeze'
    assert found.mu_min < np.tan(np.arctan(4.0 / 100.0) + 0.035) + 0.01
    np.testing.assert_allclose(found.focus, [0, 0], atol=2.0)


def test_the_same_windows_pushed_outwards_expand():
    (found,) = search(triangle_windows(4.0, expanding=True))
    assert found.kind == 'expand'


def test_windows_too_long_for_the_friction_are_rejected():
    # Shifting all three contacts 40 px the same way round needs tan = 40 / 100 > 0.4 - margin.
    assert search(triangle_windows(80.0)) == []
    assert search(triangle_windows(80.0), mu=1.0)


def test_mu_min_grows_with_window_length():
    values = [search(triangle_windows(length))[0].mu_min for length in (4.0, 20.0, 40.0)]
    assert values == sorted(values)


def test_directions_that_cannot_span_the_plane_give_nothing():
    specs = [((0.0, 0.0), (0.0, 1.0)), ((50.0, 0.0), (0.0, 1.0)), ((100.0, 0.0), (0.1, 1.0))]
    assert search(windows_of(specs, 10.0)) == []


def test_two_fingers_against_one_across_a_slab_is_a_squeeze():
    specs = [((-40.0, 0.0), (0.0, 1.0)), ((40.0, 0.0), (0.0, 1.0)), ((0.0, 80.0), (0.0, -1.0))]
    found = search(windows_of(specs, 20.0))
    assert found and found[0].kind == 'squeeze' and found[0].mu_min < 0.1


def test_contacts_farther_apart_than_the_span_are_not_combined():
    # the slab's windows: 80 px between the pair, 89.4 px from each to the third
    specs = [((-40.0, 0.0), (0.0, 1.0)), ((40.0, 0.0), (0.0, 1.0)), ((0.0, 80.0), (0.0, -1.0))]
    windows = windows_of(specs, 20.0)
    for span, expected in ((90.0, 1), (89.0, 0)):
        problem = triplets.Problem(windows, np.zeros(2), 100.0, span)
        assert len(triplets.search_many([problem], 0.4, 0.035, 30.0, 10)[0]) == expected


def test_every_reported_triplet_passes_the_exact_test_at_mu_min():
    windows = triangle_windows(30.0)
    fingers = np.arange(3)
    for found in search(windows):
        index = list(found.windows)
        points = windows.points[index][fingers, triplets.ALL_CHOICES]
        normals = windows.normals[index][fingers, triplets.ALL_CHOICES]
        assert force_closure.is_force_closure(points, normals, found.mu_min).all()
        closure = np.tan(np.arctan(found.mu_min) - 0.035)  # mu_min less the normal margin
        assert force_closure.is_force_closure(points, normals, closure * 1.01).all()
        assert not force_closure.is_force_closure(points, normals, closure * 0.99).all()


def test_batched_problems_give_the_same_triplets_as_one_by_one():
    first, second = triangle_windows(20.0), triangle_windows(10.0, expanding=True)
    problems = [triplets.Problem(first, np.zeros(2), 100.0),
                triplets.Problem(windows_of([((0, 0), (0, 1)), ((0, 50), (0, -1))], 10.0),
                                 np.zeros(2), 100.0),
                triplets.Problem(second, np.zeros(2), 100.0)]
    batched = triplets.search_many(problems, 0.4, 0.035, 30.0, 10)
    assert batched[1] == []
    for found, windows in ((batched[0], first), (batched[2], second)):
        alone = search(windows)
        assert [(t.windows, t.kind) for t in found] == [(t.windows, t.kind) for t in alone]
        np.testing.assert_allclose([t.mu_min for t in found], [t.mu_min for t in alone])


def test_a_squeeze_across_a_slab_is_centred_when_the_centroid_is_between_its_fingers():
    specs = [((-40.0, 0.0), (0.0, 1.0)), ((40.0, 0.0), (0.0, 1.0)), ((0.0, 60.0), (0.0, -1.0))]
    windows = windows_of(specs, 10.0)
    points = windows.points[[0, 1, 2]][None]
    far = np.array([[0.0, 5000.0]])  # the parallel forces' focus, far along the normals
    inside = triplets.focus_offsets(points, far, np.array([[0.0, 30.0]]))
    aside = triplets.focus_offsets(points, far, np.array([[0.0, -25.0]]))  # beyond the pair
    near = triplets.focus_offsets(points, np.array([[0.0, 20.0]]), np.array([[0.0, 30.0]]))
    assert inside[0] == 0.0 and abs(aside[0] - 25.0) < 1e-9 and abs(near[0] - 10.0) < 1e-9


def random_window_triplets(count, seed=4):
    """Window triplets (count, 3, S, 2) near a triangle's edges, normals jittered: most close
    at mu 0.4, at various angles, some not."""
    rng = np.random.default_rng(seed)
    windows = triangle_windows(40.0)
    base, normals = windows.points, windows.normals
    points = base[None] + rng.normal(scale=8.0, size=(count, 3, 1, 2))
    turn = rng.normal(scale=0.25, size=(count, 3, SAMPLES_PER_WINDOW))
    c, s = np.cos(turn), np.sin(turn)
    turned = np.stack([c * normals[None, ..., 0] - s * normals[None, ..., 1],
                       s * normals[None, ..., 0] + c * normals[None, ..., 1]], axis=-1)
    return points, turned


def counting_closes(sizes):
    """A stand-in for ``Contacts.closes`` that appends the size of each test to ``sizes``."""
    closes = force_closure.Contacts.closes

    def counted(self, mu, index):
        sizes.append(len(index))
        return closes(self, mu, index)
    return counted


def test_bisections_resumed_from_known_angles_give_the_same_worst_angles(monkeypatch):
    points, normals = random_window_triplets(300)
    limit = np.arctan(0.4) - 0.035
    for choices in (triplets.COARSE_CHOICES, triplets.ALL_CHOICES):
        whole = triplets.worst_combination_angle(points, normals, choices, limit)
        closing = whole < limit
        assert 50 < closing.sum() < 300 and len(np.unique(whole[closing])) > 20
        rough = triplets.worst_combination_angle(points, normals, choices, limit, 4)
        tested = []
        with monkeypatch.context() as patch:
            patch.setattr(force_closure.Contacts, 'closes', counting_closes(tested))
            resumed = triplets.worst_combination_angle(
                points[closing], normals[closing], choices, limit,
                open_at=rough[closing] - limit / 2 ** 4, closed_at=rough[closing])
        assert np.array_equal(resumed, whole[closing])
        assert len([n for n in tested if n]) == 10 - 4  # the first four steps are known
        fraction = np.random.default_rng(5).uniform(0.0, 1.0, len(whole))  # of the bracket's
        known_open = np.where(closing, (whole - limit / 2 ** 10) * fraction, 0.0)  # low end
        below = triplets.worst_combination_angle(points, normals, choices, limit,
                                                 open_at=known_open)
        assert np.array_equal(below, whole)


def test_ranking_angles_are_exact_for_the_best_of_each_group_and_bound_the_rest():
    points, normals = random_window_triplets(600, seed=7)
    middle = points[:, :, SAMPLES_PER_WINDOW // 2], normals[:, :, SAMPLES_PER_WINDOW // 2]
    limit = np.arctan(0.4) - 0.035
    exact = force_closure.closure_angle(*middle, limit, triplets.RANKING_ITERATIONS)
    groups = np.random.default_rng(8).integers(0, 3, len(points))
    depth = 90  # about half of each group, so that many stop early
    ranked = triplets._ranking_angles(*middle, groups, limit, depth)
    assert (ranked >= exact).all() and (ranked > exact).sum() > 200  # many stopped early
    tie = np.arange(len(points))[::-1].astype(float)
    for group in range(3):
        members = np.flatnonzero((groups == group) & (exact < limit))
        assert len(members) > depth
        best = members[np.lexsort((tie[members], exact[members]))][:depth]
        assert np.array_equal(ranked[best], exact[best])
        assert np.array_equal(members[np.lexsort((tie[members], ranked[members]))][:depth],
                              best)
