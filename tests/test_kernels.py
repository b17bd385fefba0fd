"""The compiled kernels (drake_vs.kernels) against the pure-Python numerics they replace.

Each kernel is compared on many random inputs, and on the edge cases (rank loss, points outside
the image or behind the camera, lost features), with the Python path: the systems built under
``kernels.python_only()``, or the functions of drake_vs.control_law / interaction / se3.  The
SE(3) hold is also checked against scipy's matrix exponential, and the stop check against a
direct formulation of the monitor's rules.
"""

import sys
import warnings

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from drake_vs import kernels
from drake_vs.control_law import DepthMode, PseudoInverse, ibvs_twist, pseudo_inverse_apply, saturate_twist
from drake_vs.interaction import interaction_matrix_from_features
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.se3 import (
    compose_pose_with_increment,
    pose_vector_from_rigid_transform,
    relative_rotation_and_position,
    se3_exp_pose_increment,
)
from drake_vs.systems import FreeCamera, IbvsController, PointCamera
from drake_vs.systems.ibvs_controller import IbvsParameters

from conftest import expm_twist, random_rotation

native = kernels.native
pytestmark = pytest.mark.skipif(native is None, reason="compiled kernels not built or disabled")

K = CameraIntrinsics(fx=800.0, fy=780.0, cx=319.5, cy=239.5, width=640, height=480, skew=1.0)
K_BELIEVED = CameraIntrinsics(fx=760.0, fy=800.0, cx=330.0, cy=231.0, width=640, height=480, skew=0.0)


def random_pose_vector(rng, scale_norm=True):
    """A random pose vector: either quaternion sign, and a non-unit norm (integrator drift)."""
    X = RigidTransform(RotationMatrix(random_rotation(rng)), rng.normal(size=3))
    pose = pose_vector_from_rigid_transform(X)
    pose[:4] *= rng.choice([-1.0, 1.0]) * (rng.uniform(0.9, 1.1) if scale_norm else 1.0)
    return pose


def camera_looking_at_target(rng, distance):
    """(pose_WC, pose_WO): the camera `distance` m from O, its optical axis near O."""
    X_WO = RigidTransform(RotationMatrix(random_rotation(rng)), rng.normal(size=3))
    R_OC = RotationMatrix(random_rotation(rng))
    X_OC = RigidTransform(R_OC, R_OC.matrix() @ np.array([*rng.normal(scale=0.1, size=2), -distance]))
    return pose_vector_from_rigid_transform(X_WO @ X_OC), pose_vector_from_rigid_transform(X_WO)


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1.0, np.max(np.abs(b)))


def svd_tolerance(condition):
    """How far two backward-stable SVD solutions may differ: about eps * cond; 1e-12 up to
    cond = 1000 (an IBVS interaction matrix is usually conditioned 10-100)."""
    return 1e-15 * max(condition, 1e3)


# ------------------------------------------------------------------ projection (PointCamera)


def python_point_camera(p_OP, **kwargs):
    with kernels.python_only():
        camera = PointCamera(p_OP, K, **kwargs)
    return camera, camera.CreateDefaultContext()


def python_projection(camera, context, pose_WC, pose_WO):
    camera.camera_pose_input.FixValue(context, pose_WC)
    camera.target_pose_input.FixValue(context, pose_WO)
    return (camera.features_output.Eval(context), camera.depths_output.Eval(context),
            camera.visible_output.Eval(context))


@pytest.mark.parametrize("believed, margin", [(None, 0.0), (K_BELIEVED, 12.0)])
def test_projection_agrees_with_point_camera(rng, believed, margin):
    p_OP = rng.uniform(-0.3, 0.3, (6, 3))
    camera, context = python_point_camera(p_OP, image_margin=margin, believed_intrinsics=believed)
    projector = kernels.point_projector(p_OP, K, camera.min_depth, margin, believed)
    seen = {0.0: 0, 1.0: 0}
    for trial in range(300):
        # Near (points behind or outside the image) and far (all inside) views.
        pose_WC, pose_WO = camera_looking_at_target(rng, rng.choice([0.2, 0.5, 1.0, 3.0]))
        expected = python_projection(camera, context, pose_WC, pose_WO)
        got = projector.project(pose_WC, pose_WO)
        for e, g in zip(expected, got):
            assert rel(g, e) < 1e-12, (trial, g, e)
        for v in expected[2]:
            seen[v] += 1
    assert seen[0.0] > 50 and seen[1.0] > 50  # both visibility outcomes were exercised


def test_projection_edge_cases_behind_outside_and_at_min_depth():
    # Camera at the world origin looking along +z, target frame = world (as test_point_camera).
    min_depth = 1e-6
    p_OP = np.array([[0.0, 0.0, 1.0], [0.5, 0.0, 1.0], [0.0, 0.0, -1.0], [0.39, 0.3, 1.0],
                     [0.1, 0.1, min_depth], [0.0, 0.0, 0.0], [-0.4, -0.31, 1.0]])
    camera, context = python_point_camera(p_OP)
    projector = kernels.point_projector(p_OP, K, min_depth)
    identity = np.array([1.0, 0, 0, 0, 0, 0, 0])
    expected = python_projection(camera, context, identity, identity)
    got = projector.project(identity, identity)
    np.testing.assert_array_equal(got[2], [1, 0, 0, 1, 0, 0, 0])
    for e, g in zip(expected, got):
        np.testing.assert_allclose(g, e, rtol=1e-12, atol=0)
    assert got[1][2] == -1.0  # the true depth, not the clamped one


