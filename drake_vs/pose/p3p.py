"""P3P starts of the pose estimate: every pose that fits three of the points exactly.

Grunert's solution (1841, as reviewed by Haralick, Lee, Ottenberg & Nolle, IJCV 1994): for the
model points P1, P2, P3 (in O, metres) seen along the unit bearings j1, j2, j3 (in C), the
distances ``s_i`` along the rays satisfy the law of cosines on the three sides
``a = |P2 P3|``, ``b = |P1 P3|``, ``c = |P1 P2|``; with ``s2 = u s1``, ``s3 = v s1`` they reduce to
a quartic in v, whose (up to four) real roots give u, then ``s1^2 = b^2 / (1 + v^2 - 2 v cos beta)``.
The pose ``X_CO`` of each solution maps the orthonormal frame of the triangle in O onto that of
its camera-frame points ``s_i j_i`` (exact, as a solution keeps the triangle's sides, and always
a rotation).

Everything is batched over triples and roots (the quartics' roots are the eigenvalues of their
companion matrices, one LAPACK call for the stack; no per-point Python loop): :func:`p3p_poses`
returns all of them, and :func:`ranked_starts` scores every candidate by its pixel reprojection
error over *all* the points (the points outside a triple disambiguate, as in ViSP's and
OpenCV's P3P) and returns the best distinct ones for the Gauss-Newton refinement to choose
among.  Image points are normalized coordinates (x = X/Z, y = Y/Z in C); model points metres in O.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from drake_vs import kernels

#: Two candidate starts closer than this (largest entry of the difference of their rotation
#: matrices, and of their positions relative to the largest depth p_z) are the same start.
SAME_START_TOLERANCE = 1e-3


def triples(k: int) -> np.ndarray:
    """(C(k, 3), 3) the index triples of k points, rotated so that the first points (P1, the
    one P3P puts in front of the camera) vary: for k = 4 each point is P1 of one triple."""
    if k == 4:
        return np.array([(1, 2, 3), (2, 3, 0), (3, 0, 1), (0, 1, 2)])
    return np.array([np.roll(t, -(i % 3)) for i, t in enumerate(itertools.combinations(range(k), 3))])


@dataclass(frozen=True)
class TriangleModel:
    """What P3P needs of the model's point triples (computed once per target subset).

    Attributes:
        index: (T, 3) the triples (indices P1, P2, P3 into the points).
        cosine_pairs: (2, T, 3) the point indices of the bearing pairs of the three angles
            alpha (j2, j3), beta (j1, j3), gamma (j1, j2) of each triple.
        coefficients: (T, 5, 9) Grunert's quartic ``A4 v^4 + ... + A0`` in ``v = s3 / s1``, as a
            linear map of the monomials :data:`_MONOMIALS` of the cosines (its coefficients
            depend only on the sides ``a^2 = |P2 P3|^2, b^2 = |P1 P3|^2, c^2 = |P1 P2|^2``).
        u_coefficients: (3, T, 1) ``U0, U1, U2`` of ``u = s2 / s1 = (U0 v^2 + U1 cos(beta) v + U2)
            / (2 (cos(gamma) - v cos(alpha)))``: ``(a^2 - c^2) / b^2 - 1, -2 (a^2 - c^2) / b^2,
            (a^2 - c^2) / b^2 + 1``.
        b2: (T, 1) the squared side ``b^2`` (m^2).
        frames_T: (T, 1, 3, 3) per triple the transposed orthonormal frame of its triangle in O
            (rows: the unit vector P1 -> P2, the in-plane normal to it towards P3, the normal).
        centroids: (T, 1, 3, 1) the triangles' centroids in O (m).
        local: (T, 1, 3, k) all the points' coordinates in each triangle's frame, from its
            centroid (m): a P3P solution puts them at ``F_C local + c_C`` in C.
        companion: (T, 4, 4) zeros with the companion matrix's ones below the diagonal.
    """

    index: np.ndarray
    cosine_pairs: np.ndarray
    coefficients: np.ndarray
    u_coefficients: np.ndarray
    b2: np.ndarray
    frames_T: np.ndarray
    centroids: np.ndarray
    local: np.ndarray
    companion: np.ndarray


# The monomials of (cos alpha, cos beta, cos gamma) in Grunert's quartic, each a product of three
# entries of [1, ca, cb, cg]: 1, ca^2, cb^2, cg^2, cb, ca cg, ca^2 cb, cg^2 cb, ca cb cg.
_MONOMIALS = np.array([(0, 0, 0), (1, 1, 0), (2, 2, 0), (3, 3, 0), (2, 0, 0), (1, 3, 0), (1, 1, 2), (3, 3, 2),
                       (1, 2, 3)]).T


def triangle_model(points_O, index: np.ndarray) -> TriangleModel:
    """The :class:`TriangleModel` of the triples ``index`` (T, 3) of ``points_O`` (k, 3, m)."""
    P = np.asarray(points_O, dtype=float)[index]
    a2 = ((P[:, 1] - P[:, 2]) ** 2).sum(axis=1)
    b2 = ((P[:, 0] - P[:, 2]) ** 2).sum(axis=1)
    c2 = ((P[:, 0] - P[:, 1]) ** 2).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):  # a degenerate triple gives NaN starts, rejected later
        amc, apc, a_b, c_b = (a2 - c2) / b2, (a2 + c2) / b2, a2 / b2, c2 / b2
        frames = _frames(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    C = np.zeros((len(index), 5, 9))
    # A4 = (amc - 1)^2 - 4 c_b ca^2
    C[:, 0, 0], C[:, 0, 1] = (amc - 1.0) ** 2, -4.0 * c_b
    # A3 = 4 (amc (1 - amc) cb - (1 - apc) ca cg + 2 c_b ca^2 cb)
    C[:, 1, 4], C[:, 1, 5], C[:, 1, 6] = 4.0 * amc * (1.0 - amc), -4.0 * (1.0 - apc), 8.0 * c_b
    # A2 = 2 (amc^2 - 1 + 2 amc^2 cb^2 + 2 (1 - c_b) ca^2 - 4 apc ca cb cg + 2 (1 - a_b) cg^2)
    C[:, 2, 0], C[:, 2, 2], C[:, 2, 1] = 2.0 * (amc * amc - 1.0), 4.0 * amc * amc, 4.0 * (1.0 - c_b)
    C[:, 2, 8], C[:, 2, 3] = -8.0 * apc, 4.0 * (1.0 - a_b)
    # A1 = 4 (-amc (1 + amc) cb + 2 a_b cg^2 cb - (1 - apc) ca cg)
    C[:, 3, 4], C[:, 3, 7], C[:, 3, 5] = -4.0 * amc * (1.0 + amc), 8.0 * a_b, -4.0 * (1.0 - apc)
    # A0 = (1 + amc)^2 - 4 a_b cg^2
    C[:, 4, 0], C[:, 4, 3] = (1.0 + amc) ** 2, -4.0 * a_b
    u_coefficients = np.stack([amc - 1.0, -2.0 * amc, amc + 1.0])[:, :, None]
    companion = np.zeros((len(index), 4, 4))
    companion[:, [1, 2, 3], [0, 1, 2]] = 1.0
    frames_T, centroids = np.swapaxes(frames, -1, -2), P.mean(axis=1)
    local = frames_T @ (np.asarray(points_O, dtype=float).T[None] - centroids[:, :, None])
    return TriangleModel(index, np.stack([index[:, [1, 0, 0]], index[:, [2, 2, 1]]]), C, u_coefficients,
                         b2[:, None], frames_T[:, None], centroids[:, None, :, None], local[:, None], companion)


def _cross(a, b):
    """Cross products of (..., 3) arrays (from the outer product: few NumPy calls)."""
    o = (a[..., :, None] * b[..., None, :]).reshape(*a.shape[:-1], 9)
    return o[..., _PLUS] - o[..., _MINUS]


# a x b = (a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0): entries 3 i + j of the outer product a b^T.
_PLUS, _MINUS = np.array([5, 6, 1]), np.array([7, 2, 3])


def _frames(d1, d2):
    """(..., 3, 3): the orthonormal frames (columns e1, e2, e3) of triangles with edges d1 = P2 - P1,
    d2 = P3 - P1 (..., 3): e1 along d1, e3 along d1 x d2, e2 = e3 x e1."""
    frames = np.empty((*d1.shape, 3))
    e1, e2, e3 = frames[..., 0], frames[..., 1], frames[..., 2]
    e1[...], e3[...] = d1, _cross(d1, d2)
    e13 = frames[..., ::2]  # the columns e1, e3 (a view)
    e13 /= np.sqrt(_add(e13 * e13, axis=-2))[..., None, :]
    e2[...] = _cross(e3, e1)
    return frames


_add = np.add.reduce


def camera_triangles(model: TriangleModel, xy):
    """``(F_C (T, 4, 3, 3), c_C (T, 4, 3, 1), ok (T, 4))``: for each triple of ``model`` and each
    root of its quartic (the real parts of non-real roots too, as starts near a double root), the
    frame (columns, see :class:`TriangleModel`) and centroid (m) in C of the triangle that
    projects exactly onto the triple's normalized image points (from ``xy``, (k, 2)) with P1 in
    front of the camera; ``ok`` is False where a solution is undefined (then NaN).  Solutions
    that put P2 or P3 behind the camera are kept (they tell a target straddling the camera's
    plane, see :func:`ranked_starts`).  The pose of a solution is ``R_CO = F_C F_O^T``,
    ``p_CO = c_C - R_CO c_O``: exact, as a P3P solution keeps the triangle's sides."""
    T = len(model.index)
    bearings = np.ones((len(xy), 3))
    bearings[:, :2] = xy
    bearings /= np.sqrt(_add(bearings * bearings, axis=1))[:, None]
    first, second = model.cosine_pairs
    cosines = np.ones((T, 4))  # [1, cos alpha, cos beta, cos gamma] per triple
    cosines[:, 1:] = _add(bearings[first] * bearings[second], axis=2)
    monomials = cosines[:, _MONOMIALS[0]] * cosines[:, _MONOMIALS[1]] * cosines[:, _MONOMIALS[2]]
    A = model.coefficients @ monomials[:, :, None]  # (T, 5, 1): A4 .. A0
    companion = model.companion.copy()
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        companion[:, 0, :] = A[:, 1:, 0] / -A[:, :1, 0]
        try:
            v = np.linalg.eigvals(companion).real  # (T, 4)
        except np.linalg.LinAlgError:  # a degenerate triple's quartic (A4 = 0, or not finite)
            companion[~np.isfinite(companion).all(axis=(1, 2)), 0, :] = 0.0  # roots 0: rejected below
            v = np.linalg.eigvals(companion).real
        ca, cb, cg = cosines[:, 1:2], cosines[:, 2:3], cosines[:, 3:4]
        U0, U1, U2 = model.u_coefficients
        u = ((U0 * v + U1 * cb) * v + U2) / (2.0 * (cg - v * ca))
        s1 = np.sqrt(model.b2 / ((v - 2.0 * cb) * v + 1.0))
        ok = (s1 < np.inf) & (np.abs(u) < np.inf)
        j = bearings[model.index][:, None]  # (T, 1, 3 points, 3)
        distances = np.empty((T, 4, 3, 1))
        distances[:, :, 0, 0], distances[:, :, 1, 0], distances[:, :, 2, 0] = s1, s1 * u, s1 * v
        points_C = distances * j  # (T, 4 roots, 3 points, 3)
        frames = _frames(points_C[:, :, 1] - points_C[:, :, 0], points_C[:, :, 2] - points_C[:, :, 0])
        centroids = _add(points_C, axis=2)[..., None] * (1.0 / 3.0)
    return frames, centroids, ok


