"""The robustness study: how far each law strays when the camera is badly calibrated (the
seed's section 6.5.3, Table 6.1, Fig. 6.14).

**Error model.**  At error level ``eps`` (a fraction; ``--errors`` are percent), the controller
believes all four intrinsics off by ``(1 + s_i eps)``: ``fx_b = (1 + s_1 eps) fx``,
``fy_b = (1 + s_2 eps) fy``, ``cx_b = (1 + s_3 eps) cx``, ``cy_b = (1 + s_4 eps) cy``, with signs
``s_i = +-1`` drawn per trial from ``numpy.random.default_rng(seed)`` (trial j has the same signs
at every level and for every law, so the curves compare like with like); ``eps = 0`` is the
nominal run (one per law).  In the scenario this is ``sensor.calibration_error`` (``fx_scale =
1 + s_1 eps``, ``cx_offset = s_3 eps cx`` px, ...): the camera that projects or renders stays
true, only what the controller (and a pose estimator) believes changes.  The goal is taught by
showing: the desired features are what the true camera sees at the goal, read through the
believed intrinsics.

**Extrinsic error model** (eye-to-hand scenarios, ``--extrinsic-errors``, degrees; the seed's
Table 6.3 case).  At level ``theta`` the controller believes the world-fixed camera turned by
``theta`` about a unit axis ``a_j`` (in the camera frame C) drawn per trial from
``numpy.random.default_rng([seed, 1])`` (uniform on the sphere; trial j has the same axis at
every level and for every law): ``sensor.calibration_error.extrinsic_rotation_deg = theta a_j``,
``X_WC_believed = X_WC Rot(theta a_j)``.  Only the IK's model of the camera-to-base transform
changes (the camera, the features, the pose estimate and the goal stay true).  The extrinsic
levels are a block of their own (one factor at a time: the intrinsics stay true there); both
blocks share the nominal runs.

**Metrics** per law and level (means over the trials):

* convergence rate (fraction of trials with the verdict ``converged``);
* steady-state error per axis (mm): the target's final position in the camera frame C (x right,
  y down, z along the optical axis) against the goal ``p_CO*``, as |final - goal|;
* RMS per axis (mm) over the trajectory of ``p_CO`` against the nominal run's (the shorter run
  held at its end), and the total RMS ``sqrt(rms_x^2 + rms_y^2 + rms_z^2)`` (the convention of
  the seed's Table 6.1);
* final image error (px): the mean distance of the points, as the true camera sees them at the
  end, from where it sees them at the goal (computed from the poses, so for any law);
* extrinsic runs: the base offset (mm), ``|X_WC_believed p_CO(final) - p_WO(final)|``: how far
  from the object's true position in the world (base) frame the controller would place it at
  the end from what its camera sees (what a position controller would act on; Table 6.3).

The laws are ``controller.law`` values (an override per run): a law the scenario schema does not
know is refused before any run.

**Execution.**  The nominal runs run first, in this process.  The other runs are grouped per law:
a group the batched free-camera diagram can hold (a free camera with ibvs, pbvs or hybrid:
:func:`~drake_vs.studies.batched.all_batchable`; its runs differ only in their calibration
error) runs as one batch in this process (or, with a local pool of N processes given, the
batches shared between N processes), the others (arms) on the executor given (by default a
local pool on all cores).  The metrics read only the camera trajectory
(:class:`TrajectoryMetrics`), so either path gives the same records (to ~1e-12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_vs.camera_mount import EYE_TO_HAND
from drake_vs.scenario import Scenario, ScenarioError, make_intrinsics, scenario_with
from drake_vs.se3 import pose_vector_from_rigid_transform
from drake_vs.studies.runs import Run

DEFAULT_ERRORS_PERCENT = (0.0, 5.0, 10.0, 20.0, 40.0, 80.0)
DEFAULT_LAWS = ("ibvs", "pbvs", "hybrid")
AXES = ("x", "y", "z")


def check_laws(scenario: Scenario, laws, requested: bool) -> tuple[list[str], list[str]]:
    """``(usable, unavailable)``: laws the scenario accepts as ``controller.law``.  A law asked
    for explicitly (``requested``) that it does not accept is an error naming it."""
    usable, unavailable = [], []
    for law in laws:
        try:
            scenario_with(scenario, **{"controller.law": law})
        except ScenarioError as error:
            if requested:
                raise ScenarioError(f"--laws: {law!r}: {str(error).split(': ', 1)[-1]}") from None
            unavailable.append(law)
            continue
        usable.append(law)
    if not usable:
        raise ScenarioError(f"--laws: none of {', '.join(laws)} is a controller.law this scenario accepts")
    return usable, unavailable


def trial_signs(trials: int, seed: int) -> np.ndarray:
    """(trials, 4) signs +-1 of the fx, fy, cx, cy errors."""
    return np.where(np.random.default_rng(seed).random((trials, 4)) < 0.5, -1.0, 1.0)


def trial_axes(trials: int, seed: int) -> np.ndarray:
    """(trials, 3) unit axes (in the camera frame) of the extrinsic rotation errors, uniform on
    the sphere; a stream of its own (``default_rng([seed, 1])``), so adding extrinsic levels
    leaves the intrinsic signs as they were."""
    a = np.random.default_rng([seed, 1]).normal(size=(trials, 3))
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def extrinsic_overrides(theta_deg: float, axis) -> dict:
    """The ``sensor.calibration_error`` of an extrinsic error of ``theta_deg`` about ``axis``."""
    return {"sensor.calibration_error.extrinsic_rotation_deg":
            [float(theta_deg * a) for a in np.asarray(axis, dtype=float)]}


def check_extrinsic(scenario: Scenario) -> None:
    """Extrinsic errors need an eye-to-hand arm (the believed camera-to-base transform)."""
    robot = scenario.robot
    if robot is None or robot.mount != EYE_TO_HAND:
        has = "a free camera" if robot is None else f"robot.mount: {robot.mount}"
        raise ScenarioError(f"--extrinsic-errors: {scenario.name} has {has}; an extrinsic error rotates the "
                            "believed camera-to-base transform X_WC of an eye-to-hand arm (robot.mount: eye_to_hand, "
                            "e.g. puma_eye_to_hand)")


def calibration_overrides(scenario: Scenario, eps: float, signs) -> dict:
    """The ``sensor.calibration_error`` of level ``eps`` with ``signs`` (see the module docstring)."""
    K = make_intrinsics(scenario)
    s = np.asarray(signs, dtype=float)
    return {"sensor.calibration_error.fx_scale": float(1.0 + s[0] * eps),
            "sensor.calibration_error.fy_scale": float(1.0 + s[1] * eps),
            "sensor.calibration_error.cx_offset": float(s[2] * eps * K.cx),
            "sensor.calibration_error.cy_offset": float(s[3] * eps * K.cy)}


def _held(t, values, horizon):
    """``values`` (K, 3) at the times ``horizon`` (M,), held at the last row past its end."""
    idx = np.minimum(np.searchsorted(t, horizon - 1e-9), len(t) - 1)
    return values[idx]


def true_pixels(pose_CO, p_OP, intrinsics) -> np.ndarray:
    """(K, 2N) pixels of the target points seen by the true camera from the poses ``pose_CO``
    (K, 7) of the target in the camera (from the poses, not the law's features: any law)."""
    from drake_vs.se3 import rotation_matrix_from_quaternion

    pose_CO = np.atleast_2d(pose_CO)
    p_CP = np.einsum("kij,nj->kni", rotation_matrix_from_quaternion(pose_CO[:, :4]), p_OP) + pose_CO[:, None, 4:]
    xy = p_CP[:, :, :2] / p_CP[:, :, 2:]
    return intrinsics.normalized_to_pixel(xy.reshape(-1, 2)).reshape(len(pose_CO), -1)


def trajectory_metrics(result, run, nominal=None) -> dict:
    """The study's metrics of one run (see the module docstring); ``nominal`` = (t, p_CO) of the
    law's nominal run, or None (the nominal run itself)."""
    log, loop = result.log, result.loop
    p_CO = log.p_CO
    goal = loop.geometry.X_CO_desired.translation()
    out = {f"steady_{a}_mm": float(abs(p_CO[-1, i] - goal[i]) * 1e3) for i, a in enumerate(AXES)}
    desired_px = true_pixels(pose_vector_from_rigid_transform(loop.geometry.X_CO_desired), log.p_OP,
                             loop.intrinsics).reshape(-1, 2)
    final_px = true_pixels(log.pose_CO[-1], log.p_OP, loop.intrinsics).reshape(-1, 2)
    out["final_image_error_px"] = float(np.linalg.norm(final_px - desired_px, axis=1).mean())
    if nominal is None:
        rms = np.zeros(3)
    else:
        t_nominal, p_nominal = nominal
        horizon = t_nominal if t_nominal[-1] >= log.t[-1] else log.t
        diff = _held(log.t, p_CO, horizon) - _held(t_nominal, p_nominal, horizon)
        rms = np.sqrt((diff ** 2).mean(axis=0)) * 1e3
    for i, a in enumerate(AXES):
        out[f"rms_{a}_mm"] = float(rms[i])
    out["rms_total_mm"] = float(np.sqrt((rms ** 2).sum()))
    scenario = loop.scenario
    if scenario.robot is not None and scenario.robot.mount == EYE_TO_HAND:
        out["base_offset_mm"] = base_offset(scenario, log.pose_CO[-1]) * 1e3
    return out


@dataclass(frozen=True, eq=False)
class TrajectoryMetrics:
    """A run's metrics (:func:`trajectory_metrics`) against its law's nominal run (``t`` (K,) s,
    ``p_CO`` (K, 3) m).  They read only the camera trajectory and the loop's geometry
    (``from_poses``), so a batched executor computes them from the trajectory it records."""

    nominal_t: np.ndarray
    nominal_p_CO: np.ndarray
    from_poses = True

    def __call__(self, result, run) -> dict:
        return trajectory_metrics(result, run, nominal=(self.nominal_t, self.nominal_p_CO))


def base_offset(scenario: Scenario, pose_CO) -> float:
    """|X_WC_believed p_CO - X_WC p_CO| (m): the object's position in the world (base) frame as
    the controller computes it from the camera (the true ``p_CO``), against the true one
    (``X_WC p_CO = p_WO``; exactly 0 without an extrinsic error)."""
    from drake_vs.scenario import believed_camera_mount

    p_CO = np.asarray(pose_CO[4:], dtype=float)
    X_WC = scenario.robot.camera_mount(scenario.where("robot")).X_parent_C
    return float(np.linalg.norm(believed_camera_mount(scenario).X_parent_C @ p_CO - X_WC @ p_CO))


def nominal_trajectory(result, run) -> dict:
    """The metrics of a nominal run, and its trajectory (for the others' RMS)."""
    out = trajectory_metrics(result, run)
    out["trajectory_t"] = result.log.t.tolist()
    out["trajectory_p_CO"] = result.log.p_CO.tolist()
    out["features_px"] = true_pixels(result.log.pose_CO, result.log.p_OP, result.loop.intrinsics).tolist()
    return out


nominal_trajectory.from_poses = True  # camera trajectory only: a batched executor computes it


@dataclass
class RobustnessStudy:
    """The study's inputs and, once run, its records and per law and level summary."""

    scenario: Scenario
    laws: list[str]
    errors_percent: list[float]
    trials: int
    seed: int
    unavailable: list[str] = field(default_factory=list)
    #: Extrinsic error levels (deg; with 0), or empty: no extrinsic block.
    extrinsic_deg: list[float] = field(default_factory=list)
    records: list[dict] = field(default_factory=list)
    nominal: dict = field(default_factory=dict)
    rows: list[dict] = field(default_factory=list)
    wall_time: float = 0.0
    executor: str = ""

    def law_scenario(self, law: str) -> Scenario:
        return scenario_with(self.scenario, **{"controller.law": law}) if law != self.scenario.controller.law \
            else self.scenario

    @property
    def blocks(self) -> list[str]:
        """``intrinsic`` and/or ``extrinsic``: the error kinds studied."""
        return (["intrinsic"] if self.errors_percent else []) + (["extrinsic"] if self.extrinsic_deg else [])

    def runs(self) -> list[Run]:
        """Every non-nominal run (law x level > 0 x trial), their metrics against the nominal runs."""
        signs = trial_signs(self.trials, self.seed)
        axes = trial_axes(self.trials, self.seed)
        runs = []
        for law in self.laws:
            nominal = self.nominal[law]
            metrics = TrajectoryMetrics(np.asarray(nominal["trajectory_t"]), np.asarray(nominal["trajectory_p_CO"]))
            for eps_percent in self.errors_percent:
                if eps_percent == 0:
                    continue
                for j in range(self.trials):
                    overrides = {"controller.law": law, **calibration_overrides(self.scenario, eps_percent / 100, signs[j])}
                    runs.append(Run(key=f"{law}/{eps_percent:g}/{j}", scenario=self.scenario, overrides=overrides,
                                    params={"law": law, "error_percent": eps_percent, "trial": j,
                                            "signs": "".join("+" if s > 0 else "-" for s in signs[j])},
                                    metrics=metrics))
            for theta in self.extrinsic_deg:
                if theta == 0:
                    continue
                for j in range(self.trials):
                    overrides = {"controller.law": law, **extrinsic_overrides(theta, axes[j])}
                    runs.append(Run(key=f"{law}/ext{theta:g}/{j}", scenario=self.scenario, overrides=overrides,
                                    params={"law": law, "error_percent": 0.0, "extrinsic_deg": theta, "trial": j,
                                            "signs": "", "axis": [float(a) for a in axes[j]]},
                                    metrics=metrics))
        return runs

    def summarize(self) -> None:
        """One row per law, block and level (the nominal run is level 0 of each block).  With an
        extrinsic block every row also has ``block``, ``extrinsic_deg`` and ``base_offset_mm``."""
        by = {}
        for record in self.records:
            key = (record["param.law"], record["param.error_percent"], record.get("param.extrinsic_deg", 0.0))
            by.setdefault(key, []).append(record)
        extrinsic = bool(self.extrinsic_deg)
        levels = [("intrinsic", eps, 0.0) for eps in self.errors_percent] + \
            [("extrinsic", 0.0, theta) for theta in self.extrinsic_deg]
        metrics = [f"steady_{a}_mm" for a in AXES] + [f"rms_{a}_mm" for a in AXES] + \
            ["rms_total_mm", "final_image_error_px"] + (["base_offset_mm"] if extrinsic else [])
        rows = []
        for law in self.laws:
            for block, eps, theta in levels:
                sel = by.get((law, eps, theta), [])
                row = {"law": law, **({"block": block} if extrinsic else {}), "error_percent": eps,
                       **({"extrinsic_deg": theta} if extrinsic else {}), "trials": len(sel),
                       "converged_rate": sum(r["verdict"] == "converged" for r in sel) / max(len(sel), 1)}
                for name in metrics:
                    values = [r.get(f"metric.{name}") for r in sel]
                    values = [v for v in values if v is not None and math.isfinite(v)]
                    row[name] = float(np.mean(values)) if values else float("nan")
                row["failed"] = sum(bool(r.get("error")) for r in sel)
                if extrinsic:  # after "failed": the intrinsic-only columns keep their order
                    row["base_offset_mm"] = row.pop("base_offset_mm")
                rows.append(row)
        self.rows = rows

    def block_rows(self, law: str, block: str) -> list[dict]:
        return [r for r in self.rows if r["law"] == law and r.get("block", "intrinsic") == block]


def run_robustness(scenario: Scenario, laws, errors_percent, trials: int, seed: int, executor=None, progress=True,
                   laws_requested: bool = False, extrinsic_deg=None, batch: bool = True) -> RobustnessStudy:
    """Run the study (nominal runs first, in this process; then the rest: see the module
    docstring).  ``errors_percent``: the intrinsic levels (empty: no intrinsic block, with
    ``extrinsic_deg``); ``extrinsic_deg``: the extrinsic levels (degrees; eye-to-hand only);
    ``executor``: where the runs that are not batched go (None: a local pool on all cores); a
    :class:`~drake_vs.studies.LocalPool` of N processes also shares the laws' batches between N
    processes (None: the batches run in this process); ``batch``: False runs every law's runs
    on ``executor`` (the per-run path)."""
    from drake_vs.studies import LocalPool, run_sweep

    extrinsic = sorted(set(float(e) for e in (extrinsic_deg or ())))
    if extrinsic:
        check_extrinsic(scenario)
        if 0.0 not in extrinsic:
            extrinsic = [0.0] + extrinsic
    laws, unavailable = check_laws(scenario, laws, laws_requested)
    errors = sorted(set(float(e) for e in errors_percent))
    if not errors and not extrinsic:
        raise ScenarioError("--errors: no error level to study")
    if errors and 0.0 not in errors:
        errors = [0.0] + errors
    study = RobustnessStudy(scenario, laws, errors, trials, seed, unavailable, extrinsic_deg=extrinsic)
    nominal_params = {"error_percent": 0.0, **({"extrinsic_deg": 0.0} if extrinsic else {}), "trial": 0, "signs": ""}
    nominal_runs = [Run(key=f"{law}/0/0", scenario=scenario, overrides={"controller.law": law},
                        params={"law": law, **nominal_params}, metrics=nominal_trajectory)
                    for law in laws]
    # (one run per law: a batch of one costs more than the single run, 2.6 s against 0.9 s)
    nominal = run_sweep(nominal_runs, LocalPool(1), progress=False)
    for law, record in zip(laws, nominal.records):
        if record.get("error"):
            raise ScenarioError(f"{scenario.source}: the nominal run of law {law} failed: {record['error']}")
        study.nominal[law] = {name: record.pop(f"metric.{name}")
                              for name in ("trajectory_t", "trajectory_p_CO", "features_px")}
    records, wall, executors = _run_per_law(study.runs(), executor, progress, batch)
    study.records = list(nominal.records) + records
    study.wall_time = nominal.wall_time + wall
    study.executor = executors
    study.summarize()
    return study


def _run_per_law(runs: list[Run], executor, progress: bool, batch: bool) -> tuple[list[dict], float, str]:
    """``(records in run order, wall time (s), where they ran)``: each law's runs batched when
    the batched diagram holds them (``batch``), the others together on ``executor``."""
    from drake_vs.studies import LocalPool, run_sweep
    from drake_vs.studies.batched import BatchedExecutor, all_batchable

    by_law: dict = {}
    for i, run in enumerate(runs):
        by_law.setdefault(run.params["law"], []).append(i)
    batched = [law for law, members in by_law.items() if batch and all_batchable([runs[i] for i in members])]
    # the laws' batches in this process, or shared between the processes of a local pool given
    processes = executor.processes if isinstance(executor, LocalPool) else 1
    groups = [([i for law in batched for i in by_law[law]], BatchedExecutor(max(1, min(processes, len(batched)))),
               batched)]
    rest = [law for law in by_law if law not in batched]
    groups.append(([i for law in rest for i in by_law[law]], executor if executor is not None else LocalPool(), rest))
    records: list = [None] * len(runs)
    wall, where = 0.0, []
    for members, group_executor, laws in groups:
        if not members:
            continue
        outcome = run_sweep([runs[i] for i in members], group_executor, progress=progress,
                            desc=f"robustness {','.join(laws)}")
        for i, record in zip(members, outcome.records):
            records[i] = record
        wall += outcome.wall_time
        where.append(f"{', '.join(laws)}: {outcome.executor}")
    return records, wall, "; ".join(where)


# ----------------------------------------------------------------------- outputs


_HEADER = ("| error (%) | converged | steady x (mm) | steady y (mm) | steady z (mm) | RMS x (mm) | RMS y (mm) | "
           "RMS z (mm) | RMS total (mm) | final image error (px) |")


_EXTRINSIC_HEADER = ("| rotation (deg) | converged | steady x (mm) | steady y (mm) | steady z (mm) | RMS x (mm) | "
                     "RMS y (mm) | RMS z (mm) | RMS total (mm) | final image error (px) | base offset (mm) |")
_ROW_METRICS = ("steady_x_mm", "steady_y_mm", "steady_z_mm", "rms_x_mm", "rms_y_mm", "rms_z_mm", "rms_total_mm",
                "final_image_error_px")


def robustness_markdown(study: RobustnessStudy) -> str:
    s = study.scenario
    lines = [f"# Robustness to calibration errors: `{s.name}`", ""]
    if study.errors_percent:
        lines += [f"Intrinsic errors: all four intrinsics believed as (1 + s_i eps) times the true ones, signs s_i "
                  f"drawn per trial (seed {study.seed}); {study.trials} trials per level, eps = 0 the nominal run.", ""]
    if study.extrinsic_deg:
        lines += [f"Extrinsic errors: the world-fixed camera believed turned by theta about a random unit axis (in "
                  f"the camera frame) drawn per trial (seed {study.seed}), X_WC_believed = X_WC Rot(theta a_j); "
                  f"{study.trials} trials per level, theta = 0 the nominal run; the intrinsics stay true.  Base "
                  "offset: |X_WC_believed p_CO(final) - p_WO(final)|, where the controller would place the object "
                  "in the base frame (the seed's Table 6.3).", ""]
    lines += ["Steady-state error: |p_CO(final) - p_CO*| per axis of the camera frame; RMS: p_CO against the nominal "
              "run over the trajectory; total RMS = sqrt(sum of the squared axis RMS) (the seed's Table 6.1 "
              "convention).", ""]
    if study.unavailable:
        lines += [f"Not run: {', '.join(study.unavailable)} (not a `controller.law` of this build).", ""]
    for law in study.laws:
        if study.errors_percent:
            lines += [f"## {law.upper()}", "", _HEADER, "|" + "---|" * 10]
            for row in study.block_rows(law, "intrinsic"):
                lines.append(f"| {row['error_percent']:g} | {100 * row['converged_rate']:.0f}% ({row['trials']}) | "
                             + " | ".join(_num(row[k]) for k in _ROW_METRICS) + " |")
            lines.append("")
        if study.extrinsic_deg:
            lines += [f"## {law.upper()}: extrinsic rotation error", "", _EXTRINSIC_HEADER, "|" + "---|" * 11]
            for row in study.block_rows(law, "extrinsic"):
                lines.append(f"| {row['extrinsic_deg']:g} | {100 * row['converged_rate']:.0f}% ({row['trials']}) | "
                             + " | ".join(_num(row[k]) for k in _ROW_METRICS + ("base_offset_mm",)) + " |")
            lines.append("")
    lines += [f"{len(study.records)} runs in {study.wall_time:.1f} s ({study.executor}).", ""]
    lines += ["## What the study shows", ""] + findings(study)
    return "\n".join(lines) + "\n"


def _steady(row) -> float:
    return math.sqrt(sum(row[f"steady_{a}_mm"] ** 2 for a in AXES))


def findings(study: RobustnessStudy) -> list[str]:
    """Plain statements read off the table (not forced: what the numbers say)."""
    out = []
    for law in study.laws:
        rows = study.block_rows(law, "intrinsic")
        if not rows:
            continue
        nominal = rows[0]
        steady = _steady
        worst = max(rows, key=lambda r: steady(r) if math.isfinite(steady(r)) else -1)
        upto40 = [r for r in rows if r["error_percent"] <= 40]
        out.append(f"- {law}: steady-state position error {steady(nominal):.3g} mm nominal, at most "
                   f"{max(steady(r) for r in upto40):.3g} mm up to 40 %, {steady(rows[-1]):.3g} mm at "
                   f"{rows[-1]['error_percent']:g} % (worst {worst['error_percent']:g} %); convergence "
                   f"{', '.join(f'{r['error_percent']:g}%: {100 * r['converged_rate']:.0f}%' for r in rows)}; "
                   f"final image error {rows[-1]['final_image_error_px']:.3g} px at {rows[-1]['error_percent']:g} %.")
    for law in study.laws:
        rows = study.block_rows(law, "extrinsic")
        if not rows:
            continue
        last = rows[-1]
        out.append(f"- {law}, extrinsic: steady-state position error {_steady(rows[0]):.3g} mm nominal, "
                   f"{', '.join(f'{_steady(r):.3g} mm at {r['extrinsic_deg']:g} deg' for r in rows[1:])}; total RMS "
                   f"against the nominal path {', '.join(f'{r['rms_total_mm']:.3g}' for r in rows[1:])} mm; "
                   f"convergence {', '.join(f'{r['extrinsic_deg']:g} deg: {100 * r['converged_rate']:.0f}%' for r in rows)}; "
                   f"final image error {last['final_image_error_px']:.3g} px and base offset "
                   f"{last['base_offset_mm']:.3g} mm at {last['extrinsic_deg']:g} deg.")
    return out


def _num(value) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.3g}"


