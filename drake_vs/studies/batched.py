"""Batched free-camera runs: B runs of one free-camera scenario (one law; each its own start pose
and, optionally, its own intrinsic calibration error: the intrinsics its controller believes,
hence its own desired features) in one Drake diagram, integrated by Drake's Simulator like the
single-run diagram.

::

    BatchedFreeCamera ─camera_pose (7B)─► BatchedPointCamera ─features, depths, visible─►
          ▲   ▲                                   BatchedIbvsController ─camera_twist (6B)─┐
          │   └──────────── active (B) ◄── BatchedRunJudge ◄──── twist, condition ────────┤
          └─────────────────────────────────────────────────────────────────────────────────┘

Every system updates at the controller's samples ``k T`` (the camera's exact hold, the law, the
judge), reading the state of before, as the single loop does; a run the judge ends is masked
out (its camera stays where the run ended, its law and judge skip it).  The diagram stops when
every run has ended, or at the single run's end time.

:func:`simulate_batch` gives one summary per run (the verdict and reason the single run would
give, its final errors and times) and optionally the camera trajectories; :class:`BatchedExecutor`
is the sweep engine's executor for such runs.  :func:`batchable` says whether a scenario can be
batched: a free camera with an ideal sensor, a sampled law (IBVS, or pbvs / hybrid in their
closed form with the estimated pose: :func:`~drake_vs.systems.batched_pose_servo.pose_law_batchable`),
the exact hold, a still target, and features lost ending the run (``on_feature_loss: stop``).

The pose laws' batch (:class:`~drake_vs.systems.batched_pose_servo.BatchedPoseServo`) puts the
pose estimate and the law in one system whose ``law_error`` and ``pose_valid`` the judge also
reads (the single loop's PoseEstimator, ServoController and RunJudge with ``law_error``)::

    BatchedPointCamera ─features, visible─► BatchedPoseServo ─camera_twist─► BatchedFreeCamera
                                                  └─ interaction_condition, law_error, pose_valid ─► BatchedRunJudge

**Calibration errors.**  Runs that differ in ``sensor.calibration_error`` (fx_scale, fy_scale,
cx_offset, cy_offset) share a batch: as in the single-run loop, the camera projects with the
true intrinsics (what is visible, the depths), each run's features are read through its
believed intrinsics ``K_b^-1 K (x, y)``, and its goal ``s*_b`` is what the true camera sees at
the goal read through the same belief (:func:`~drake_vs.loops.parts.desired_measurement`);
``Z*`` does not depend on the belief.

**Metrics.**  A run's ``metrics`` callable is computed here when it says it reads only the
camera trajectory (an attribute ``from_poses = True``): it is given a :class:`PoseResult`
whose ``log`` has ``t``, ``pose_WC``, ``pose_WO``, ``p_OP`` (and ``pose_CO``, ``p_CO``), the
rows the single run logs, and whose ``loop`` has ``scenario``, ``geometry``, ``intrinsics``
and ``believed_intrinsics``.  Other metrics make their runs go one by one.
"""

from __future__ import annotations

import functools
import os
import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import LogVectorOutput

from drake_vs.loops.parts import desired_measurement, desired_pose_vector
from drake_vs.projection import DEFAULT_MIN_DEPTH
from drake_vs.scenario import (
    Scenario,
    believed_intrinsics,
    derive_geometry,
    ibvs_parameters,
    make_intrinsics,
    scenario_with,
    servo_parameters,
    target_points,
)
from drake_vs.se3 import pose_vector_from_rigid_transform, relative_pose_vectors, rotation_angle_between
from drake_vs.systems.batched_camera import BatchedFreeCamera, BatchedPointCamera
from drake_vs.systems.batched_pose_servo import BatchedPoseServo, pose_law_batchable
from drake_vs.systems.batched_servo import (
    JUDGE_COLUMNS,
    LAW_NON_FINITE,
    LOCAL_MINIMUM_RATIO,
    LOST,
    NON_FINITE,
    POSE_INVALID,
    RETREAT,
    SINGULAR,
    SINGULAR_CONDITION,
    VERDICT_CODES,
    BatchedIbvsController,
    BatchedRunJudge,
)
from drake_vs.systems.run_judge import JudgeRules, deepest_point

