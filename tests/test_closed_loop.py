"""The kinematic IBVS loop against textbook solutions, and its verdicts."""

import numpy as np
import pytest
from pydrake.systems.framework import EventStatus

from drake_vs import Verdict, load_scenario, scenario_with, simulate
from drake_vs.loops import build_free_camera_loop
from drake_vs.se3 import rigid_transform_from_pose_vector
from drake_vs.simulation import make_simulator

from conftest import expm_twist

TUTORIAL = load_scenario("tutorial4pts")
THREE_POINTS = [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.0, 0.12, 0.0]]


def test_three_points_continuous_law_error_decays_exactly_exponentially():
    """With 3 points L is square and invertible, so de/dt = -lambda L L^-1 e = -lambda e."""
    s = scenario_with(TUTORIAL, **{
        "target.points": THREE_POINTS, "controller.period": 0.0, "controller.gain": 0.8,
        "simulation.duration": 6.0, "simulation.integrator.integration_scheme": "runge_kutta5",
        "simulation.integrator.accuracy": 1e-10, "simulation.stop_tolerance": 1e-12,
    })
    r = simulate(s)
    e = r.log.error
    expected = e[0] * np.exp(-0.8 * r.log.t)[:, None]
    assert len(r.log.t) > 20 and r.log.t[-1] == pytest.approx(6.0)
    np.testing.assert_allclose(e, expected, atol=1e-8 * np.abs(e[0]).max())


def test_sampled_law_holds_twist_and_moves_camera_by_its_exponential():
    """Sampled at T with the camera integrated by the integrator (not the exact hold):
    the twist is constant over each period and X_WC(t_k + T) = X_WC(t_k) exp(T twist_k^)."""
    s = scenario_with(TUTORIAL, **{
        "simulation.camera_motion": "integrate", "simulation.duration": 0.4,
        "simulation.integrator.integration_scheme": "runge_kutta5", "simulation.integrator.accuracy": 1e-12,
        "simulation.integrator.max_step_size": 0.007,
    })
    loop = build_free_camera_loop(s)
    controller, camera = loop.controller.system, loop.free_camera.camera
    simulator = make_simulator(loop)
    samples = []

    def record(context):
        twist = controller.camera_twist_output.Eval(controller.GetMyContextFromRoot(context)).copy()
        pose = camera.camera_pose_output.Eval(camera.GetMyContextFromRoot(context)).copy()
        samples.append((context.get_time(), twist, pose))
        return EventStatus.Succeeded()

    simulator.set_monitor(record)
    simulator.AdvanceTo(0.4)
    T = 0.04
    times = np.array([t for t, _, _ in samples])
    assert np.sum((times > 0) & (times < T)) >= 4  # several integrator steps per period
    for k in range(9):
        inside = [(t, w, p) for t, w, p in samples if k * T < t < (k + 1) * T - 1e-12]
        twists = np.array([w for _, w, _ in inside])
        np.testing.assert_array_equal(twists, np.broadcast_to(twists[0], twists.shape))
        start = [p for t, _, p in samples if abs(t - k * T) < 1e-12][-1]
        end = [p for t, _, p in samples if abs(t - (k + 1) * T) < 1e-12][0]
        expected = rigid_transform_from_pose_vector(start).GetAsMatrix4() @ expm_twist(twists[0], T)
        np.testing.assert_allclose(rigid_transform_from_pose_vector(end).GetAsMatrix4(), expected, atol=1e-10)


def test_log_twist_is_the_one_computed_from_the_same_row():
    r = simulate(scenario_with(TUTORIAL, **{"simulation.duration": 1.0}))
    from drake_vs.control_law import ibvs_twist

    depths = r.log.depths
    for k in (0, 1, 7, len(r.log.t) - 1):
        twist, _ = ibvs_twist(r.log.features[k], depths[k], r.loop.desired_features, r.loop.desired_depths, 0.5)
        np.testing.assert_allclose(r.log.twist[k], twist, atol=1e-12)
    np.testing.assert_allclose(np.diff(r.log.t), 0.04, atol=1e-12)


