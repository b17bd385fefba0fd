"""The object's pose from its image, for demonstrations recorded without one (seed 001
section 6.4.1: "the pose of the object ... by employing the homography matrix").

For coplanar object points the plane-to-image homography ``H ~ [r1 r2 t]`` (in normalized
coordinates, points written in a frame P of their plane) is found by the direct linear
transform, decomposed into a pose, and refined by Gauss-Newton on the reprojection error
through the object-twist interaction matrix (:mod:`drake_vs.planning.kinematics`).  All frames
are processed together (batched linear algebra, no per-frame Python loop).
"""

from __future__ import annotations

import numpy as np

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.planning.demonstrations import Demonstration
from drake_vs.planning.preprocess import theta_u_of_rotations

GAUSS_NEWTON_ITERATIONS = 8


class PoseEstimationError(ValueError):
    """The pose cannot be estimated from these points (names why)."""


def _plane_frame(points_O: np.ndarray):
    """``(R_OP, p_OP0, XY)``: a frame P in the points' plane (origin at their centroid) and the
    points' in-plane coordinates; raises unless the points are coplanar and not collinear."""
    centroid = points_O.mean(axis=0)
    _, sigma, Vt = np.linalg.svd(points_O - centroid)
    scale = max(sigma[0], 1e-12)
    if sigma[2] > 1e-9 * scale + 1e-12:
        raise PoseEstimationError(f"the object's points are not coplanar (out-of-plane spread {sigma[2]:.3g} m); "
                                  f"give the pose columns in the demonstration file")
    if len(points_O) < 4 or sigma[1] < 1e-6 * scale:
        raise PoseEstimationError("a homography needs at least 4 coplanar points, not all on a line")
    R_OP = Vt.T.copy()
    if np.linalg.det(R_OP) < 0:
        R_OP[:, 2] *= -1
    XY = (points_O - centroid) @ R_OP[:, :2]
    return R_OP, centroid, XY


def _orthonormalize(M: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(M)
    D = np.ones(M.shape[:-1])
    D[..., -1] = np.sign(np.linalg.det(U @ Vt))
    return (U * D[..., None, :]) @ Vt


def homography_poses(xy: np.ndarray, XY: np.ndarray):
    """Poses ``(R_CP, p_CP)`` (K, 3, 3), (K, 3) of the plane frame from normalized image points
    ``xy`` (K, N, 2) of plane points ``XY`` (N, 2), by DLT and decomposition."""
    K, N = xy.shape[:2]
    X, Y = XY[:, 0], XY[:, 1]
    x, y = xy[..., 0], xy[..., 1]
    ones, zeros = np.ones((K, N)), np.zeros((K, N))
    Xk, Yk = np.broadcast_to(X, (K, N)), np.broadcast_to(Y, (K, N))
    rows_u = np.stack([Xk, Yk, ones, zeros, zeros, zeros, -x * X, -x * Y, -x], axis=-1)
    rows_v = np.stack([zeros, zeros, zeros, Xk, Yk, ones, -y * X, -y * Y, -y], axis=-1)
    A = np.concatenate([rows_u, rows_v], axis=1)              # (K, 2N, 9)
    H = np.linalg.svd(A)[2][:, -1].reshape(K, 3, 3)
    scale = 2.0 / (np.linalg.norm(H[:, :, 0], axis=1) + np.linalg.norm(H[:, :, 1], axis=1))
    scale *= np.sign(H[:, 2, 2])                               # the plane's origin in front: t_z > 0
    H = H * scale[:, None, None]
    r1, r2 = H[:, :, 0], H[:, :, 1]
    R = _orthonormalize(np.stack([r1, r2, np.cross(r1, r2)], axis=-1))
    return R, H[:, :, 2]


def _refine(xy, XYZ, R, p):
    """Gauss-Newton on the normalized reprojection error, all frames at once."""
    for _ in range(GAUSS_NEWTON_ITERATIONS):
        r = np.einsum("kij,nj->kni", R, XYZ)                    # R p_PQ  (K, N, 3)
        P = r + p[:, None, :]
        Z = P[..., 2]
        proj = P[..., :2] / Z[..., None]
        residual = (xy - proj).reshape(len(R), -1)
        inv_z = 1.0 / Z
        A = np.zeros(P.shape[:2] + (2, 3))
        A[..., 0, 0] = A[..., 1, 1] = inv_z
        A[..., 0, 2] = -proj[..., 0] * inv_z
        A[..., 1, 2] = -proj[..., 1] * inv_z
        skew = np.zeros(P.shape[:2] + (3, 3))
        skew[..., 0, 1], skew[..., 0, 2] = -r[..., 2], r[..., 1]
        skew[..., 1, 0], skew[..., 1, 2] = r[..., 2], -r[..., 0]
        skew[..., 2, 0], skew[..., 2, 1] = -r[..., 1], r[..., 0]
        J = np.concatenate([A, -A @ skew], axis=-1).reshape(len(R), -1, 6)
        delta = np.linalg.solve(np.einsum("kri,krj->kij", J, J), np.einsum("kri,kr->ki", J, residual)[..., None])[..., 0]
        p = p + delta[:, :3]
        R = _rotation_exp(delta[:, 3:]) @ R
    return R, p


def _rotation_exp(w: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(w, axis=1)
    safe = np.where(angle > 1e-15, angle, 1.0)
    k = w / safe[:, None]
    Kx = np.zeros((len(w), 3, 3))
    Kx[:, 0, 1], Kx[:, 0, 2], Kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    Kx = Kx - np.swapaxes(Kx, 1, 2)
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * Kx + (1.0 - c) * (Kx @ Kx)


def estimate_object_poses(pixels, points_O, intrinsics: CameraIntrinsics):
    """``(p_CO, R_CO)`` (K, 3), (K, 3, 3) of the object from its feature pixels (K, N, 2)."""
    points_O = np.asarray(points_O, dtype=float)
    R_OP, p_OP0, XY = _plane_frame(points_O)
    xy = intrinsics.pixel_to_normalized(np.asarray(pixels, dtype=float))
    R_CP, p_CP = homography_poses(xy, XY)
    XYZ = np.column_stack([XY, np.zeros(len(XY))])
    R_CP, p_CP = _refine(xy, XYZ, R_CP, p_CP)
    # X_CO = X_CP X_PO with X_PO = (R_OP^T, -R_OP^T p_OP0)
    R_CO = R_CP @ R_OP.T
    p_CO = p_CP - np.einsum("kij,j->ki", R_CO, p_OP0)
    return p_CO, R_CO


def with_estimated_poses(demonstrations: list[Demonstration], points_O, intrinsics: CameraIntrinsics
                         ) -> list[Demonstration]:
    """The demonstrations with ``p_CO``/``theta_u_CO`` estimated from their features where absent."""
    out = []
    for d in demonstrations:
        if d.has_pose:
            out.append(d)
            continue
        try:
            p_CO, R_CO = estimate_object_poses(d.features, points_O, intrinsics)
        except PoseEstimationError as exc:
            raise PoseEstimationError(f"{d.source}: {exc}") from None
        theta_u = theta_u_of_rotations(R_CO)
        out.append(Demonstration(t=d.t, features=d.features, p_CO=p_CO, theta_u_CO=theta_u, source=d.source))
    return out