def test_projection_rejects_bad_shapes():
    with pytest.raises(ValueError, match="p_OP must be an N x 3"):
        native.PointProjector(np.zeros((4, 2)), np.eye(2), np.zeros(2), np.zeros(2), np.ones(2), 1e-6)
    projector = kernels.point_projector(np.zeros((4, 3)), K, 1e-6)
    with pytest.raises(ValueError, match="pose_WC: expected 7 values, got 6"):
        projector.project(np.zeros(6), np.zeros(7))


# ------------------------------------------------------------------ interaction matrix, pseudo-inverse


def test_interaction_matrix_agrees(rng):
    for _ in range(500):
        n = rng.integers(1, 12)
        s, Z = rng.normal(scale=0.5, size=2 * n), rng.uniform(0.1, 5.0, n)
        np.testing.assert_allclose(native.interaction_matrix(s, Z), interaction_matrix_from_features(s, Z),
                                   rtol=1e-15, atol=0)


#: The compiled pseudo-inverse's two SVDs: SciPy's LAPACK (the default, registered at import)
#: and the one-sided Jacobi fallback.
SVD_METHODS = ["lapack", "jacobi"]


def pinv_pair(L, e, kind, damping, method="lapack"):
    x_py, c_py = pseudo_inverse_apply(L, e, kind, damping)
    x_c, c_c = native.pseudo_inverse_apply(L, e, kind == PseudoInverse.DAMPED, damping, jacobi=method == "jacobi")
    return x_py, c_py, x_c, c_c


def test_scipy_lapack_is_registered():
    """The extension runs SciPy's own dgesdd and dgemv (f2py capsules) where SciPy has them."""
    from drake_vs import _lapack

    assert native.uses_scipy_lapack() == hasattr(_lapack.dgesdd, "_cpointer")
    with pytest.raises(TypeError):
        native.use_scipy_lapack("dgesdd", "dgemv", "ddot", "dgeev", "dsyevd")  # not capsules
    assert native.uses_scipy_lapack() == hasattr(_lapack.dgesdd, "_cpointer")  # a refusal keeps them


@pytest.mark.parametrize("kind", list(PseudoInverse))
def test_pseudo_inverse_is_the_python_path_bit_for_bit(rng, kind):
    """Through SciPy's LAPACK the compiled pseudo-inverse is the Python path's, bit for bit (the
    same dgesdd on the same column-major copy; SciPy's dgemv computes NumPy's dot here)."""
    if not native.uses_scipy_lapack():
        pytest.skip("SciPy's LAPACK capsules are not available: the Jacobi SVD runs")
    for trial in range(1000):
        m = 2 * int(rng.integers(3, 20))
        L = rng.normal(size=(m, 6)) * np.exp(rng.uniform(-2, 2, size=6))
        if trial % 10 == 0:
            L[:, int(rng.integers(6))] = 0.0  # rank-deficient: the cutoff branch
        x_py, c_py, x_c, c_c = pinv_pair(L, rng.normal(size=m), kind, rng.uniform(0.0, 0.5))
        np.testing.assert_array_equal(x_c, x_py)
        assert c_c == c_py


@pytest.mark.parametrize("method", SVD_METHODS)
@pytest.mark.parametrize("kind", list(PseudoInverse))
def test_pseudo_inverse_agrees_on_random_matrices(rng, kind, method):
    for _ in range(1000):
        m = int(rng.integers(6, 40))
        L = rng.normal(size=(m, 6)) * np.exp(rng.uniform(-2, 2, size=6))  # unequal column scales
        e = rng.normal(size=m)
        x_py, c_py, x_c, c_c = pinv_pair(L, e, kind, rng.uniform(0.0, 0.5), method)
        # Two backward-stable SVDs agree to about eps * cond.
        assert rel(x_c, x_py) < svd_tolerance(c_py), (c_py, x_c, x_py)
        assert abs(c_c - c_py) < svd_tolerance(c_py) * c_py


@pytest.mark.parametrize("method", SVD_METHODS)
def test_pseudo_inverse_rank_loss(rng, method):
    for rank in (1, 3, 5):
        for _ in range(50):
            L = rng.normal(size=(8, rank)) @ rng.normal(size=(rank, 6))
            e = rng.normal(size=8)
            x_py, c_py, x_c, c_c = pinv_pair(L, e, PseudoInverse.PLAIN, 0.0, method)
            assert rel(x_c, x_py) < 1e-12  # both drop the null directions
            assert c_py > 1e12 and c_c > 1e12  # numerically singular in both
    L = rng.normal(size=(8, 6))
    L[:, 4] = 0.0  # exactly rank-deficient: sigma_min is exactly 0 in both
    x_py, c_py, x_c, c_c = pinv_pair(L, rng.normal(size=8), PseudoInverse.PLAIN, 0.0, method)
    assert c_py == c_c == np.inf and rel(x_c, x_py) < 1e-12 and x_c[4] == 0.0
    x, c = native.pseudo_inverse_apply(np.zeros((8, 6)), np.ones(8), False, 0.0, jacobi=method == "jacobi")
    assert c == np.inf and not x.any()