def p3p_poses(model: TriangleModel, xy):
    """``(R_CO (4T, 3, 3), p_CO (4T, 3), ok (4T,))``: the poses of :func:`camera_triangles`."""
    frames, centroids, ok = camera_triangles(model, xy)
    R = frames @ model.frames_T
    return R.reshape(-1, 3, 3), (centroids - R @ model.centroids).reshape(-1, 3), ok.reshape(-1)


def ranked_starts(points_O, model: TriangleModel, xy, K2, count: int, min_depth: float = 1e-6):
    """:func:`ranked_starts_python`, in C++ when the compiled kernels are active (``p3p_ranked_starts``
    of src/p3p.hpp: the same starts to about 1e-12, its quartic's roots by SciPy's dgeev where
    this calls NumPy's eigvals; a root near a double one, and the order of equal costs, may
    differ: they are starts, refined by Gauss-Newton)."""
    native = kernels.active()
    if native is None or not native.uses_scipy_lapack():
        return ranked_starts_python(points_O, model, xy, K2, count, min_depth)
    return native.p3p_ranked_starts(points_O, model.index, xy, K2, int(count), float(min_depth))


def ranked_starts_python(points_O, model: TriangleModel, xy, K2, count: int, min_depth: float = 1e-6):
    """The P3P poses of the triples of ``model`` (of the points ``points_O``, (k, 3) m in O) that
    keep every point in front of the camera (Z > ``min_depth``, m), ranked by their pixel
    reprojection cost over all k points (``|K2 (xy_hat - xy)|^2``, px^2): ``(R (m, 3, 3),
    p (m, 3), cost (m,), behind)`` with ``m <= count`` (near-duplicates not removed: see
    :func:`distinct`), and ``behind`` the lowest cost (px^2) of the solutions that put a point
    behind the camera (projected through the centre all the same: ``x = X / Z`` with Z < 0), inf
    if none: far below the best cost in front, the points are not all in front of the camera."""
    frames, centroids, ok = camera_triangles(model, xy)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_C = frames @ model.local + centroids  # (T, 4, 3, k): every point, per solution
        Z = p_C[:, :, 2:]
        d = K2 @ (p_C[:, :, :2] / Z - xy.T)
        cost = _add(_add(d * d, axis=3), axis=2)
        cost[~(ok & (np.abs(Z) > min_depth).all(axis=(2, 3)))] = np.inf
    front = (Z > min_depth).all(axis=(2, 3))
    behind = float(np.where(front, np.inf, cost).min())
    cost = np.where(front, cost, np.inf).reshape(-1)
    order = np.argsort(cost)[:count]
    order = order[cost[order] < np.inf]
    R = frames.reshape(-1, 3, 3)[order] @ model.frames_T[order // 4, 0]
    p = centroids.reshape(-1, 3)[order] - (R @ model.centroids[order // 4, 0])[:, :, 0]
    return R, p, cost[order], behind


def distinct(R, p) -> np.ndarray:
    """The indices of the poses (R (m, 3, 3), p (m, 3) m) that no earlier one duplicates (within
    :data:`SAME_START_TOLERANCE`)."""
    scale = SAME_START_TOLERANCE * float(np.abs(p[:, 2]).max())
    same = ((np.abs(R[:, None] - R[None]).max(axis=(2, 3)) < SAME_START_TOLERANCE)
            & (np.abs(p[:, None] - p[None]).max(axis=2) <= scale))
    return np.flatnonzero(~np.tril(same, -1).any(axis=1))