def test_exact_hold_and_integrated_camera_agree():
    a = simulate(scenario_with(TUTORIAL, **{"simulation.duration": 3.0}))
    b = simulate(scenario_with(TUTORIAL, **{
        "simulation.duration": 3.0, "simulation.camera_motion": "integrate",
        "simulation.integrator.integration_scheme": "runge_kutta5", "simulation.integrator.accuracy": 1e-10}))
    np.testing.assert_array_equal(a.log.t, b.log.t)
    np.testing.assert_allclose(a.log.features, b.log.features, atol=1e-9)
    np.testing.assert_allclose(a.log.twist, b.log.twist, atol=1e-9)


@pytest.mark.parametrize("depth", ["current", "desired", "mean"])
@pytest.mark.parametrize("period", [0.04, 0.0])
def test_tutorial4pts_converges_to_the_desired_pose(depth, period):
    r = simulate(scenario_with(TUTORIAL, **{"controller.depth": depth, "controller.period": period,
                                            "simulation.duration": 40.0}))
    assert r.summary.verdict == Verdict.CONVERGED, r.summary.reason
    assert r.summary.final_translation_error < 1e-4
    assert r.summary.final_rotation_error < 1e-3
    assert r.summary.final_error_norm < TUTORIAL.simulation.stop_tolerance
    assert r.summary.time_error_below_1e_3 < r.summary.time_error_below_1e_6 <= r.summary.final_time + 1e-9


INTEGRATORS = ["runge_kutta2", "runge_kutta3", "runge_kutta5", "bogacki_shampine3", "radau3", "implicit_euler"]


@pytest.fixture(scope="module")
def continuous_reference():
    s = scenario_with(TUTORIAL, **{
        "controller.period": 0.0, "simulation.duration": 4.0, "simulation.log_period": 0.5,
        "simulation.integrator.integration_scheme": "runge_kutta5", "simulation.integrator.accuracy": 1e-11})
    return simulate(s)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_results_do_not_depend_on_the_integrator_beyond_its_tolerance(integrator, continuous_reference):
    accuracy, factor = 1e-6, 20
    changes = {"controller.period": 0.0, "simulation.duration": 4.0, "simulation.log_period": 0.5,
               "simulation.integrator.integration_scheme": integrator, "simulation.integrator.accuracy": accuracy}
    if integrator == "runge_kutta2":  # fixed step: the accuracy is the step size's
        changes["simulation.integrator.max_step_size"] = 0.002
    if integrator == "implicit_euler":
        # First order: its global error here is about 100x the per-step accuracy setting
        # (measured: 1.2e-4 at 1e-6, 1.2e-3 at 1e-4), so test it at 1e-5 with that factor.
        changes["simulation.integrator.accuracy"] = accuracy = 1e-5
        factor = 150
    r = simulate(scenario_with(TUTORIAL, **changes))
    ref = continuous_reference
    np.testing.assert_array_equal(r.log.t, ref.log.t)
    scale = np.abs(ref.log.features[0]).max()
    np.testing.assert_allclose(r.log.features, ref.log.features, atol=factor * accuracy * scale)


def test_rot90z_converges():
    r = simulate("rot90z")
    assert r.summary.verdict == Verdict.CONVERGED and r.summary.final_translation_error < 1e-4


def test_rot180z_ends_with_camera_retreat_verdict():
    r = simulate("rot180z")
    assert r.summary.verdict == Verdict.DIVERGED and "camera retreat" in r.summary.reason
    assert r.summary.final_time < 5.0
    # The camera moved back along its axis: the target's depth grew.
    assert r.log.p_CO[-1, 2] > 5 * r.log.p_CO[0, 2]
    # And it never rotated much about the optical axis.
    assert np.abs(r.log.twist[:, 5]).max() < 0.05


