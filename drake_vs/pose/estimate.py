"""Pose estimation: pixels of the target points -> ``X_CO``, with validity, reason and RMS.

:func:`estimate_pose` converts the usable pixels to normalized coordinates with the intrinsics
it is given (a controller passes its *believed* intrinsics, so a calibration error reaches the
pose as on a real robot), checks the input, starts from a linear solution (planar homography
for a coplanar target, EPnP otherwise) or from a previous estimate (warm start, as a tracker
does), and refines by Gauss-Newton on the pixel reprojection error.

Four or five non-coplanar points skip EPnP (their 8 x 12 and 10 x 12 systems have a 4- and a
2-dimensional null space for exact pixels, in an arbitrary basis: with 4 points its weights
often converge to a wrong pose, with 5 the start depends on the last bits of the basis): every
P3P solution of the point triples (:mod:`~drake_vs.pose.p3p`) is ranked by its reprojection
error over all the points, the best ``starts`` distinct ones are refined a few iterations, and
the lowest RMS is refined to convergence (the ``p3p`` start).  The same multi-start backs up a
non-coplanar estimate from EPnP (6 or more points) or from a warm start whose RMS exceeds
``retry_rms``: the lower RMS wins.
(benchmarks/pose_minima.py counts the wrong minima on random views.)

An estimate is invalid, with its reason, when: fewer than 4 points are usable (flagged valid
with finite pixels); the usable model points are collinear; the image points are collinear
(a plane seen edge-on); the linear start fails; the result puts a point behind the camera; the
refinement does not converge; or (optionally) the RMS exceeds a bound.  An invalid estimate
carries the identity pose (or the warm start) and an infinite RMS, never NaN.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np

from drake_vs.features.rotation import quaternion_from_rotation_matrix, rotation_from_quaternion
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.pose.linear import LinearStartError, epnp_pose, homography_pose
from drake_vs.pose.p3p import distinct, ranked_starts

#: Non-coplanar targets of up to this many points start from P3P, not EPnP (see the module
#: docstring; benchmarks/pose_minima.py: 0 wrong minima either way on 300 five-point views at 0.3
#: and 1 px, and the cold estimate 360 -> 172 us).
MAX_P3P_POINTS = 5
from drake_vs.pose.refine import refine_pose
from drake_vs.pose.target import PoseTarget

#: Fewest points for a pose estimate.
MIN_POSE_POINTS = 4

_IDENTITY_POSE = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class EstimatorOptions:
    """Settings of :func:`estimate_pose`.

    Attributes:
        max_iterations: Gauss-Newton iterations at most.
        tolerance: convergence: the norm of a Gauss-Newton step ``[dp; dtheta]`` (m, rad) below
            this, or
        relative_cost_tolerance: a step lowering the squared reprojection error by less than
            this fraction of it.
        min_depth: a point of the estimate closer than this (m) along the optical axis is
            behind the camera.
        collinearity_tolerance: relative second singular value below which the centred image
            points are a line.
        max_rms: bound on the reprojection RMS (px) of a valid estimate, or None.
        starts: for 4 or 5 non-coplanar points, how many of the best distinct P3P starts
            (ranked by their reprojection error over all the points) are refined; the lowest
            RMS wins.
        start_iterations: Gauss-Newton iterations on each of those starts before the best one
            is refined to convergence.
        exact_rms: px: a start refined below this RMS is taken at once (exact pixels: no other
            start can do better).
        retry_rms: px: a non-coplanar estimate refined from a warm start or from EPnP (6 or
            more points) whose RMS exceeds this also runs the P3P multi-start, and the lower
            RMS wins; at or below it the estimate is kept without trying other starts (the
            tracker's case).  Raise it where a calibration error leaves every estimate's RMS
            above it (each would pay the multi-start for the same minimum).
    """

    max_iterations: int = 50
    tolerance: float = 1e-12
    relative_cost_tolerance: float = 1e-10
    min_depth: float = 1e-6
    collinearity_tolerance: float = 1e-6
    max_rms: float | None = None
    starts: int = 3
    start_iterations: int = 4
    exact_rms: float = 1e-6
    retry_rms: float = 1.0


@dataclass(frozen=True)
class PoseEstimate:
    """An estimate of ``X_CO``.

    Attributes:
        valid: whether the estimate can be used.
        reason: None when valid, else why not.
        pose_CO: (7,) pose vector ``[qw, qx, qy, qz, px, py, pz]`` (``qw >= 0``).
        R_CO, p_CO: the same as a rotation matrix and a position (m).
        rms: reprojection RMS (px), inf when invalid.
        iterations: Gauss-Newton iterations.
        start: ``homography``, ``epnp``, ``p3p`` or ``warm`` (what the refinement started from).
        jacobian, residual: the pixel Jacobian (2k x 6) and residual (2k) at the estimate, and
        used: the mask of the points used (for the AutoDiff step of a PoseEstimator).
    """

    valid: bool
    reason: str | None
    pose_CO: np.ndarray
    R_CO: np.ndarray
    p_CO: np.ndarray
    rms: float
    iterations: int = 0
    start: str = ""
    jacobian: np.ndarray | None = None
    residual: np.ndarray | None = None
    used: np.ndarray | None = None


def invalid_estimate(reason: str, pose=None) -> PoseEstimate:
    pose = _IDENTITY_POSE.copy() if pose is None else np.asarray(pose, dtype=float).copy()
    return PoseEstimate(False, reason, pose, rotation_from_quaternion(pose[:4]), pose[4:7].copy(), np.inf)


def estimate_pose(pixels, valid, target: PoseTarget, intrinsics: CameraIntrinsics, initial_pose=None,
                  options: EstimatorOptions = EstimatorOptions()) -> PoseEstimate:
    """Estimate ``X_CO`` from pixels.

    Args:
        pixels: (N, 2) or (2N,) pixel coordinates ``u0, v0, u1, ...`` of the target points.
        valid: (N,) flags (bool or 0/1), or None for all.
        target: the model (:class:`~drake_vs.pose.target.PoseTarget`).
        intrinsics: the intrinsics to interpret the pixels with (the believed ones).
        initial_pose: a pose vector (7,) to warm-start from (e.g. the previous estimate), or
            None for the linear start.  A warm start that fails falls back to the linear one.
        options: :class:`EstimatorOptions`.
    """
    uv = np.asarray(pixels, dtype=float).reshape(-1, 2)
    if len(uv) != target.num_points:
        raise ValueError(f"estimate_pose: {len(uv)} pixel pairs for a target of {target.num_points} points")
    usable = np.isfinite(uv).all(axis=1)
    if valid is not None:
        usable &= np.asarray(valid, dtype=float) > 0.5
    k = int(usable.sum())
    if k < MIN_POSE_POINTS:
        return invalid_estimate(f"{k} usable points, a pose needs at least {MIN_POSE_POINTS}", initial_pose)
    mask = None if k == len(uv) else usable
    geometry = target.geometry(mask)
    if geometry.kind == "collinear":
        return invalid_estimate("the usable target points are collinear (the rotation about their line is unobservable)",
                                initial_pose)
    uv = uv[usable] if mask is not None else uv
    K2, K2_inverse, c = _calibration(intrinsics)
    xy = (uv - c) @ K2_inverse.T
    if _flatness(xy) <= options.collinearity_tolerance:
        return invalid_estimate("the image points are collinear (a degenerate view, e.g. a plane seen edge-on)",
                                initial_pose)
    result, start, failure = None, "", None
    if initial_pose is not None:
        pose = np.asarray(initial_pose, dtype=float)
        result = refine_pose(rotation_from_quaternion(pose[:4]), pose[4:7], geometry.points, xy, K2,
                             options.max_iterations, options.tolerance, options.min_depth, options.relative_cost_tolerance)
        start = "warm"
        if not _acceptable(result, options):
            result = None
    if result is None and not (geometry.kind == "general" and len(xy) <= MAX_P3P_POINTS):
        # 4 or 5 non-coplanar points skip EPnP: their 2k x 12 system has a 4- or 2-dimensional
        # null space, in whose arbitrary basis EPnP's weights can converge to a wrong pose (4) or
        # to a start that depends on rounding (5); P3P below finds every pose of each triple.
        try:
            R, p = homography_pose(geometry, xy) if geometry.kind == "coplanar" else epnp_pose(geometry, xy)
        except (LinearStartError, np.linalg.LinAlgError) as error:
            failure = f"the linear start failed: {error}"
        else:
            start = "homography" if geometry.kind == "coplanar" else "epnp"
            result = refine_pose(R, p, geometry.points, xy, K2, options.max_iterations, options.tolerance,
                                 options.min_depth, options.relative_cost_tolerance)
    if geometry.kind == "general" and (result is None or not _acceptable(result, options)
                                       or result.rms > options.retry_rms):
        candidate = _p3p_estimate(geometry, xy, K2, options)
        if isinstance(candidate, str):
            if start != "warm" or result is None or not _acceptable(result, options):
                return invalid_estimate(failure or f"the linear start failed: {candidate}", initial_pose)
        elif result is None or not _acceptable(result, options) or (
                _acceptable(candidate, options) and candidate.rms < result.rms * (1.0 - 1e-9)):
            result, start = candidate, "p3p"  # (a tie to rounding is the same minimum: kept)
    if result is None:
        return invalid_estimate(failure, initial_pose)
    reason = _problem(result, options)
    if reason is not None:
        return invalid_estimate(reason, initial_pose)
    q = quaternion_from_rotation_matrix(result.R_CO)
    return PoseEstimate(True, None, np.concatenate([q, result.p_CO]), result.R_CO, result.p_CO, result.rms,
                        result.iterations, start, result.jacobian, result.residual, usable)


def _p3p_estimate(geometry, xy, K2, options: EstimatorOptions):
    """The multi-start of a non-coplanar target (normalized image points ``xy`` (k, 2), pixel
    Jacobian ``K2``; RMS in px): the ``options.starts`` best distinct P3P starts
    (:func:`~drake_vs.pose.p3p.ranked_starts`) each refined ``start_iterations`` times, the lowest
    RMS of them refined to convergence (its iterations count the start's, ``max_iterations`` in
    all).  A reason (str)
    instead when no start keeps the points in front of the camera, or when a P3P solution with a
    point behind the camera fits the image 10 times better (in RMS) than the best pose in front,
    which is above ``retry_rms``: a target straddling the camera's plane."""
    R, p, _, behind = ranked_starts(geometry.points, geometry.triangles, xy, K2, 4 * options.starts,
                                    options.min_depth)
    best = None
    if len(R):
        best = _short_refinement(R[0], p[0], geometry, xy, K2, options)
        if best is None or best.rms > options.exact_rms:  # not exact pixels: the other distinct starts
            for i in distinct(R, p)[1:options.starts]:
                trial = _short_refinement(R[i], p[i], geometry, xy, K2, options)
                # Lower by a margin: starts in the same basin tie to rounding, and the better-ranked
                # one is kept (the compiled and the Python refinement then pick the same start).
                if trial is not None and (best is None or trial.rms < best.rms * (1.0 - 1e-9)):
                    best = trial
                    if best.rms <= options.exact_rms:
                        break
    if best is not None and not best.converged:
        result = refine_pose(best.R_CO, best.p_CO, geometry.points, xy, K2,
                             max(options.max_iterations - best.iterations, 1), options.tolerance, options.min_depth,
                             options.relative_cost_tolerance)
        best = replace(result, iterations=best.iterations + result.iterations)
    behind_rms = np.sqrt(behind / len(xy))
    if best is None or (best.rms > options.retry_rms and behind_rms < 0.1 * best.rms):
        fit = f" (a pose with a point behind it fits to {behind_rms:.3g} px)" if np.isfinite(behind_rms) else ""
        return f"no pose puts every point in front of the camera{fit}"
    return best


def _short_refinement(R, p, geometry, xy, K2, options: EstimatorOptions):
    """``options.start_iterations`` of Gauss-Newton from a start, or None if it failed."""
    trial = refine_pose(R, p, geometry.points, xy, K2, options.start_iterations, options.tolerance,
                        options.min_depth, options.relative_cost_tolerance)
    return trial if trial.reason is None else None


@functools.lru_cache(maxsize=16)
def _calibration(intrinsics: CameraIntrinsics):
    """``(K2, K2^-1, principal point)`` of (hashable, frozen) intrinsics, computed once."""
    K2 = intrinsics.pixel_jacobian
    return K2, np.linalg.inv(K2), np.array([intrinsics.cx, intrinsics.cy])


def _flatness(xy) -> float:
    """sigma_2 / sigma_1 of the centred points (k, 2): 0 for collinear points, 1 for isotropic
    ones (closed-form eigenvalues of their 2 x 2 scatter matrix)."""
    d = xy - xy.sum(axis=0) / len(xy)
    (sxx, sxy), (_, syy) = (d.T @ d).tolist()
    half_trace, gap = 0.5 * (sxx + syy), np.hypot(0.5 * (sxx - syy), sxy)
    largest, smallest = half_trace + gap, max(half_trace - gap, 0.0)
    return float(np.sqrt(smallest / largest)) if largest > 0 else 0.0


def _problem(result, options: EstimatorOptions) -> str | None:
    if result.reason is not None:
        return result.reason
    if not np.isfinite(result.rms):
        return "the target is behind the camera"
    if not result.converged:
        return f"Gauss-Newton did not converge in {result.iterations} iterations (RMS {result.rms:.3g} px)"
    if options.max_rms is not None and result.rms > options.max_rms:
        return f"reprojection RMS {result.rms:.3g} px exceeds max_rms {options.max_rms:g} px"
    return None


def _acceptable(result, options) -> bool:
    return _problem(result, options) is None