@pytest.mark.parametrize("method", SVD_METHODS)
def test_pseudo_inverse_wide_and_non_finite(rng, method):
    for _ in range(200):
        L, e = rng.normal(size=(4, 6)), rng.normal(size=4)
        x_py, c_py, x_c, c_c = pinv_pair(L, e, PseudoInverse.PLAIN, 0.0, method)
        assert rel(x_c, x_py) < svd_tolerance(c_py) and abs(c_c - c_py) < svd_tolerance(c_py) * c_py
    L = rng.normal(size=(8, 6))
    for bad in (np.nan, np.inf):
        L[2, 3] = bad
        with pytest.raises(np.linalg.LinAlgError, match="NaN or infinite"):
            native.pseudo_inverse_apply(L, np.ones(8), False, 0.0, jacobi=method == "jacobi")


def test_saturation_agrees(rng):
    for _ in range(300):
        twist = rng.normal(size=6) * rng.uniform(0.01, 3.0)
        lin, ang = rng.choice([None, 0.05, 0.5, 5.0]), rng.choice([None, 0.05, 0.5, 5.0])
        expected = saturate_twist(twist, lin, ang)
        np.testing.assert_allclose(native.saturate_twist(twist, lin or 0.0, ang or 0.0), expected, rtol=1e-15)


# ------------------------------------------------------------------ the IBVS law (IbvsController)


def random_measurement(rng, n):
    s_star = rng.normal(scale=0.2, size=2 * n)
    Z_star = rng.uniform(0.5, 1.5, n)
    s = s_star + rng.normal(scale=0.05, size=2 * n)
    Z = Z_star * rng.uniform(0.8, 1.25, n)
    return s, Z, s_star, Z_star


PARAMETER_CASES = [
    IbvsParameters(gain=0.5),
    IbvsParameters(gain=0.7, depth_mode=DepthMode.DESIRED),
    IbvsParameters(gain=0.3, depth_mode=DepthMode.MEAN, max_linear_speed=0.02, max_angular_speed=0.05),
    IbvsParameters(gain=1.0, depth_mode=DepthMode.CONSTANT, constant_depth=0.8),
    IbvsParameters(gain=0.5, pseudo_inverse=PseudoInverse.DAMPED, damping=0.05, max_angular_speed=0.1),
]


@pytest.mark.parametrize("parameters", PARAMETER_CASES, ids=lambda p: f"{p.depth_mode.value}-{p.pseudo_inverse.value}")
def test_ibvs_law_agrees_with_controller(rng, parameters):
    n = 5
    with kernels.python_only():
        controller = IbvsController(n, parameters)
    law = kernels.ibvs_law(n, parameters)
    for trial in range(300):
        s, Z, s_star, Z_star = random_measurement(rng, n)
        valid = None
        if trial % 3 == 1:  # some features lost, some depths missing
            valid_flags = (rng.random(n) > 0.3).astype(float)
            Z = np.where(rng.random(n) > 0.8, np.nan, Z)
            mask = (valid_flags > 0.5) & np.isfinite(Z)
            valid = None if mask.all() else mask
        twist_py, c_py = controller.law_on(s, Z, s_star, Z_star, valid)
        twist_c, c_c = law(s, Z, s_star, Z_star, valid_flags if trial % 3 == 1 else None)
        if valid is not None and valid.sum() < 3:
            assert c_c == c_py == np.inf and not twist_c.any()
            continue
        assert rel(twist_c, twist_py) < svd_tolerance(c_py), (trial, c_py, twist_c, twist_py)
        assert abs(c_c - c_py) < svd_tolerance(c_py) * c_py  # sigma_min: normwise accurate in LAPACK
        if native.uses_scipy_lapack():  # the same LAPACK and BLAS: the same bits
            np.testing.assert_array_equal(twist_c, twist_py)
            assert c_c == c_py
        into = np.full(6, np.nan)
        assert law.update(s, Z, s_star, Z_star, valid_flags if trial % 3 == 1 else None, into) == c_c
        np.testing.assert_array_equal(into, twist_c)


def test_ibvs_law_matches_the_functional_form_with_all_features(rng):
    p = PARAMETER_CASES[0]
    law = kernels.ibvs_law(4, p)
    for _ in range(300):
        s, Z, s_star, Z_star = random_measurement(rng, 4)
        twist_py, c_py = ibvs_twist(s, Z, s_star, Z_star, p.gain)
        twist_c, c_c = law(s, Z, s_star, Z_star)
        assert rel(twist_c, twist_py) < svd_tolerance(c_py) and abs(c_c - c_py) < svd_tolerance(c_py) * c_py


