"""Synthetic demonstrations for the planner: seed 001's Simulation 1 and Simulation 2 shapes.

Each demonstration m moves the object from a start to an end position (in the camera frame C)
while rotating it by ``rotation_deg`` about the camera axis ``rotation_axis_C`` through the
object's origin, over ``durations[m]`` seconds, sampled at the camera's frame period:

    p_CO(t) = p0_m + s(t) (p1_m - p0_m) + sin(pi s(t)) d_m,
    R_CO(t) = R(axis, s(t) rotation) R_CO0,

with ``s`` the time profile (``constant_velocity``: s = t/T; ``minimum_jerk``: the fifth-order
rest-to-rest profile of human reaching), ``d_m`` a random mid-course deviation (the human-like
spread of Simulation 2; zero in Simulation 1), and per-demonstration start/end offsets.  The
features are the exact projections of the object's points through the work cell's camera,
plus optional Gaussian pixel noise; the pose columns carry optional pose noise.

Every frame is checked to be reachable by the Puma 560 holding the object at ``X_EO``, inside
its joint limits (by continuation of
:func:`drake_vs.planning.kinematics.solve_object_configuration`, which finds the same solution as
:func:`drake_vs.arm_model.solve_configuration`): the plan
is made for this arm, so its demonstrations must be ones it could have done.

Simulation 1 (:func:`simulation_1`): M = 3, constant velocity, 60 deg about y, 6 coplanar
points; the demonstrations end near the top of the image: two of them leave it (v < 0), their
mean ends inside the 10-px margin (above v = 9.5 px), the deliberate field-of-view violation
of the seed.
Simulation 2 (:func:`simulation_2`): M = 5, minimum-jerk ("human") timing with random
mid-course deviations, start/end offsets and durations, pixel and pose noise, the same 60 deg.
"""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_vs.planning.demonstrations import Demonstration
from drake_vs.planning.kinematics import ObjectKinematics, solve_object_configuration
from drake_vs.planning.preprocess import theta_u_of_rotations
from drake_vs.planning.synthetic_config import (  # noqa: F401  (re-exported: the generator's API)
    MAX_COORDINATE,
    MAX_DURATION,
    MAX_FRAMES,
    PROFILES,
    RANGES,
    SIX_POINTS,
    SyntheticDemonstrationError,
    SyntheticDemonstrationsConfig,
    validate_synthetic_config,
)
from drake_vs.planning.workcell import Workcell, eye_to_hand_workcell
from drake_vs.projection import project_points


def simulation_1(**overrides) -> SyntheticDemonstrationsConfig:
    """Seed 001 Simulation 1: three constant-velocity demonstrations with a 60 deg rotation about
    the camera's y axis; they end near the top edge: demonstration 2 leaves the image, and the
    features' mean ends above the 10-px field-of-view bound."""
    config = SyntheticDemonstrationsConfig(
        num_demonstrations=3,
        points=[list(p) for p in SIX_POINTS],
        durations=[2.0, 2.2, 2.4],
        start_offsets=[[0.0, 0.0, 0.0], [0.01, 0.0, 0.005], [-0.005, 0.01, 0.0]],
        end_offsets=[[0.0, 0.004, 0.0], [0.01, -0.002, 0.0], [-0.01, -0.012, 0.005]],
        profile="constant_velocity",
    )
    return dataclasses.replace(config, **overrides)


def simulation_2(**overrides) -> SyntheticDemonstrationsConfig:
    """Seed 001 Simulation 2's shape: five human-like demonstrations (minimum-jerk timing, random
    deviations, offsets and durations) with pixel and pose noise, plus the 60 deg rotation."""
    config = SyntheticDemonstrationsConfig(
        num_demonstrations=5,
        points=[list(p) for p in SIX_POINTS],
        durations=[2.4],
        duration_spread=0.3,
        start_translation=[-0.06, 0.05, 0.40],
        end_translation=[0.05, -0.04, 0.34],
        offset_spread=0.004,
        via_spread=0.012,
        profile="minimum_jerk",
        pixel_noise=0.5,
        position_noise=0.0005,
        rotation_noise_deg=0.2,
        seed=2,
    )
    return dataclasses.replace(config, **overrides)


def load_synthetic_config(path: str | Path) -> SyntheticDemonstrationsConfig:
    """Load a generator configuration from YAML (unknown keys are errors naming the file)."""
    try:
        return yaml_load_typed(schema=SyntheticDemonstrationsConfig, filename=str(path))
    except (RuntimeError, ValueError, TypeError) as exc:
        raise SyntheticDemonstrationError(str(exc), None, str(path)) from exc


@dataclass(frozen=True)
class SyntheticDemonstrations:
    """Generated demonstrations, their noise-free truth, and the arm's joint paths.

    Attributes:
        demonstrations: what a recorder would give (noisy if noise was asked for).
        truth: the same demonstrations without noise.
        joint_paths: per demonstration, (K, 6) joint angles (rad) holding the object on its path
            (empty if the reachability check was off).
        workcell: the cell they were generated in (with the configuration's points).
    """

    demonstrations: list[Demonstration]
    truth: list[Demonstration]
    joint_paths: list[np.ndarray]
    workcell: Workcell


