"""The summary of a finished run: the verdict and the figures a user looks at first."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_vs.log_collection import logged
from drake_vs.loops import Loop
from drake_vs.run_log import RunLog, RunSummary, first_time_below
from drake_vs.se3 import pose_vector_from_rigid_transform, rotation_angle_between
from drake_vs.verdicts import Verdict

#: A joint within this distance (rad) of a position limit counts as at the limit.
JOINT_LIMIT_MARGIN = 1e-3
#: A camera Jacobian J_rel with a condition number above this is near a singular arm configuration.
NEAR_SINGULAR_ARM = 100.0


@dataclass
class Outcome:
    """How the simulation ended: the judge's verdict and reason, or None (the duration elapsed)."""

    verdict: Verdict | None = None
    reason: str = ""


def limits_touched(loop: Loop, root_context) -> tuple[list[int], list[int]]:
    """Joints (numbered from 1) that touched a position limit, and joints whose torque command
    exceeded the actuator limit (so the saturation clipped it), at the torque-loop rate."""
    _, x = logged(loop.logs.fast["state"], root_context)
    _, tau = logged(loop.logs.fast["torque_command"], root_context)
    robot = loop.robot
    n = robot.arm.num_joints
    q = x[:, :n]
    lo, hi = robot.arm.joint_limits[:, 0], robot.arm.joint_limits[:, 1]
    at_limit = ((q <= lo + JOINT_LIMIT_MARGIN) | (q >= hi - JOINT_LIMIT_MARGIN)).any(axis=0)
    saturated = (np.abs(tau) > robot.torque_limits).any(axis=0)
    return [int(j) + 1 for j in np.flatnonzero(at_limit)], [int(j) + 1 for j in np.flatnonzero(saturated)]


def summarize(loop: Loop, log: RunLog, outcome: Outcome, root_context, wall_time: float, steps: int) -> RunSummary:
    scenario = loop.scenario
    error_norm = log.error_norm
    if len(log.t) == 0:  # stopped before the first sample completed: nothing to report but why
        return _empty_summary(loop, outcome, wall_time, steps)
    joints_hit, torques_hit = limits_touched(loop, root_context) if loop.robot is not None else ([], [])
    conditions = log.camera_jacobian_condition[:, 0] if log.camera_jacobian_condition is not None else None
    if outcome.verdict is None:
        verdict = Verdict.TIME_OUT
        reason = (f"the duration {scenario.simulation.duration:g} s elapsed with ||s - s*|| = "
                  f"{error_norm[-1]:.3g} above the tolerance {scenario.simulation.stop_tolerance:.3g}")
        if torques_hit:
            reason += f"; torque limits hit on joints {torques_hit}"
        if joints_hit:
            reason += f"; joint limits hit on joints {joints_hit}"
        if conditions is not None and conditions[0] > NEAR_SINGULAR_ARM:
            reason += (f"; the arm started near a singular configuration (camera Jacobian condition "
                       f"{conditions[0]:.3g})")
    else:
        verdict, reason = outcome.verdict, outcome.reason
    desired = pose_vector_from_rigid_transform(loop.geometry.X_CO_desired)
    final = log.pose_CO[-1]
    return RunSummary(
        scenario=scenario.name,
        converged=verdict == Verdict.CONVERGED,
        verdict=verdict.value,
        reason=reason,
        final_time=float(log.t[-1]),
        time_error_below_1e_3=first_time_below(log.t, error_norm, 1e-3, not loop.sampled),
        time_error_below_1e_6=first_time_below(log.t, error_norm, 1e-6, not loop.sampled),
        final_error_norm=float(error_norm[-1]),
        final_translation_error=float(np.linalg.norm(final[4:] - desired[4:])),
        final_rotation_error=float(rotation_angle_between(final[:4], desired[:4])),
        wall_time=wall_time,
        integrator_steps=int(steps),
        controller_samples=int(len(log.t)) if loop.sampled else 0,
        rows=int(len(log.t)),
        integrator=scenario.simulation.integrator.integration_scheme,
        accuracy=scenario.simulation.integrator.accuracy,
        controller_period=scenario.controller.period,
        depth_mode=scenario.controller.depth,
        extra={**_arm_summary(loop, log, joints_hit, torques_hit, conditions), **_law_summary(loop, log),
               **_tracking_summary(loop, log)},
    )


def _law_summary(loop: Loop, log: RunLog) -> dict:
    """A law other than ibvs: its name and final error; an estimated pose: the estimate's
    final reprojection RMS (px) and how many rows had no valid estimate."""
    c = loop.scenario.controller
    if c.law == "ibvs":
        return {}
    cols = log.extra_columns
    law_error = np.column_stack([cols[k] for k in cols if k.startswith("law_e")])
    acting = "pose_valid" not in cols or cols["pose_valid"][-1] > 0.5  # else the law's error reads 0
    extra = {"law": c.law, "final_law_error_norm": float(np.linalg.norm(law_error[-1])) if acting else None}
    if c.uses_pose:
        extra["pose_source"] = "true" if c.true_pose else "estimated"
    if "pose_rms" in cols:
        rms = float(cols["pose_rms"][-1])
        extra["pose_estimate"] = {"final_reprojection_rms_px": rms if np.isfinite(rms) else None,
                                  "invalid_rows": int(np.sum(cols["pose_valid"] < 0.5))}
    return extra


def _empty_summary(loop: Loop, outcome: Outcome, wall_time: float, steps: int) -> RunSummary:
    scenario, nan = loop.scenario, float("nan")
    verdict = outcome.verdict or Verdict.TIME_OUT
    return RunSummary(
        scenario=scenario.name, converged=False, verdict=verdict.value,
        reason=(outcome.reason or "no sample completed") + "; no sample was logged", final_time=0.0,
        time_error_below_1e_3=None, time_error_below_1e_6=None, final_error_norm=nan, final_translation_error=nan,
        final_rotation_error=nan, wall_time=wall_time, integrator_steps=int(steps), controller_samples=0, rows=0,
        integrator=scenario.simulation.integrator.integration_scheme, accuracy=scenario.simulation.integrator.accuracy,
        controller_period=scenario.controller.period, depth_mode=scenario.controller.depth, extra={})


def _tracking_summary(loop: Loop, log: RunLog) -> dict:
    if getattr(loop, "tracking", None) is None:
        return {}
    from drake_vs.tracking_report import tracking_metrics

    return {"tracking": tracking_metrics(loop, log)}


def _arm_summary(loop: Loop, log: RunLog, joints_hit, torques_hit, conditions) -> dict:
    if loop.robot is None:
        return {}
    robot = loop.scenario.robot
    n = loop.robot.arm.num_joints
    q = np.array([log.extra_columns[f"q{j}"][-1] for j in range(n)])
    return {
        "robot": robot.model,
        "mount": robot.mount,
        "control": robot.control,
        "plant": "discrete" if robot.discrete_plant else "continuous",
        "joint_limits_hit": joints_hit,
        "torque_limits_hit": torques_hit,
        "final_q_deg": np.degrees(q).round(4).tolist(),
        "initial_camera_jacobian_condition": float(conditions[0]),
        "max_camera_jacobian_condition": float(conditions.max()),
        "joints_numbered_from": 1,
    }
