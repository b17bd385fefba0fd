"""Every servo law through scenarios: the shipped loops built with ``controller.law`` (free
camera, arm eye-in-hand and eye-to-hand), checked against closed forms (straight lines, the
geometric decay (1 - lambda T)^k of the exact hold, exp(-lambda t) of the continuous laws),
rot180z (where IBVS retreats), and the verdicts of a law that cannot act."""

import numpy as np
import pytest

from drake_vs import load_scenario, scenario_with, simulate
from drake_vs.se3 import pose_vector_from_rigid_transform, relative_pose_vectors, theta_u_from_quaternion


def _run(name, **changes):
    return simulate(scenario_with(load_scenario(name), **changes))


def _law_error(log):
    cols = log.columns()
    return np.column_stack([cols[k] for k in cols if k.startswith("law_e")])


def _path_length(points):
    return np.linalg.norm(np.diff(points, axis=0), axis=1).sum()


def test_pbvs_camera_in_desired_exact_hold_moves_the_camera_on_a_straight_line():
    """Sampled PBVS with the exact-hold discretization and the true pose on tutorial4pts: the
    camera centre's samples lie on the segment to the goal (path / chord - 1 < 1e-6; measured
    about 1e-15), and the law's error is e_0 (1 - lambda T)^k (to 1e-12)."""
    result = _run("tutorial4pts", **{"controller.law": "pbvs", "controller.pose_source": "true",
                                     "controller.discretization": "exact_hold", "simulation.duration": 10.0})
    log, c = result.log, result.scenario.controller
    centres = log.pose_WC[:, 4:]
    assert _path_length(centres) / np.linalg.norm(centres[-1] - centres[0]) - 1 < 1e-6
    e = _law_error(log)
    k = np.arange(len(log.t))
    np.testing.assert_allclose(e, e[0] * ((1 - c.gain * c.period) ** k)[:, None], atol=1e-12)
    goal = np.asarray(result.loop.geometry.X_WC_desired.translation())
    np.testing.assert_allclose(np.linalg.norm(centres - goal, axis=1),
                               np.linalg.norm(centres[0] - goal) * (1 - c.gain * c.period) ** k, rtol=1e-9)


def test_ibvs_and_servo_controller_ibvs_paths_differ_from_pbvs():
    """The same start: PBVS (camera_in_desired) moves the camera on a shorter path than IBVS."""
    ibvs = _run("tutorial4pts", **{"simulation.duration": 10.0})
    pbvs = _run("tutorial4pts", **{"controller.law": "pbvs", "simulation.duration": 10.0})
    assert _path_length(pbvs.log.pose_WC[:, 4:]) < _path_length(ibvs.log.pose_WC[:, 4:])


@pytest.mark.parametrize("law,changes", [
    ("pbvs", {}),
    ("pbvs", {"controller.pbvs_translation": "target_in_camera"}),
    ("hybrid", {}),
    ("pbvs", {"controller.pose_source": "true"}),
    ("hybrid", {"controller.pose_source": "true"}),
])
def test_rot180z_pose_laws_converge_without_retreat(law, changes):
    result = _run("rot180z", **{"controller.law": law, **changes})
    depths = result.log.depths
    assert result.summary.verdict == "converged", result.summary.reason
    assert depths.max() <= depths[0].max() + 1e-9


def test_rot180z_ibvs_retreats():
    result = _run("rot180z")
    assert result.summary.verdict == "diverged" and "camera retreat" in result.summary.reason
    assert result.log.depths.max() > 3 * result.log.depths[0].max()


def _continuous(name, law, **changes):
    return _run(name, **{"controller.law": law, "controller.period": 0.0, "controller.pose_source": "true",
                         "simulation.duration": 6.0, "simulation.stop_tolerance": 0.0,
                         "simulation.integrator.integration_scheme": "runge_kutta5",
                         "simulation.integrator.accuracy": 1e-12, "simulation.log_period": 0.5, **changes})


@pytest.mark.parametrize("variant", ["camera_in_desired", "target_in_camera"])
def test_continuous_pbvs_error_is_e0_exp_minus_lambda_t(variant):
    result = _continuous("tutorial4pts", "pbvs", **{"controller.pbvs_translation": variant})
    log = result.log
    e = _law_error(log)
    assert np.linalg.norm(e[0]) > 0.3 and log.t[-1] == pytest.approx(6.0)
    np.testing.assert_allclose(e, e[0] * np.exp(-result.scenario.controller.gain * log.t)[:, None], atol=1e-8)


def test_continuous_hybrid_log_depth_ratio_and_theta_u_decay_exponentially():
    """The 2.5-D law: log(Z/Z*) (its third feature) and theta-u (the last three) follow
    e_0 exp(-lambda t); theta-u is also that of the true R_C*C, computed from the log."""
    result = _continuous("tutorial4pts", "hybrid")
    log = result.log
    e = _law_error(log)
    decay = np.exp(-result.scenario.controller.gain * log.t)
    assert abs(e[0, 2]) > 0.1 and np.linalg.norm(e[0, 3:]) > 0.5
    np.testing.assert_allclose(e[:, 2], e[0, 2] * decay, atol=1e-8)
    np.testing.assert_allclose(e[:, 3:], e[0, 3:] * decay[:, None], atol=1e-8)
    X_WD = result.loop.geometry.X_WC_desired
    pose_WD = np.tile(pose_vector_from_rigid_transform(X_WD), (len(log.t), 1))
    theta_u_DC = theta_u_from_quaternion(relative_pose_vectors(pose_WD, log.pose_WC)[:, :4])  # R_C*C
    np.testing.assert_allclose(theta_u_DC, e[:, 3:], atol=1e-8)