def test_feature_error_agrees_with_controller_output(rng):
    n = 4
    with kernels.python_only():
        controller = IbvsController(n, IbvsParameters(gain=0.5))
    context = controller.CreateDefaultContext()
    law = kernels.ibvs_law(n, controller.parameters)
    for _ in range(50):
        s, Z, s_star, Z_star = random_measurement(rng, n)
        Z[rng.integers(n)] = np.nan
        valid = (rng.random(n) > 0.3).astype(float)
        for port, value in ((controller.features_input, s), (controller.depths_input, Z),
                            (controller.desired_features_input, s_star), (controller.desired_depths_input, Z_star),
                            (controller.feature_valid_input, valid)):
            port.FixValue(context, value)
        np.testing.assert_array_equal(law.feature_error(s, s_star, Z, valid),
                                      controller.feature_error_output.Eval(context))


def test_ibvs_law_rejects_bad_sizes():
    law = kernels.ibvs_law(4, PARAMETER_CASES[0])
    with pytest.raises(ValueError, match="IbvsLaw: Z: expected 4 values, got 3"):
        law(np.zeros(8), np.ones(3), np.zeros(8), np.ones(4))
    with pytest.raises(ValueError, match="at least 3 points"):
        native.IbvsLaw(2, 0.5, 0, 0, 0.0, 0.0, 0.0, 0.0)
    read_only = np.zeros(6)
    read_only.flags.writeable = False
    for out in (read_only, np.zeros(5)):
        with pytest.raises(ValueError, match="twist_out: must be a writable, contiguous array of 6"):
            law.update(np.zeros(8), np.ones(4), np.zeros(8), np.ones(4), None, out)


# ------------------------------------------------------------------ SE(3) hold (FreeCamera)


@pytest.mark.parametrize("angle", np.logspace(-8, 0, 17))
def test_se3_exp_matches_expm(rng, angle):
    for _ in range(10):
        axis = rng.normal(size=3)
        w = angle * axis / np.linalg.norm(axis)
        twist = np.concatenate([rng.normal(size=3), w])
        q, p = native.se3_exp_increment(twist, 1.0)
        T = expm_twist(twist, 1.0)
        np.testing.assert_allclose(p, T[:3, 3], rtol=0, atol=1e-15 * np.linalg.norm(T[:3, 3]))
        np.testing.assert_allclose(q_to_rotation(q), T[:3, :3], rtol=0, atol=1e-15)
        assert abs(np.linalg.norm(q) - 1.0) < 1e-15


def q_to_rotation(q):
    """Rotation matrix of a unit quaternion [w, x, y, z] (the textbook formula)."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


@pytest.mark.parametrize("angle", [1.5, 2.0, 2.5, 3.0, 6.0])
def test_se3_exp_matches_expm_at_large_angles(rng, angle):
    for _ in range(20):
        axis = rng.normal(size=3)
        twist = np.concatenate([rng.normal(size=3), angle * axis / np.linalg.norm(axis)])
        q, p = native.se3_exp_increment(twist, 1.0)
        T = expm_twist(twist, 1.0)
        np.testing.assert_allclose(p, T[:3, 3], rtol=0, atol=1e-14 * np.linalg.norm(T[:3, 3]))
        np.testing.assert_allclose(q_to_rotation(q), T[:3, :3], rtol=0, atol=1e-14)


def test_se3_exp_agrees_with_python(rng):
    # Rotation angles w dt of 0 (a pure translation), ~1e-10 (the series of both) and 0.01-0.5.
    # Not 1e-6..1e-3: there the Python closed form (1 - cos a) / a^2 loses digits (eps / a^2
    # relative); the kernel's half-angle form does not (the expm test above covers that range).
    for scale in (0.0, 1e-8, 0.3, 2.0, 5.0):
        for _ in range(100):
            twist, dt = rng.normal(size=6) * scale, rng.uniform(0.01, 0.1)
            twist[:3] = rng.normal(size=3)
            q_py, p_py = se3_exp_pose_increment(twist, dt)
            q_c, p_c = native.se3_exp_increment(twist, dt)
            assert rel(q_c, q_py) < 1e-14 and rel(p_c, p_py) < 1e-12


def test_compose_and_relative_pose_agree(rng):
    for _ in range(300):
        pose_A, pose_B = random_pose_vector(rng), random_pose_vector(rng)
        q, p = random_pose_vector(rng, scale_norm=False)[:4], rng.normal(size=3)
        q /= np.linalg.norm(q)
        assert rel(native.compose_pose_with_increment(pose_A, q, p), compose_pose_with_increment(pose_A, q, p)) < 1e-14
        R_c, p_c = native.relative_rotation_and_position(pose_A, pose_B)
        R_py, p_py = relative_rotation_and_position(pose_A, pose_B)
        assert rel(R_c, R_py) < 1e-14 and rel(p_c, p_py) < 1e-14


def test_held_pose_agrees_with_free_camera(rng):
    period = 0.04
    with kernels.python_only():
        camera = FreeCamera(random_pose_vector(rng, scale_norm=False), hold_period=period)
    context = camera.CreateDefaultContext()
    for trial in range(200):
        t_k = rng.uniform(0, 10)
        held = np.concatenate([random_pose_vector(rng), [t_k]])
        twist = rng.normal(size=6) * rng.choice([1e-9, 0.1, 1.0, 10.0])
        t = t_k + (0.0 if trial % 10 == 0 else rng.uniform(0, period))
        context.SetTime(t)
        context.SetDiscreteState(0, held)
        camera.camera_twist_input.FixValue(context, twist)
        expected = camera.camera_pose_output.Eval(context)
        got = native.held_pose_at(held, twist, t)
        into = np.full(7, np.nan)
        native.held_pose_at_into(held, twist, t, into)
        np.testing.assert_array_equal(into, got)
        if t == t_k:
            np.testing.assert_array_equal(got, held[:7])  # unchanged, as FreeCamera returns it
        assert rel(got, expected) < 1e-12, (trial, got, expected)


def test_free_camera_hold_compiled_agrees_with_python(rng):
    """FreeCamera's hold output and update, compiled and in Python, over a few held samples."""
    period, pose0 = 0.04, random_pose_vector(rng, scale_norm=False)
    compiled = FreeCamera(pose0, hold_period=period)
    with kernels.python_only():
        python = FreeCamera(pose0, hold_period=period)
    assert compiled._held_pose_at is not None and python._held_pose_at is None
    contexts = [system.CreateDefaultContext() for system in (compiled, python)]
    for k in range(20):
        twist = rng.normal(size=6) * rng.choice([1e-9, 0.1, 1.0])
        t = k * period + rng.uniform(0, period) * (k % 3 > 0)  # some at the sample instant
        poses = []
        for system, context in zip((compiled, python), contexts):
            system.camera_twist_input.FixValue(context, twist)
            context.SetTime(t)
            poses.append(system.camera_pose_output.Eval(context).copy())
            context.SetTime((k + 1) * period)
            state = system.EvalUniquePeriodicDiscreteUpdate(context)
            context.SetDiscreteState(state.get_vector(0).get_value())
        assert rel(poses[0], poses[1]) < 1e-12, k
    np.testing.assert_allclose(contexts[0].get_discrete_state_vector().get_value(),
                               contexts[1].get_discrete_state_vector().get_value(), rtol=0, atol=1e-12)


