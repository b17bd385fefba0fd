"""Batched free-camera runs: each batched system against B copies of its single system, and the
batched diagram against the single-run diagram (same verdicts, trajectories to 1e-9)."""

import contextlib
import os

import numpy as np
import pytest

from drake_vs import kernels
from drake_vs.analysis.region import SweepSpec, region_runs
from drake_vs.control_law import IbvsParameters, ibvs_twist
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.scenario import load_scenario, scenario_with
from drake_vs.simulation import simulate
from drake_vs.studies import LocalPool, comparable, run_sweep
from drake_vs.studies.batched import BatchedExecutor, all_batchable, batchable, simulate_batch
from drake_vs.studies.engine import default_executor
from drake_vs.systems import FreeCamera, PointCamera
from drake_vs.systems.batched_camera import BatchedFreeCamera, BatchedPointCamera
from drake_vs.systems.batched_servo import (
    VERDICT_CODES,
    BatchedIbvsController,
    BatchedRunJudge,
    batched_ibvs_twists,
)
from drake_vs.systems.run_judge import JudgeRules, JudgeTiming, RunJudge

TUTORIAL = load_scenario("tutorial4pts")
K = CameraIntrinsics(fx=800.0, fy=780.0, cx=320.0, cy=240.0, width=640, height=480)
K_BELIEVED = CameraIntrinsics(fx=880.0, fy=700.0, cx=330.0, cy=231.0, width=640, height=480)
P_OP = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])


def _random_poses(rng, B):
    q = rng.normal(size=(B, 4)) * [4, 0.3, 0.3, 1.0]
    q[:, 0] = np.abs(q[:, 0])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.hstack([q, rng.normal(scale=0.2, size=(B, 3)) + [0, 0, -0.8]])


def test_batched_free_camera_is_b_free_cameras_and_holds_an_ended_run(rng):
    B, T = 5, 0.04
    poses = _random_poses(rng, B)
    twists = rng.normal(scale=0.5, size=(B, 6))
    active = np.array([1, 1, 0, 1, 1.0])
    batch = BatchedFreeCamera(poses, T)
    context = batch.CreateDefaultContext()
    batch.GetInputPort("camera_twist").FixValue(context, twists.reshape(-1))
    batch.GetInputPort("active").FixValue(context, active)
    context.SetTime(0.031)
    out = batch.GetOutputPort("camera_pose").Eval(context).reshape(B, 7)
    for b in range(B):
        single = FreeCamera(poses[b], hold_period=T)
        c = single.CreateDefaultContext()
        single.GetInputPort("camera_twist").FixValue(c, twists[b] if active[b] else np.zeros(6))
        c.SetTime(0.031)
        np.testing.assert_allclose(out[b], single.GetOutputPort("camera_pose").Eval(c), atol=1e-14)
    np.testing.assert_allclose(out[2], poses[2] / np.r_[np.linalg.norm(poses[2, :4]) * np.ones(4), np.ones(3)],
                               atol=1e-15)  # the ended run does not move


