"""Exact force-closure test for planar point contacts with Coulomb friction (SPEC 3.2).

A contact i at p_i pushing along the unit direction d_i (into the material) with friction
coefficient mu can apply any force in the cone of half-angle atan(mu) about d_i. The grasp is
force-closure iff the edge wrenches (f_x, f_y, (p - o) x f / L) of all cones positively span
R^3. Positive spanning is tested exactly: the vectors fail to span iff some closed half-space
through the origin holds them all, and such a half-space can always be bounded by a plane
through two of them, so every pair's cross product is tried as the half-space normal (a
vector off any such plane also proves rank 3).

Three contacts, the search's case, have a closed form (:meth:`Contacts.closes`): each edge
wrench is cos h a_i +- sin h b_i for two friction-free wrenches a_i, b_i of contact i, so every
determinant of three edges is a polynomial in cos h and sin h whose 20 coefficients are
computed once per triplet; each friction then costs one small matrix product instead of the
15 cross products and their dot products. :func:`is_force_closure` keeps the general test as
the reference (the tests compare the two on random and exactly degenerate triplets).

The public functions are vectorised over leading batch dimensions; inside, the edge index
comes first and the batch after it.
"""
from __future__ import annotations

import functools
import itertools

import numpy as np

_TOLERANCE = 1e-9


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z-component of the cross product of (..., 2) vectors."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


