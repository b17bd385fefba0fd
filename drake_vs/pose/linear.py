"""Linear starts of the pose estimate from normalized image points (calibrated camera, f = 1).

* :func:`homography_pose` (coplanar targets): the DLT of the plane-to-image homography
  ``H ~ [r1 r2 t]`` (Hartley-normalized), decomposed as in Zhang's calibration: the scale from
  the norms of its first two columns, the sign that puts the points in front of the camera, the
  nearest rotation to ``[r1 r2 r1 x r2]``.
* :func:`epnp_pose` (general targets, N >= 4): EPnP (Lepetit, Moreno-Noguer & Fua 2009): the
  camera coordinates of four control points are a combination of the null vectors of a
  2N x 12 system; the weights come from the control points' distances (the 1-, 2-, 3-vector
  approximations, each refined by Gauss-Newton on the distances), the pose from the 3-D
  point sets by Procrustes; the best of the three by reprojection is kept.

Both return ``(R_CO, p_CO)`` and raise :class:`LinearStartError` on a degenerate system.
Everything is vectorized over the points.
"""

from __future__ import annotations

import numpy as np

from drake_vs import kernels
from drake_vs._lapack import dgesdd, dposv, dsyevd  # SciPy's, without importing scipy.linalg
from drake_vs.pose.target import TargetGeometry


class LinearStartError(ArithmeticError):
    """The linear pose start is undefined for this input (named in the message)."""


def homography(geometry: TargetGeometry, xy) -> np.ndarray:
    """The 3x3 homography H (up to scale) with ``xy ~ H [ab; 1]``, ab the in-plane coordinates
    of the target points (k >= 4), by the DLT with Hartley's normalization of both sides."""
    k = len(xy)
    mean = xy.sum(axis=0) / k
    d = xy - mean
    spread = np.sqrt((d * d).sum(axis=1)).sum() / k
    if not spread > 0:
        raise LinearStartError("all image points coincide")
    sx, sa = np.sqrt(2.0) / spread, geometry.plane_scale
    x = d * sx
    A = np.zeros((2 * k, 9))
    A[0::2, 0:2] = A[1::2, 3:5] = geometry.plane_coordinates * sa
    A[0::2, 2] = A[1::2, 5] = 1.0
    A[0::2, 6:9] = -x[:, :1] * A[0::2, 0:3]
    A[1::2, 6:9] = -x[:, 1:] * A[0::2, 0:3]
    _, sigma, vt, info = dgesdd(A, full_matrices=1)
    if info != 0 or not sigma[7] > 1e-12 * sigma[0]:
        raise LinearStartError("the homography is not determined (the points are degenerate)")
    # H = Tx^-1 Hn Ta with Ta = diag(sa, sa, 1) (ab is centred) and Tx^-1 = [[1/sx, 0, m], [0, 1/sx, m], [0, 0, 1]].
    Hn = vt[-1].reshape(3, 3) * np.array([sa, sa, 1.0])
    H = Hn.copy()
    H[:2] = Hn[:2] / sx + mean[:, None] * Hn[2]
    return H


def nearest_rotation(M) -> np.ndarray:
    """The rotation nearest to a 3x3 matrix in the Frobenius norm (polar decomposition)."""
    u, _, vt, _ = dgesdd(M)
    R = u @ vt
    if np.linalg.det(R) < 0:
        R = u @ np.diag([1.0, 1.0, -1.0]) @ vt
    return R


_HOMOGRAPHY_ERRORS = {1: "all image points coincide",
                      2: "the homography is not determined (the points are degenerate)",
                      3: "no plane pose puts every point in front of the camera"}


def homography_pose(geometry: TargetGeometry, xy):
    """``(R_CO, p_CO)`` of a coplanar target from its normalized image points (k, 2).

    With the compiled kernels (and SciPy's LAPACK registered) it runs in C++
    (src/homography.hpp, the same steps: equal to rounding); :func:`homography_pose_python`
    is the reference."""
    native = kernels.active()
    if native is not None and native.uses_scipy_lapack():
        status, R_CO, p_CO = native.homography_pose(np.asarray(xy, dtype=float), geometry.plane_coordinates,
                                                    float(geometry.plane_scale), geometry.plane_basis,
                                                    geometry.centroid)
        if status == 0:
            return R_CO, p_CO
        if status in _HOMOGRAPHY_ERRORS:
            raise LinearStartError(_HOMOGRAPHY_ERRORS[status])
    return homography_pose_python(geometry, xy)


