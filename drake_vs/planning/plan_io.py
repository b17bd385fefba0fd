"""A plan as data: ``plan.csv`` (the table), ``plan.json`` (solver report, constraint checks,
problem size, the work cell) and ``plan.png`` (:mod:`drake_vs.planning.plan_plot`).

``plan.csv`` columns, one row per step k (see docs/planning.md):

    t, u0, v0, ..., u{N-1}, v{N-1}                 planned feature pixels
    upsilon_x, upsilon_y, upsilon_z,               object twist in C held over [t_k, t_k+1)
    omega_x, omega_y, omega_z                      (m/s, rad/s; zero on the last row)
    p_CO_x, p_CO_y, p_CO_z                         object position in C (m)
    theta_u_CO_x, theta_u_CO_y, theta_u_CO_z       object orientation in C (rad)
    Z0, ..., Z{N-1}                                feature depths (m)
    q0, ..., q5                                    joint angles (rad)
    ref_u0, ref_v0, ...                            the Kalman reference features (px)
    ref_p_CO_x, ..., ref_upsilon_x, ..., ref_omega_z   reference position and twist

:func:`load_plan` reads a folder (or its plan.csv) back into a :class:`Plan` whose ``steps`` are
empty and whose ``metadata`` is the plan.json (the work cell is rebuilt from it).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.math import RigidTransform

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.planning.checks import UNITS
from drake_vs.planning.planner import Plan
from drake_vs.planning.workcell import Workcell

TWIST_COLUMNS = ["upsilon_x", "upsilon_y", "upsilon_z", "omega_x", "omega_y", "omega_z"]
POSITION_COLUMNS = ["p_CO_x", "p_CO_y", "p_CO_z"]
ROTATION_COLUMNS = ["theta_u_CO_x", "theta_u_CO_y", "theta_u_CO_z"]


class PlanFileError(ValueError):
    """A plan folder or file that cannot be read; names the file and the column."""


def plan_columns(num_points: int) -> list[str]:
    features = [f"{a}{i}" for i in range(num_points) for a in "uv"]
    return (["t"] + features + TWIST_COLUMNS + POSITION_COLUMNS + ROTATION_COLUMNS
            + [f"Z{i}" for i in range(num_points)] + [f"q{j}" for j in range(6)]
            + ["ref_" + c for c in features] + ["ref_" + c for c in POSITION_COLUMNS]
            + ["ref_" + c for c in TWIST_COLUMNS])


def plan_table(plan: Plan) -> np.ndarray:
    K = plan.num_steps
    return np.hstack([plan.t[:, None], plan.features.reshape(K, -1), plan.twists, plan.p_CO, plan.theta_u_CO,
                      plan.depths, plan.q, plan.reference_features.reshape(K, -1), plan.reference_p_CO,
                      plan.reference_twists])


def plan_report(plan: Plan) -> dict:
    """The plan.json content (see docs/planning.md)."""
    steps = plan.steps
    times = np.array([s.solve_time for s in steps])
    solver_times = np.array([s.solver_time for s in steps])
    violations = plan.max_violations()
    groups = sorted({g for s in steps for g in s.active})
    statuses = sorted({s.status for s in steps})
    return {
        "solver": plan.solver,
        "status": statuses[0] if len(statuses) == 1 else statuses,
        "solver_status": sorted({s.solver_status for s in steps}),
        "num_steps": plan.num_steps,
        "num_socps": len(steps),
        "period_s": plan.period,
        "duration_s": plan.duration,
        "num_features": plan.num_points,
        "problem_size": plan.problem_size,
        "time": {
            "total_solve_s": float(times.sum()),
            "per_step_mean_ms": float(times.mean() * 1e3),
            "per_step_max_ms": float(times.max() * 1e3),
            "solver_reported_mean_ms": float(solver_times.mean() * 1e3),
            "iterations_mean": float(np.mean([s.iterations for s in steps])),
        },
        "largest_violation": {g: {"value": v, "unit": UNITS[g]}
                              for g, v in violations.items()},
        "slack": {
            "image_envelope_max_px": max(s.image_slack for s in steps),
            "image_envelope_steps_used": sum(1 for s in steps if "I-2" in s.active),
            "cartesian_envelope_max_m": max(s.cartesian_slack for s in steps),
            "cartesian_envelope_steps_used": sum(1 for s in steps if "C-2" in s.active),
        },
        "active_steps": {g: sum(1 for s in steps if g in s.active) for g in groups},
        "realization_gap_max_px": max(s.realization_gap for s in steps),
        "fov_retries": sum(s.fov_retries for s in steps),
        "propagation": plan.config.propagation if plan.config else None,
        "workcell": workcell_dict(plan.workcell) if plan.workcell else None,
        "config_yaml": yaml_dump_typed(plan.config) if plan.config else None,
        "columns": plan_columns(plan.num_points),
        "per_step": [
            {"k": k, "t": float(plan.t[k]), "status": s.status, "solver_status": s.solver_status,
             "solve_time_ms": s.solve_time * 1e3, "solver_time_ms": s.solver_time * 1e3, "iterations": s.iterations, "cost": s.cost,
             "active": s.active, "image_slack_px": s.image_slack, "cartesian_slack_m": s.cartesian_slack,
             "realization_gap_px": s.realization_gap, "fov_retries": s.fov_retries, "violations": s.violations}
            for k, s in enumerate(steps)],
    }


def workcell_dict(cell: Workcell) -> dict:
    K = cell.intrinsics
    return {
        "intrinsics": {"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy, "width": K.width, "height": K.height,
                       "skew": K.skew},
        "X_WC": cell.X_WC.GetAsMatrix4().tolist(),
        "X_EO": cell.X_EO.GetAsMatrix4().tolist(),
        "points_O": np.asarray(cell.points_O).tolist(),
        "q_guess": np.asarray(cell.q_guess).tolist(),
        "joint_limits": None if cell.joint_limits is None else np.asarray(cell.joint_limits).tolist(),
    }


def workcell_from_dict(d: dict) -> Workcell:
    return Workcell(
        intrinsics=CameraIntrinsics(**d["intrinsics"]),
        X_WC=RigidTransform(np.array(d["X_WC"])), X_EO=RigidTransform(np.array(d["X_EO"])),
        points_O=np.array(d["points_O"], dtype=float), q_guess=np.array(d["q_guess"], dtype=float),
        joint_limits=None if d.get("joint_limits") is None else np.array(d["joint_limits"], dtype=float))


def write_plan(plan: Plan, out_dir: str | Path, plot: bool = True) -> dict[str, Path]:
    """Write plan.csv, plan.json and (if ``plot``) plan.png into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out / "plan.csv", "json": out / "plan.json"}
    np.savetxt(paths["csv"], plan_table(plan), delimiter=",", header=",".join(plan_columns(plan.num_points)),
               comments="", fmt="%.17g")
    paths["json"].write_text(json.dumps(plan_report(plan), indent=1))
    if plot:
        from drake_vs.planning.plan_plot import plot_plan

        paths["png"] = plot_plan(plan, out / "plan.png")
    return paths