def test_feature_leaving_the_image_stops_with_a_verdict_and_keeps_the_log():
    s = scenario_with(load_scenario("rot90z"), **{"controller.depth": "desired", "camera.width": 400,
                                                  "camera.height": 400, "camera.cx": 199.5, "camera.cy": 199.5})
    r = simulate(s)
    assert r.summary.verdict == Verdict.FEATURES_LOST and "outside the image" in r.summary.reason
    assert 0.1 < r.summary.final_time < 5
    assert len(r.log.t) == round(r.summary.final_time / 0.04) + 1  # nothing before the stop is lost
    last = r.log.pixels[-1].reshape(-1, 2)
    assert ((last < -0.5) | (last > 399.5)).any()


def test_feature_loss_continue_mode_servos_on_the_rest():
    s = scenario_with(load_scenario("rot90z"), **{"controller.depth": "desired", "camera.width": 400,
                                                  "camera.height": 400, "camera.cx": 199.5, "camera.cy": 199.5,
                                                  "simulation.on_feature_loss": "continue"})
    r = simulate(s)
    stop_mode = simulate(scenario_with(s, **{"simulation.on_feature_loss": "stop"}))
    # It went on after the first loss (which ends the stop-mode run) until fewer than 3 remained.
    assert r.summary.final_time > stop_mode.summary.final_time
    assert r.summary.verdict == Verdict.FEATURES_LOST and "fewer than 3 features left" in r.summary.reason


def test_singular_interaction_matrix_verdict():
    s = scenario_with(TUTORIAL, **{"target.points": [[-0.1, 0, 0], [0, 0, 0], [0.1, 0, 0]], "controller.depth": "desired"})
    r = simulate(s)
    assert r.summary.verdict == Verdict.SINGULAR and "condition number" in r.summary.reason


def test_local_minimum_verdict_for_mean_depth_half_turn():
    r = simulate(scenario_with(load_scenario("rot180z"), **{"controller.depth": "mean"}))
    assert r.summary.verdict == Verdict.LOCAL_MINIMUM
    assert r.summary.final_error_norm > 0.1


def test_last_row_is_a_sample_when_the_duration_is_not_a_whole_number_of_periods():
    r = simulate(scenario_with(TUTORIAL, **{"simulation.duration": 1.01}))
    from drake_vs.control_law import ibvs_twist

    assert r.log.t[-1] == pytest.approx(1.0) and r.summary.final_time == pytest.approx(1.0)
    twist, _ = ibvs_twist(r.log.features[-1], r.log.depths[-1], r.loop.desired_features, r.loop.desired_depths, 0.5)
    np.testing.assert_allclose(r.log.twist[-1], twist, atol=1e-12)


def test_calibration_error_still_converges_to_the_desired_image():
    """IBVS is robust to intrinsics errors: with fx, fy off by 10% and the principal point off
    by 15 px, the loop still brings the pixels to the desired pixels (the features are what the
    controller computes with its belief, both now and at the goal)."""
    s = scenario_with(TUTORIAL, **{"sensor.calibration_error.fx_scale": 1.1, "sensor.calibration_error.fy_scale": 0.9,
                                   "sensor.calibration_error.cx_offset": 15.0, "sensor.calibration_error.cy_offset": -10.0})
    r = simulate(s)
    assert r.summary.verdict == Verdict.CONVERGED
    exact = simulate(TUTORIAL)
    assert r.summary.final_translation_error < 1e-4 and exact.summary.final_translation_error < 1e-4
    # The path differs from the calibrated one (the law's L_hat is wrong on the way).
    n = min(len(r.log.t), len(exact.log.t))
    assert np.abs(r.log.p_CO[:n] - exact.log.p_CO[:n]).max() > 1e-3
    np.testing.assert_allclose(r.log.pixels[-1], exact.log.pixels[-1], atol=1e-3)
