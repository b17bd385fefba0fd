"""Region of attraction: sweep the initial pose, classify every run, in parallel.

An initial pose is the desired ``X_CO*`` perturbed by (see :func:`perturbed_X_CO`):

* ``roll_deg``: rotation of the target about the camera's optical axis (through the camera
  centre) — the classic IBVS stress test, 0 to 180 degrees;
* ``depth_ratio``: the target's depth along the optical axis times this factor;
* ``tilt_x_deg``, ``tilt_y_deg``: rotation of the target about its own origin, about axes
  parallel to the camera's x and y;
* ``offset_x``, ``offset_y``: lateral translation (m) in the camera frame.

Each run is classified from its verdict: ``converged``, ``camera_retreat`` (diverged along
the optical axis), ``diverged`` (runaway or non-finite), ``local_minimum``, ``singular``,
``features_lost``, ``pose_invalid``, ``limit_reached``, ``time_out`` (and ``error``, ``interrupted``).

Runs go to the sweep engine (:mod:`drake_vs.studies`: a process pool by default, Dask, or the
batched free-camera diagram).  Each worker builds one Diagram per depth mode and reuses it,
resetting only the initial camera pose.  Random samples come from
``numpy.random.default_rng(seed)`` drawn in the parent, so a sweep is reproducible whatever the
executor or its number of workers.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_vs.scenario import Scenario, derive_geometry, scenario_with
from drake_vs.se3 import pose_vector_from_rigid_transform
from drake_vs.verdicts import Verdict

CLASSES = ("converged", "camera_retreat", "diverged", "local_minimum", "singular", "features_lost",
           "pose_invalid", "limit_reached", "time_out", "error", "interrupted")
CLASS_COLORS = {
    "converged": "#2ca02c", "camera_retreat": "#d62728", "diverged": "#8c564b", "local_minimum": "#9467bd",
    "singular": "#e377c2", "features_lost": "#ff7f0e", "limit_reached": "#7f7f7f", "time_out": "#bcbd22",
    "pose_invalid": "#17becf", "error": "#000000", "interrupted": "#aaaaaa",
}


@dataclass(frozen=True)
class Perturbation:
    """An initial pose relative to the goal (see the module docstring)."""

    roll_deg: float = 0.0
    depth_ratio: float = 1.0
    tilt_x_deg: float = 0.0
    tilt_y_deg: float = 0.0
    offset_x: float = 0.0
    offset_y: float = 0.0


def perturbed_X_CO(X_CO_desired: RigidTransform, p: Perturbation) -> RigidTransform:
    """``X_CO0 = Rz(roll) [Rx(tilt_x) Ry(tilt_y) R*, (px*, py*, ratio pz*) ] + offset``."""
    R_roll = RotationMatrix.MakeZRotation(np.radians(p.roll_deg))
    R_tilt = RotationMatrix(RollPitchYaw(np.radians(p.tilt_x_deg), 0.0, 0.0)) @ \
        RotationMatrix(RollPitchYaw(0.0, np.radians(p.tilt_y_deg), 0.0))
    p_star = X_CO_desired.translation()
    position = R_roll.matrix() @ (p_star * np.array([1.0, 1.0, p.depth_ratio])) + np.array([p.offset_x, p.offset_y, 0.0])
    return RigidTransform(R_roll @ R_tilt @ X_CO_desired.rotation(), position)


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Attributes:
        rolls_deg, depth_ratios: the grid (every combination), tilt and offset zero.
        random_samples: extra runs with every parameter drawn uniformly from the ranges below.
        seed: of the random samples.
        depth_modes: the controller depth modes to compare (each gets every run).
        roll_range_deg, depth_ratio_range, tilt_range_deg, offset_range: random ranges.
        stop_tolerance: overrides the scenario's (None keeps it).
        duration: overrides the scenario's (None keeps it).
    """

    rolls_deg: tuple = tuple(np.linspace(0.0, 180.0, 13))
    depth_ratios: tuple = tuple(np.linspace(0.6, 1.8, 7))
    random_samples: int = 0
    seed: int = 0
    depth_modes: tuple = ("current", "desired", "mean")
    roll_range_deg: tuple = (0.0, 180.0)
    depth_ratio_range: tuple = (0.6, 1.8)
    tilt_range_deg: tuple = (-30.0, 30.0)
    offset_range: tuple = (-0.1, 0.1)
    stop_tolerance: float | None = None
    duration: float | None = None

    def perturbations(self) -> list[Perturbation]:
        grid = [Perturbation(roll_deg=float(r), depth_ratio=float(d)) for d in self.depth_ratios for r in self.rolls_deg]
        rng = np.random.default_rng(self.seed)
        n = self.random_samples
        draws = dict(
            roll_deg=rng.uniform(*self.roll_range_deg, n), depth_ratio=rng.uniform(*self.depth_ratio_range, n),
            tilt_x_deg=rng.uniform(*self.tilt_range_deg, n), tilt_y_deg=rng.uniform(*self.tilt_range_deg, n),
            offset_x=rng.uniform(*self.offset_range, n), offset_y=rng.uniform(*self.offset_range, n),
        )
        return grid + [Perturbation(**{k: float(v[i]) for k, v in draws.items()}) for i in range(n)]