ARM_DURATION = {"partitioned": 30.0}  # measured: converges at 22.5 s on puma_eye_to_hand (20 s shipped)


@pytest.mark.parametrize("name", ["puma_eye_in_hand", "puma_eye_to_hand"])
@pytest.mark.parametrize("law", ["pbvs", "hybrid", "partitioned"])
def test_every_law_converges_on_the_arm(name, law):
    changes = {"controller.law": law}
    if law in ARM_DURATION:
        changes["simulation.duration"] = ARM_DURATION[law]
    result = _run(name, **changes)
    assert result.summary.verdict == "converged", result.summary.reason
    assert result.loop.controller.system.get_name() == "servo_controller"
    assert result.summary.final_translation_error < 1e-3
    if law != "partitioned":
        assert result.log.columns()["pose_valid"].min() == 1.0


def test_pose_law_logs_the_estimate_validity_and_rms():
    result = _run("tutorial4pts", **{"controller.law": "hybrid", "simulation.duration": 2.0})
    cols = result.log.columns()
    assert (cols["pose_valid"] == 1).all() and (cols["pose_rms"] < 1e-6).all()
    true = _run("tutorial4pts", **{"controller.law": "hybrid", "simulation.duration": 2.0,
                                   "controller.pose_source": "true"})
    assert "pose_rms" not in true.log.columns()
    # exact pixels: the estimated and the true pose give the same run
    np.testing.assert_allclose(result.log.pose_WC, true.log.pose_WC, atol=1e-9)


def _judge(law_error, pose_valid, reason="", features_error=0.1, tolerance=1e-6, condition=1.0):
    """A RunJudge with its inputs fixed (4 points, all visible): the verdict of one sample."""
    from drake_vs.systems.run_judge import JudgeRules, JudgeTiming, RunJudge

    judge = RunJudge(4, JudgeRules(tolerance, True, 0.5, False, 1e-3), JudgeTiming(0.04), law_error_size=6,
                     with_pose=True)
    context = judge.CreateDefaultContext()
    judge.set_depth_limit(context, 10.0)
    for name, value in (("features", np.full(8, features_error)), ("depths", np.ones(4)), ("valid", np.ones(4)),
                        ("desired_features", np.zeros(8)), ("camera_twist", np.full(6, 0.1)),
                        ("interaction_condition", [condition]), ("law_error", law_error), ("pose_valid", [pose_valid])):
        judge.GetInputPort(name).FixValue(context, np.asarray(value, dtype=float))
    judge.GetInputPort("pose_reason").FixValue(context, reason)
    return judge._judge(context)


def test_the_judge_converges_on_the_law_error_and_stops_on_an_invalid_pose():
    converged = _judge(np.full(6, 1e-7), 1.0)  # the image error is 0.28: the law's error decides
    assert converged.message().startswith("converged: the law's error ||e|| = 2.45e-07")
    invalid = _judge(np.full(6, 1e-7), 0.0, "3 usable points, a pose needs at least 4")
    assert invalid.message() == "pose_invalid: the pose estimate is invalid: 3 usable points, a pose needs at least 4"
    # a law that cannot act reports a zero error with an infinite condition: not converged
    assert _judge(np.zeros(6), 1.0, condition=np.inf).message().startswith("singular")
    # an acting law above the tolerance: the run goes on
    assert _judge(np.full(6, 1e-2), 1.0).message() == ""


def test_a_point_leaving_the_image_invalidates_the_estimated_pose():
    """pbvs_out_of_view with on_feature_loss: continue: three points would keep IBVS going, but
    a pose needs four, so PBVS stops (at 0.6 s, measured) with pose_invalid and the reason."""
    result = _run("pbvs_out_of_view", **{"simulation.on_feature_loss": "continue"})
    s = result.summary
    assert s.verdict == "pose_invalid" and s.reason.endswith("3 usable points, a pose needs at least 4")
    assert result.log.columns()["pose_valid"][-1] == 0.0 and np.isfinite(result.log.twist).all()


def test_a_retreat_names_the_first_of_equally_deep_points():
    """rot180z's points retreat together: the message names the first of those within 1e-9 of
    the deepest, whatever the last bits of rounding say (NaN depths are ignored)."""
    from drake_vs.systems.run_judge import deepest_point

    assert deepest_point([1.0, 3.0, 2.0]) == 1
    assert deepest_point([7.76, 7.0, 7.76 * (1 + 1e-15), 7.76 * (1 - 1e-15)]) == 0
    assert deepest_point([np.nan, 7.76 * (1 - 1e-6), 7.76, 7.76]) == 2
    result = _run("rot180z")  # IBVS's pure retreat: the points' depths differ by rounding only
    depths = result.log.depths[-1]
    assert result.summary.reason.startswith("camera retreat: point 0 at depth")
    assert np.ptp(depths) <= 1e-9 * depths.max()