# ------------------------------------------------------------------ stop check (StopMonitor._judge)


def reference_stop_code(s, s_star, Z, visible, twist, condition, tol, max_depth, factor2, ibvs, stop_on_loss,
                        law_error=None, pose_valid=None):
    """The monitor's rules, written directly (the order decides which verdict wins)."""
    e = s - s_star
    finite_Z = Z[np.isfinite(Z)]
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(twist)) and not np.any(np.isinf(Z))):
        return 1
    v = np.where(np.isfinite(Z), visible, 0.0) if ibvs else visible
    if v.min() < 0.5:
        if stop_on_loss or v.sum() < 3:
            return 2
        e = e * np.repeat(v, 2)
    if finite_Z.size and finite_Z.max() > max_depth:
        return 3
    if pose_valid is not None and pose_valid[0] < 0.5:
        return 7
    if law_error is not None:
        if not np.all(np.isfinite(law_error)):
            return 1
        if np.isfinite(condition) and np.linalg.norm(law_error) < tol:
            return 4
    elif np.linalg.norm(e) < tol:
        return 4
    if ibvs and twist @ twist < factor2 * (e @ e):
        return 5
    return 6 if not condition < 1e8 else 0


def test_stop_check_agrees_with_the_monitor_rules(rng):
    n = 4
    seen = set()
    for trial in range(3000):
        s_star = rng.normal(scale=0.2, size=2 * n)
        s = s_star + rng.normal(size=2 * n) * rng.choice([1e-8, 1e-5, 1e-2])
        Z = rng.uniform(0.5, 2.0, n)
        visible = (rng.random(n) > 0.1).astype(float)
        twist = rng.normal(size=6) * rng.choice([1e-12, 1e-3, 0.1])
        condition = rng.choice([10.0, 1e9, np.inf])
        if trial % 17 == 0:
            Z[rng.integers(n)] = rng.choice([np.nan, np.inf, 10.0])
        if trial % 29 == 0:
            s[rng.integers(2 * n)] = np.nan
        tol, max_depth, factor2 = 1e-6, 5.0, (1e-4 * 0.5) ** 2
        ibvs, stop_on_loss = bool(trial % 2), bool(trial % 3 == 0)
        # a law with its own error (pbvs, hybrid: 6; partitioned: 2N + 2), and a pose estimate's flag
        law_error = pose_valid = None
        if trial % 4 == 1:
            law_error = rng.normal(size=rng.choice([6, 2 * n + 2])) * rng.choice([1e-8, 1e-2])
            if trial % 7 == 0:
                law_error[0] = np.nan
        if trial % 5 == 2:
            pose_valid = np.array([float(rng.random() > 0.3)])
        check = native.StopCheck(n, tol, max_depth, factor2, ibvs, stop_on_loss, 1e8)
        code = check.check(s, s_star, Z, visible, twist, condition, law_error=law_error, pose_valid=pose_valid)[0]
        unbounded = native.StopCheck(n, tol, np.inf, factor2, ibvs, stop_on_loss, 1e8)
        assert unbounded.check(s, s_star, Z, visible, twist, condition, max_depth, law_error, pose_valid)[0] == code
        assert code == reference_stop_code(s, s_star, Z, visible, twist, condition, tol, max_depth, factor2,
                                           ibvs, stop_on_loss, law_error, pose_valid), trial
        seen.add(code)
    assert seen == set(range(8))