#: Largest batch one diagram holds (bigger sweeps are split).
MAX_BATCH = 4096
#: Least work (run-samples, a pose law's counted three times) a spawned process of
#: ``BatchedExecutor(processes=N)`` must get: about 2 s of batch, against the 1-3 s its start-up
#: (importing pydrake) costs.
MIN_SPAWNED_COST = 250_000


def batchable(scenario: Scenario) -> str | None:
    """None when the scenario's runs can be batched, else why not."""
    sim, controller = scenario.simulation, scenario.controller
    law = getattr(controller, "law", "ibvs")
    checks = (
        (scenario.robot is None, "it has a robot"),
        (scenario.sensor.kind == "ideal", f"its sensor is {scenario.sensor.kind}"),
        (law in ("ibvs", "pbvs", "hybrid"), f"its law is {law}"),
        (law == "ibvs" or not controller.true_pose, "its pose law uses the true pose (controller.pose_source: true)"),
        (controller.period > 0, "its law is continuous (controller.period 0)"),
        (sim.camera_motion == "exact_hold", f"its camera motion is {sim.camera_motion}"),
        (scenario.target.twist is None, "its target moves"),
        (sim.on_feature_loss == "stop", "it continues on feature loss"),
    )
    for ok, why in checks:
        if not ok:
            return why
    return None if law == "ibvs" else pose_law_batchable(servo_parameters(scenario))


@dataclass
class BatchedLoop:
    """The batched diagram and its systems; ``end_time`` as the single loop's."""

    scenario: Scenario
    diagram: object
    camera: BatchedFreeCamera
    point_camera: BatchedPointCamera
    controller: BatchedIbvsController | BatchedPoseServo
    judge: BatchedRunJudge
    pose_log: object | None
    desired_pose_CO: np.ndarray
    pose_WO: np.ndarray
    period: float
    end_time: float