@dataclass(frozen=True)
class RunRecord:
    index: int
    depth_mode: str
    perturbation: Perturbation
    run_class: str
    reason: str
    final_time: float
    final_error_norm: float
    grid: bool


@dataclass
class SweepResult:
    spec: SweepSpec
    records: list[RunRecord]
    wall_time: float
    processes: int
    runs_per_second: float = 0.0
    fractions: dict = field(default_factory=dict)
    executor: str = ""

    def fraction_converged(self, depth_mode: str) -> float:
        rows = [r for r in self.records if r.depth_mode == depth_mode]
        return sum(r.run_class == "converged" for r in rows) / max(len(rows), 1)

    def counts(self, depth_mode: str) -> dict[str, int]:
        rows = [r for r in self.records if r.depth_mode == depth_mode]
        return {c: sum(r.run_class == c for r in rows) for c in CLASSES if any(r.run_class == c for r in rows)}

    def to_json_dict(self) -> dict:
        return {
            "processes": self.processes,
            "executor": self.executor,
            "wall_time_s": self.wall_time,
            "runs": len(self.records),
            "seed": self.spec.seed,
            "fraction_converged": {m: self.fraction_converged(m) for m in self.spec.depth_modes},
            "counts": {m: self.counts(m) for m in self.spec.depth_modes},
            "records": [dict(index=r.index, depth_mode=r.depth_mode, run_class=r.run_class, reason=r.reason,
                             final_time=r.final_time, final_error_norm=r.final_error_norm, grid=r.grid,
                             **asdict(r.perturbation)) for r in self.records],
        }


def classify(verdict: str, reason: str) -> str:
    if verdict == Verdict.DIVERGED.value:
        return "camera_retreat" if "camera retreat" in reason else "diverged"
    return verdict


# ---------------------------------------------------------------------------- the sweep


def region_runs(scenario: Scenario, spec: SweepSpec) -> tuple[list, list[RunRecord]]:
    """The sweep as engine runs (one per perturbation and depth mode, keyed by its index), and
    the records of the starts that need no run (a point behind the camera: ``features_lost``).

    Returns ``(runs, immediate)``; each run's ``params`` carry the index, depth mode, grid flag
    and perturbation that :func:`run_sweep` turns back into a :class:`RunRecord`."""
    from drake_vs.scenario import target_points
    from drake_vs.studies import Run

    geometry = derive_geometry(scenario)
    p_OP = target_points(scenario)
    perturbations = spec.perturbations()
    n_grid = len(spec.rolls_deg) * len(spec.depth_ratios)
    runs, immediate = [], []
    for i, perturbation in enumerate(perturbations):
        X_CO0 = perturbed_X_CO(geometry.X_CO_desired, perturbation)
        X_WC0 = geometry.X_WO @ X_CO0.inverse()
        min_depth = float((X_CO0.rotation().matrix()[2] @ p_OP.T + X_CO0.translation()[2]).min())
        for j, mode in enumerate(spec.depth_modes):
            index = i * len(spec.depth_modes) + j
            grid = i < n_grid
            if min_depth <= 0:
                immediate.append(RunRecord(index, mode, perturbation, "features_lost",
                                           f"a point starts behind the camera (Z = {min_depth:.3g} m)", 0.0,
                                           float("nan"), grid))
                continue
            overrides = {} if scenario.controller.depth == mode else {"controller.depth": mode}
            runs.append(Run(key=str(index), scenario=scenario, overrides=overrides,
                            initial_pose_WC=tuple(pose_vector_from_rigid_transform(X_WC0)),
                            params={"index": index, "depth_mode": mode, "grid": grid, **asdict(perturbation)}))
    return runs, immediate