def generate_demonstrations(config: SyntheticDemonstrationsConfig, workcell: Workcell | None = None,
                            ) -> SyntheticDemonstrations:
    """Generate the configured demonstrations in ``workcell`` (default: the shipped eye-to-hand
    cell), with the configuration's points if it gives them, else the cell's."""
    validate_synthetic_config(config)
    cell = workcell or eye_to_hand_workcell()
    if config.points is not None:
        cell = cell.with_points(config.points)
    rng = np.random.default_rng(config.seed)
    M = config.num_demonstrations
    durations = np.resize(np.asarray(config.durations, dtype=float), M)
    durations = durations + rng.uniform(-config.duration_spread, config.duration_spread, M)
    offsets0 = _offsets(config.start_offsets, M) + rng.normal(0, config.offset_spread, (M, 3))
    offsets1 = _offsets(config.end_offsets, M) + rng.normal(0, config.offset_spread, (M, 3))
    deviations = rng.normal(0, config.via_spread, (M, 3))
    axis = np.asarray(config.rotation_axis_C, dtype=float)
    axis = axis / np.linalg.norm(axis)
    R0 = RotationMatrix(RollPitchYaw(np.radians(config.start_rpy_deg))).matrix()
    kinematics = ObjectKinematics(cell.arm(), cell.intrinsics, cell.points_O)
    demos, truths, joints = [], [], []
    for m in range(M):
        t = np.arange(int(round(durations[m] / config.frame_period)) + 1) * config.frame_period
        s = _profile(t / t[-1], config.profile)
        p0 = np.asarray(config.start_translation) + offsets0[m]
        p1 = np.asarray(config.end_translation) + offsets1[m]
        p = p0 + s[:, None] * (p1 - p0) + np.sin(np.pi * s)[:, None] * deviations[m]
        R = _rotations_about(axis, np.radians(config.rotation_deg) * s) @ R0
        source = f"synthetic demo {m}"
        truth = _demonstration(cell, t, p, R, source)
        joints.append(_check_reachable(kinematics, p, R, cell.q_guess, config.check_reachability, source, t))
        truths.append(truth)
        demos.append(_add_noise(truth, config, rng))
    return SyntheticDemonstrations(demos, truths, joints, cell)


def _offsets(rows, M) -> np.ndarray:
    if not rows:
        return np.zeros((M, 3))
    return np.asarray(rows, dtype=float)


def _profile(tau, kind) -> np.ndarray:
    if kind == "constant_velocity":
        return tau
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _rotations_about(axis, angles) -> np.ndarray:
    """(K, 3, 3) rotations by ``angles`` about the unit ``axis`` (Rodrigues, vectorized)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def _demonstration(cell: Workcell, t, p, R, source) -> Demonstration:
    p_CP = np.einsum("kij,nj->kni", R, cell.points_O) + p[:, None, :]
    xy, _ = project_points(p_CP.reshape(-1, 3), where=f"{source}: object point")
    pixels = cell.intrinsics.normalized_to_pixel(xy).reshape(len(t), -1, 2)
    theta_u = theta_u_of_rotations(R)
    return Demonstration(t=t, features=pixels, p_CO=p.copy(), theta_u_CO=theta_u, source=source)


def _check_reachable(kinematics, p, R, q_guess, which, source, t) -> np.ndarray:
    if which == "none":
        return np.empty((0, 6))
    frames = range(len(t))
    lo, hi = kinematics.arm.joint_limits[:, 0], kinematics.arm.joint_limits[:, 1]
    q, path = np.asarray(q_guess, dtype=float), []
    for k in frames:
        X_CO = RigidTransform(RotationMatrix(R[k]), p[k])
        try:
            q = solve_object_configuration(kinematics, X_CO, q)
        except RuntimeError as exc:
            raise SyntheticDemonstrationError(
                f"{source}, frame {k} (t = {t[k]:.3f} s): the Puma cannot hold the object at p_CO = "
                f"{np.round(p[k], 4).tolist()} m ({exc})", where=None) from None
        outside = np.flatnonzero((q < lo) | (q > hi))
        if outside.size:
            j = outside[0]
            raise SyntheticDemonstrationError(
                f"{source}, frame {k} (t = {t[k]:.3f} s): joint {j + 1} at {np.degrees(q[j]):.1f} deg is outside "
                f"its limits [{np.degrees(lo[j]):.0f}, {np.degrees(hi[j]):.0f}] deg", where=None)
        path.append(q)
    return np.array(path)


def _add_noise(truth: Demonstration, config: SyntheticDemonstrationsConfig, rng) -> Demonstration:
    if config.pixel_noise == 0 and config.position_noise == 0 and config.rotation_noise_deg == 0:
        return truth
    K = truth.num_frames
    features = truth.features + rng.normal(0.0, config.pixel_noise, truth.features.shape)
    p_CO = truth.p_CO + rng.normal(0.0, config.position_noise, (K, 3))
    theta_u = truth.theta_u_CO + rng.normal(0.0, np.radians(config.rotation_noise_deg), (K, 3))
    return Demonstration(t=truth.t, features=features, p_CO=p_CO, theta_u_CO=theta_u, source=truth.source)