def build_batched_loop(scenario: Scenario, initial_poses_WC, log_poses: bool = False,
                       believed=None) -> BatchedLoop:
    """The batched diagram of ``scenario`` for B start poses ``initial_poses_WC`` (B, 7) (the
    pose vectors of C in W).  ``believed``: None (every run believes the scenario's intrinsics),
    or B :class:`~drake_vs.intrinsics.CameraIntrinsics`, the intrinsics each run's controller
    believes (see the module docstring)."""
    why = batchable(scenario)
    if why is not None:
        raise ValueError(f"{scenario.source}: cannot batch this scenario: {why}")
    poses = np.atleast_2d(np.asarray(initial_poses_WC, dtype=float))
    intrinsics = make_intrinsics(scenario)
    geometry = derive_geometry(scenario)
    p_OP = target_points(scenario)
    pose_law = scenario.controller.law != "ibvs"
    parameters = servo_parameters(scenario) if pose_law else ibvs_parameters(scenario)
    sim = scenario.simulation
    B, n, T = len(poses), len(p_OP), parameters.period
    pose_WO = pose_vector_from_rigid_transform(geometry.X_WO)
    if believed is None and pose_law:
        believed = [believed_intrinsics(scenario)] * B
    if believed is None:
        believed = believed_intrinsics(scenario)
        s_star, Z_star = desired_measurement(geometry, p_OP, intrinsics, believed)
        believed_map = None if believed is intrinsics else believed
    else:
        believed = [intrinsics if k is None or k == intrinsics else k for k in believed]
        if len(believed) != B:
            raise ValueError(f"build_batched_loop: {len(believed)} believed intrinsics for {B} start poses")
        distinct = {k: desired_measurement(geometry, p_OP, intrinsics, k) for k in dict.fromkeys(believed)}
        goals = [distinct[k] for k in believed]
        s_star, Z_star = np.stack([g[0] for g in goals]), goals[0][1]  # Z* is the true camera's
        believed_map = [None if k is intrinsics else k for k in believed]

    builder = DiagramBuilder()
    camera = builder.AddNamedSystem("batched_free_camera", BatchedFreeCamera(poses, T))
    point_camera = builder.AddNamedSystem("batched_point_camera", BatchedPointCamera(
        p_OP, intrinsics, pose_WO, B, image_margin=sim.image_margin, believed_intrinsics=believed_map))
    if pose_law:  # each run's desired pose: the estimate from the desired image through its belief
        distinct = {k: desired_pose_vector(scenario, geometry, p_OP, intrinsics, k) for k in dict.fromkeys(believed)}
        desired = [distinct[k] for k in believed]
        controller = builder.AddNamedSystem("batched_pose_servo", BatchedPoseServo(p_OP, believed, desired, parameters))
    else:
        controller = builder.AddNamedSystem("batched_ibvs_controller",
                                            BatchedIbvsController(n, B, parameters, s_star, Z_star))
    _, Z0, _ = point_camera.project(camera.initial_poses_WC)
    limits = sim.max_depth_ratio * np.maximum(Z0.max(axis=1), Z_star.max())
    rules = JudgeRules(tolerance=sim.stop_tolerance, stop_on_loss=True, gain=scenario.controller.gain,
                       local_minimum=not pose_law, min_depth=DEFAULT_MIN_DEPTH)
    judge = builder.AddNamedSystem("batched_run_judge", BatchedRunJudge(n, B, rules, s_star, limits, T,
                                                                        pose_law=pose_law))
    builder.Connect(camera.camera_pose_output, point_camera.camera_pose_input)
    builder.Connect(point_camera.features_output, controller.features_input)
    if pose_law:
        builder.Connect(point_camera.visible_output, controller.visible_input)
        builder.Connect(controller.law_error_output, judge.law_error_input)
        builder.Connect(controller.pose_valid_output, judge.pose_valid_input)
    else:
        builder.Connect(point_camera.depths_output, controller.depths_input)
    for port in ("features", "depths", "visible"):
        builder.Connect(point_camera.GetOutputPort(port), judge.GetInputPort(port))
    builder.Connect(controller.camera_twist_output, judge.camera_twist_input)
    builder.Connect(controller.interaction_condition_output, judge.interaction_condition_input)
    builder.Connect(controller.camera_twist_output, camera.camera_twist_input)
    builder.Connect(judge.active_output, camera.active_input)
    builder.Connect(judge.active_output, controller.active_input)
    pose_log = LogVectorOutput(camera.camera_pose_output, builder, publish_period=T) if log_poses else None
    diagram = builder.Build()
    diagram.set_name(f"{scenario.name}_batch_{B}")
    end_time = float(np.floor(sim.duration / T + 1e-9) * T)
    return BatchedLoop(scenario, diagram, camera, point_camera, controller, judge, pose_log,
                       pose_vector_from_rigid_transform(geometry.X_CO_desired), pose_WO, T, end_time)


@dataclass
class BatchResult:
    """What :func:`simulate_batch` returns: one summary dict per run (the fields of the sweep
    engine's records), the camera trajectories (``t`` (K,), ``pose_WC`` (K, 7) per run, the rows
    its single run would log) when asked for, and the batch's wall time (s) and steps."""

    summaries: list[dict]
    trajectories: list | None
    wall_time: float
    steps: int


