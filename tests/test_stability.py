"""Stability analysis: local conditions, linearizations against closed forms, the sampled
gain bound against simulation, Lyapunov checks and the region-of-attraction sweep."""

import json

import numpy as np
import pytest

from drake_vs import load_scenario, scenario_with, simulate
from drake_vs.analysis.linearization import linearize_continuous_loop, linearize_sampled_loop, sampled_gain_bound
from drake_vs.analysis.local import local_conditions
from drake_vs.analysis.lyapunov import lyapunov_along_run
from drake_vs.analysis.region import Perturbation, SweepSpec, perturbed_X_CO, run_sweep
from drake_vs.loops import build_free_camera_loop
from drake_vs.se3 import compose_pose_with_increment, pose_vector_from_rigid_transform, se3_exp_pose_increment

from conftest import assert_png_drawn

TUTORIAL = load_scenario("tutorial4pts")
CONSTANT_DEPTH = scenario_with(TUTORIAL, **{"controller.depth": "constant", "controller.constant_depth": 0.5})


def test_local_condition_holds_for_tutorial4pts():
    loop = build_free_camera_loop(TUTORIAL)
    lc = local_conditions(loop.desired_features, loop.desired_depths, 0.5, "current")
    assert lc.locally_stable and lc.rank == 6 and lc.null_space_dimension == 2
    np.testing.assert_allclose(lc.eig_Lhat_pinv_L, np.ones(6), atol=1e-12)
    np.testing.assert_allclose(np.sort(lc.eig_L_Lhat_pinv.real), [0, 0, 1, 1, 1, 1, 1, 1], atol=1e-12)
    # A wrong constant depth still converges locally, at other rates: the translation part
    # of L scales with 1/Z, so the translational eigenvalues are Z_hat / Z* = 0.5 / 0.75.
    lc2 = local_conditions(loop.desired_features, loop.desired_depths, 0.5, "constant", constant_depth=0.5)
    assert lc2.locally_stable
    np.testing.assert_allclose(np.sort(lc2.eig_Lhat_pinv_L.real), [2 / 3] * 3 + [1] * 3, atol=1e-9)


def test_local_condition_reports_an_unobservable_goal():
    """Three collinear points: L* has rank < 6, so the goal pose is not determined."""
    s_star = np.array([-0.1, 0.0, 0.0, 0.0, 0.1, 0.0])
    lc = local_conditions(s_star, np.ones(3), 0.5, "current")
    assert lc.rank < 6 and not lc.locally_stable and "not observable" in lc.verdict


@pytest.mark.parametrize("scenario", [TUTORIAL, CONSTANT_DEPTH, scenario_with(TUTORIAL, **{"controller.depth": "mean"})],
                         ids=["current", "constant", "mean"])
def test_linearization_matches_closed_form_and_finite_differences(scenario):
    lin = linearize_continuous_loop(scenario)
    assert lin.drake_vs_closed_form < 1e-6
    assert lin.drake_vs_finite_difference < 1e-6
    closed = np.sort_complex(np.linalg.eigvals(lin.A_closed_form))
    np.testing.assert_allclose(np.sort_complex(lin.eigenvalues), closed, atol=1e-6)
    assert lin.stable and lin.slowest_time_constant == pytest.approx(-1 / closed.real.max(), rel=1e-6)
    # The full 7-state Diagram adds exactly the quaternion-norm mode.
    full = np.sort_complex(lin.eigenvalues_full)
    assert np.any(np.abs(full - lin.quaternion_norm_eigenvalue) < 1e-6)


@pytest.mark.parametrize("scenario", [TUTORIAL, CONSTANT_DEPTH], ids=["current", "constant"])
def test_sampled_one_period_map_matches_closed_form(scenario):
    lin = linearize_sampled_loop(scenario)
    assert lin.simulated_vs_closed_form < 1e-6
    assert lin.stable


def test_gain_bound_formula():
    assert sampled_gain_bound(np.ones(6), 0.04) == pytest.approx(50.0)
    assert sampled_gain_bound(np.array([1.0, 2 / 3]), 0.04) == pytest.approx(50.0)
    assert sampled_gain_bound(np.array([1.0, 1.5]), 0.1) == pytest.approx(2 / (0.1 * 1.5))
    assert sampled_gain_bound(np.array([1.0 + 1.0j]), 0.1) == pytest.approx(2 * 1 / (0.1 * 2))
    assert sampled_gain_bound(np.array([1.0, -0.1]), 0.1) == 0.0


def _error_growth(scenario, gain, samples=100):
    """||e|| after ``samples`` periods / ||e|| at the start, from a small perturbation."""
    s = scenario_with(scenario, **{"controller.gain": gain, "simulation.duration": samples * 0.04,
                                   "simulation.stop_tolerance": 0.0, "simulation.max_depth_ratio": 1e6})
    loop = build_free_camera_loop(s)
    q, p = se3_exp_pose_increment(1e-4 * np.array([1.0, -0.5, 0.3, 0.2, 0.4, -1.0]), 1.0)
    start = compose_pose_with_increment(pose_vector_from_rigid_transform(loop.geometry.X_WC_desired), q, p)
    r = simulate(s, loop=loop, initial_pose_WC=start)
    assert len(r.log.t) == samples + 1
    return r.log.error_norm[-1] / r.log.error_norm[0]


@pytest.mark.parametrize("scenario", [TUTORIAL, CONSTANT_DEPTH], ids=["current", "constant"])
def test_sampled_gain_bound_separates_convergence_from_divergence(scenario):
    bound = linearize_sampled_loop(scenario).gain_bound
    if scenario is TUTORIAL:
        assert bound == pytest.approx(2 / 0.04)  # the textbook lambda T < 2
    else:
        assert bound == pytest.approx(2 / (0.04 * 1.0))  # the largest eigenvalue of L_hat^+ L* is 1
    assert _error_growth(scenario, 0.97 * bound) < 0.2
    assert _error_growth(scenario, 1.03 * bound) > 5.0