def homography_pose_python(geometry: TargetGeometry, xy):
    """:func:`homography_pose` in NumPy (the reference)."""
    ab = geometry.plane_coordinates
    H = homography(geometry, xy)
    # Projective depths of the points: positive in front of the camera.
    depth = ab @ H[2, :2] + H[2, 2]
    if depth.sum() < 0:
        H = -H
        depth = -depth
    if not (depth > 0).all():
        raise LinearStartError("no plane pose puts every point in front of the camera")
    h1, h2 = H[:, 0], H[:, 1]
    scale = 2.0 / (np.sqrt(h1 @ h1) + np.sqrt(h2 @ h2))
    M = np.empty((3, 3))
    M[:, 0], M[:, 1] = scale * h1, scale * h2
    M[:, 2] = _cross(M[:, 0], M[:, 1])
    R_CO = nearest_rotation(M) @ geometry.plane_basis.T
    return R_CO, scale * H[:, 2] - R_CO @ geometry.centroid


def _cross(a, b):
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def procrustes(points_O, points_C):
    """``(R, p)`` minimizing ``sum |R points_O + p - points_C|^2`` (Kabsch/Umeyama, no scale)."""
    k = len(points_O)
    c_O, c_C = points_O.sum(axis=0) / k, points_C.sum(axis=0) / k
    u, _, vt, _ = dgesdd((points_C - c_C).T @ (points_O - c_O))
    R = u @ vt
    if np.linalg.det(R) < 0:
        R = u @ np.diag([1.0, 1.0, -1.0]) @ vt
    return R, c_C - R @ c_O


def epnp_pose(geometry: TargetGeometry, xy):
    """``(R_CO, p_CO)`` of a non-coplanar target (k >= 4 points) from normalized points (k, 2).

    With the compiled kernels (and SciPy's LAPACK registered) and 6 or more points (all the
    pose estimate asks EPnP for: 4 and 5 points start from P3P) it runs in C++ (src/epnp.hpp: the
    same steps, its eigenvectors from the same dsyevd; equal to rounding: 5e-10 on random views).
    With 4 or 5 points the 2k x 12 system has a null space of dimension 4 or 2 for exact pixels,
    whose basis LAPACK picks by the last bits of ``M^T M`` (NumPy's syrk here, a plain sum there):
    the compiled start would be another start (of 450 five-point views, one ended from another
    kind of start and one 2.5e-8 away), so those stay on :func:`epnp_pose_python`, the reference."""
    native = kernels.active()
    if native is not None and native.uses_scipy_lapack() and len(xy) >= COMPILED_EPNP_POINTS:
        status, R_CO, p_CO = native.epnp_pose(geometry.points, geometry.alphas, geometry.control_distances,
                                              np.asarray(xy, dtype=float))
        if status == 0:
            return R_CO, p_CO
        raise LinearStartError(_EPNP_ERRORS[status])
    return epnp_pose_python(geometry, xy)


#: Fewest points whose EPnP start runs compiled (see :func:`epnp_pose`).
COMPILED_EPNP_POINTS = 6

_EPNP_ERRORS = {1: "the EPnP eigenproblem did not converge",
                2: "a rank-deficient EPnP sub-system (degenerate configuration)",
                3: "EPnP found no pose with the points in front of the camera"}