def _reasons(loop: BatchedLoop, table: np.ndarray, code: int, run: int, final_WC=None) -> str:
    rules, c, n = loop.judge.rules, loop.judge.col, loop.point_camera.num_points
    row = table[run]
    k = len(JUDGE_COLUMNS)
    Z, visible = row[k:k + n], row[k + n:]
    error, twist = float(np.sqrt(row[c["error2"]])), float(np.sqrt(row[c["twist2"]]))
    if code == NON_FINITE:
        return "a feature, depth or twist became non-finite (NaN or inf)"
    if code == POSE_INVALID:  # the estimator's words, from the pose the run ended at
        xy, _, seen = loop.point_camera.project(final_WC)
        why = loop.controller.estimate_reason(run, xy.reshape(len(xy), -1), seen.astype(float))
        return f"the pose estimate is invalid: {why}"
    if code == LAW_NON_FINITE:
        return "the law's error became non-finite (NaN or inf)"
    if VERDICT_CODES[code] == "converged" and loop.judge.pose_law:
        return (f"the law's error ||e|| = {np.sqrt(row[c['law_error2']]):.3g} < tolerance {rules.tolerance:.3g} "
                f"(||s - s*|| = {error:.3g})")
    if code == LOST:
        lost = np.flatnonzero(visible < 0.5)
        where = ", ".join(f"point {i} ({'behind the camera, Z = %.3g m' % Z[i] if Z[i] <= rules.min_depth else 'outside the image'})"
                          for i in lost)
        return f"{where}; {int(visible.sum())} of {n} valid (stop at the first lost feature)"
    if code == RETREAT:
        i = deepest_point(Z)
        return f"camera retreat: point {i} at depth {Z[i]:.3g} m beyond the limit {loop.judge.depth_limits[run]:.3g} m"
    if code == SINGULAR:
        return f"interaction matrix condition number {row[c['condition']]:.3g} > {SINGULAR_CONDITION:.0e}"
    if VERDICT_CODES[code] == "converged":
        return f"||s - s*|| = {error:.3g} < tolerance {rules.tolerance:.3g}"
    assert LOCAL_MINIMUM_RATIO > 0
    return f"twist {twist:.3g} ~ 0 while ||s - s*|| = {error:.3g} (L_hat^+ e ~ 0)"


def simulate_batch(scenario: Scenario, initial_poses_WC, trajectories: bool = False,
                   on_runs_ended=None, believed=None) -> BatchResult:
    """Run B start poses of a batchable scenario together (see the module docstring).

    ``on_runs_ended(count)``, if given, is called whenever the number of runs the judge has
    ended grows (a progress bar's hook: runs end one by one, long before the batch does).
    ``believed``: None, or the B intrinsics the runs' controllers believe (see
    :func:`build_batched_loop`)."""
    loop = build_batched_loop(scenario, initial_poses_WC, log_poses=trajectories, believed=believed)
    simulator = Simulator(loop.diagram)
    judge = loop.judge
    judge_context = judge.GetMyContextFromRoot(simulator.get_context())
    ended = [0]

    def monitor(root):
        context = judge.GetMyContextFromRoot(root)
        if on_runs_ended is not None:
            count = judge.ended_count(context)
            if count > ended[0]:
                ended[0] = count
                on_runs_ended(count)
        return EventStatus.ReachedTermination(judge, "every run ended") if judge.all_done(context) \
            else EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(loop.end_time)
    if not judge.all_done(judge.GetMyContextFromRoot(simulator.get_context())):
        simulator.AdvancePendingEvents()  # the samples at the end time: the last judgement
    wall = time.perf_counter() - start
    context = simulator.get_context()
    judge_context = judge.GetMyContextFromRoot(context)
    table = judge.table(judge_context)
    c = judge.col
    final_WC = loop.camera.poses_at(loop.camera.GetMyContextFromRoot(context))
    final_CO = relative_pose_vectors(final_WC, np.broadcast_to(loop.pose_WO, final_WC.shape))
    sim = scenario.simulation
    summaries = []
    for b, row in enumerate(table):
        code = int(row[c["code"]])
        if code == 0:
            verdict = "time_out"
            reason = (f"the duration {sim.duration:g} s elapsed with ||s - s*|| = {row[c['last_error_norm']]:.3g} "
                      f"above the tolerance {sim.stop_tolerance:.3g}")
            final_time = loop.end_time
        else:
            verdict, reason = VERDICT_CODES[code], _reasons(loop, table, code, b, final_WC)
            final_time = float(row[c["stop_time"]])
        final = final_CO[b]
        below3, below6 = row[c["time_below_1e_3"]], row[c["time_below_1e_6"]]
        summaries.append(dict(
            verdict=verdict, reason=reason, final_time=float(final_time), final_error_norm=float(row[c["last_error_norm"]]),
            final_translation_error=float(np.linalg.norm(final[4:] - loop.desired_pose_CO[4:])),
            final_rotation_error=float(rotation_angle_between(final[:4], loop.desired_pose_CO[:4])),
            time_error_below_1e_3=None if np.isnan(below3) else float(below3),
            time_error_below_1e_6=None if np.isnan(below6) else float(below6),
            integrator_steps=int(row[c["rows"]])))
    paths = None
    if trajectories:
        log = loop.pose_log.FindLog(context)
        t, data = log.sample_times(), log.data().T.reshape(-1, len(table), 7)
        paths = [(t[:int(row[c["rows"]])], data[:int(row[c["rows"]]), b]) for b, row in enumerate(table)]
    return BatchResult(summaries, paths, wall, simulator.get_num_steps_taken())