def load_plan(path: str | Path) -> Plan:
    """Read a plan folder (or its plan.csv; plan.json beside it is read when present)."""
    path = Path(path)
    csv_path = path / "plan.csv" if path.is_dir() else path
    json_path = csv_path.with_name("plan.json")
    if not csv_path.is_file():
        raise PlanFileError(f"{csv_path}: no such plan file")
    with csv_path.open(newline="") as f:
        header = next(csv.reader(f), [])
    n = sum(1 for c in header if c.startswith("u") and c[1:].isdigit())
    expected = plan_columns(n)
    if header != expected:
        missing = [c for c in expected if c not in header]
        extra = [c for c in header if c not in expected]
        raise PlanFileError(f"{csv_path}: row 1: not a plan table for {n} features"
                            + (f"; missing column(s) {', '.join(missing[:5])}" if missing else "")
                            + (f"; unexpected column(s) {', '.join(extra[:5])}" if extra else ""))
    table = np.atleast_2d(np.loadtxt(csv_path, delimiter=",", skiprows=1))
    bad = np.argwhere(~np.isfinite(table))
    if bad.size:
        r, c = bad[0]
        raise PlanFileError(f"{csv_path}: row {r + 2}, column '{expected[c]}': not a finite number")
    metadata = json.loads(json_path.read_text()) if json_path.is_file() else {}
    cols = {name: table[:, i] for i, name in enumerate(expected)}
    K = len(table)
    stack = lambda names: np.column_stack([cols[c] for c in names])  # noqa: E731
    features = [f"{a}{i}" for i in range(n) for a in "uv"]
    return Plan(
        t=cols["t"], features=stack(features).reshape(K, n, 2), twists=stack(TWIST_COLUMNS),
        p_CO=stack(POSITION_COLUMNS), theta_u_CO=stack(ROTATION_COLUMNS),
        depths=stack([f"Z{i}" for i in range(n)]), q=stack([f"q{j}" for j in range(6)]),
        reference_features=stack(["ref_" + c for c in features]).reshape(K, n, 2),
        reference_p_CO=stack(["ref_" + c for c in POSITION_COLUMNS]),
        reference_twists=stack(["ref_" + c for c in TWIST_COLUMNS]),
        problem_size=metadata.get("problem_size", {}),
        workcell=workcell_from_dict(metadata["workcell"]) if metadata.get("workcell") else None,
        solver=metadata.get("solver", ""), metadata=metadata)
