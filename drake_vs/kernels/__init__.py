"""Compiled per-sample numerics (a C++ extension), drop-in for the pure-Python ones.

The kernels compute exactly what the Python path computes (tests/test_kernels.py holds them
to 1e-12 of it), for float inputs only: AutoDiffXd, ``Linearize`` and the reference stay in
Python.  Which path runs:

* :func:`active` returns the extension module, or None for the pure-Python path.  Systems ask
  once, when they are built, and keep the kernel objects they make from it.
* The environment variable ``DRAKE_VS_KERNELS=python`` forces the Python path (set it before
  the process starts); :func:`python_only` does so for the systems built inside a ``with``.
* If the extension cannot be imported (not compiled, broken toolchain), the Python path is
  used and one :class:`KernelsUnavailableWarning` line says why.

Frames and units everywhere: pose vectors ``[qw, qx, qy, qz, px, py, pz]`` (quaternion of
``R_AB``, ``p_AB`` in metres); camera twist ``[v; w]`` (m/s, rad/s) of the camera frame C
expressed in C; features are normalized image coordinates interleaved ``x0, y0, x1, y1, ...``;
depths Z in metres along C's optical axis.

The extension's API (``drake_vs.kernels._native``, see :func:`active`):

``PointProjector(p_OP, pixel_jacobian, principal_point, uv_centre, uv_inverse_half_size, min_depth, calibration_A=None, calibration_b=None)``
    ``.project(pose_WC, pose_WO) -> (features (2N,), depths (N,), visible (N,))``: PointCamera's
    cache value.  Build it with :func:`point_projector`.
``use_scipy_lapack(dgesdd, dgemv, ddot, dgeev, dsyevd)`` (f2py ``_cpointer`` capsules), ``uses_scipy_lapack()``
    the pseudo-inverse's LAPACK: registered at import with SciPy's own routines (f2py
    ``_cpointer`` capsules), so the compiled law reproduces the Python law bit for bit; without
    them a one-sided Jacobi SVD (equal to about 1e-15).
``IbvsLaw(num_points, gain, depth_mode, pseudo_inverse, damping, max_linear_speed, max_angular_speed, constant_depth)``
    ``law(s, Z, s_star, Z_star, feature_valid=None) -> (twist (6,), condition)``: IbvsController's
    ``law_on`` including the valid mask (``feature_valid > 0.5`` and a finite depth; fewer than 3
    usable points give a zero twist and an infinite condition).
    ``.update(s, Z, s_star, Z_star, feature_valid, twist_out) -> condition``: the same twist
    written into ``twist_out`` (a writable contiguous array of 6: the sampled controller's state).
    ``.batch_update(s (B*2N), Z (B*N), s_star, Z_star, active (B), twists_out (B*6), conditions_out (B), jacobi=False)``:
    the law on every active run of a batch, in place (BatchedIbvsController); ``s_star`` (2N)
    and ``Z_star`` (N) are one goal for every run, or a goal per run (B*2N, B*N); ``jacobi`` picks
    the one-sided Jacobi SVD (faster, ~1e-15) over SciPy's LAPACK (the single run's bits).
    ``.feature_error(s, s_star, Z, feature_valid=None)``: ``s - s*`` with unusable rows zeroed.
    Build it with :func:`ibvs_law`.
``StopCheck(num_points, tolerance, max_depth, local_minimum_factor2, check_local_minimum, stop_on_loss, singular_condition)``
    ``.check(s, s_star, Z, visible, twist, condition, max_depth=None, law_error=None, pose_valid=None) -> (code, error2, twist2, depth_max, deepest, visible_count)``:
    the visual conditions of RunJudge (codes in :data:`STOP_CODES`); ``max_depth`` (m), if
    given, replaces the constructor's bound for the call; ``law_error`` (a pose-based or
    partitioned law's error) replaces ``s - s*`` in the convergence test (while the law acts:
    a finite condition); ``pose_valid`` (1) adds the pose estimate's check.
``held_pose_at(held (8,), twist (6,), t) -> pose (7,)``
    FreeCamera's exact hold: the pose at time t (s) of a camera at ``held[:7]`` at ``held[7]``.
``held_pose_at_into(held, twist, t, out)``
    the same written into ``out`` (a writable contiguous float64 array of 7, e.g. an output's
    storage), no allocation.
``se3_exp_increment(twist, dt) -> (q (4,), p (3,))``, ``compose_pose_with_increment(pose_WA, q_AB, p_AB)``
    the pieces of the hold (half-angle form, series for the cancelling coefficient).
``refine_pose(R, p, points_O, xy_measured, K2, max_iterations, tolerance, min_depth, relative_cost_tolerance)``
    ``-> (R, p, rms, iterations, converged, reason_code, jacobian, residual)``: the pose
    estimate's Gauss-Newton (drake_vs.pose.refine.refine_pose).
``p3p_ranked_starts(points_O, triples, xy, K2, count, min_depth) -> (R (m, 3, 3), p (m, 3), cost (m,), behind)``
    the pose estimate's P3P starts (drake_vs.pose.p3p.ranked_starts; needs SciPy's LAPACK).
``epnp_pose(points_O, alphas, control_distances, xy) -> (status, R_CO, p_CO)``
    a non-coplanar target's EPnP start (drake_vs.pose.linear.epnp_pose; needs SciPy's LAPACK).
``refine_pose_batch(R0 (m, 3, 3), p0 (m, 3), points_O, xy (m, k, 2), K2 (m, 2, 2), max_iterations, tolerance, min_depth, relative_cost_tolerance) -> (R, p, rms, converged, reason)``
    ``refine_pose`` on m views of one target at once (the batched pose estimate).
``homography_pose(xy, plane_coordinates, plane_scale, plane_basis, centroid) -> (status, R_CO, p_CO)``
    a coplanar target's linear pose start (drake_vs.pose.linear.homography_pose; needs SciPy's LAPACK).
``PoseLaw(num_points, kind, gain, depth_mode, constant_depth, max_linear_speed, max_angular_speed, exact_hold, period, p_OP, reference_index)``
    the closed forms of pbvs (kind 0 camera_in_desired, 1 target_in_camera) and hybrid (2)
    (src/pose_laws.hpp; build it with :func:`pose_law`): ``law(features, desired_features,
    feature_valid, pose_CO, pose_valid, desired_pose_CO) -> (twist, condition, reason)``
    (reason codes in :data:`POSE_LAW_REASONS`), ``.update(..., twist_out) -> condition`` in
    place, ``.error_into(..., out)`` the law's error e (6).
``PartitionedLaw(num_points, gain, gain_wz, gain_vz, depth_mode, constant_depth, pseudo_inverse, damping, max_linear_speed, max_angular_speed)``
    the partitioned law (src/partitioned_law.hpp; build it with :func:`partitioned_law`):
    ``law(s, Z, s_star, Z_star, feature_valid) -> (twist, condition, reason)`` (codes in
    :data:`PARTITIONED_LAW_REASONS`), ``.update(..., twist_out) -> condition``,
    ``.error_into(..., out)`` the law's error (2N + 2, lost points' rows 0).
``relative_pose_vector(pose_WC, pose_WO) -> pose_CO``, ``relative_pose_vector_into(pose_WC, pose_WO, out)``
    RelativePose's X_CO = X_WC^-1 X_WO (unit quaternion, qw >= 0).
``DotTracker(projection, min_saturation, min_value, cos_tolerance, prefilter, min_area, max_area, edge_band, border_margin, merge_distance, max_area_change, window_radius_factor, window_margin)``, ``dot_tracker_supported()``
    the windowed dot tracking of drake_vs.dots (src/dots.hpp; made by dots._compiled_tracker,
    which says when there is none): ``.track_previous(image, previous_centroids, previous_areas)
    -> (centroids (N, 2), areas (N,), tracked (N,))`` in the windows of dots.tracking_windows
    (``.windows(previous_centroids, previous_areas, H, W)``), or None when the image's middle
    row is uniform (check_image decides); ``.track(image, windows, previous_areas)`` in given
    windows; ``.classify(image)`` the colour labels.  Images are uint8 (H, W, 3 or 4) at any
    strides (read in place); a dot not tracked (NaN) is left to the Python reference.
``interaction_matrix(s, Z) -> (2N, 6)``, ``pseudo_inverse_apply(L, e, damped, damping, jacobi=False) -> (x, condition)``,
``saturate_twist(twist, max_linear_speed, max_angular_speed)`` (a bound <= 0: none),
``relative_rotation_and_position(pose_WA, pose_WB) -> (R_AB, p_AB)``.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import warnings

import numpy as np

#: Environment variable choosing the path: ``python`` forces the pure-Python numerics.
ENV_VAR = "DRAKE_VS_KERNELS"

#: StopCheck codes and what they mean (the verdict the monitor gives).
STOP_CODES = {
    0: "continue",
    1: "diverged: non-finite feature, depth or twist",
    2: "features lost",
    3: "diverged: camera retreat (depth beyond max_depth)",
    4: "converged",
    5: "local minimum",
    6: "singular interaction matrix",
    7: "the pose estimate is invalid",
}


class KernelsUnavailableWarning(RuntimeWarning):
    """The compiled kernels could not be imported (or were built from other sources); the
    pure-Python numerics run instead."""


#: The extension's API this Python side expects (``_native.API_VERSION``, src/module.cpp): an
#: extension built from older or newer sources (a checkout updated without a rebuild) is not used.
API_VERSION = 6


def _load():
    if os.environ.get(ENV_VAR, "").strip().lower() == "python":
        return None
    try:
        _native = importlib.import_module("drake_vs.kernels._native")
    except ImportError as error:
        _unavailable(f"compiled kernels unavailable ({error})", "reinstall with a C++17 compiler")
        return None
    built = getattr(_native, "API_VERSION", None)
    if built != API_VERSION:
        _unavailable(f"compiled kernels built from other sources (their API {built}, this drake_vs expects "
                     f"{API_VERSION})", "rebuild them: pip install -e . or python setup.py build_ext --inplace")
        return None
    _use_scipy_lapack(_native)
    return _native


def _unavailable(what: str, remedy: str) -> None:
    # warn_explicit with no source file: the warning prints as one line.
    warnings.warn_explicit(f"drake_vs: {what}; using the pure-Python numerics ({remedy}, or set {ENV_VAR}=python "
                           "to silence this)", KernelsUnavailableWarning, filename="drake_vs.kernels", lineno=0)


def _use_scipy_lapack(module) -> None:
    """Give the extension SciPy's own dgesdd, dgemv, ddot, dgeev and dsyevd, so its laws are the Python path's
    bit for bit (see src/lapack.hpp); without them it keeps its Jacobi SVD (and the laws that
    need NumPy's BLAS products stay in Python)."""
    from drake_vs import _lapack

    try:
        module.use_scipy_lapack(_lapack.dgesdd._cpointer, _lapack.dgemv._cpointer, _lapack.ddot._cpointer,
                                _lapack.dgeev._cpointer, _lapack.dsyevd._cpointer)
    except (AttributeError, TypeError, ValueError):  # another SciPy layout, or an extension built
        # from other sources: the Jacobi SVD (~1e-15 apart), and the kernels that need LAPACK off
        pass


#: The extension module, or None (not built, failed to import, or disabled by the environment).
native = _load()
_forced_python = 0


def active():
    """The extension module when the compiled path is in use, else None (pure Python)."""
    return None if _forced_python else native


def _active_or_raise():
    """:func:`active`'s module, or the RuntimeError the kernel factories raise on the Python path."""
    module = active()
    if module is None:
        raise RuntimeError("drake_vs.kernels: the compiled kernels are not active")
    return module


@contextlib.contextmanager
def python_only():
    """Within the ``with``, :func:`active` returns None: systems built there use Python."""
    global _forced_python
    _forced_python += 1
    try:
        yield
    finally:
        _forced_python -= 1


def point_projector(p_OP, intrinsics, min_depth: float, image_margin: float = 0.0, believed_intrinsics=None):
    """A ``PointProjector`` with the constants PointCamera derives, computed the same way.

    Args:
        p_OP: (N, 3) target points in O (m).
        intrinsics: the true :class:`drake_vs.intrinsics.CameraIntrinsics` (pixels and the
            visibility box).
        min_depth: smallest depth (m) counted in front of the camera.
        image_margin: pixels kept clear at the image border for a point to count as visible.
        believed_intrinsics: intrinsics the controller believes (a calibration error), or None.
    """
    module = _active_or_raise()
    from drake_vs.intrinsics import pixel_maps

    maps = pixel_maps(intrinsics, image_margin, believed_intrinsics)
    A = None if maps.calibration_A_T is None else maps.calibration_A_T.T.copy()  # x_believed = A x_true + b
    return module.PointProjector(np.asarray(p_OP, dtype=float), maps.K2_T.T.copy(), maps.principal_point,
                                 maps.uv_centre, maps.uv_inverse_half_size, float(min_depth), A, maps.calibration_b)

_DEPTH_MODES = {"current": 0, "desired": 1, "mean": 2, "constant": 3}
_PSEUDO_INVERSES = {"plain": 0, "damped": 1}


def ibvs_law(num_points: int, parameters):
    """An ``IbvsLaw`` for IbvsController's parameters (any object with the attributes of
    ``IbvsParameters``: gain, depth_mode, pseudo_inverse, damping, max_linear_speed,
    max_angular_speed, constant_depth)."""
    module = _active_or_raise()
    p = parameters
    depth_mode = _DEPTH_MODES[getattr(p.depth_mode, "value", p.depth_mode)]
    pseudo_inverse = _PSEUDO_INVERSES[getattr(p.pseudo_inverse, "value", p.pseudo_inverse)]
    return module.IbvsLaw(int(num_points), float(p.gain), depth_mode, pseudo_inverse, float(p.damping),
                          float(p.max_linear_speed or 0.0), float(p.max_angular_speed or 0.0),
                          float(p.constant_depth or 0.0))


#: PoseLaw reason codes (why the camera is stopped), each with the words the Python law's
#: message (``ServoController.stop_reason``, which writes the message) contains.
POSE_LAW_REASONS = {
    0: None,
    1: "the pose is not valid",
    2: "not in front of the camera",
    3: "not valid in the image",
}


def pose_law(num_points: int, parameters, target_points=None):
    """A ``PoseLaw`` for a ServoController's parameters (``drake_vs.features.ServoParameters``),
    or None when that configuration has no compiled form: only the closed forms with the plain
    pseudo-inverse are compiled (pbvs in depth modes current and desired, hybrid in every mode,
    the continuous or exact-hold discretization); the generic ``-lambda L_hat^+ e`` forms stay
    in Python (the partitioned law is :func:`partitioned_law`).  ``target_points`` (N x 3, m, in O) give the hybrid
    law's reference point."""
    module = _active_or_raise()
    from drake_vs.features.hybrid import HybridFeatures
    from drake_vs.features.laws import Discretization, Form, Law

    p = parameters
    if p.law not in (Law.PBVS, Law.HYBRID) or p.form is not Form.CLOSED or p.pseudo_inverse.value != "plain":
        return None
    depth_mode = _DEPTH_MODES[p.depth_mode.value]
    p_OP, index = np.zeros(3), -1
    if p.law is Law.PBVS:
        if p.depth_mode.value not in ("current", "desired"):
            return None
        kind = 0 if p.pbvs_translation.value == "camera_in_desired" else 1
    else:
        kind = 2
        reference = HybridFeatures.for_target(target_points, p.reference_point)
        p_OP, index = reference.p_OP, -1 if reference.index is None else reference.index
    return module.PoseLaw(int(num_points), kind, float(p.gain), depth_mode, float(p.constant_depth or 0.0),
                          float(p.max_linear_speed or 0.0), float(p.max_angular_speed or 0.0),
                          p.discretization is Discretization.EXACT_HOLD, float(p.period), np.asarray(p_OP, dtype=float),
                          int(index))


#: PartitionedLaw reason codes, each with the words of the Python law's message.
PARTITIONED_LAW_REASONS = {
    0: None,
    1: "usable points",
    2: "collinear",
    3: "collapsed or flipped",
    4: "does not grow",
}


def partitioned_law(num_points: int, parameters):
    """A ``PartitionedLaw`` for a ServoController's parameters, or None when they have no compiled
    form (the generic ``form: pseudo_inverse``, or no SciPy LAPACK/BLAS to reproduce NumPy's)."""
    module = _active_or_raise()
    from drake_vs.features.laws import Form, Law

    p = parameters
    if p.law is not Law.PARTITIONED or p.form is not Form.CLOSED or not module.uses_scipy_lapack():
        return None
    return module.PartitionedLaw(int(num_points), float(p.gain), float(p.gain_wz or p.gain), float(p.gain_vz or p.gain),
                                 _DEPTH_MODES[p.depth_mode.value], float(p.constant_depth or 0.0),
                                 _PSEUDO_INVERSES[p.pseudo_inverse.value], float(p.damping),
                                 float(p.max_linear_speed or 0.0), float(p.max_angular_speed or 0.0))


__all__ = ["API_VERSION", "ENV_VAR", "PARTITIONED_LAW_REASONS", "POSE_LAW_REASONS", "STOP_CODES", "KernelsUnavailableWarning", "active", "ibvs_law", "native",
           "partitioned_law", "point_projector", "pose_law", "python_only"]