class Contacts:
    """Batches of contacts (N, ..., K, 2) with their directions, prepared for force-closure
    tests at many friction coefficients: what does not depend on mu (unit directions, the
    positions about the contacts' centroid and their RMS distance) is computed once.

    Inside, one array holds it all, rows first and the batch after them (6K + 1, N, ...):
    each operation works on whole rows of the batch, and picking batch entries is one gather.
    """

    def __init__(self, points: np.ndarray, directions: np.ndarray) -> None:
        pu, pv = _by_component(points)
        du, dv = _by_component(directions)
        size = np.sqrt(du * du + dv * dv)
        count = len(pu)
        cu, cv = pu - pu.sum(axis=0) / count, pv - pv.sum(axis=0) / count
        length = np.sqrt((cu * cu + cv * cv).sum(axis=0) / count)
        # Rows: unit directions u, v (K each), centred positions u, v (each twice, once for
        # each edge of the cone), the RMS spread.
        self._count = count
        self._rows = np.concatenate([du / size, dv / size, cu, cu, cv, cv,
                                     np.where(length > 0, length, 1.0)[None]])
        rows = self._rows
        self._three = (_three_contact_terms(rows[0:3], rows[3:6], rows[6:9], rows[12:15],
                                            rows[18]) if count == 3 else None)

    def edge_components(self, mu: float | np.ndarray, index: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The (f_x, f_y, torque) components, each (2K, ...), of the edge wrenches: the K
        edges rotated by +atan(mu), then the K rotated by -atan(mu); of the batch entries
        ``index`` (along the first batch axis) only, when given."""
        rows = self._rows if index is None else self._rows[:, index]
        k = self._count
        du, dv, cu, cv = rows[:k], rows[k:2 * k], rows[2 * k:4 * k], rows[4 * k:6 * k]
        length = rows[6 * k]
        half_angle = np.arctan(np.asarray(mu, dtype=float))
        c, s = np.cos(half_angle), np.sin(half_angle)
        fu = np.concatenate([c * du - s * dv, c * du + s * dv])
        fv = np.concatenate([s * du + c * dv, c * dv - s * du])
        return fu, fv, (cu * fv - cv * fu) / length

    def closes(self, mu: float | np.ndarray, index: np.ndarray | None = None) -> np.ndarray:
        """Force closure at friction mu (see :meth:`edge_components` for ``index``).

        Three contacts take :func:`_spans_three` (the same test on terms prepared once);
        other counts the edge wrenches' :func:`positively_spans`."""
        if self._three is not None:
            return _spans_three(self._three if index is None else self._three[:, index], mu)
        return _spans(*self.edge_components(mu, index))


def _by_component(vectors: np.ndarray) -> tuple[np.ndarray, ...]:
    """The components, each (n, ...) and C-contiguous, of n vectors (..., n, d)."""
    vectors = np.asarray(vectors, dtype=float)
    last = vectors.ndim - 1
    return tuple(np.ascontiguousarray(vectors.transpose(last, last - 1, *range(last - 1))))


def edge_wrenches(points: np.ndarray, directions: np.ndarray, mu: float | np.ndarray
                  ) -> np.ndarray:
    """Wrenches of the friction-cone edges: (..., K, 2) contacts -> (..., 2K, 3).

    Torques are about the contacts' centroid and divided by their RMS distance from it, which
    leaves positive spanning unchanged and keeps the three components comparable.
    """
    return np.stack([np.moveaxis(component, 0, -1)
                     for component in Contacts(points, directions).edge_components(mu)],
                    axis=-1)


@functools.lru_cache(maxsize=8)
def _triples(count: int) -> tuple[np.ndarray, ...]:
    """Index arrays of the pairs and triples of ``count`` vectors for :func:`_spans`.

    The pairs' first and second vectors (P,); for each triple a < b < c (T,) its pair (a, b)
    and c, so that det[v_a, v_b, v_c] = n_ab . v_c with n_ab = v_a x v_b; and for each pair
    (i, j) and each of the other count - 2 vectors k (count - 2, P), where det[v_i, v_j, v_k]
    sits in the triples' determinants followed by their negatives.
    """
    pairs = list(itertools.combinations(range(count), 2))
    triples = list(itertools.combinations(range(count), 3))
    pair_index = {pair: p for p, pair in enumerate(pairs)}
    triple_index = {triple: t for t, triple in enumerate(triples)}
    signed = np.empty((count - 2, len(pairs)), np.intp)
    for p, (i, j) in enumerate(pairs):
        for row, k in enumerate(k for k in range(count) if k not in (i, j)):
            t = triple_index[tuple(sorted((i, j, k)))]
            signed[row, p] = t + len(triples) if i < k < j else t  # odd permutation: -det
    first, second = np.array(pairs).T
    return (first, second, np.array([pair_index[(a, b)] for a, b, _ in triples]),
            np.array([c for _, _, c in triples]), signed)


def _spans(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """:func:`positively_spans` of n vectors given by their components, each (n, ...).

    Written out per component on rows of the batch (reductions over tiny axes are slow):
    this is the innermost loop of the triplet search. The dot products of the vectors with
    the plane normals are the triples' determinants, each computed once. The half-space test
    is against the normals as they come, not of unit length, so its tolerance is scaled by
    their lengths; a normal's own two vectors lie on its plane and decide nothing.
    """
    if len(x) < 4:  # fewer than four vectors never positively span R^3
        return np.zeros(x.shape[1:], bool)
    inverse = 1.0 / np.maximum(np.sqrt(x * x + y * y + z * z), 1e-300)
    x, y, z = x * inverse, y * inverse, z * inverse
    first, second, pair_of, third, signed = _triples(len(x))
    ax, ay, az = x[first], y[first], z[first]  # (P, ...) pairs
    bx, by, bz = x[second], y[second], z[second]
    nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    size = np.sqrt(nx * nx + ny * ny + nz * nz)
    determinants = x[third] * nx[pair_of] + y[third] * ny[pair_of] + z[third] * nz[pair_of]
    dots = np.concatenate([determinants, -determinants])[signed]  # (count - 2, P, ...)
    low, high = dots.min(axis=0), dots.max(axis=0)
    valid = size > 1e-12
    tolerance = _TOLERANCE * size
    one_side = (low >= -tolerance) | (high <= tolerance)
    rank3 = (valid & (np.maximum(high, -low) > tolerance)).any(axis=0)
    return ~(valid & one_side).any(axis=0) & rank3


@functools.lru_cache(maxsize=1)
def _three_contact_layout() -> tuple[list[tuple[int, int]], list[tuple[int, ...]], np.ndarray,
                                     np.ndarray]:
    """Constants of :func:`_spans_three`: the ordered contact pairs (i, j), the subsets S of
    the contacts (as 0/1 per contact), the (60, 20) matrix from the weighted terms to the
    determinants of each of the 15 pairs' planes with its 4 other edges (row 15 r + p: the
    r-th other edge of pair p; pairs in ``itertools.combinations`` order of the edges
    (0+, 1+, 2+, 0-, 1-, 2-)), and each term's weight index into (2c²s, 2cs², c³, c²s, cs²,
    s³)."""
    ordered = [(i, j) for i in range(3) for j in range(3) if j != i]
    subsets = list(itertools.product((0, 1), repeat=3))
    signs = list(itertools.product((1, -1), repeat=3))
    # The 20 determinants, in terms: det(w_i+, w_i-, w_jt) = -(2c²s A_ij + t 2cs² B_ij)
    # (12, by (i, j) then t = +1, -1) and det(w_0s0, w_1s1, w_2s2) = sum over S of
    # prod_{i in S} s_i c^(3-|S|) s^|S| D_S (8, by (s0, s1, s2)).
    determinant = np.zeros((20, 20))
    mixed = {}
    for o, (i, j) in enumerate(ordered):
        for t, sign in enumerate((1, -1)):
            mixed[(i, j, sign)] = 2 * o + t
            determinant[2 * o + t, o] = -1.0
            determinant[2 * o + t, 6 + o] = -sign
    for n, sign in enumerate(signs):
        for m, subset in enumerate(subsets):
            determinant[12 + n, 12 + m] = np.prod([sign[i] for i in range(3) if subset[i]])
    edges = [(i, sign) for sign in (1, -1) for i in range(3)]
    pairs = list(itertools.combinations(range(6), 2))
    rows = np.zeros((4, len(pairs), 20))
    for p, (first, second) in enumerate(pairs):
        for r, third in enumerate(e for e in range(6) if e not in (first, second)):
            triple = [edges[first], edges[second], edges[third]]
            contacts = [contact for contact, _ in triple]
            if len(set(contacts)) == 3:
                canonical = sorted(triple)
                row = 12 + signs.index(tuple(sign for _, sign in canonical))
            else:
                shared = max(contacts, key=contacts.count)
                other = next(edge for edge in triple if edge[0] != shared)
                canonical = [(shared, 1), (shared, -1), other]
                row = mixed[(shared, *other)]
            order = [triple.index(edge) for edge in canonical]
            inversions = sum(order[a] > order[b] for a, b in itertools.combinations(range(3), 2))
            rows[r, p] = (-1.0) ** inversions * determinant[row]
    weights = np.array([0] * 6 + [1] * 6 + [2 + sum(subset) for subset in subsets])
    return ordered, subsets, np.ascontiguousarray(rows.reshape(60, 20)), weights


def _three_contact_terms(du: np.ndarray, dv: np.ndarray, cu: np.ndarray, cv: np.ndarray,
                         length: np.ndarray) -> np.ndarray:
    """The friction-independent terms (20, ...) of three contacts' edge-wrench determinants,
    from the unit directions, the centred positions (each (3, ...)) and the spread.

    Contact i (unit direction d, position q about the centroid, spread L) has the wrenches
    a_i = (d, q x d / L) and b_i = (t, q x t / L), t = d turned by +90 degrees; its cone
    edges at half-angle h are w_i+- = cos h a_i +- sin h b_i. Rows: A_ij = (a_i x b_i) . a_j and
    B_ij = (a_i x b_i) . b_j for the ordered pairs i != j, then D_S = det[x_0, x_1, x_2] with
    x_i = b_i for i in S, else a_i. Since |d| = 1, a_i x b_i = (d_v tb_i - d_u ta_i,
    -(d_v ta_i + d_u tb_i), 1) with ta, tb the torques of a and b; the determinants are
    expanded along the torque column."""
    ordered, subsets, _, _ = _three_contact_layout()
    first, second = np.array(ordered).T
    ta, tb = (cu * dv - cv * du) / length, (cu * du + cv * dv) / length
    mx, my = (dv * tb - du * ta)[first], -(dv * ta + du * tb)[first]
    u, v = du[second], dv[second]
    a_terms = mx * u + my * v + ta[second]
    b_terms = my * u - mx * v + tb[second]
    # Force parts and torques of a (option 0) and b (option 1) per contact: (2, 3, ...).
    fx, fy, torque = np.stack([du, -dv]), np.stack([dv, du]), np.stack([ta, tb])
    option, contact = np.array(subsets), np.arange(3)  # option (8, 3): b for contact i
    x, y, z = fx[option, contact], fy[option, contact], torque[option, contact]  # (8, 3, ...)
    determinants = (z[:, 0] * (x[:, 1] * y[:, 2] - y[:, 1] * x[:, 2])
                    - z[:, 1] * (x[:, 0] * y[:, 2] - y[:, 0] * x[:, 2])
                    + z[:, 2] * (x[:, 0] * y[:, 1] - y[:, 0] * x[:, 1]))
    return np.concatenate([a_terms, b_terms, determinants])


def _spans_three(terms: np.ndarray, mu: float | np.ndarray) -> np.ndarray:
    """Force closure of three contacts from their :func:`_three_contact_terms` (20, N) at mu
    (a scalar or (N,)): :func:`_spans` of their six edge wrenches, in closed form.

    The determinants of every triple of edge wrenches are polynomials in cos h and sin h of
    the prepared terms, so one (60, 20) matrix product gives, for each of the 15 planes
    through two edges, its determinants with the 4 other edges. The contacts are not
    force-closure when some plane has the others strictly on one side only (the rest within
    the tolerance), or when no determinant leaves the tolerance (rank below 3). A plane
    whose two edges are parallel has only zero determinants and decides nothing, as in
    :func:`_spans`. The terms are of order one, so the tolerance is absolute.
    """
    _, _, rows, weights = _three_contact_layout()
    shape = terms.shape[1:]
    half = np.arctan(np.broadcast_to(np.asarray(mu, dtype=float), shape).reshape(-1))
    c, s = np.cos(half), np.sin(half)
    scale = np.stack([2 * c * c * s, 2 * c * s * s, c ** 3, c * c * s, c * s * s, s ** 3])
    dots = (rows @ (terms.reshape(20, -1) * scale[weights])).reshape(4, 15, -1)
    above = (dots > _TOLERANCE).any(axis=0)
    below = (dots < -_TOLERANCE).any(axis=0)
    return (~(above ^ below).any(axis=0) & (above | below).any(axis=0)).reshape(shape)


def positively_spans(vectors: np.ndarray) -> np.ndarray:
    """Whether the (..., n, 3) vectors positively span R^3 (bool array of shape (...))."""
    return _spans(*_by_component(vectors))


def is_force_closure(points: np.ndarray, directions: np.ndarray, mu: float | np.ndarray
                     ) -> np.ndarray:
    """Force closure of contacts (..., K, 2) with directions (..., K, 2) at friction mu.

    The reference test: the edge wrenches' :func:`positively_spans`, for any K (the search's
    :meth:`Contacts.closes` takes a faster form of it for K = 3; the checks of published
    grasps, :mod:`grasp_vision.groundtruth`, take this one)."""
    return _spans(*Contacts(points, directions).edge_components(mu))


def closure_angle(points: np.ndarray, directions: np.ndarray, upper: float = np.pi / 2,
                  iterations: int = 10) -> np.ndarray:
    """Smallest friction half-angle (rad) at which contacts (..., K, 2) are force-closure.

    Bisection on the exact test over [0, ``upper``] (force closure only grows with the
    cones), to ``upper / 2 ** iterations``; pi/2 for contacts that are not force-closure at
    ``upper``. Returns the upper end of the final bracket, so the contacts are force-closure
    at the returned angle (when it is below pi/2). Only the contacts that close at ``upper``
    are bisected.
    """
    points = np.asarray(points, dtype=float)
    directions = np.asarray(directions, dtype=float)
    shape = points.shape[:-2]
    points = points.reshape(-1, *points.shape[-2:])
    directions = directions.reshape(-1, *directions.shape[-2:])
    angle = np.full(len(points), np.pi / 2)
    contacts = Contacts(points, directions)
    closing = (np.flatnonzero(contacts.closes(np.tan(upper))) if upper < np.pi / 2
               else np.arange(len(points)))
    low, high = np.zeros(len(closing)), np.full(len(closing), float(upper))
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        closed = contacts.closes(np.tan(middle), closing)
        high = np.where(closed, middle, high)
        low = np.where(closed, low, middle)
    angle[closing] = high
    return angle.reshape(shape)