#: The overrides that may differ within a batch (besides the start pose): the intrinsics the
#: controller believes.
CALIBRATION_KEYS = tuple(f"sensor.calibration_error.{name}" for name in ("fx_scale", "fy_scale", "cx_offset",
                                                                         "cy_offset"))


def metrics_from_poses(metrics) -> bool:
    """Whether a run's ``metrics`` callable reads only the camera trajectory (``from_poses``)."""
    return metrics is None or bool(getattr(metrics, "from_poses", False))


class PoseLog:
    """The rows of a batched run's log that a batch records: ``t`` (K,) s, ``pose_WC`` (K, 7) and
    ``pose_WO`` (K, 7) pose vectors in W, ``p_OP`` (N, 3) m in O; ``pose_CO`` and ``p_CO`` as
    :class:`~drake_vs.run_log.RunLog`'s (the same function of the same rows)."""

    def __init__(self, t, pose_WC, pose_WO, p_OP):
        self.t, self.pose_WC, self.p_OP = t, pose_WC, p_OP
        self.pose_WO = np.broadcast_to(pose_WO, pose_WC.shape)

    @functools.cached_property
    def pose_CO(self) -> np.ndarray:  # computed once (a metric reads it several times)
        return relative_pose_vectors(self.pose_WC, self.pose_WO)

    @property
    def p_CO(self) -> np.ndarray:
        return self.pose_CO[:, 4:]


@dataclass
class PoseLoop:
    """What a pose-only metric may read of a batched run's loop."""

    scenario: Scenario
    geometry: object
    intrinsics: object
    believed_intrinsics: object


@dataclass
class PoseResult:
    """A batched run's result for a ``from_poses`` metric: ``log`` (:class:`PoseLog`), ``loop``
    (:class:`PoseLoop`), ``summary`` (the record's summary fields, a dict)."""

    log: PoseLog
    loop: PoseLoop
    summary: dict


class BatchedExecutor:
    """The sweep engine's executor for batchable runs: runs that share a scenario and overrides
    (and differ by ``initial_pose_WC`` and the intrinsic calibration error,
    :data:`CALIBRATION_KEYS`) go into one diagram; runs that cannot be batched (another
    scenario kind, a ``metrics`` callable that is not ``from_poses``) run one by one.
    ``processes`` 1 (the default): everything in this process; N > 1: a task's batches shared
    (the costliest first) between this process and N - 1 spawned ones, when it has several
    batches (e.g. a study's laws) and each process gets at least :data:`MIN_SPAWNED_COST`; the
    records are the same."""

    name = "batched"
    chunk_size = MAX_BATCH
    #: Set by the sweep engine: called with a number of runs a batch has ended so far, before
    #: its records arrive (the progress bar then moves with the batch, not at its end).
    on_runs_ended = None

    def __init__(self, processes: int = 1):
        if processes < 1:
            raise ValueError(f"BatchedExecutor: processes must be >= 1, got {processes}")
        self.processes = int(processes)

    @property
    def workers(self) -> int:
        return self.processes

    def describe(self) -> str:
        return "batched diagram (in-process)" if self.processes == 1 else \
            f"batched diagrams on up to {self.processes} processes"

    def map_tasks(self, tasks):
        for index, (texts, runs) in enumerate(tasks):
            groups = _groups(runs)
            if self.processes == 1 or len(groups) < 2:
                yield index, task_records(texts, runs, self.on_runs_ended)
                continue
            yield index, self._on_pool(texts, runs, groups)

    def _on_pool(self, texts, runs, groups) -> list:
        """The batches shared out (longest first, each to the least loaded) between this
        process and ``processes - 1`` spawned ones."""
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        from drake_vs.studies.worker import _scenario

        def cost(members):  # run-samples at most; a pose law's cost about three times an IBVS one's
            overrides = runs[members[0]].all_overrides()
            scenario = _scenario(runs[members[0]].scenario, texts)
            duration = float(overrides.get("simulation.duration", scenario.simulation.duration))
            period = float(overrides.get("controller.period", scenario.controller.period)) or 1.0
            law = overrides.get("controller.law", scenario.controller.law)
            return len(members) * duration / period * (1 if law == "ibvs" else 3)

        bins: list = [[] for _ in range(min(self.processes, len(groups)))]
        loads = [0.0] * len(bins)
        for members in sorted(groups, key=cost, reverse=True):
            k = loads.index(min(loads))
            bins[k] += members
            loads[k] += cost(members)
        if min(loads) < MIN_SPAWNED_COST:  # a spawned process would not repay its start-up
            return task_records(texts, runs, self.on_runs_ended)
        records: list = [None] * len(runs)
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=len(bins) - 1, mp_context=context) as pool:
            futures = [(members, pool.submit(task_records, texts, [runs[i] for i in members])) for members in bins[1:]]
            for i, record in zip(bins[0], task_records(texts, [runs[i] for i in bins[0]])):
                records[i] = record
            for members, future in futures:
                for i, record in zip(members, future.result()):
                    records[i] = record
        return records