@pytest.mark.parametrize("believed", [None, K_BELIEVED])
def test_batched_point_camera_is_b_point_cameras(rng, believed):
    B = 6
    poses = _random_poses(rng, B)
    poses[0, 6] = 0.05  # target points behind this camera
    pose_WO = np.array([1.0, 0, 0, 0, 0.0, 0.0, 0.0])
    batch = BatchedPointCamera(P_OP, K, pose_WO, B, image_margin=2.0, believed_intrinsics=believed)
    context = batch.CreateDefaultContext()
    batch.GetInputPort("camera_pose").FixValue(context, poses.reshape(-1))
    features = batch.GetOutputPort("features").Eval(context).reshape(B, -1)
    depths = batch.GetOutputPort("depths").Eval(context).reshape(B, -1)
    visible = batch.GetOutputPort("visible").Eval(context).reshape(B, -1)
    single = PointCamera(P_OP, K, image_margin=2.0, believed_intrinsics=believed)
    c = single.CreateDefaultContext()
    single.GetInputPort("target_pose").FixValue(c, pose_WO)
    for b in range(B):
        single.GetInputPort("camera_pose").FixValue(c, poses[b])
        np.testing.assert_allclose(features[b], single.GetOutputPort("features").Eval(c), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(depths[b], single.GetOutputPort("depths").Eval(c), atol=1e-14)
        np.testing.assert_array_equal(visible[b], single.GetOutputPort("visible").Eval(c))
    assert visible[0].sum() == 0 and visible[1:].sum() > 0


@pytest.mark.parametrize("options", [dict(depth_mode="current"), dict(depth_mode="desired"), dict(depth_mode="mean"),
                                     dict(depth_mode="constant", constant_depth=0.9),
                                     dict(pseudo_inverse="damped", damping=0.3),
                                     dict(max_linear_speed=0.05, max_angular_speed=0.2)])
def test_batched_law_is_the_ibvs_law_per_run(rng, options):
    B = 7
    p = IbvsParameters(gain=0.7, period=0.04, **options)
    s_star = np.array([-0.13, -0.13, 0.13, -0.13, 0.13, 0.13, -0.13, 0.13])
    Z_star = np.full(4, 0.75)
    s = s_star + rng.normal(scale=0.1, size=(B, 8))
    Z = 0.75 + rng.uniform(-0.2, 0.4, size=(B, 4))
    twists, conditions = batched_ibvs_twists(s, Z, s_star, Z_star, p,
                                             BatchedIbvsController(4, 1, p, s_star, Z_star)._L_star)
    singles = [ibvs_twist(s[b], Z[b], s_star, Z_star, p.gain, p.depth_mode, p.pseudo_inverse, p.damping,
                          p.max_linear_speed, p.max_angular_speed, p.constant_depth) for b in range(B)]
    for b, (twist, condition) in enumerate(singles):
        np.testing.assert_allclose(twists[b], twist, rtol=1e-11, atol=1e-14)
        assert conditions[b] == pytest.approx(condition, rel=1e-11)
    # The system (compiled law, and the NumPy batch): an initialization update computes every
    # active run's twist, skips the others.
    active = np.ones(B)
    active[3] = 0
    held = {}
    for path in ("compiled", "lapack", "python"):
        with kernels.python_only() if path == "python" else contextlib.nullcontext():
            controller = BatchedIbvsController(4, B, p, s_star, Z_star, lapack_svd=path == "lapack")
        assert (controller._law_kernel is not None) == (path != "python" and kernels.native is not None)
        context = controller.CreateDefaultContext()
        controller.GetInputPort("features").FixValue(context, s.reshape(-1))
        controller.GetInputPort("depths").FixValue(context, Z.reshape(-1))
        controller.GetInputPort("active").FixValue(context, active)
        update = controller.EvalUniquePeriodicDiscreteUpdate(context)
        held[path] = update.get_vector(0).get_value().reshape(B, 6), update.get_vector(1).get_value()
        np.testing.assert_allclose(np.delete(held[path][0], 3, axis=0), np.delete(twists, 3, axis=0),
                                   rtol=1e-12, atol=1e-16)
        np.testing.assert_array_equal(held[path][0][3], np.zeros(6))
        assert held[path][1][3] == 0.0
    if kernels.native is not None and kernels.native.uses_scipy_lapack():  # the single-run law's bits
        for b in np.flatnonzero(active):
            np.testing.assert_array_equal(held["lapack"][0][b], singles[b][0])
            assert held["lapack"][1][b] == singles[b][1]


def test_batched_law_gives_non_finite_runs_nan(rng):
    """A run whose features or depths make the law undefined gets a NaN twist and condition (the
    judge ends it as non-finite), in both paths; the other runs are unaffected."""
    p = IbvsParameters(gain=0.5, period=0.04)
    s_star = np.array([-0.13, -0.13, 0.13, -0.13, 0.13, 0.13, -0.13, 0.13])
    Z_star = np.full(4, 0.75)
    s = s_star + rng.normal(scale=0.05, size=(3, 8))
    Z = np.full((3, 4), 0.8)
    s[0, 3] = np.nan
    Z[1, 2] = 0.0  # 1/Z infinite
    for path in ("compiled", "lapack", "python"):
        with kernels.python_only() if path == "python" else contextlib.nullcontext():
            controller = BatchedIbvsController(4, 3, p, s_star, Z_star, lapack_svd=path == "lapack")
        context = controller.CreateDefaultContext()
        controller.GetInputPort("features").FixValue(context, s.reshape(-1))
        controller.GetInputPort("depths").FixValue(context, Z.reshape(-1))
        controller.GetInputPort("active").FixValue(context, np.ones(3))
        update = controller.EvalUniquePeriodicDiscreteUpdate(context)
        twists, conditions = update.get_vector(0).get_value().reshape(3, 6), update.get_vector(1).get_value()
        assert np.isnan(twists[:2]).all() and np.isnan(conditions[:2]).all(), path
        expected, condition = ibvs_twist(s[2], Z[2], s_star, Z_star, p.gain)
        np.testing.assert_allclose(twists[2], expected, rtol=1e-12)
        assert conditions[2] == pytest.approx(condition, rel=1e-12)


def test_batched_law_on_rank_deficient_matrices_is_the_pseudo_inverse(rng):
    """Coincident or collinear points: the batch drops the small singular values as the single
    law does (the full-rank rows take the QR path, these the SVD's)."""
    p = IbvsParameters(gain=0.5, period=0.04)
    s_star = np.array([-0.13, -0.13, 0.13, -0.13, 0.13, 0.13, -0.13, 0.13])
    Z_star = np.full(4, 0.75)
    s = s_star + rng.normal(scale=0.05, size=(4, 8))
    s[1] = np.tile([0.02, -0.03], 4)                       # four coincident points: rank 2
    s[2] = np.array([-0.1, 0.0, 0.0, 0.0, 0.1, 0.0, 0.2, 0.0])  # collinear: rank 5
    Z = np.full((4, 4), 0.8)
    twists, conditions = batched_ibvs_twists(s, Z, s_star, Z_star, p, None)
    for b in range(4):
        twist, condition = ibvs_twist(s[b], Z[b], s_star, Z_star, p.gain)
        np.testing.assert_allclose(twists[b], twist, rtol=1e-10, atol=1e-12)
        assert conditions[b] == pytest.approx(condition, rel=1e-6) or conditions[b] > 1e12
    assert conditions[1] > 1e12 and conditions[2] > 1e12


def test_batched_judge_gives_each_run_the_run_judges_verdict(rng):
    n = 4
    rules = JudgeRules(tolerance=1e-3, stop_on_loss=True, gain=0.5, local_minimum=True, min_depth=1e-6)
    s_star = np.array([-0.13, -0.13, 0.13, -0.13, 0.13, 0.13, -0.13, 0.13])
    cases = [  # (features, depths, visible, twist, condition)
        (s_star + 0.05, np.full(n, 0.8), np.ones(n), np.full(6, 0.1), 10.0),                    # none
        (s_star + 1e-4, np.full(n, 0.8), np.ones(n), np.full(6, 0.1), 10.0),                    # converged
        (s_star + 0.05, np.full(n, 0.8), np.array([1, 0, 1, 1.0]), np.full(6, 0.1), 10.0),      # lost
        (s_star + 0.05, np.array([0.8, 9.0, 0.8, 0.8]), np.ones(n), np.full(6, 0.1), 10.0),      # retreat
        (s_star + 0.05, np.full(n, 0.8), np.ones(n), np.full(6, 1e-9), 10.0),                   # local minimum
        (s_star + 0.05, np.full(n, 0.8), np.ones(n), np.full(6, 0.1), 1e9),                     # singular
        (s_star + np.nan, np.full(n, 0.8), np.ones(n), np.full(6, 0.1), 10.0),                  # non-finite
        (s_star + 0.05, np.array([0.8, -0.5, 0.8, 0.8]), np.array([1, 0, 1, 1.0]), np.full(6, 0.1), 10.0),  # behind
    ]
    B = len(cases)
    limits = np.full(B, 5.0)
    judge = BatchedRunJudge(n, B, rules, s_star, limits, 0.04)
    context = judge.CreateDefaultContext()
    for name, k in (("features", 0), ("depths", 1), ("visible", 2), ("camera_twist", 3)):
        judge.GetInputPort(name).FixValue(context, np.concatenate([np.ravel(case[k]) for case in cases]))
    judge.GetInputPort("interaction_condition").FixValue(context, np.array([case[4] for case in cases]))
    context.SetTime(0.4)
    update = judge.EvalUniquePeriodicDiscreteUpdate(context)
    table = update.get_vector(0).get_value().reshape(B, judge.width)
    single = RunJudge(n, rules, JudgeTiming(0.04))
    c = single.CreateDefaultContext()
    single.set_depth_limit(c, 5.0)
    for b, (s, Z, visible, twist, condition) in enumerate(cases):
        for name, value in (("features", s), ("depths", Z), ("valid", visible), ("desired_features", s_star),
                            ("camera_twist", twist), ("interaction_condition", [condition])):
            single.GetInputPort(name).FixValue(c, np.asarray(value, float))
        verdict, _ = single._judge_visual(c)
        code = int(table[b, judge.col["code"]])
        assert (VERDICT_CODES[code] if code else None) == (verdict.value if verdict else None), b
        assert table[b, judge.col["active"]] == (0.0 if verdict else 1.0)
        if verdict:
            assert table[b, judge.col["stop_time"]] == 0.4


def _region_starts(samples, seed=0, rolls=()):
    runs, immediate = region_runs(TUTORIAL, SweepSpec(rolls_deg=rolls, depth_ratios=(1.0,) if rolls else (),
                                                      random_samples=samples, seed=seed, depth_modes=("current",)))
    assert not immediate
    return np.array([run.initial_pose_WC for run in runs])


def _check_agreement(scenario, poses, members=None):
    """Each run of the batch of ``scenario`` from ``poses`` (members: each run's own scenario,
    e.g. with its calibration error, else ``scenario``) against its single run: the same verdict,
    reason, end and steps, the sample times, the camera path to 1e-9.  Returns the verdicts."""
    believed = None
    if members is not None:
        from drake_vs.scenario import believed_intrinsics

        believed = [believed_intrinsics(member) for member in members]
    batch = simulate_batch(scenario, poses, trajectories=True, believed=believed)
    verdicts = []
    for b, (pose, summary, (t, path)) in enumerate(zip(poses, batch.summaries, batch.trajectories)):
        single = simulate(scenario if members is None else members[b], initial_pose_WC=pose)
        s = single.summary
        assert (summary["verdict"], summary["reason"], summary["final_time"], summary["integrator_steps"]) == \
            (s.verdict, s.reason, s.final_time, s.integrator_steps)
        np.testing.assert_array_equal(t, single.log.t)
        np.testing.assert_allclose(path, single.log.pose_WC, atol=1e-9, rtol=0)
        for name in ("final_error_norm", "final_translation_error", "final_rotation_error"):
            assert summary[name] == pytest.approx(getattr(s, name), abs=1e-9)
        for name in ("time_error_below_1e_3", "time_error_below_1e_6"):
            assert summary[name] == getattr(s, name)
        verdicts.append(s.verdict)
    return verdicts


def test_a_batch_agrees_with_the_single_runs():
    # 20 random starts of the region sweep (roll 0-180 deg, depth 0.6-1.8, tilt, offset) and the
    # half turn: they converge, lose features and retreat, each at its own sample.
    verdicts = _check_agreement(TUTORIAL, _region_starts(20, rolls=(30.0, 180.0)))
    assert {"converged", "features_lost", "diverged"} <= set(verdicts)


def test_a_batch_agrees_with_single_runs_for_other_laws_and_a_calibration_error():
    scenario = scenario_with(TUTORIAL, **{"controller.depth": "mean", "controller.pseudo_inverse": "damped",
                                          "controller.damping": 0.01, "controller.max_angular_speed": 0.3,
                                          "sensor.calibration_error.fx_scale": 1.2,
                                          "sensor.calibration_error.cy_offset": -15.0,
                                          "simulation.duration": 15.0, "simulation.stop_tolerance": 1e-2})
    verdicts = _check_agreement(scenario, _region_starts(8, seed=3))
    assert "converged" in verdicts


def test_the_engine_batches_free_camera_runs_and_gets_the_pool_records():
    runs, _ = region_runs(scenario_with(TUTORIAL, **{"simulation.duration": 10.0}),
                          SweepSpec(rolls_deg=(0.0, 90.0), depth_ratios=(0.8, 1.4), random_samples=4,
                                    depth_modes=("current", "desired")))
    assert all_batchable(runs) and isinstance(default_executor(runs), BatchedExecutor)
    batched = run_sweep(runs, progress=False)
    pool = run_sweep(runs, LocalPool(1), progress=False)
    assert batched.executor == "batched diagram (in-process)"
    floats = ("final_error_norm", "final_translation_error", "final_rotation_error")
    for a, b in zip(batched.records, pool.records):
        a, b = comparable(a), comparable(b)
        for name in floats:
            assert a.pop(name) == pytest.approx(b.pop(name), abs=1e-9)
        assert a == b


def test_the_progress_bar_moves_as_the_batch_ends_runs(monkeypatch):
    """A batch's records arrive when the batch ends; the bar follows the runs the judge ends
    while it runs (counts growing to the number of runs), not one jump at the end."""
    from drake_vs.studies import engine

    runs, _ = region_runs(scenario_with(TUTORIAL, **{"simulation.duration": 10.0, "simulation.stop_tolerance": 1e-2}),
                          SweepSpec(rolls_deg=(0.0, 60.0, 150.0), depth_ratios=(0.5, 0.9, 1.6), random_samples=0,
                                    depth_modes=("current",)))
    positions = []

    class RecordingBar:
        n = 0

        def update(self, k):
            self.n += k
            positions.append(self.n)

        def close(self):
            pass

    monkeypatch.setattr("drake_vs.progress.progress_bar", lambda *args, **kwargs: RecordingBar())
    executor = BatchedExecutor()
    outcome = engine.run_sweep(runs, executor, progress=True)
    assert positions[-1] == len(runs) == len(outcome.records) and positions == sorted(positions)
    stop_times = sorted({round(r["final_time"], 9) for r in outcome.records})
    assert len(stop_times) > 2  # the runs end at different samples, and the bar moved at each
    assert len(positions) == len(stop_times) < len(runs)  # (one step per record would be 9 steps)
    assert executor.on_runs_ended is None  # the engine's hook is removed after the sweep


def test_what_cannot_be_batched_is_said_and_runs_one_by_one():
    assert batchable(TUTORIAL) is None
    assert batchable(scenario_with(TUTORIAL, **{"controller.period": 0.0})) == "its law is continuous (controller.period 0)"
    assert batchable(load_scenario("puma_eye_in_hand")) == "it has a robot"
    assert batchable(load_scenario("moving_target")) == "its target moves"
    continuous = scenario_with(TUTORIAL, **{"controller.period": 0.0, "simulation.duration": 2.0})
    from drake_vs.studies import Run

    runs = [Run("a", continuous), Run("b", TUTORIAL, {"simulation.duration": 2.0})]
    assert not all_batchable(runs)
    outcome = run_sweep(runs, BatchedExecutor(), progress=False)  # the continuous one runs alone
    alone = simulate(continuous).summary
    assert outcome.records[0]["reason"] == alone.reason and outcome.records[0]["worker"].endswith(":batched") is False


@pytest.mark.skipif(os.environ.get("DRAKE_VS_SLOW_TESTS") != "1", reason="slow: DRAKE_VS_SLOW_TESTS=1 (5 min of CPU)")
def test_the_1000_run_region_sweep_batched_agrees_with_single_runs():
    verdicts = _check_agreement(TUTORIAL, _region_starts(1000))
    assert len(verdicts) == 1000


K_BELIEVED_2 = CameraIntrinsics(fx=760.0, fy=820.0, cx=300.0, cy=250.0, width=640, height=480)


def test_a_batched_point_camera_with_a_belief_per_run_is_each_runs_point_camera(rng):
    B = 4
    poses = _random_poses(rng, B)
    pose_WO = np.array([1.0, 0, 0, 0, 0.0, 0.0, 0.0])
    beliefs = [K_BELIEVED, None, K_BELIEVED_2, K]  # None and K itself: no calibration error
    batch = BatchedPointCamera(P_OP, K, pose_WO, B, image_margin=2.0, believed_intrinsics=beliefs)
    context = batch.CreateDefaultContext()
    batch.GetInputPort("camera_pose").FixValue(context, poses.reshape(-1))
    features = batch.GetOutputPort("features").Eval(context).reshape(B, -1)
    visible = batch.GetOutputPort("visible").Eval(context).reshape(B, -1)
    for b, believed in enumerate(beliefs):
        single = PointCamera(P_OP, K, image_margin=2.0, believed_intrinsics=None if believed is K else believed)
        c = single.CreateDefaultContext()
        single.GetInputPort("target_pose").FixValue(c, pose_WO)
        single.GetInputPort("camera_pose").FixValue(c, poses[b])
        np.testing.assert_allclose(features[b], single.GetOutputPort("features").Eval(c), rtol=1e-13, atol=1e-13)
        np.testing.assert_array_equal(visible[b], single.GetOutputPort("visible").Eval(c))
    with pytest.raises(ValueError, match="3 believed intrinsics for a batch of 4"):
        BatchedPointCamera(P_OP, K, pose_WO, B, believed_intrinsics=beliefs[:3])


def test_the_batched_law_with_a_goal_per_run_is_the_ibvs_law_per_run(rng):
    B = 5
    p = IbvsParameters(gain=0.7, period=0.04, depth_mode="mean")
    s_star = np.array([-0.13, -0.13, 0.13, -0.13, 0.13, 0.13, -0.13, 0.13]) + rng.normal(scale=0.02, size=(B, 8))
    Z_star = np.full(4, 0.75)
    s = s_star + rng.normal(scale=0.1, size=(B, 8))
    Z = 0.75 + rng.uniform(-0.2, 0.4, size=(B, 4))
    singles = [ibvs_twist(s[b], Z[b], s_star[b], Z_star, p.gain, p.depth_mode) for b in range(B)]
    active = np.ones(B)
    active[1] = 0
    for path in ("compiled", "python"):
        with kernels.python_only() if path == "python" else contextlib.nullcontext():
            controller = BatchedIbvsController(4, B, p, s_star, Z_star)
        context = controller.CreateDefaultContext()
        controller.GetInputPort("features").FixValue(context, s.reshape(-1))
        controller.GetInputPort("depths").FixValue(context, Z.reshape(-1))
        controller.GetInputPort("active").FixValue(context, active)
        update = controller.EvalUniquePeriodicDiscreteUpdate(context)
        twists, conditions = update.get_vector(0).get_value().reshape(B, 6), update.get_vector(1).get_value()
        for b in np.flatnonzero(active):
            np.testing.assert_allclose(twists[b], singles[b][0], rtol=1e-12, atol=1e-15, err_msg=path)
            assert conditions[b] == pytest.approx(singles[b][1], rel=1e-12)
        np.testing.assert_array_equal(twists[1], np.zeros(6))


def test_a_batch_of_calibration_errors_agrees_with_the_single_runs():
    """Runs that differ in the intrinsics their controllers believe (two robustness levels, three
    sign draws each, from the scenario's start and from two region starts): each batched run is
    its single run (verdict, reason, steps, sample times; camera poses to 1e-9)."""
    from drake_vs.studies.robustness import calibration_overrides, trial_signs

    scenario = scenario_with(TUTORIAL, **{"simulation.duration": 12.0, "simulation.stop_tolerance": 1e-4})
    scenarios = [scenario_with(scenario, **calibration_overrides(scenario, eps, signs))
                 for eps in (0.1, 0.4) for signs in trial_signs(3, seed=2)]
    start = simulate(scenario).log.pose_WC[0]
    poses = np.vstack([np.tile(start, (len(scenarios), 1)), _region_starts(2, seed=5)])
    scenarios += scenarios[:2]
    verdicts = _check_agreement(scenario, poses, scenarios)
    assert len(set(verdicts)) >= 2  # converged and timed out (or lost) runs in one batch


def test_the_engine_batches_runs_that_differ_in_calibration_and_gets_the_pool_records():
    from drake_vs.studies import Run
    from drake_vs.studies.robustness import calibration_overrides, trial_signs

    scenario = scenario_with(TUTORIAL, **{"simulation.duration": 6.0})
    runs = [Run(f"{eps}/{j}", scenario, calibration_overrides(scenario, eps, signs))
            for eps in (0.05, 0.2) for j, signs in enumerate(trial_signs(3, seed=4))]
    assert all_batchable(runs) and isinstance(default_executor(runs), BatchedExecutor)
    batched = run_sweep(runs, BatchedExecutor(), progress=False)
    pool = run_sweep(runs, LocalPool(1), progress=False)
    assert all(r["worker"].endswith(":batched") for r in batched.records)
    for a, b in zip(batched.records, pool.records):
        a, b = comparable(a), comparable(b)
        for name in ("final_error_norm", "final_translation_error", "final_rotation_error"):
            assert a.pop(name) == pytest.approx(b.pop(name), abs=1e-9)
        assert a == b


@pytest.mark.parametrize("law", ["pbvs", "hybrid"])
def test_a_batch_of_a_pose_law_agrees_with_the_single_runs(law):
    """pbvs and hybrid with the estimated pose: runs of calibration errors (the study's) and of
    region starts in one batch, each its single run (verdict, reason, steps, sample times; camera
    poses to 1e-9)."""
    from drake_vs.studies.robustness import calibration_overrides, trial_signs

    scenario = scenario_with(TUTORIAL, **{"controller.law": law, "simulation.duration": 8.0,
                                          "simulation.stop_tolerance": 1e-2})
    assert batchable(scenario) is None
    scenarios = [scenario_with(scenario, **calibration_overrides(scenario, eps, signs))
                 for eps in (0.05, 0.4) for signs in trial_signs(3, seed=0)]
    start = simulate(scenario).log.pose_WC[0]
    poses = np.vstack([np.tile(start, (len(scenarios), 1)), _region_starts(3, seed=1)])
    scenarios += [scenario] * 3
    verdicts = _check_agreement(scenario, poses, scenarios)
    assert len(set(verdicts)) >= 2


def test_pose_laws_that_are_not_batched_say_why():
    pbvs = scenario_with(TUTORIAL, **{"controller.law": "pbvs"})
    assert batchable(scenario_with(pbvs, **{"controller.pose_source": "true"})) == \
        "its pose law uses the true pose (controller.pose_source: true)"
    assert batchable(scenario_with(pbvs, **{"controller.depth": "mean"})) == "its pose law's depth mode is mean"
    assert batchable(scenario_with(pbvs, **{"controller.pbvs_translation": "target_in_camera"})) is None
    hybrid = scenario_with(TUTORIAL, **{"controller.law": "hybrid"})
    assert batchable(scenario_with(hybrid, **{"controller.reference_point": 2})) == \
        "its hybrid reference point is a target point"
    assert batchable(scenario_with(TUTORIAL, **{"controller.law": "partitioned"})) == "its law is partitioned"


def test_the_batched_linear_pose_starts_are_the_single_ones(rng):
    """The four-point homography starts on arrays against the single homography_pose (to
    rounding), and their nearest rotations against the SVD's."""
    from drake_vs.pose import PoseTarget
    from drake_vs.pose.linear import homography_pose_python, nearest_rotation
    from drake_vs.se3 import rotation_matrix_from_quaternion
    from drake_vs.systems.batched_pose_servo import homography_starts, nearest_rotations

    geometry = PoseTarget(P_OP).geometry(None)
    B = 40
    poses = _random_poses(rng, B)
    R = rotation_matrix_from_quaternion(poses[:, :4])
    p_CP = np.einsum("bij,nj->bni", R, P_OP) + np.array([0.0, 0.0, 0.9]) + rng.normal(scale=0.1, size=(B, 1, 3))
    xy = p_CP[:, :, :2] / p_CP[:, :, 2:] * [1.4, 0.7] + [0.04, -0.02]  # seen through wrong intrinsics
    ok, R_CO, p_CO = homography_starts(geometry, xy)
    assert ok.all()
    for b in range(B):
        R_single, p_single = homography_pose_python(geometry, xy[b])
        np.testing.assert_allclose(R_CO[b], R_single, atol=1e-12)
        np.testing.assert_allclose(p_CO[b], p_single, atol=1e-12)
    M = rng.normal(size=(B, 3, 3))
    M[np.linalg.det(M) < 0, :, 0] *= -1.0
    nearest = nearest_rotations(M)
    for b in range(B):
        np.testing.assert_allclose(nearest[b], nearest_rotation(M[b]), atol=1e-13)


@pytest.mark.parametrize("configuration", [dict(law="pbvs"), dict(law="pbvs", depth_mode="desired"),
                                           dict(law="pbvs", pbvs_translation="target_in_camera"),
                                           dict(law="hybrid"), dict(law="hybrid", depth_mode="mean"),
                                           dict(law="pbvs", max_linear_speed=0.02, discretization="exact_hold")],
                         ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()))
