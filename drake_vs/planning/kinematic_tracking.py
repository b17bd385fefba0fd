"""Tracking a plan on the arm's exact kinematics, without dynamics: a quick, Drake-free check
of the feed-forward law, and the measurement behind the gain-unit decision (docs/planning.md).

Every control period ``T`` the ideal camera measures the pixels ``s_k`` of the object held by
the arm at ``q``; the law of seed 001 section 6.5,

    v_o = L_hat^+ (xi_dot(t_k) - k e_k),   e_k = s_k - xi(t_k),   k in 1/s,

gives the object twist ``[upsilon; omega]`` in C (pixels and the object's pixel interaction
matrix, :func:`~drake_vs.planning.kinematics.object_interaction_matrix_pixels`, with the
believed intrinsics and the true depths); ``qdot = J_o(q)^+ v_o`` is held over the period (the
project's resolved-rate loop holds the joint-rate command between frames; a perfect joint servo
follows it).  ``xi`` is the plan's
first-order hold and ``xi_dot`` its per-step rate, as the trajectory source outputs them
(:func:`~drake_vs.planning.trajectory.feature_trajectory`, :func:`~drake_vs.planning.trajectory.feed_forward_trajectory`).

The Drake arm loop (a planning scenario with ``planning.track``, :mod:`drake_vs.loops.tracking_parts`)
adds the dynamics, the differential IK's limits and the rendered camera.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.planning.kinematics import ObjectKinematics, object_interaction_matrix_pixels
from drake_vs.planning.trajectory import feature_trajectory, feed_forward_trajectory


@dataclass(frozen=True)
class KinematicTracking:
    """A kinematic tracking run, one row per control sample.

    Attributes:
        t: (S,) sample times (s); the plan ends at ``plan_end``.
        errors: (S, N, 2) ``s_k - xi(t_k)`` (px).
        pixels: (S, N, 2) measured pixels.
        q: (S, 6) joint angles (rad).
        plan_end: the plan's last time (s).
    """

    t: np.ndarray
    errors: np.ndarray
    pixels: np.ndarray
    q: np.ndarray
    plan_end: float

    def error_norms(self) -> np.ndarray:
        """(S,) largest feature error per sample (px): ``max_n ||e_n||``."""
        return np.linalg.norm(self.errors, axis=2).max(axis=1)

    def rms_during_plan(self) -> float:
        """RMS over the plan's samples of every coordinate's error (px)."""
        during = self.t <= self.plan_end + 1e-9
        return float(np.sqrt(np.mean(self.errors[during] ** 2)))

    def error_at(self, time: float) -> float:
        """Largest feature error (px) at the last sample at or before ``time``."""
        i = int(np.searchsorted(self.t, time + 1e-9)) - 1
        return float(self.error_norms()[max(i, 0)])

    def lowest_v(self) -> float:
        return float(self.pixels[..., 1].min())


def track_kinematically(plan, gains_per_second=(22.5, 3.0), switch_fraction: float = 0.8, period: float = 1 / 30,
                        extra: float = 1.0, source: str = "plan", q_start=None,
                        believed: CameraIntrinsics | None = None) -> KinematicTracking:
    """Track ``plan`` (its features, or ``source='reference'`` its Kalman reference) for its
    duration plus ``extra`` seconds.

    Args:
        gains_per_second: k (1/s) before and after ``switch_fraction`` of the plan's duration.
        q_start: the arm's start (rad); default the plan's first row.
        believed: the controller's intrinsics (default the plan's cell's: no calibration error).
    """
    cell = plan.workcell
    believed = believed or cell.intrinsics
    kinematics = ObjectKinematics(cell.arm(), cell.intrinsics, cell.points_O)
    xi = feature_trajectory(plan, units="pixels", source=source)
    xi_dot = feed_forward_trajectory(xi)
    t0, end = float(plan.t[0]), float(plan.t[-1])
    q = np.array(plan.q[0] if q_start is None else q_start, dtype=float)
    times = t0 + period * np.arange(int(round((plan.duration + extra) / period)) + 1)
    errors, pixels, joints = [], [], []
    for t in times:
        state = kinematics.state(q)
        e = state.pixels.ravel() - xi.value(min(t, end)).ravel()
        feed_forward = xi_dot.value(t).ravel()
        k = gains_per_second[0] if t < t0 + switch_fraction * plan.duration - 1e-9 else gains_per_second[1]
        L_hat = object_interaction_matrix_pixels(state.pixels, state.depths, state.r_C, believed)
        v = np.linalg.pinv(L_hat) @ (feed_forward - k * e)
        qdot = np.linalg.pinv(state.J_o) @ v
        errors.append(e.reshape(-1, 2))
        pixels.append(state.pixels)
        joints.append(q.copy())
        q = q + period * qdot
    return KinematicTracking(times, np.array(errors), np.array(pixels), np.array(joints), end)


#: The disturbances of the gain-unit study: a start offset (0.5 deg on joints 1 and 2, about
#: 16 px) and the seed's calibration error of section 6.5.3 (+10 % on fx, fy, cx, cy).
START_OFFSET_DEG = (0.5, 0.5, 0.0, 0.0, 0.0, 0.0)
CALIBRATION_ERROR = 0.10


def gain_unit_study(plan, period: float = 1 / 30, per_sample=(0.75, 0.1)) -> list[dict]:
    """The seed's gains read per second (``per_sample`` as 1/s) and per sample (``/ period``),
    tracking ``plan`` nominally, from an offset start, with a calibration error, and with both:
    one row per case and reading (RMS during the plan, error at its end and one second later,
    lowest v, all in px)."""
    K = plan.workcell.intrinsics
    s = 1.0 + CALIBRATION_ERROR
    believed = CameraIntrinsics(fx=s * K.fx, fy=s * K.fy, cx=s * K.cx, cy=s * K.cy, width=K.width, height=K.height)
    offset = plan.q[0] + np.radians(START_OFFSET_DEG)
    cases = {"nominal": {}, "start offset": {"q_start": offset}, "intrinsics +10 %": {"believed": believed},
             "both": {"q_start": offset, "believed": believed}}
    readings = {"per second": tuple(per_sample), "per sample": (per_sample[0] / period, per_sample[1] / period)}
    rows = []
    for case, options in cases.items():
        for reading, gains in readings.items():
            run = track_kinematically(plan, gains, period=period, **options)
            rows.append({"case": case, "reading": reading, "rms_px": run.rms_during_plan(),
                         "end_px": run.error_at(plan.t[-1]), "end_plus_1s_px": run.error_at(plan.t[-1] + 1.0),
                         "lowest_v_px": run.lowest_v()})
    return rows


if __name__ == "__main__":  # python -m drake_vs.planning.kinematic_tracking: the table of docs/planning.md
    from drake_vs.planning.planner import make_plan
    from drake_vs.planning.synthetic import generate_demonstrations, simulation_1, simulation_2

    print("| plan | case | lambda read | RMS (px) | at the end (px) | 1 s later (px) | lowest v (px) |")
    print("|---|---|---|---|---|---|---|")
    for name, config in (("Sim 1", simulation_1()), ("Sim 2", simulation_2())):
        generated = generate_demonstrations(config)
        for r in gain_unit_study(make_plan(generated.demonstrations, workcell=generated.workcell)):
            print(f"| {name} | {r['case']} | {r['reading']} | {r['rms_px']:.3f} | {r['end_px']:.3f} | "
                  f"{r['end_plus_1s_px']:.3f} | {r['lowest_v_px']:.2f} |")
