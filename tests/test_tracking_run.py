"""Executing a plan (issue 10, seed 001 section 6.5): ``drake-vs simulate plan_sim1`` plans and
tracks the plan with IBVS and feed-forward through the Puma's arm loop (ideal camera), and
tracking the raw Kalman reference instead lets a feature leave the image (seed Fig. 6.11).

Measured here (this machine): plan_sim1 tracks with an RMS image error of 0.41 px during the
plan (2.57 px at most, at the step where the plan meets the field-of-view bound), ends 0.035 px
and 0.014 mm from the plan's end, and converges at 3.63 s (the plan ends at 2.4 s); about 4 s of
wall time for the run.  Its raw reference loses point 0 above the image at 2.37 s."""

import json

import numpy as np
import pytest

from drake_vs import Verdict
from drake_vs.run_log import read_log_csv
from drake_vs.scenario import ScenarioError, load_scenario, scenario_with
from drake_vs.scenario_planning import tracking_plan
from drake_vs.simulation import simulate
from drake_vs.systems.run_judge import JudgeRules, JudgeTiming, RunJudge
from drake_vs.tracking_report import tracking_metrics

from conftest import assert_png_drawn


@pytest.fixture(scope="module")
def sim1_run(tmp_path_factory):
    """``drake-vs simulate plan_sim1`` into a folder: (folder, printed text)."""
    import contextlib
    import io

    from drake_vs.cli import main

    out = tmp_path_factory.mktemp("plan_sim1")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["simulate", "plan_sim1", "--out", str(out)]) == 0
    return out, printed.getvalue()


def test_simulate_plan_sim1_tracks_the_plan_to_under_half_a_pixel(sim1_run):
    out, printed = sim1_run
    summary = json.loads((out / "summary.json").read_text())
    tracking = summary["extra"]["tracking"]
    assert summary["verdict"] == "converged"
    assert tracking["source"] == "plan"
    assert tracking["final_px"] < 0.5                 # the target (measured 0.035 px)
    assert tracking["rms_px"] < 1.0                   # measured 0.41 px
    assert tracking["final_position_error_m"] < 1e-3  # measured 0.014 mm
    assert tracking["lowest_margin_px"] > 0           # no feature left the image
    assert "tracking   plan (2.40 s): RMS" in printed
    assert_png_drawn(out / "tracking.png")


def test_a_stiff_joint_servo_approaches_the_kinematic_tracking(sim1_run):
    """The same law on the arm's exact kinematics with a perfect joint servo
    (``track_kinematically``, computed without Drake) is what the arm loop tends to as its
    joint servo stiffens: measured RMS 0.073 px kinematic, 0.099 px at kp = 4e4, kd = 400
    (200 rad/s), 0.41 px at the default kp = 400, kd = 40 (20 rad/s)."""
    from drake_vs.planning.kinematic_tracking import track_kinematically
    from drake_vs.planning.trajectory import seed_gains

    out, _ = sim1_run
    default = json.loads((out / "summary.json").read_text())["extra"]["tracking"]
    scenario = load_scenario("plan_sim1")
    plan = tracking_plan(scenario)
    assert default["gains_per_s"] == pytest.approx(list(seed_gains(scenario.controller.period)))
    kinematic = track_kinematically(plan, default["gains_per_s"]).rms_during_plan()
    stiff = simulate(scenario_with(scenario, **{"robot.kp": 4.0e4, "robot.kd": 400.0, "simulation.duration": 4.0}))
    stiff_rms = tracking_metrics(stiff.loop, stiff.log)["rms_px"]
    assert abs(stiff_rms - kinematic) < 0.05
    assert default["rms_px"] - kinematic > 0.2


def test_convergence_is_not_declared_before_the_plans_end(sim1_run):
    out, _ = sim1_run
    summary = json.loads((out / "summary.json").read_text())
    log = read_log_csv(out / "log.csv")
    plan_end = summary["extra"]["tracking"]["plan_end_s"]
    assert summary["final_time"] >= plan_end
    # The tracking error was below the tolerance long before the end: the judge waited.
    n = sum(1 for c in log if c.startswith("xi_x"))
    e = np.column_stack([log[f"{a}{i}"] - log[f"xi_{a}{i}"] for i in range(n) for a in "xy"])
    early = log["t"] < plan_end - 0.1
    assert (np.linalg.norm(e[early], axis=1) < load_scenario("plan_sim1").simulation.stop_tolerance).any()


def test_the_logged_xi_is_the_plan_at_its_knots(sim1_run):
    """The log's xi(t) columns are the plan's pixels at each row time (the rows are the frames,
    the plan's knots are the frames), and its normalized columns the same through the intrinsics."""
    out, _ = sim1_run
    log = read_log_csv(out / "log.csv")
    scenario = load_scenario("plan_sim1")
    plan = tracking_plan(scenario)
    K = len(plan.t)
    rows = np.rint(log["t"] / plan.period).astype(int)
    knots = rows[rows < K]
    xi = np.stack([np.column_stack([log[f"xi_u{i}"], log[f"xi_v{i}"]]) for i in range(plan.num_points)], axis=1)
    np.testing.assert_allclose(xi[: len(knots)], plan.features[knots], atol=1e-7)
    np.testing.assert_allclose(xi[len(knots):], np.broadcast_to(plan.features[-1], xi[len(knots):].shape), atol=1e-7)
    intrinsics = plan.workcell.intrinsics
    normalized = np.stack([np.column_stack([log[f"xi_x{i}"], log[f"xi_y{i}"]]) for i in range(plan.num_points)], axis=1)
    np.testing.assert_allclose(intrinsics.normalized_to_pixel(normalized), xi, atol=1e-6)