# ------------------------------------------------------------------ the fallback


def test_environment_variable_forces_python(monkeypatch):
    monkeypatch.setenv(kernels.ENV_VAR, "python")
    assert kernels._load() is None
    monkeypatch.setenv(kernels.ENV_VAR, "")
    assert kernels._load() is native


def test_missing_extension_falls_back_with_one_warning_line(monkeypatch):
    monkeypatch.setenv(kernels.ENV_VAR, "")
    monkeypatch.setitem(sys.modules, "drake_vs.kernels._native", None)  # the import then fails
    with pytest.warns(kernels.KernelsUnavailableWarning, match="compiled kernels unavailable") as record:
        assert kernels._load() is None
    (warning,) = record
    text = warnings.formatwarning(warning.message, warning.category, warning.filename, warning.lineno)
    assert len(text.strip().splitlines()) == 1  # no source line under it


def test_an_extension_built_from_other_sources_is_not_used(monkeypatch):
    """A checkout updated without rebuilding its extension: the API numbers differ, and the
    pure-Python numerics run, with one warning line that says how to rebuild."""
    import types

    monkeypatch.setenv(kernels.ENV_VAR, "")
    assert native.API_VERSION == kernels.API_VERSION  # this build's
    stale = types.ModuleType("drake_vs.kernels._native")
    stale.API_VERSION = kernels.API_VERSION - 1
    monkeypatch.setitem(sys.modules, "drake_vs.kernels._native", stale)
    with pytest.warns(kernels.KernelsUnavailableWarning, match="built from other sources.*rebuild") as record:
        assert kernels._load() is None
    assert len(record) == 1


def test_python_only_context():
    assert kernels.active() is native
    with kernels.python_only():
        assert kernels.active() is None
        with pytest.raises(RuntimeError, match="not active"):
            kernels.ibvs_law(4, PARAMETER_CASES[0])
    assert kernels.active() is native


# ------------------------------------------------------------------ whole runs: the systems wired to the kernels

FREE_CAMERA_VARIANTS = [
    ("tutorial4pts", {"controller.depth": "desired"}),
    ("tutorial4pts", {"controller.period": 0.0}),
    ("tutorial4pts", {"simulation.camera_motion": "integrate"}),
    ("rot90z", {"controller.pseudo_inverse": "damped", "controller.damping": 0.01}),
    # the compiled pose-based laws (kernels.pose_law) and RelativePose
    ("tutorial4pts", {"controller.law": "pbvs", "controller.pose_source": "true"}),
    ("tutorial4pts", {"controller.law": "pbvs", "controller.pose_source": "true",
                      "controller.pbvs_translation": "target_in_camera"}),
    ("tutorial4pts", {"controller.law": "pbvs", "controller.pose_source": "true",
                      "controller.discretization": "exact_hold"}),
    ("tutorial4pts", {"controller.law": "hybrid"}),
    ("tutorial4pts", {"controller.law": "hybrid", "controller.pose_source": "true", "controller.period": 0.0}),
    ("rot180z", {"controller.law": "hybrid", "controller.pose_source": "true", "controller.depth": "mean"}),
    ("tutorial4pts", {"controller.law": "partitioned"}),
]


def free_camera_runs():
    from drake_vs.scenario import load_scenario, shipped_scenario_names

    runs = [(name, {}) for name in shipped_scenario_names() if load_scenario(name).robot is None]
    return runs + FREE_CAMERA_VARIANTS


@pytest.mark.parametrize("name, changes", free_camera_runs(),
                         ids=lambda v: v if isinstance(v, str) else ",".join(f"{k}={x}" for k, x in v.items()))
def test_whole_runs_agree_with_the_python_path(name, changes):
    """Each free-camera scenario run with the kernels (PointCamera, FreeCamera's hold, RunJudge)
    and with the pure-Python systems: every logged column within 1e-12, the same verdict."""
    from drake_vs.scenario import load_scenario, scenario_with
    from drake_vs.simulation import simulate

    scenario = scenario_with(load_scenario(name), **changes)
    compiled = simulate(scenario)
    with kernels.python_only():
        reference = simulate(scenario)
    # A continuous law keeps the Python projection (see PointCamera): the judge still compiles.
    assert (compiled.loop.point_camera._projector is not None) == (scenario.controller.period > 0)
    # The compiled stop check knows every law's rules (a law with its own error converges on it).
    assert compiled.loop.judge._stop_check is not None
    assert reference.loop.judge._stop_check is None
    # The compiled laws run in the regulating controller, sampled or continuous: IBVS, the
    # closed forms of pbvs and hybrid, and the partitioned law.
    controller = compiled.loop.controller.system
    uses_law_kernel = getattr(controller, "_law_kernel", None) is not None
    assert uses_law_kernel == (not controller.tracking)
    assert getattr(reference.loop.controller.system, "_law_kernel", None) is None
    assert reference.loop.point_camera._projector is None
    got, expected = compiled.log.columns(), reference.log.columns()
    assert got.keys() == expected.keys() and len(expected["t"]) > 10
    for key, values in expected.items():
        values, other = np.asarray(values, dtype=float), np.asarray(got[key], dtype=float)
        assert other.shape == values.shape, key
        np.testing.assert_array_equal(np.isnan(other), np.isnan(values), err_msg=key)
        assert rel(np.nan_to_num(other), np.nan_to_num(values)) <= 1e-12, key
    assert compiled.summary.verdict == reference.summary.verdict
    assert compiled.summary.reason == reference.summary.reason


