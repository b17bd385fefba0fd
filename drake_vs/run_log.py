"""The record of a run: per-sample arrays (:class:`RunLog`) and the outcome (:class:`RunSummary`).

Rows are controller samples (sampled law) or logged integrator steps (continuous law).  In
row k, ``twist[k]`` is the twist commanded from the features of row k: for a sampled law it
is the value held over ``[t_k, t_k + T)``.
"""

from __future__ import annotations

import csv
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from drake_vs.se3 import relative_pose_vectors, rotation_matrix_from_quaternion, theta_u_from_quaternion
from drake_vs.strict_json import write_json

TWIST_COLUMNS = ("vx", "vy", "vz", "wx", "wy", "wz")


@dataclass
class RunLog:
    """Per-row arrays of a run (K rows, N points).

    Attributes:
        t: (K,) times (s).
        features: (K, 2N) normalized features ``x0, y0, x1, y1, ...``.
        desired_features: (2N,) s*.
        twist: (K, 6) commanded camera twist ``V_C = [v; w]`` of C relative to the target, in C
            (m/s, rad/s): the one computed from row k's sample (held over [t_k, t_k+1) when sampled).
        pose_WC, pose_WO: (K, 7) pose vectors ``[q; p]`` of the camera and target in W.
        p_OP: (N, 3) target points in O (m).
        pixels: (K, 2N) the features in pixels.
        extra_columns: more log.csv columns (arms: joints, torques; rendered: validity ...).
        camera_jacobian_condition: arms: (K, 1) condition number of J_rel(q) (not in log.csv).
    """

    t: np.ndarray
    features: np.ndarray
    desired_features: np.ndarray
    twist: np.ndarray
    pose_WC: np.ndarray
    pose_WO: np.ndarray
    p_OP: np.ndarray
    pixels: np.ndarray
    extra_columns: dict[str, np.ndarray] = field(default_factory=dict)
    camera_jacobian_condition: np.ndarray | None = None

    @property
    def num_points(self) -> int:
        return self.p_OP.shape[0]

    @property
    def error(self) -> np.ndarray:
        """(K, 2N) feature error s - s*."""
        return self.features - self.desired_features

    @property
    def error_norm(self) -> np.ndarray:
        """(K,) ||s - s*|| (normalized units)."""
        return np.linalg.norm(self.error, axis=1)

    @property
    def pose_CO(self) -> np.ndarray:
        """(K, 7) pose vectors of the target in the camera frame (``cMo``)."""
        return relative_pose_vectors(self.pose_WC, self.pose_WO)

    @property
    def p_CO(self) -> np.ndarray:
        return self.pose_CO[:, 4:]

    @property
    def theta_u_CO(self) -> np.ndarray:
        """(K, 3) rotation of the target in the camera frame as theta-u (rad)."""
        return theta_u_from_quaternion(self.pose_CO[:, :4])

    @property
    def depths(self) -> np.ndarray:
        """(K, N) depth Z of each point in the camera frame (m)."""
        pose_CO = self.pose_CO
        R = rotation_matrix_from_quaternion(pose_CO[:, :4])
        return np.einsum("kj,nj->kn", R[:, 2, :], self.p_OP) + pose_CO[:, 6:7]

    def columns(self) -> dict[str, np.ndarray]:
        """Named columns in log.csv order."""
        n = self.num_points
        cols: dict[str, np.ndarray] = {"t": self.t}
        for i in range(n):
            cols[f"x{i}"] = self.features[:, 2 * i]
            cols[f"y{i}"] = self.features[:, 2 * i + 1]
        cols["error_norm"] = self.error_norm
        for j, name in enumerate(TWIST_COLUMNS):
            cols[name] = self.twist[:, j]
        for j, axis in enumerate("xyz"):
            cols[f"p_CO_{axis}"] = self.p_CO[:, j]
        theta_u = self.theta_u_CO
        for j, axis in enumerate("xyz"):
            cols[f"theta_u_CO_{axis}"] = theta_u[:, j]
        for i in range(n):
            cols[f"u{i}"] = self.pixels[:, 2 * i]
            cols[f"v{i}"] = self.pixels[:, 2 * i + 1]
        depths = self.depths
        for i in range(n):
            cols[f"Z{i}"] = depths[:, i]
        for j, axis in enumerate("xyz"):
            cols[f"p_WC_{axis}"] = self.pose_WC[:, 4 + j]
        for j, axis in enumerate("wxyz"):
            cols[f"q_WC_{axis}"] = self.pose_WC[:, j]
        clash = set(cols) & set(self.extra_columns)
        if clash:
            raise ValueError(f"RunLog: extra columns {sorted(clash)} would overwrite the standard ones")
        cols.update(self.extra_columns)
        return cols

    def write_csv(self, path: Path) -> None:
        cols = self.columns()
        names = list(cols)
        data = np.column_stack([np.asarray(cols[k], dtype=float) for k in names])
        with open(path, "w", newline="") as f:
            f.write(",".join(names) + "\n")
            np.savetxt(f, data, delimiter=",", fmt="%.12g")