def _groups(runs) -> list[list[int]]:
    """Indices of the runs that one batch may hold: same scenario, same overrides but the
    calibration error."""
    groups: dict = {}
    for i, run in enumerate(runs):
        shared, _ = split_calibration(run.all_overrides())
        groups.setdefault((run.scenario, repr(sorted(shared.items()))), []).append(i)
    return list(groups.values())


def task_records(texts: dict, runs, on_runs_ended=None) -> list[dict]:
    """The records of a task's runs (see :class:`BatchedExecutor`), computed in this process."""
    from drake_vs.studies.worker import execute_run

    done = 0  # runs of this task ended so far (the engine adds those of the tasks before)
    records: list = [None] * len(runs)
    for members in _groups(runs):
        batch = _batch_of([runs[i] for i in members], texts)
        if isinstance(batch, str):  # why not: one by one
            for i in members:
                records[i] = execute_run(runs[i], texts)
            done += len(members)
            continue
        scenario, poses, believed, member_scenarios = batch
        with_metrics = any(runs[i].metrics is not None for i in members)
        hook = None if on_runs_ended is None else (lambda k, s=done: on_runs_ended(s + k))
        result = simulate_batch(scenario, poses, trajectories=with_metrics, believed=believed, on_runs_ended=hook)
        done += len(members)
        loop_parts = None
        if with_metrics:
            geometry, intrinsics = derive_geometry(scenario), make_intrinsics(scenario)
            p_OP, pose_WO = target_points(scenario), pose_vector_from_rigid_transform(geometry.X_WO)
            loop_parts = geometry, intrinsics, p_OP, pose_WO
        for k, (i, summary) in enumerate(zip(members, result.summaries)):
            record = _record(runs[i], texts, summary, result.wall_time / len(members))
            if runs[i].metrics is not None:
                _add_metrics(record, runs[i], summary, result.trajectories[k], member_scenarios[k], believed[k],
                             loop_parts)
            records[i] = record
    return records


def split_calibration(overrides: dict) -> tuple[dict, dict]:
    """``(shared, calibration)``: the overrides a batch's runs share, and the intrinsic
    calibration error (:data:`CALIBRATION_KEYS`) they may differ in."""
    shared = {k: v for k, v in overrides.items() if k not in CALIBRATION_KEYS}
    return shared, {k: v for k, v in overrides.items() if k in CALIBRATION_KEYS}