def _record_from(record: dict) -> RunRecord:
    perturbation = Perturbation(**{f: record[f"param.{f}"] for f in Perturbation.__dataclass_fields__})
    verdict, reason = record["verdict"], record["reason"]
    final_error = record["final_error_norm"]
    return RunRecord(record["param.index"], record["param.depth_mode"], perturbation, classify(verdict, reason),
                     reason, record["final_time"] if record["final_time"] is not None else 0.0,
                     float("nan") if final_error is None else final_error, record["param.grid"])


def run_sweep(scenario: Scenario, spec: SweepSpec, processes: int | None = None, chunk_size: int | None = None,
              progress=sys.stderr, executor=None) -> SweepResult:
    """Run every perturbation for every depth mode on the sweep engine (:mod:`drake_vs.studies`).

    ``executor`` is any of the engine's; by default a :class:`~drake_vs.studies.LocalPool` of
    ``processes`` when given (1 runs in this process), else the engine's choice (the batched
    diagram for the sampled IBVS law, else all cores); ``progress`` None shows no bar."""
    from drake_vs.studies import LocalPool
    from drake_vs.studies import run_sweep as run_engine

    changes = {}
    if spec.stop_tolerance is not None:
        changes["simulation.stop_tolerance"] = spec.stop_tolerance
    if spec.duration is not None:
        changes["simulation.duration"] = spec.duration
    if changes:
        scenario = scenario_with(scenario, **changes)
    runs, immediate = region_runs(scenario, spec)
    if executor is None and processes is not None:
        executor = LocalPool(processes)
    outcome = run_engine(runs, executor, chunk_size=chunk_size, progress=progress is not None, desc="region sweep")
    records = sorted(immediate + [_record_from(r) for r in outcome.records], key=lambda r: r.index)
    wall = outcome.wall_time
    return SweepResult(spec=spec, records=records, wall_time=wall, processes=outcome.workers,
                       runs_per_second=len(records) / wall if wall > 0 else 0.0, executor=outcome.executor)


def plot_region(result: SweepResult, path, title: str = "") -> None:
    """Roll angle vs depth ratio, coloured by class, one panel per depth mode (grid runs as
    squares, random runs as dots)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    modes = result.spec.depth_modes
    fig, axes = plt.subplots(1, len(modes), figsize=(5.2 * len(modes), 4.6), squeeze=False, sharey=True)
    for ax, mode in zip(axes[0], modes):
        rows = [r for r in result.records if r.depth_mode == mode]
        for cls in CLASSES:
            for grid, marker, size in ((True, "s", 70), (False, "o", 14)):
                sel = [r for r in rows if r.run_class == cls and r.grid == grid]
                if sel:
                    ax.scatter([r.perturbation.roll_deg for r in sel], [r.perturbation.depth_ratio for r in sel],
                               c=CLASS_COLORS[cls], marker=marker, s=size, label=cls if grid or not any(
                                   r.run_class == cls and r.grid for r in rows) else None, edgecolors="none")
        ax.set_title(f"depth = {mode}: {100 * result.fraction_converged(mode):.0f}% converged")
        ax.set_xlabel("rotation about the optical axis (deg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    axes[0][0].set_ylabel("initial depth / desired depth")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
