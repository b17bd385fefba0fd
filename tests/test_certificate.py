"""The certified region of attraction: Taylor arithmetic, the exact error dynamics against the
law and the SE(3) kinematics, the Taylor model's order, the Lyapunov matrix against closed
forms, the SOS level against a known answer and against samples, the sampled check on the true
loop, and every start inside the certified set converging (scipy ODE, Drake simulation, the
region sweep)."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from drake_vs import load_scenario, scenario_with, simulate
from drake_vs.analysis.certificate import agreement_with_sweep, certify_region, lyapunov_matrix
from drake_vs.analysis.certificate_check import sample_unit_set, shrink_to_true_loop
from drake_vs.analysis.certificate_plot import certified_slice, plot_certified_region
from drake_vs.analysis.error_dynamics import IbvsErrorDynamics, right_jacobian_inverse, rodrigues
from drake_vs.analysis.region import Perturbation, SweepSpec, perturbed_X_CO, run_sweep
from drake_vs.analysis.sos_level import largest_decreasing_level
from drake_vs.analysis.taylor import (
    JetSpace,
    exp_coefficients,
    matrix_power_series,
    right_jacobian_inverse_coefficients,
    skew_jet,
)
from drake_vs.control_law import ibvs_twist
from drake_vs.loops import build_free_camera_loop
from drake_vs.scenario import derive_geometry, make_intrinsics, target_points
from drake_vs.se3 import pose_vector_from_rigid_transform

from conftest import assert_png_drawn

TUTORIAL = load_scenario("tutorial4pts")
GEOMETRY = derive_geometry(TUTORIAL)
P_OP = target_points(TUTORIAL)
INTRINSICS = make_intrinsics(TUTORIAL)
GAIN = TUTORIAL.controller.gain


def dynamics(mode="current", **kw):
    return IbvsErrorDynamics(P_OP, GEOMETRY.X_CO_desired, GAIN, mode, constant_depth=0.5, **kw)


@pytest.fixture(scope="module")
def certificate():
    return certify_region(P_OP, GEOMETRY.X_CO_desired, GAIN, "current", intrinsics=INTRINSICS, samples=6000, seed=3)


# ---------------------------------------------------------------------------- Taylor arithmetic


def test_jets_reproduce_known_series():
    """Degree-4 jets of a quotient and of a matrix inverse: exact at 0 and wrong by O(|x|^5)
    (halving x divides the error by 32)."""
    space = JetSpace(2, 4)
    x0, x1 = space.variables()
    pts = 0.1 * np.random.default_rng(1).normal(size=(20, 2))
    jet = space.reciprocal(space.constant(2.0) + x0 + space.mul(x1, x1))
    M = np.array([[space.constant(3.0) + x0, space.mul(x0, x1)], [x1, space.constant(1.0) - x0]])
    inv = space.inverse(M)
    assert np.abs(space.matmul(M, inv)[..., 0] - np.eye(2)).max() < 1e-15
    assert np.abs(space.matmul(M, inv)[..., 1:]).max() < 1e-14  # the identity to degree 4

    def errors(x):
        exact_inv = np.linalg.inv(np.array([[[3 + a, a * b], [b, 1 - a]] for a, b in x]))
        return (np.abs(space.evaluate(jet, x) - 1.0 / (2.0 + x[:, 0] + x[:, 1] ** 2)).max(),
                np.abs(space.evaluate(inv, x) - exact_inv).max())

    big, small = errors(pts), errors(pts / 2)
    assert max(big) < 1e-2
    assert np.log2(big[0] / small[0]) > 4.3 and np.log2(big[1] / small[1]) > 4.3


def test_rotation_series_match_closed_forms():
    space = JetSpace(3, 5)
    S = skew_jet(space, space.variables())
    R = matrix_power_series(space, exp_coefficients(5), S)
    J = matrix_power_series(space, right_jacobian_inverse_coefficients(5), S)
    assert right_jacobian_inverse_coefficients(4)[:5] == pytest.approx([1, 0.5, 1 / 12, 0, -1 / 720])
    r = 0.02 * np.random.default_rng(2).normal(size=(10, 3))
    np.testing.assert_allclose(space.evaluate(R, r), rodrigues(r), atol=1e-11)
    np.testing.assert_allclose(space.evaluate(J, r), right_jacobian_inverse(r), atol=1e-11)
    np.testing.assert_allclose(rodrigues(r)[0], scipy.linalg.expm(np.array(
        [[0, -r[0, 2], r[0, 1]], [r[0, 2], 0, -r[0, 0]], [-r[0, 1], r[0, 0], 0]])), atol=1e-15)


# ---------------------------------------------------------------------------- the error dynamics


@pytest.mark.parametrize("mode", ["current", "desired", "mean", "constant"])
def test_vector_field_is_the_law_moving_the_camera(mode):
    """dx/dt from the law's twist (drake_vs.control_law) and a central difference of the pose
    coordinates under the SE(3) exponential (scipy expm, independent of drake_vs.se3)."""
    dyn = dynamics(mode)
    rng = np.random.default_rng(4)
    x = np.concatenate([0.2 * rng.normal(size=(5, 3)), 0.3 * rng.normal(size=(5, 3))], axis=1)
    f = dyn.vector_field(x)
    h = 1e-6
    for k in range(len(x)):
        X_CO = dyn.X_CO(x[k])
        p = X_CO.multiply(P_OP.T).T
        twist, _ = ibvs_twist((p[:, :2] / p[:, 2:]).ravel(), p[:, 2], dyn.s_star, dyn.Z_star, GAIN, mode,
                              constant_depth=0.5)
        T = X_CO.GetAsMatrix4()
        ends = []
        for sign in (1, -1):
            M = np.zeros((4, 4))
            M[:3, :3] = [[0, -twist[5], twist[4]], [twist[5], 0, -twist[3]], [-twist[4], twist[3], 0]]
            M[:3, 3] = twist[:3]
            T1 = np.linalg.inv(scipy.linalg.expm(sign * h * M)) @ T  # X_C1O = X_C1C0 X_C0O
            ends.append(dyn.coordinates(T1[None, :3, :3], T1[None, :3, 3])[0])
        np.testing.assert_allclose(f[k], (ends[0] - ends[1]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(dyn.coordinates_of_transforms([dyn.X_CO(x[0])])[0], x[0], atol=1e-12)


def test_vector_field_is_undefined_behind_the_camera():
    x = np.zeros((2, 6))
    x[1, 2] = 1.5  # the camera moved 1.5 d forward: the target is behind it
    f = dynamics().vector_field(x)
    assert np.all(f[0] == 0) and np.all(np.isnan(f[1]))


@pytest.mark.parametrize("mode", ["current", "desired", "mean", "constant"])
def test_taylor_model_is_exact_to_third_order(mode):
    dyn = dynamics(mode)
    model = dyn.taylor_model(3)
    np.testing.assert_allclose(model.A, dyn.A_closed_form, atol=1e-12)
    u = np.random.default_rng(5).normal(size=(40, 6))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    errors = [np.abs(model(s * u) - dyn.vector_field(s * u)).max() for s in (0.08, 0.04)]
    assert np.log2(errors[0] / errors[1]) > 3.7  # O(|x|^4): halving x divides the error by 16
    assert errors[1] < 1e-4


def test_linear_part_matches_drakes_linearization_of_the_diagram():
    from drake_vs.analysis.linearization import linearize_continuous_loop

    lin = linearize_continuous_loop(scenario_with(TUTORIAL, **{"controller.depth": "constant",
                                                               "controller.constant_depth": 0.5}))
    dyn = dynamics("constant")
    D = np.diag([1 / dyn.length_scale] * 3 + [1.0] * 3)
    np.testing.assert_allclose(dyn.taylor_model(3).A, D @ lin.A_tangent_drake @ np.linalg.inv(D), atol=1e-6)


# ---------------------------------------------------------------------------- Lyapunov and SOS


@pytest.mark.parametrize("mode", ["current", "constant"])
def test_lyapunov_matrix_solves_the_lyapunov_equation(mode):
    dyn = dynamics(mode)
    A = dyn.A_closed_form
    Q = np.diag([1.0, 2.0, 3.0, 0.5, 1.5, 4.0])
    P = lyapunov_matrix(A, Q)
    np.testing.assert_allclose(A.T @ P + P @ A, -Q, atol=1e-12)
    # The Kronecker form: (I x A^T + A^T x I) vec(P) = -vec(Q).
    K = np.kron(np.eye(6), A.T) + np.kron(A.T, np.eye(6))
    np.testing.assert_allclose(P, np.linalg.solve(K, -Q.reshape(-1)).reshape(6, 6), atol=1e-12)
    if mode == "current":  # A = -lambda I at the goal: P = Q / (2 lambda)
        np.testing.assert_allclose(P, Q / (2 * GAIN), atol=1e-12)


def test_sos_level_of_the_cubic_example_is_one():
    """dx/dt = -x + x^3, V = x^2: dV/dt < 0 exactly on 0 < x^2 < 1."""
    exponents = np.array([[0], [1], [2], [3]])
    level = largest_decreasing_level(exponents, np.array([[0.0, -1.0, 0.0, 1.0]]), np.eye(1))
    assert level.rho == pytest.approx(1.0, abs=1e-5) and level.solver == "Clarabel"
    scs = largest_decreasing_level(exponents, np.array([[0.0, -1.0, 0.0, 1.0]]), np.eye(1), solver="scs")
    assert scs.rho == pytest.approx(1.0, abs=1e-3) and scs.solver == "SCS"
    with pytest.raises(ValueError, match="solver"):
        largest_decreasing_level(exponents, np.array([[0.0, -1.0, 0.0, 1.0]]), np.eye(1), solver="mosek")


def test_sos_answer_is_consistent_with_the_polynomial_model(certificate):
    c = certificate
    assert np.linalg.eigvalsh(c.P).min() > 0
    model = c.dynamics.taylor_model(c.degree)
    exps, coeffs = model.space.exponents, model.coefficients

    def model_rate(x):  # dV/dt / V of the polynomial model, evaluated monomial by monomial here
        f = np.prod(x[:, None, :] ** exps[None], axis=2) @ coeffs.T
        return 2 * np.einsum("ki,ij,kj->k", x, c.P, f) / np.einsum("ki,ij,kj->k", x, c.P, x)

    z = sample_unit_set(c.P, 20000, seed=11)
    assert model_rate(np.sqrt(c.rho_model) * z).max() < 0
    # ...and the level is not trivially small: at twice the level the model's V grows somewhere.
    assert model_rate(np.sqrt(2 * c.rho_model) * z).max() > 0
    assert c.rho <= c.rho_model and c.worst_rate_true < 0


def test_true_loop_check_shrinks_an_optimistic_level():
    """Without the image, the mean-depth model certifies more than the true loop keeps."""
    dyn = dynamics("mean")
    P = lyapunov_matrix(dyn.A_closed_form, np.eye(6))
    z = sample_unit_set(P, 4000, seed=1)
    check = shrink_to_true_loop(dyn, P, 1.2, z)
    assert check.rho < 1.2 and "dV/dt" in check.reason and check.worst_rate < 0
    fresh = np.sqrt(check.rho) * sample_unit_set(P, 4000, seed=2)
    f = dyn.vector_field(fresh)
    assert (np.einsum("ki,ij,kj->k", fresh, P, f) < 0).mean() > 0.999
    # With the image: a point leaves the view first.
    with_image = shrink_to_true_loop(dyn, P, check.rho, z, INTRINSICS)
    assert with_image.rho < check.rho and "image" in with_image.reason


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="depth_mode"):
        certify_region(P_OP, GEOMETRY.X_CO_desired, GAIN, "median")
    with pytest.raises(ValueError, match="weights"):
        certify_region(P_OP, GEOMETRY.X_CO_desired, GAIN, weights=[1, 1, 1, 1, 1, -1])
    with pytest.raises(ValueError, match="gain"):
        certify_region(P_OP, GEOMETRY.X_CO_desired, -0.5)
    with pytest.raises(ValueError, match="constant_depth"):
        certify_region(P_OP, GEOMETRY.X_CO_desired, GAIN, "constant")
    with pytest.raises(ValueError, match="p_OP"):
        certify_region(P_OP[:, :2], GEOMETRY.X_CO_desired, GAIN)


# ---------------------------------------------------------------------------- against the loop


def test_sizes_and_slice_match_the_region_sweeps_perturbations(certificate):
    c = certificate
    lo, hi = c.depth_ratio_interval
    edge = [perturbed_X_CO(GEOMETRY.X_CO_desired, Perturbation(roll_deg=s * c.max_roll_deg)) for s in (0.999, 1.001)]
    assert list(c.contains_X_CO(edge)) == [True, False]
    edge = [perturbed_X_CO(GEOMETRY.X_CO_desired, Perturbation(depth_ratio=r)) for r in (lo + 1e-4, lo - 1e-4, hi + 1e-4)]
    assert list(c.contains_X_CO(edge)) == [True, False, False]
    roll, ratio = certified_slice(c)
    starts = [perturbed_X_CO(GEOMETRY.X_CO_desired, Perturbation(roll_deg=a, depth_ratio=b)) for a, b in zip(roll, ratio)]
    np.testing.assert_allclose(c.V(c.dynamics.coordinates_of_transforms(starts)), c.rho, rtol=1e-9)
    assert c.max_roll_deg > 10 and lo < 0.8 and hi > 1.2  # tutorial4pts: about 20 deg and [0.65, 1.35]


def _inside_starts(c, count, seed):
    """Starts inside the certified set: on its boundary (0.999 rho), uniform inside, its roll and depth
    extremes."""
    z = sample_unit_set(c.P, count, seed, axis_radii=1)
    return np.sqrt(0.999 * c.rho) * z


def test_every_start_inside_converges_on_the_exact_ode(certificate):
    """All starts integrated at once (one stacked ODE): V falls monotonically to ~0 and every point
    stays in the image along the way."""
    c = certificate
    x0 = _inside_starts(c, 40, seed=21)
    K = len(x0)
    sol = scipy.integrate.solve_ivp(lambda t, y: c.dynamics.vector_field(y.reshape(K, 6)).reshape(-1), (0.0, 30.0),
                                    x0.reshape(-1), rtol=1e-8, atol=1e-12, t_eval=np.linspace(0, 30, 151))
    assert sol.success
    x = sol.y.T.reshape(-1, K, 6)  # (times, starts, 6)
    V = np.einsum("tki,ij,tkj->tk", x, c.P, x)
    assert np.all(np.diff(V, axis=0) < 0) and np.all(V[-1] < 1e-9 * V[0])
    p = c.dynamics.points_in_camera(x.reshape(-1, 6))
    assert np.all(INTRINSICS.in_image(INTRINSICS.normalized_to_pixel(p[..., :2] / p[..., 2:])))


def test_starts_inside_converge_in_the_drake_simulation(certificate):
    """The continuous-law Diagram (FreeCamera, PointCamera with the image check, IbvsController)
    from a boundary point and the roll and depth extremes."""
    c = certificate
    continuous = scenario_with(TUTORIAL, **{"controller.period": 0.0, "simulation.stop_tolerance": 1e-4})
    loop = build_free_camera_loop(continuous)
    for x in _inside_starts(c, 1, seed=22):
        X_WC0 = GEOMETRY.X_WO @ c.dynamics.X_CO(x).inverse()
        r = simulate(continuous, loop=loop, initial_pose_WC=pose_vector_from_rigid_transform(X_WC0))
        assert r.summary.verdict == "converged", r.summary.reason


def test_sampled_sweep_starts_inside_the_set_all_converge(certificate, tmp_path):
    """The region sweep (the scenario's sampled law, as `drake-vs analyze` runs it) on a box around
    the goal: the certified set holds some of its starts, and every one of them converged."""
    c = certificate
    spec = SweepSpec(rolls_deg=(0.0, 15.0), depth_ratios=(0.7, 1.0, 1.3), random_samples=6, seed=5,
                     depth_modes=("current",), roll_range_deg=(0.0, 25.0), depth_ratio_range=(0.7, 1.3),
                     tilt_range_deg=(-4.0, 4.0), offset_range=(-0.04, 0.04), stop_tolerance=1e-4, duration=25.0)
    result = run_sweep(TUTORIAL, spec, processes=1, progress=None)
    starts = [perturbed_X_CO(GEOMETRY.X_CO_desired, r.perturbation) for r in result.records]
    agreement = agreement_with_sweep(c, starts, [r.run_class for r in result.records])
    assert agreement.inside >= 4 and agreement.consistent and agreement.inside_converged == agreement.inside
    assert "starts inside the set" in c.markdown(agreement)
    assert c.to_json_dict()["rho"] == c.rho and set(c.to_json_dict()["semi_axes"]) == {"tx", "ty", "tz", "rx", "ry", "rz"}
    plot_certified_region([c], tmp_path / "certified.png", sweep=result)
    assert_png_drawn(tmp_path / "certified.png")
