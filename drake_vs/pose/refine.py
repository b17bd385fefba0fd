"""Gauss-Newton refinement of ``X_CO`` on the reprojection error in pixels (ViSP's virtual
visual servoing pose, ``vpPose::poseVirtualVS``, with the full Gauss-Newton step).

Residual ``r = pi_K(R p_OP + p) - uv`` (2k, pixels) with the believed intrinsics K.  The pose is
perturbed in C, ``p_CP -> p_CP + dv + dw x p_CP``, so the Jacobian of the normalized image
points is ``-L`` (the point interaction matrix of :mod:`drake_vs.interaction`: moving the
points by a twist is moving the camera by its opposite) and that of the pixels is ``K2 (-L)``,
``K2 = [[fx, skew], [0, fy]]``.  The update ``R <- exp([dw]x) R``, ``p <- exp([dw]x) p + dv``
agrees with the perturbation to first order, so the iteration converges quadratically on
exact data.  A step that raises the cost is halved (at most 8 times).  It stops when a step is
below the tolerance or lowers the cost by less than ``relative_cost_tolerance`` of it: with
noisy pixels Gauss-Newton converges only linearly, slowly where the pose is weakly observable
(a small target seen fronto-parallel: 10-25 iterations at a rate of about 0.6), and a relative
decrease of 1e-10 leaves the pose within about 1e-6 rad of the minimum, far inside its noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_vs import kernels
from drake_vs._lapack import dposv  # SciPy's, without importing scipy.linalg (start-up)
from drake_vs.features.rotation import rotation_from_theta_u
from drake_vs.interaction import interaction_matrix_from_features


@dataclass(frozen=True)
class Refinement:
    """Result of :func:`refine_pose`.

    Attributes:
        R_CO, p_CO: the refined pose.
        rms: reprojection RMS (px): ``sqrt(mean over points of |uv_hat - uv|^2)``.
        iterations: Gauss-Newton iterations taken.
        converged: the last step was below the tolerance.
        reason: None, or why the refinement stopped early (a point behind the camera, a
            singular system).
        jacobian: (2k, 6) the pixel Jacobian at the result (for the AutoDiff step).
        residual: (2k,) the pixel residual at the result.
    """

    R_CO: np.ndarray
    p_CO: np.ndarray
    rms: float
    iterations: int
    converged: bool
    reason: str | None
    jacobian: np.ndarray | None = None
    residual: np.ndarray | None = None


def reprojection(R, p, points_O, K2, min_depth):
    """``(xy_hat (k, 2), jacobian (2k, 6))``: the normalized image points of the pose and the
    Jacobian of their pixels, or None if a point is not in front of the camera (Z <= min_depth)."""
    p_C = points_O @ R.T + p
    Z = p_C[:, 2]
    if not Z.min() > min_depth:
        return None
    xy = p_C[:, :2] / Z[:, None]
    L = interaction_matrix_from_features(xy.reshape(-1), Z).reshape(-1, 2, 6)
    if K2[0, 1] == 0.0:
        J = L * np.array([[-K2[0, 0]], [-K2[1, 1]]])
    else:
        J = -(K2 @ L)  # (2, 2) @ (k, 2, 6): each point's pixel rows
    return xy, J.reshape(-1, 6)


_REASONS = {0: None, 1: "the start puts a point behind the camera",
            2: "the reprojection Jacobian is singular (degenerate configuration)"}


def refine_pose(R, p, points_O, xy_measured, K2, max_iterations: int = 50, tolerance: float = 1e-12,
                min_depth: float = 1e-6, relative_cost_tolerance: float = 1e-10) -> Refinement:
    """Gauss-Newton from ``(R, p)`` for the image points of ``points_O`` (k, 3) measured at the
    normalized coordinates ``xy_measured`` (k, 2); the residual is in pixels,
    ``K2 (xy_hat - xy_measured)`` (the principal point cancels).

    With the compiled kernels active (:mod:`drake_vs.kernels`) the same iteration runs in C++
    (``refine_pose`` of src/pose_refine.hpp); :func:`refine_pose_python` is the reference."""
    native = kernels.active()
    if native is None:
        return refine_pose_python(R, p, points_O, xy_measured, K2, max_iterations, tolerance, min_depth,
                                  relative_cost_tolerance)
    R_out, p_out, rms, iterations, converged, reason, J, r = native.refine_pose(
        R, p, points_O, xy_measured, K2, int(max_iterations), float(tolerance), float(min_depth),
        float(relative_cost_tolerance))
    return Refinement(R_out, p_out, rms, iterations, converged, _REASONS[reason], J, r)


def refine_pose_python(R, p, points_O, xy_measured, K2, max_iterations: int = 50, tolerance: float = 1e-12,
                       min_depth: float = 1e-6, relative_cost_tolerance: float = 1e-10) -> Refinement:
    """:func:`refine_pose` in NumPy (the reference of the compiled iteration)."""
    current = reprojection(R, p, points_O, K2, min_depth)
    if current is None:
        return Refinement(R, p, np.inf, 0, False, "the start puts a point behind the camera")
    xy_hat, J = current
    r = ((xy_hat - xy_measured) @ K2.T).reshape(-1)
    cost = r @ r
    converged, reason, iterations = False, None, 0
    tolerance_squared = tolerance * tolerance
    while iterations < max_iterations and not converged:
        iterations += 1
        _, step, info = dposv(J.T @ J, J.T @ r)
        if info != 0:
            reason = "the reprojection Jacobian is singular (degenerate configuration)"
            break
        step = -step
        for _ in range(9):
            R_d = rotation_from_theta_u(step[3:])
            R_new, p_new = R_d @ R, R_d @ p + step[:3]
            trial = reprojection(R_new, p_new, points_O, K2, min_depth)
            if trial is not None:
                r_new = ((trial[0] - xy_measured) @ K2.T).reshape(-1)
                cost_new = r_new @ r_new
                if cost_new <= cost * (1.0 + 1e-12) + 1e-300:
                    break
            step = 0.5 * step
        else:
            converged = True  # no step lowers the cost: a minimum to machine precision
            break
        converged = float(step @ step) < tolerance_squared or cost - cost_new <= relative_cost_tolerance * cost
        R, p, (xy_hat, J), r, cost = R_new, p_new, trial, r_new, cost_new
    rms = float(np.sqrt(cost / len(points_O)))
    return Refinement(R, p, rms, iterations, converged, reason, J, r)