def test_tracking_the_raw_reference_lets_a_feature_leave_the_image():
    """Seed Fig. 6.11: without the optimization step the Simulation 1 reference leaves the field
    of view (two of its demonstrations do), and the run stops on a lost feature; the plan's run
    keeps every feature inside (test above)."""
    scenario = scenario_with(load_scenario("plan_sim1"), **{"planning.track": "reference", "simulation.duration": 4.0})
    result = simulate(scenario)
    assert result.summary.verdict == Verdict.FEATURES_LOST.value
    assert "outside the image" in result.summary.reason
    metrics = tracking_metrics(result.loop, result.log)
    assert metrics["source"] == "reference"
    assert metrics["lowest_margin_px"] < 0
    assert result.log.t[-1] < metrics["plan_end_s"]


def test_tracking_through_the_rendered_camera_and_the_dot_tracker():
    """The plan through Drake's rendered camera and the dot tracker (the 6-dot object of radius
    4 mm, about 9 px in the image: the plan's field of view moved to 25 px inside the image so
    that the whole dot stays in it).  The issue's targets: final image error under 2 px and
    object position error under 2 mm.  Measured: 0.12 px (dot tracker; true projections
    within 0.2 px), 0.06 mm, RMS 0.71 px during the plan; about 30 s of wall time."""
    scenario = scenario_with(load_scenario("plan_sim1"), **{
        "sensor.kind": "rendered", "sensor.target_model": "target_object_6dots", "sensor.latency": 0.001,
        "simulation.stop_tolerance": 2e-4, "simulation.duration": 6.0, "planning.image_margin_px": 25.0})
    result = simulate(scenario)
    assert result.summary.verdict == Verdict.CONVERGED.value
    metrics = tracking_metrics(result.loop, result.log)
    assert metrics["final_px"] < 2.0
    assert metrics["true_final_px"] < 2.0
    assert metrics["final_position_error_m"] < 2e-3
    assert metrics["lowest_margin_px"] > 0


def test_a_saved_plan_is_tracked_like_the_plan_made_on_the_fly(tmp_path):
    from drake_vs.planning import write_plan

    scenario = load_scenario("plan_sim2")
    write_plan(tracking_plan(scenario), tmp_path / "saved", plot=False)
    short = {"simulation.duration": 1.0}
    on_the_fly = simulate(scenario_with(scenario, **short))
    saved = simulate(scenario_with(scenario, **short, **{"planning.plan_file": str(tmp_path / "saved")}))
    for name in ("u0", "v5", "vx", "wz", "xi_u3", "q2"):
        np.testing.assert_allclose(saved.log.columns()[name], on_the_fly.log.columns()[name], rtol=0, atol=1e-9)


def test_a_missing_plan_file_names_the_field(tmp_path):
    with pytest.raises(ScenarioError, match=r"planning.plan_file: no plan at .*nowhere"):
        scenario_with(load_scenario("plan_sim1"), **{"planning.plan_file": str(tmp_path / "nowhere")})


def test_bad_tracking_fields_name_the_field():
    base = load_scenario("plan_sim1")
    with pytest.raises(ScenarioError, match=r"planning.track: 'plans' is not one of plan, reference, none"):
        scenario_with(base, **{"planning.track": "plans"})
    with pytest.raises(ScenarioError, match=r"planning.tracking_gains\[0\]: 2.5 per control sample is outside"):
        scenario_with(base, **{"planning.tracking_gains": [2.5, 0.1]})
    with pytest.raises(ScenarioError, match=r"planning.tracking_gains: give 2 gains"):
        scenario_with(base, **{"planning.tracking_gains": [0.5]})
    with pytest.raises(ScenarioError, match=r"planning.tracking_switch_fraction: 1 is outside its range"):
        scenario_with(base, **{"planning.tracking_switch_fraction": 1.0})


def test_the_judge_waits_for_converge_after():
    """RunJudge alone, inputs fixed by port name: a zero error is converged only from
    ``converge_after`` on (the first judged instant at or after it)."""
    from pydrake.systems.analysis import Simulator

    n = 3
    rules = JudgeRules(tolerance=1e-4, stop_on_loss=True, gain=1.0, local_minimum=True, min_depth=0.01,
                       converge_after=0.45)
    judge = RunJudge(n, rules, JudgeTiming(0.1))
    simulator = Simulator(judge)
    context = simulator.get_mutable_context()
    s = np.array([0.1, 0.0, -0.1, 0.05, 0.0, 0.1])
    for name, value in dict(features=s, depths=np.ones(n), valid=np.ones(n), desired_features=s,
                            camera_twist=np.zeros(6), interaction_condition=[10.0]).items():
        judge.GetInputPort(name).FixValue(context, value)
    simulator.Initialize()
    status = simulator.AdvanceTo(2.0)
    assert status.message().startswith("converged")
    assert context.get_time() == pytest.approx(0.5)