def test_the_batched_pose_law_is_the_servo_controllers_per_run(rng, configuration):
    """BatchedPoseServo.law on B random poses (some invalid, some runs inactive) against the
    single ServoController's law and feature_error on each run's pose, its inputs fixed by port
    name: the same twist, condition and error (bit for bit with the compiled law; to 1e-12 on
    the Python path); an inactive run keeps zeros and an infinite condition."""
    from drake_vs import kernels
    from drake_vs.features import ServoParameters
    from drake_vs.intrinsics import CameraIntrinsics
    from drake_vs.systems.batched_pose_servo import BatchedPoseServo
    from drake_vs.systems.servo_controller import ServoController

    parameters = ServoParameters(gain=0.6, period=0.04, **configuration)
    B, n = 12, len(P_OP)
    K = CameraIntrinsics(800.0, 800.0, 319.5, 239.5, 640, 480)
    desired = _random_poses(rng, B)
    desired[:, 6] += 0.8
    poses = _random_poses(rng, B)
    poses[:, 6] += 0.9
    valid = rng.uniform(size=B) > 0.2
    rows = np.flatnonzero(rng.uniform(size=B) > 0.25)
    for python in (False, True):
        with kernels.python_only() if python else contextlib.nullcontext():
            batch = BatchedPoseServo(P_OP, [K] * B, desired, parameters)
            single = ServoController(n, parameters, target_points=P_OP)
        assert (batch._law_kernel is None) == python
        twists, conditions, errors = batch.law(poses, valid, rows)
        context = single.CreateDefaultContext()
        for name, value in (("features", np.zeros(2 * n)), ("depths", np.ones(n)), ("desired_features", np.zeros(2 * n)),
                            ("desired_depths", np.ones(n)), ("feature_valid", np.ones(n))):
            single.GetInputPort(name).FixValue(context, value)
        for b in range(B):
            if b not in rows:
                assert not twists[b].any() and not errors[b].any() and conditions[b] == np.inf
                continue
            single.GetInputPort("pose_CO").FixValue(context, poses[b])
            single.GetInputPort("pose_valid").FixValue(context, [float(valid[b])])
            single.GetInputPort("desired_pose_CO").FixValue(context, desired[b])
            twist, condition = single.compute_law(context)
            error = single.feature_error_output.Eval(context)
            if python:
                np.testing.assert_allclose(twists[b], twist, rtol=1e-12, atol=1e-15)
                np.testing.assert_allclose(errors[b], error, rtol=1e-12, atol=1e-15)
            else:
                np.testing.assert_array_equal(twists[b], twist)
                np.testing.assert_array_equal(errors[b], error)
            assert conditions[b] == pytest.approx(condition, rel=1e-12)
            assert valid[b] or (conditions[b] == np.inf and not twists[b].any())