def epnp_pose_python(geometry: TargetGeometry, xy):
    """:func:`epnp_pose` in NumPy (the reference)."""
    alphas, k = geometry.alphas, len(xy)
    M = np.zeros((k, 2, 4, 3))
    M[:, 0, :, 0] = M[:, 1, :, 1] = alphas
    M[:, 0, :, 2] = -alphas * xy[:, :1]
    M[:, 1, :, 2] = -alphas * xy[:, 1:]
    M = M.reshape(2 * k, 12)
    _, eigenvectors, info = dsyevd(M.T @ M)
    if info != 0:
        raise LinearStartError("the EPnP eigenproblem did not converge")
    V = eigenvectors[:, :4].T.reshape(4, 4, 3)  # V[n]: the n-th null vector, as 4 control points
    dv = V[:, _A] - V[:, _B]  # (4 vectors, 6 pairs, 3)
    L = np.einsum("kpd,kpd->pk", dv[_I], dv[_J]) * _TWICE_OFF_DIAGONAL
    rho = geometry.control_distances
    betas = _refine_betas(np.array(_beta_approximations(L, rho)), L, rho)  # (3 candidates, 4)
    # The control points of each candidate, (3, 4, 3), then the points: (3, k, 3).
    points_C = geometry.alphas @ (betas @ eigenvectors[:, :4].T).reshape(-1, 4, 3)
    points_C *= np.where(points_C[:, :, 2].sum(axis=1) < 0, -1.0, 1.0)[:, None, None]
    in_front = (points_C[:, :, 2] > 0).all(axis=1)
    if not in_front.any():
        raise LinearStartError("EPnP found no pose with the points in front of the camera")
    d = points_C[:, :, :2] / np.where(in_front[:, None], points_C[:, :, 2], 1.0)[:, :, None] - xy
    errors = np.where(in_front, (d * d).sum(axis=(1, 2)), np.inf)
    return procrustes(geometry.points, points_C[int(np.argmin(errors))])


def _solve_least_squares(A, b):
    """Least squares by the normal equations (small, full-rank systems of the linear start)."""
    _, x, info = dposv(A.T @ A, A.T @ b)
    if info != 0:
        raise LinearStartError("a rank-deficient EPnP sub-system (degenerate configuration)")
    return x


def _beta_approximations(L, rho):
    """EPnP's three initial weight vectors (4,) from sub-systems of the 6 x 10 distance system."""
    b4 = _solve_least_squares(L[:, [0, 1, 3, 6]], rho)
    # b4 = (b00, b01, b02, b03) = beta_0 (beta_0, beta_1, beta_2, beta_3), or minus that.
    b0 = np.sqrt(abs(b4[0]))
    sign = 1.0 if b4[0] >= 0 else -1.0
    out = [np.concatenate([[b0], sign * b4[1:] / b0]) if b0 > 0 else np.zeros(4)]
    for columns in ([0, 1, 2], [0, 1, 2, 3, 4]):
        b = _solve_least_squares(L[:, columns], rho)
        sign = 1.0 if b[0] >= 0 else -1.0
        beta0 = np.sqrt(abs(b[0]))
        beta1 = np.sqrt(abs(b[2])) if sign * b[2] > 0 else 0.0
        if b[1] < 0:
            beta0 = -beta0
        beta2 = b[3] / beta0 if len(columns) == 5 and beta0 != 0 else 0.0
        out.append(np.array([beta0, beta1, beta2, 0.0]))
    return out


def _refine_betas(betas, L, rho, iterations: int = 2):
    """Gauss-Newton on ``L beta_products(betas) = rho`` (4 unknowns) for a batch of starts
    (B, 4), the normal equations regularized by 1e-12 I.  Two iterations (EPnP's authors use
    five): the reprojection Gauss-Newton that follows does the rest, and on 2400 random views of
    4-, 5- and 6-point targets (exact and 0.5 px noise) two and five gave the same poses."""
    for _ in range(iterations):
        residual = (betas[:, _I] * betas[:, _J]) @ L.T - rho  # (B, 6)
        # d(beta_i beta_j) / d beta_n = delta_in beta_j + delta_jn beta_i.
        J = L @ (_E_I * betas[:, _J, None] + _E_J * betas[:, _I, None])  # (B, 6, 4)
        Jt = J.transpose(0, 2, 1)
        normal = Jt @ J + 1e-12 * np.eye(4)
        betas = betas - np.linalg.solve(normal, (Jt @ residual[:, :, None]))[:, :, 0]
    return betas


# The 6 pairs of control points, and the 10 products beta_i beta_j (columns of the 6 x 10
# distance system, in EPnP's order).
_A, _B = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]).T
_I, _J = np.array([(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2), (0, 3), (1, 3), (2, 3), (3, 3)]).T
_TWICE_OFF_DIAGONAL = np.where(_I == _J, 1.0, 2.0)
_E_I = np.eye(4)[_I]
_E_J = np.eye(4)[_J]
