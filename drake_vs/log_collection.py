"""From a finished simulation's loggers to a :class:`~drake_vs.run_log.RunLog`.

Rows are the loop's sample times (or logged steps of a continuous law).  Row signals were
logged at the row times; a sampled system's record (:class:`~drake_vs.loops.protocol.SampleRecord`)
holds what it decided from each sample, tagged with the sample's time, and is joined to the
rows by that time.  So row k of the log is sample k, by construction: no shifting, no
re-evaluation.
"""

from __future__ import annotations

import numpy as np

from drake_vs.loops.protocol import LoggedSignal, LogPlan, Loop, SampleRecord
from drake_vs.run_log import RunLog


def logged(logger, root_context) -> tuple[np.ndarray, np.ndarray]:
    """``(times (K,), values (K, m))`` a VectorLogSink (or a :class:`LoggedSignal`) holds."""
    if isinstance(logger, LoggedSignal):
        return logger.logged(root_context)
    log = logger.FindLog(root_context)
    return log.sample_times().copy(), log.data().T.copy()


def current_value(logger, root_context) -> np.ndarray:
    """What the logger's input port carries in ``root_context`` (a sample not logged yet)."""
    if isinstance(logger, LoggedSignal):
        return logger.current_value(root_context)
    port = logger.get_input_port()
    return np.array(port.Eval(logger.GetMyContextFromRoot(root_context)), dtype=float)


def record_rows(record: SampleRecord, root_context, num_rows: int, period: float) -> dict[str, np.ndarray]:
    """The record's signals, one row per sample ``k = 0 .. num_rows - 1`` (rows it has no
    sample for, at the end of an interrupted run, are missing: the result may be shorter)."""
    _, times = logged(record.sample_time, root_context)
    times = np.append(times[:, 0], current_value(record.sample_time, root_context)[0])
    index = np.full(len(times), -1)
    finite = np.isfinite(times)
    index[finite] = np.rint((times[finite] - record.offset) / period).astype(int)
    position = {}
    for i, k in enumerate(index):  # the last occurrence of each sample wins (a repeated sample is identical)
        if 0 <= k < num_rows:
            position[int(k)] = i
    complete = 0
    while complete in position:
        complete += 1
    rows = [position[k] for k in range(complete)]
    signals = {}
    for name, logger in record.signals.items():
        _, values = logged(logger, root_context)
        values = np.vstack([values, current_value(logger, root_context)[None, :]])
        signals[name] = values[rows]
    return signals


def collect_signals(plan: LogPlan, root_context) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(t, {signal: (K, m)})`` of every row and record signal of the plan."""
    t = None
    signals = {}
    for name, logger in plan.rows.items():
        times, values = logged(logger, root_context)
        t = times if t is None else t
        signals[name] = values
    for record in plan.records:
        signals.update(record_rows(record, root_context, len(t), plan.period))
    rows = min(len(v) for v in signals.values())
    return t[:rows], {name: v[:rows] for name, v in signals.items()}


def run_log(loop: Loop, root_context) -> RunLog:
    """The log of a run from the loop's loggers (see the module docstring)."""
    t, signals = collect_signals(loop.logs, root_context)
    features = signals["features"]
    # Pixels back through the intrinsics that made the features (the believed ones).
    n = loop.goal.depths.shape[0]
    pixels = loop.believed_intrinsics.normalized_to_pixel(features.reshape(len(t), n, 2)).reshape(len(t), 2 * n)
    extra = {}
    if "state" in signals:
        x = signals["state"]
        n = x.shape[1] // 2
        extra.update({f"q{j}": x[:, j] for j in range(n)})
        extra.update({f"qdot{j}": x[:, n + j] for j in range(n)})
    if "torque" in signals:
        extra.update({f"tau{j}": tau for j, tau in enumerate(signals["torque"].T)})
    if "valid" in signals:
        extra.update({f"valid{i}": v for i, v in enumerate(signals["valid"].T)})
        extra.update({f"Z_measured{i}": z for i, z in enumerate(signals["measured_depths"].T)})
        true_features = signals["true_features"]
        for i in range(true_features.shape[1] // 2):
            extra[f"x_true{i}"] = true_features[:, 2 * i]
            extra[f"y_true{i}"] = true_features[:, 2 * i + 1]
    if "planned_features" in signals:  # a tracking run's xi(t), normalized and in pixels (believed intrinsics)
        xi = signals["planned_features"]
        xi_pixels = loop.believed_intrinsics.normalized_to_pixel(xi.reshape(len(t), -1, 2)).reshape(len(t), -1)
        for i in range(xi.shape[1] // 2):
            extra[f"xi_x{i}"], extra[f"xi_y{i}"] = xi[:, 2 * i], xi[:, 2 * i + 1]
            extra[f"xi_u{i}"], extra[f"xi_v{i}"] = xi_pixels[:, 2 * i], xi_pixels[:, 2 * i + 1]
    if "law_error" in signals:
        extra.update({f"law_e{i}": e for i, e in enumerate(signals["law_error"].T)})
    if "pose_valid" in signals:
        extra["pose_valid"] = signals["pose_valid"][:, 0]
        extra["pose_rms"] = signals["pose_rms"][:, 0]
    if "joint_velocity_command" in signals:
        extra.update({f"qdot_cmd{j}": qd for j, qd in enumerate(signals["joint_velocity_command"].T)})
    return RunLog(t=t, features=features, desired_features=loop.desired_features, twist=signals["twist"],
                  pose_WC=signals["camera_pose"], pose_WO=signals["target_pose"], p_OP=loop.point_camera.p_OP,
                  pixels=pixels, extra_columns=extra,
                  camera_jacobian_condition=signals.get("camera_jacobian_condition"))