def test_lyapunov_rate_matches_finite_difference_of_V():
    s = scenario_with(load_scenario("rot90z"), **{"controller.period": 0.0, "controller.depth": "desired",
                                                  "simulation.duration": 3.0, "simulation.log_period": 0.001,
                                                  "simulation.integrator.accuracy": 1e-10})
    r = simulate(s)
    check = lyapunov_along_run(r.log, sampled=False)
    dV = np.gradient(check.V, r.log.t)
    np.testing.assert_allclose(check.rate[5:-5], dV[5:-5], rtol=1e-3, atol=1e-8)


def test_lyapunov_decreases_for_current_depth_and_detects_growth_otherwise():
    r = simulate("rot90z")
    assert lyapunov_along_run(r.log, sampled=True).decreasing_everywhere  # V' = -lambda e^T L L^+ e <= 0
    r2 = simulate(scenario_with(load_scenario("rot90z"), **{"controller.depth": "desired"}))
    check = lyapunov_along_run(r2.log, sampled=True)
    assert not check.decreasing_everywhere and check.max_relative_increase > 0


def test_perturbation_geometry():
    X = perturbed_X_CO(build_free_camera_loop(TUTORIAL).geometry.X_CO_desired, Perturbation(roll_deg=90, depth_ratio=2.0))
    np.testing.assert_allclose(X.translation(), [0, 0, 1.5], atol=1e-12)
    np.testing.assert_allclose(X.rotation().matrix(), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)


def test_sweep_classifies_half_turn_as_camera_retreat_and_30_degrees_as_converged():
    spec = SweepSpec(rolls_deg=(30.0, 180.0), depth_ratios=(1.0,), depth_modes=("current",), stop_tolerance=1e-4)
    result = run_sweep(TUTORIAL, spec, processes=1, progress=None)
    classes = {r.perturbation.roll_deg: r.run_class for r in result.records}
    assert classes == {30.0: "converged", 180.0: "camera_retreat"}
    assert result.fraction_converged("current") == 0.5


def test_sweep_is_reproducible_across_process_counts():
    spec = SweepSpec(rolls_deg=(0.0, 120.0), depth_ratios=(0.8,), random_samples=4, seed=7,
                     depth_modes=("current", "mean"), stop_tolerance=1e-3, duration=8.0)
    one = run_sweep(TUTORIAL, spec, processes=1, progress=None)
    two = run_sweep(TUTORIAL, spec, processes=2, chunk_size=3, progress=None)
    assert len(one.records) == 12
    assert [(r.index, r.run_class, r.final_time) for r in one.records] == \
        [(r.index, r.run_class, r.final_time) for r in two.records]
    assert [r.perturbation for r in one.records] == [r.perturbation for r in two.records]
    again = SweepSpec(**{**spec.__dict__, "seed": 8}).perturbations()
    assert again[2:] != spec.perturbations()[2:]


def test_analyze_cli_writes_the_report(tmp_path):
    from drake_vs.cli import main

    assert main(["analyze", "tutorial4pts", "--out", str(tmp_path), "--rolls", "2", "--depths", "1",
                 "--depth-modes", "current", "--tolerance", "1e-3", "--processes", "1"]) == 0
    data = json.loads((tmp_path / "stability.json").read_text())
    assert data["local"]["locally_stable"] is True
    assert data["continuous_linearization"]["max_abs_drake_minus_closed_form"] < 1e-6
    assert data["sampled_linearization"]["gain_bound"] == pytest.approx(50.0)
    assert data["region_of_attraction"]["counts"]["current"] == {"converged": 1, "camera_retreat": 1}
    md = (tmp_path / "stability.md").read_text()
    assert "## Local conditions at the goal" in md and "Region of attraction" in md
    for name in ("eigenvalues.png", "lyapunov.png", "region.png"):
        assert_png_drawn(tmp_path / name)


def test_arm_level_linearization_of_visual_computed_torque_matches_closed_form():
    from drake_vs.analysis.arm import linearize_arm_loop

    lin = linearize_arm_loop(load_scenario("puma_dynamic_vs"))
    assert lin.kind == "continuous" and lin.stable and len(lin.eigenvalues) == 12
    assert np.all(lin.eigenvalues.real < 0)
    # s^2 + 4 s + 4: a double root at -2, six times; repeated roots move by ~sqrt(eps * |A|).
    np.testing.assert_allclose(lin.eigenvalues, lin.closed_form, atol=1e-4)
    assert lin.max_abs_drake_minus_finite_difference < 1e-6


def test_arm_level_one_frame_map_is_stable_with_the_expected_modes():
    from drake_vs.analysis.arm import linearize_arm_loop

    s = load_scenario("puma_eye_in_hand")
    lin = linearize_arm_loop(s)
    assert lin.kind == "one_frame_map" and lin.stable
    mu = np.sort(np.abs(lin.eigenvalues))
    T, gain = s.controller.period, s.controller.gain
    # Six visual modes near the kinematic 1 - lambda T (slightly slower joint tracking lag aside)...
    np.testing.assert_allclose(mu[-6:], 1 - gain * T, atol=1e-3)
    # ...six joint-tracking modes near exp(-omega T) for the critically damped PD (omega = sqrt(kp))...
    np.testing.assert_allclose(mu[6:18], np.exp(-np.sqrt(s.robot.kp) * T), atol=0.02)
    # ...and the held joint rate, recomputed every frame (zero).
    np.testing.assert_allclose(mu[:6], 0.0, atol=1e-6)