def with_calibration(scenario: Scenario, calibration: dict) -> Scenario:
    """``scenario_with(scenario, **calibration)`` for the four intrinsic calibration fields, without
    its deep copy and re-validation of the whole scenario (a few ms: a batch makes one per run):
    a shallow copy with a new ``sensor.calibration_error``.  A value that is not a positive
    finite scale or a finite offset raises ValueError (the caller then runs the runs one by one,
    where ``scenario_with`` says what is wrong)."""
    import dataclasses
    import math

    if not calibration:
        return scenario
    error = scenario.sensor.calibration_error
    values = {}
    for key, value in calibration.items():
        name = key.rsplit(".", 1)[1]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{key}: not a finite number: {value!r}")
        if name.endswith("_scale") and not value > 0:
            raise ValueError(f"{key}: must be positive, got {value}")
        values[name] = float(value)
    sensor = dataclasses.replace(scenario.sensor, calibration_error=dataclasses.replace(error, **values))
    return dataclasses.replace(scenario, sensor=sensor)


def _batch_of(runs, texts):
    """``(scenario, poses (B, 7), believed (B), scenarios (B))`` of runs that one batch can
    hold (they share a scenario and the overrides but the calibration error), or why not (a
    str)."""
    from drake_vs.studies.worker import _loop_for

    first = runs[0]
    try:
        shared, _ = split_calibration(first.all_overrides())
        scenario, loop = _loop_for(first.scenario, texts, shared)
        why = batchable(scenario)
        if why is None and not all(metrics_from_poses(run.metrics) for run in runs):
            why = "a run computes metrics from more than the camera trajectory"
        if why is not None:
            return why
        scenarios = [with_calibration(scenario, split_calibration(run.all_overrides())[1]) for run in runs]
    except Exception:
        return "the scenario does not build"
    default = pose_vector_from_rigid_transform(loop.geometry.X_WC_initial)
    poses = np.array([default if run.initial_pose_WC is None else run.initial_pose_WC for run in runs], dtype=float)
    return scenario, poses, [believed_intrinsics(s) for s in scenarios], scenarios


def _add_metrics(record: dict, run, summary: dict, trajectory, scenario: Scenario, believed, loop_parts) -> None:
    """The run's ``from_poses`` metrics as ``metric.<name>`` columns (an error in them is the
    record's error, as in :func:`~drake_vs.studies.worker.execute_run`)."""
    geometry, intrinsics, p_OP, pose_WO = loop_parts
    t, pose_WC = trajectory
    result = PoseResult(PoseLog(t, pose_WC, pose_WO, p_OP), PoseLoop(scenario, geometry, intrinsics, believed),
                        summary)
    try:
        for name, value in run.metrics(result, run).items():
            record[f"metric.{name}"] = value
    except Exception as error:
        message = str(error).splitlines()[0] if str(error) else ""
        record.update(verdict="error", reason=f"{type(error).__name__}: {message}"[:500],
                      error=f"{type(error).__name__}: {message}"[:2000])


def _record(run, texts, summary: dict, wall: float) -> dict:
    from drake_vs.studies.runs import base_record

    record = base_record(run, texts[run.scenario][2])
    record.update(summary)
    record["wall_time"] = wall
    record["worker"] = f"{os.getpid()}:batched"
    return record


def all_batchable(runs) -> bool:
    """Every run is metrics-free or its metrics read only the camera trajectory
    (:func:`metrics_from_poses`), and every scenario-and-overrides of them is batchable
    (free-camera runs of a sampled law: see :func:`batchable`)."""
    from drake_vs.scenario import load_scenario

    if not runs or not all(metrics_from_poses(run.metrics) for run in runs):
        return False
    checked: dict = {}
    for run in runs:
        overrides, calibration = split_calibration(run.all_overrides())
        key = (id(run.scenario) if isinstance(run.scenario, Scenario) else str(run.scenario),
               repr(sorted(overrides.items())))
        try:
            if key not in checked:
                scenario = run.scenario if isinstance(run.scenario, Scenario) else load_scenario(run.scenario)
                checked[key] = scenario_with(scenario, **overrides) if overrides else scenario
            if batchable(with_calibration(checked[key], calibration)) is not None:
                return False
        except Exception:
            return False
    return True