def test_a_batch_member_is_the_scenario_with_its_calibration_error():
    from drake_vs.scenario import scenario_to_yaml
    from drake_vs.studies.batched import split_calibration, with_calibration

    overrides = {"controller.law": "pbvs", "sensor.calibration_error.fx_scale": 1.2,
                 "sensor.calibration_error.cy_offset": -9.6}
    shared, calibration = split_calibration(overrides)
    assert shared == {"controller.law": "pbvs"} and len(calibration) == 2
    base = scenario_with(TUTORIAL, **shared)
    assert scenario_to_yaml(with_calibration(base, calibration)) == scenario_to_yaml(scenario_with(TUTORIAL, **overrides))
    assert base.sensor.calibration_error.fx_scale == 1.0  # the shared scenario is not changed
    with pytest.raises(ValueError, match="must be positive"):
        with_calibration(base, {"sensor.calibration_error.fy_scale": -1.0})


def test_batches_shared_between_processes_give_the_in_process_records(monkeypatch):
    from drake_vs.studies import Run, batched
    from drake_vs.studies.robustness import calibration_overrides, trial_signs

    scenario = scenario_with(TUTORIAL, **{"simulation.duration": 2.0})
    runs = [Run(f"{law}/{j}", scenario, {"controller.law": law, **calibration_overrides(scenario, 0.1, signs)})
            for law in ("ibvs", "pbvs") for j, signs in enumerate(trial_signs(2, seed=1))]
    here = run_sweep(runs, BatchedExecutor(), progress=False)
    small = run_sweep(runs, BatchedExecutor(processes=2), progress=False)  # too little work to spawn for
    assert len({r["worker"] for r in small.records}) == 1
    monkeypatch.setattr(batched, "MIN_SPAWNED_COST", 0)
    shared = run_sweep(runs, BatchedExecutor(processes=2), progress=False)
    assert shared.executor == "batched diagrams on up to 2 processes"
    assert [comparable(r) for r in shared.records] == [comparable(r) for r in here.records]
    assert len({r["worker"] for r in shared.records}) == 2  # this process and a spawned one