# ------------------------------------------------------------------ pose refinement (PoseEstimator)


def test_pose_refinement_agrees_with_the_python_path(rng):
    """The compiled Gauss-Newton (src/pose_refine.hpp) against refine_pose_python: the same
    iterations, convergence and reason, the pose to 1e-12 (m, and rotation entries), on exact and
    noisy pixels, coplanar and not, from near and far starts."""
    from drake_vs.features.rotation import rotation_from_theta_u
    from drake_vs.pose.refine import refine_pose, refine_pose_python

    K2 = np.array([[800.0, 0.0], [0.0, 790.0]])
    for trial in range(300):
        k = int(rng.integers(4, 9))
        points = rng.uniform(-0.08, 0.08, size=(k, 3)) * ([1, 1, 0] if trial % 2 else 1)
        R_true, p_true = rotation_from_theta_u(rng.normal(scale=0.4, size=3)), np.array([0.0, 0.0, 0.6]) + rng.normal(
            scale=0.05, size=3)
        p_C = points @ R_true.T + p_true
        xy = p_C[:, :2] / p_C[:, 2:]
        if trial % 3:
            xy = xy + rng.normal(scale=0.3 / 800.0, size=xy.shape)  # 0.3 px of noise
        start_error = rng.choice([1e-3, 0.05, 0.3])
        R0 = rotation_from_theta_u(rng.normal(scale=start_error, size=3)) @ R_true
        p0 = p_true + rng.normal(scale=start_error * 0.1, size=3)
        if trial % 50 == 0:
            p0 = p_true - [0, 0, 1.0]  # behind the camera at the start
        got = refine_pose(R0, p0, points, xy, K2)
        expected = refine_pose_python(R0, p0, points, xy, K2)
        assert (got.iterations, got.converged, got.reason) == (expected.iterations, expected.converged, expected.reason)
        np.testing.assert_allclose(got.R_CO, expected.R_CO, rtol=0, atol=1e-12)
        np.testing.assert_allclose(got.p_CO, expected.p_CO, rtol=0, atol=1e-12)
        if expected.jacobian is None:
            assert got.jacobian is None and got.rms == expected.rms == np.inf
            continue
        assert got.rms == pytest.approx(expected.rms, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(got.jacobian, expected.jacobian, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(got.residual, expected.residual, rtol=0, atol=1e-9)
    with kernels.python_only():  # the Python path when the kernels are off
        assert refine_pose(R0, p0, points, xy, K2).iterations == expected.iterations


def test_homography_start_agrees_with_the_python_path(rng):
    """The compiled plane-pose start (src/homography.hpp) against homography_pose_python: the
    same pose to rounding on random coplanar targets and views, exact and noisy, and the same
    LinearStartError on degenerate input."""
    from drake_vs.features.rotation import rotation_from_theta_u
    from drake_vs.pose import PoseTarget
    from drake_vs.pose.linear import LinearStartError, homography_pose, homography_pose_python

    if not native.uses_scipy_lapack():
        pytest.skip("the compiled start needs SciPy's LAPACK")
    for trial in range(300):
        k = int(rng.integers(4, 9))
        plane = np.column_stack([rng.uniform(-0.08, 0.08, size=(k, 2)), np.zeros(k)])
        tilt = rotation_from_theta_u(rng.normal(scale=0.5, size=3))
        points = plane @ tilt.T + rng.normal(scale=0.02, size=3)  # coplanar, in any plane of O
        geometry = PoseTarget(points).geometry(None)
        assert geometry.kind == "coplanar"
        R_true = rotation_from_theta_u(rng.normal(scale=0.5, size=3))
        p_true = np.array([0.0, 0.0, 0.5]) + rng.normal(scale=0.05, size=3)
        p_C = points @ R_true.T + p_true
        xy = p_C[:, :2] / p_C[:, 2:]
        if trial % 2:
            xy = xy + rng.normal(scale=0.5 / 800.0, size=xy.shape)
        try:
            R_py, p_py = homography_pose_python(geometry, xy)
        except LinearStartError as error:  # a noisy near-degenerate view: the same refusal
            with pytest.raises(LinearStartError, match=str(error)):
                homography_pose(geometry, xy)
            continue
        R_c, p_c = homography_pose(geometry, xy)
        np.testing.assert_allclose(R_c, R_py, rtol=0, atol=1e-9)
        np.testing.assert_allclose(p_c, p_py, rtol=0, atol=1e-9)
        if trial % 2 == 0:  # exact pixels: the start is the pose itself
            np.testing.assert_allclose(R_c, R_true, atol=1e-9)
            np.testing.assert_allclose(p_c, p_true, atol=1e-9)
    geometry = PoseTarget(np.array([[0.0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0]])).geometry(None)
    for xy, why in ((np.full((4, 2), 0.1), "coincide"), (np.array([[0.0, 0], [0.1, 0.0], [0.2, 0], [0.3, 0.0]]), "degenerate")):
        for function in (homography_pose, homography_pose_python):
            with pytest.raises(LinearStartError, match=why):
                function(geometry, xy)


def test_p3p_starts_agree_with_the_python_path(rng):
    """The compiled P3P starts (src/p3p.hpp) against ranked_starts_python on random 4-point views
    (exact and noisy pixels): as many starts, the same best one (its cost to 1e-6 relative); the
    others can differ where a root is near a double one (the real part of a complex pair:
    conditioned like sqrt(eps), 0.5 % apart in cost measured), which is why what matters is
    checked next: the estimates built on them (compiled path) against the all-Python estimate,
    the same verdicts, reasons and start kinds, the poses to 1e-9."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    import pose_views

    from drake_vs.pose import PoseTarget, estimate_pose
    from drake_vs.pose.p3p import ranked_starts, ranked_starts_python, triangle_model, triples

    if not native.uses_scipy_lapack():
        pytest.skip("the compiled P3P needs SciPy's LAPACK")
    K2 = pose_views.K.pixel_jacobian
    checked = 0
    for sigma in (0.0, 0.3, 2.0):
        for points, R, p, uv, noisy in pose_views.cases(int(rng.integers(1000)), 4, 100, sigma):
            target = PoseTarget(points)
            pixels = (noisy if sigma else uv).reshape(-1)
            xy = (pixels.reshape(-1, 2) - [pose_views.K.cx, pose_views.K.cy]) @ np.linalg.inv(K2).T
            model = triangle_model(points, triples(4))
            _, _, cost_c, _ = ranked_starts(points, model, xy, K2, 12)
            _, _, cost_py, _ = ranked_starts_python(points, model, xy, K2, 12)
            assert len(cost_c) == len(cost_py)
            if len(cost_c):
                assert cost_c[0] == pytest.approx(cost_py[0], rel=1e-6, abs=1e-4)  # px^2
            compiled = estimate_pose(pixels, None, target, pose_views.K)
            with kernels.python_only():
                python = estimate_pose(pixels, None, target, pose_views.K)
            assert (compiled.valid, compiled.reason, compiled.start) == (python.valid, python.reason, python.start)
            if compiled.valid:
                np.testing.assert_allclose(compiled.R_CO, python.R_CO, atol=1e-9)
                np.testing.assert_allclose(compiled.p_CO, python.p_CO, atol=1e-9)
                checked += 1
    assert checked > 250
    with pytest.raises(ValueError, match="not a point"):
        native.p3p_ranked_starts(np.eye(4, 3), np.array([[0, 1, 7]]), np.zeros((4, 2)), K2, 4, 1e-6)


def test_epnp_start_agrees_with_the_python_path():
    """The compiled EPnP start (src/epnp.hpp, 6 points or more) against epnp_pose_python on random
    6- and 8-point views, exact and noisy: the start to 1e-8 (m, and rotation entries), and the
    estimates built on it against the all-Python ones: the same verdicts and starts, the poses to
    1e-12.  Fewer points keep the Python start (their null space's basis is arbitrary)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    import pose_views

    from drake_vs.pose import PoseTarget, estimate_pose
    from drake_vs.pose.linear import COMPILED_EPNP_POINTS, epnp_pose, epnp_pose_python

    if not native.uses_scipy_lapack():
        pytest.skip("the compiled EPnP needs SciPy's LAPACK")
    assert COMPILED_EPNP_POINTS == 6
    inverse_K2 = np.linalg.inv(pose_views.K.pixel_jacobian)
    for k in (6, 8):
        for sigma in (0.0, 0.5):
            for points, R, p, uv, noisy in pose_views.cases(40 + k, k, 60, sigma):
                target = PoseTarget(points)
                pixels = (noisy if sigma else uv).reshape(-1)
                xy = (pixels.reshape(-1, 2) - [pose_views.K.cx, pose_views.K.cy]) @ inverse_K2.T
                geometry = target.geometry(None)
                R_c, p_c = epnp_pose(geometry, xy)
                R_py, p_py = epnp_pose_python(geometry, xy)
                np.testing.assert_allclose(R_c, R_py, atol=1e-8)
                np.testing.assert_allclose(p_c, p_py, atol=1e-8)
                if sigma == 0.0:
                    np.testing.assert_allclose(R_c, R, atol=1e-7)
                compiled = estimate_pose(pixels, None, target, pose_views.K)
                with kernels.python_only():
                    python = estimate_pose(pixels, None, target, pose_views.K)
                assert (compiled.valid, compiled.reason, compiled.start) == (python.valid, python.reason, python.start)
                np.testing.assert_allclose(compiled.pose_CO, python.pose_CO, atol=1e-12)
    status, _, _ = native.epnp_pose(np.eye(6, 3), np.zeros((6, 4)), np.zeros(6), np.zeros((6, 2)))
    assert status == 2  # all-zero weights: a rank-deficient sub-system, refused (LinearStartError in Python)