def write_robustness(study: RobustnessStudy, out: Path) -> list[Path]:
    import csv

    from drake_vs.strict_json import write_json

    out = Path(out)
    (out / "robustness.md").write_text(robustness_markdown(study))
    columns = list(study.rows[0])
    with open(out / "robustness.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(study.rows)
    write_json(out / "robustness.json", {
        "scenario": study.scenario.name, "laws": study.laws, "not_run": study.unavailable,
        "errors_percent": study.errors_percent, "trials": study.trials, "seed": study.seed,
        "error_model": "fx, fy, cx, cy believed as (1 + s_i eps) x true, signs per trial",
        **({"extrinsic_deg": study.extrinsic_deg,
            "extrinsic_error_model": "X_WC believed as X_WC Rot(theta a_j), a_j a unit axis in C per trial "
                                     "(default_rng([seed, 1]))"} if study.extrinsic_deg else {}),
        "wall_time_s": study.wall_time, "executor": study.executor, "summary": study.rows,
        "runs": study.records})
    plot_robustness(study, out / "robustness.png")
    return [out / "robustness.md", out / "robustness.csv", out / "robustness.json", out / "robustness.png"]


def plot_robustness(study: RobustnessStudy, path: Path) -> None:
    """Intrinsic block: steady-state error and total RMS against eps per law, and (the seed's
    Fig. 6.14 view) the nominal run's image trajectories (true pixels) and the same Cartesian
    motion as a camera believed off by eps = 5, 10, 20 % would draw it.  Extrinsic block (the
    last panel): steady-state error, total RMS and base offset against the rotation per law."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = 2 * bool(study.errors_percent) + bool(study.extrinsic_deg)
    fig, axes = plt.subplots(1, panels, figsize=(6.5 * panels, 5), squeeze=False)
    if study.extrinsic_deg:
        _plot_extrinsic(study, axes[0, -1])
    if study.errors_percent:
        _plot_intrinsic(study, axes[0, 0], axes[0, 1])
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_extrinsic(study: RobustnessStudy, c) -> None:
    """Steady-state error, total RMS and base offset against the extrinsic rotation per law."""
    for law in study.laws:
        rows = study.block_rows(law, "extrinsic")
        theta = [r["extrinsic_deg"] for r in rows]
        line, = c.plot(theta, [_steady(r) for r in rows], "o-", label=f"{law}: steady-state |error|")
        c.plot(theta, [r["rms_total_mm"] for r in rows], "s--", color=line.get_color(),
               label=f"{law}: total RMS vs nominal")
        c.plot(theta, [r["base_offset_mm"] for r in rows], "^:", color=line.get_color(),
               label=f"{law}: base offset")
    c.set_xlabel("extrinsic rotation error theta (deg)")
    c.set_ylabel("mm")
    c.set_yscale("symlog", linthresh=1e-3)
    c.grid(alpha=0.3)
    c.legend(fontsize=8)
    c.set_title(f"{study.scenario.name}: believed X_WC turned, {study.trials} trials per level", fontsize=10)


def _plot_intrinsic(study: RobustnessStudy, a, b) -> None:
    for law in study.laws:
        rows = study.block_rows(law, "intrinsic")
        eps = [r["error_percent"] for r in rows]
        steady = [math.sqrt(sum(r[f"steady_{x}_mm"] ** 2 for x in AXES)) for r in rows]
        line, = a.plot(eps, steady, "o-", label=f"{law}: steady-state |error|")
        a.plot(eps, [r["rms_total_mm"] for r in rows], "s--", color=line.get_color(), label=f"{law}: total RMS vs nominal")
    a.set_xlabel("calibration error eps (%)")
    a.set_ylabel("mm")
    a.set_yscale("symlog", linthresh=1e-3)
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
    a.set_title(f"{study.scenario.name}: {study.trials} trials per level")
    law = study.laws[0]
    px = np.asarray(study.nominal[law]["features_px"])
    K = make_intrinsics(study.scenario)
    n = px.shape[1] // 2
    xy = K.pixel_to_normalized(px.reshape(-1, 2)) if hasattr(K, "pixel_to_normalized") else None
    styles = {0: ("k", "-", "true camera (eps = 0)"), 5: ("tab:blue", "--", "eps = 5 %"),
              10: ("tab:orange", "--", "eps = 10 %"), 20: ("tab:red", "--", "eps = 20 %")}
    signs = trial_signs(max(study.trials, 1), study.seed)[0]
    for eps, (colour, style, label) in styles.items():
        if xy is None:
            break
        scenario = scenario_with(study.scenario, **calibration_overrides(study.scenario, eps / 100, signs))
        from drake_vs.scenario import believed_intrinsics

        Kb = believed_intrinsics(scenario)
        uv = Kb.normalized_to_pixel(xy).reshape(-1, n, 2)
        for i in range(n):
            b.plot(uv[:, i, 0], uv[:, i, 1], color=colour, ls=style, lw=1.2, label=label if i == 0 else None)
        b.plot(uv[-1, :, 0], uv[-1, :, 1], "o", color=colour, ms=4)
    b.set_xlim(0, K.width)
    b.set_ylim(K.height, 0)
    b.set_aspect("equal")
    b.set_xlabel("u (px)")
    b.set_ylabel("v (px)")
    b.set_title(f"{law}: nominal motion through believed intrinsics (signs "
                f"{''.join('+' if s > 0 else '-' for s in signs)})", fontsize=10)
    b.legend(fontsize=8)
    b.grid(alpha=0.3)