def read_log_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a log.csv as a dict of arrays."""
    with open(path) as f:
        names = next(csv.reader(f))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, j] for j, name in enumerate(names)}


@dataclass
class RunSummary:
    """The outcome of a run (written as summary.json).

    Attributes:
        scenario: scenario name.
        converged: True iff the verdict is ``converged``.
        verdict: a :class:`drake_vs.verdicts.Verdict` value.
        reason: one sentence on why the run stopped, with the numbers that decided it.
        final_time: simulated time at the end (s).
        time_error_below_1e-3, time_error_below_1e-6: first time ||s - s*|| < 1e-3 / 1e-6
            (s), or None.  Sampled law: the first sample.  Continuous law: interpolated in
            log(error) between the bracketing logged steps.
        final_error_norm: ||s - s*|| at the end.
        final_translation_error: ||p_CO - p_CO*|| at the end (m).
        final_rotation_error: angle of R_CO* R_CO^T at the end (rad).
        wall_time: seconds of wall time in Simulator.AdvanceTo (not build or import).
        integrator_steps: Simulator steps taken.
        controller_samples: sampled law: samples taken; continuous: 0.
        rows: rows in log.csv.
    """

    scenario: str
    converged: bool
    verdict: str
    reason: str
    final_time: float
    time_error_below_1e_3: float | None
    time_error_below_1e_6: float | None
    final_error_norm: float
    final_translation_error: float
    final_rotation_error: float
    wall_time: float
    integrator_steps: int
    controller_samples: int
    rows: int
    integrator: str
    accuracy: float
    controller_period: float
    depth_mode: str
    extra: dict = field(default_factory=dict)

    def to_json_dict(self) -> dict:
        d = asdict(self)
        d["time_error_below_1e-3"] = d.pop("time_error_below_1e_3")
        d["time_error_below_1e-6"] = d.pop("time_error_below_1e_6")
        d["final_pose_error"] = {
            "translation_m": d.pop("final_translation_error"),
            "rotation_rad": d.pop("final_rotation_error"),
        }
        return d

    def write_json(self, path: Path) -> None:
        write_json(path, self.to_json_dict())


def first_time_below(t: np.ndarray, values: np.ndarray, threshold: float, interpolate: bool) -> float | None:
    """First time ``values`` < threshold; optionally log-linear interpolated between rows."""
    below = np.flatnonzero(values < threshold)
    if below.size == 0:
        return None
    k = int(below[0])
    if not interpolate or k == 0 or not values[k] > 0 or not values[k - 1] > 0:
        return float(t[k])
    a, b = np.log(values[k - 1]), np.log(values[k])
    frac = (a - np.log(threshold)) / (a - b)
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))
