"""The configuration of synthetic demonstrations (what ``demonstrations.synthetic`` holds in a
scenario) and its validation, apart from the generator (:mod:`drake_vs.planning.synthetic`),
which needs the arm's kinematics: a scenario's schema imports this module only."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field

import numpy as np

from drake_vs.planning.config import check_range

#: 6 coplanar points (m) in the object frame: a 40 x 60 mm grid, z = 0.
SIX_POINTS = [[0.02, 0.03, 0.0], [-0.02, 0.03, 0.0], [0.02, 0.0, 0.0],
              [-0.02, 0.0, 0.0], [0.02, -0.03, 0.0], [-0.02, -0.03, 0.0]]
PROFILES = ("constant_velocity", "minimum_jerk")


class SyntheticDemonstrationError(ValueError):
    """A generator configuration that cannot produce demonstrations.  ``field`` names the bad
    field (None for a frame the arm cannot reach: the message names the demonstration and
    frame); ``message`` is the text without the prefix."""

    def __init__(self, message: str, field: str | None = None, where: str | None = "synthetic demonstrations"):
        super().__init__(": ".join(part for part in (where, field, message) if part))
        self.field = field
        self.message = message


@dataclass
class SyntheticDemonstrationsConfig:
    """What to generate (YAML-loadable; all lengths in metres, angles in degrees).

    Attributes:
        num_demonstrations: M.
        frame_period: camera frame period (s).
        durations: one duration per demonstration (s), or one value for all.
        duration_spread: extra uniform random duration in [-spread, +spread] (s).
        points: the object's feature points ``p_OP`` (m), N x 3; None: the work cell's (in a
            scenario, always ``target.points``).
        start_translation, end_translation: nominal ``p_CO`` at the start and end (m).
        start_rpy_deg: ``R_CO`` at the start as roll-pitch-yaw (deg).
        rotation_deg: total rotation over the motion (deg) about ``rotation_axis_C``.
        rotation_axis_C: the rotation axis, in the camera frame.
        start_offsets, end_offsets: per-demonstration offsets (m), M x 3 (empty: none).
        offset_spread: std of random start and end offsets, per axis (m).
        via_spread: std of the random mid-course deviation ``d_m``, per axis (m).
        profile: ``constant_velocity`` or ``minimum_jerk``.
        pixel_noise: std of the Gaussian noise on every pixel coordinate (px).
        position_noise: std of the noise on the recorded p_CO (m).
        rotation_noise_deg: std of the noise on each theta-u component of the recorded R_CO (deg).
        seed: random seed (offsets, durations, deviations, noise).
        check_reachability: ``all`` frames (by continuation from the cell's q_guess, so a frame
            is reached on the same arm branch as the one before it) or ``none``.
    """

    num_demonstrations: int = 3
    frame_period: float = 1.0 / 30.0
    durations: list[float] = field(default_factory=lambda: [2.0])
    duration_spread: float = 0.0
    points: list[list[float]] | None = None
    start_translation: list[float] = field(default_factory=lambda: [-0.06, 0.05, 0.40])
    end_translation: list[float] = field(default_factory=lambda: [0.06, -0.07, 0.34])
    start_rpy_deg: list[float] = field(default_factory=lambda: [180.0, -30.0, 0.0])
    rotation_deg: float = 60.0
    rotation_axis_C: list[float] = field(default_factory=lambda: [0.0, 1.0, 0.0])
    start_offsets: list[list[float]] = field(default_factory=list)
    end_offsets: list[list[float]] = field(default_factory=list)
    offset_spread: float = 0.0
    via_spread: float = 0.0
    profile: str = "constant_velocity"
    pixel_noise: float = 0.0
    position_noise: float = 0.0
    rotation_noise_deg: float = 0.0
    seed: int = 0
    check_reachability: str = "all"


#: The documented ranges (low, high, unit) of the scalar fields (docs/scenarios.md).
RANGES = {
    "num_demonstrations": (1, 100, ""),
    "frame_period": (1e-4, 1.0, "s"),
    "duration_spread": (0.0, 60.0, "s"),
    "rotation_deg": (-360.0, 360.0, "deg"),
    "offset_spread": (0.0, 0.5, "m"),
    "via_spread": (0.0, 0.5, "m"),
    "pixel_noise": (0.0, 100.0, "px"),
    "position_noise": (0.0, 0.1, "m"),
    "rotation_noise_deg": (0.0, 30.0, "deg"),
    "seed": (0, 2**63 - 1, ""),
}
MAX_DURATION = 600.0            # s, each demonstration
MAX_COORDINATE = 10.0           # m, |p_CO| components and offsets; points within 1 m of O
MAX_FRAMES = 100_000            # per demonstration: duration / frame_period


def validate_synthetic_config(config: SyntheticDemonstrationsConfig) -> None:
    """Raise :class:`SyntheticDemonstrationError` naming the first bad field (every numeric
    field has the documented range of docs/scenarios.md)."""
    def fail(name, why):
        raise SyntheticDemonstrationError(why, name)

    for name, (low, high, unit) in RANGES.items():
        check_range(fail, name, getattr(config, name), low, high, unit)
    if not config.durations:
        fail("durations", "give one duration (s) per demonstration, or one for all")
    if len(config.durations) not in (1, config.num_demonstrations):
        fail("durations", f"give 1 or {config.num_demonstrations} durations, got {len(config.durations)}")
    shortest = 3 * config.frame_period + config.duration_spread
    for d in config.durations:
        check_range(fail, "durations", d, shortest, MAX_DURATION, f"s (above 3 frame periods plus the spread "
                    f"{config.duration_spread:g} s)", low_open=True)
    frames = (max(config.durations) + config.duration_spread) / config.frame_period
    if frames > MAX_FRAMES:
        fail("durations", f"{frames:.0f} frames per demonstration at frame_period {config.frame_period:g} s; "
                          f"at most {MAX_FRAMES}")
    if config.points is not None:
        points = np.asarray(config.points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) < 3:
            fail("points", f"need N >= 3 points of 3 coordinates (m), got {config.points}")
        if np.abs(points).max() > 1.0:
            fail("points", f"coordinates must be within 1 m of the object's origin, got {config.points}")
    for name in ("start_translation", "end_translation", "start_rpy_deg", "rotation_axis_C"):
        if len(getattr(config, name)) != 3:
            fail(name, f"need 3 values, got {getattr(config, name)}")
    for name in ("start_translation", "end_translation"):
        x, y, z = getattr(config, name)
        check_range(fail, name, z, 0.0, MAX_COORDINATE, "m (in front of the camera: z > 0)", low_open=True)
        for c in (x, y):
            check_range(fail, name, c, -MAX_COORDINATE, MAX_COORDINATE, "m")
    for angle in config.start_rpy_deg:
        check_range(fail, "start_rpy_deg", angle, -360.0, 360.0, "deg")
    if not np.linalg.norm(config.rotation_axis_C) > 0:
        fail("rotation_axis_C", f"must be a non-zero vector, got {config.rotation_axis_C}")
    for name in ("start_offsets", "end_offsets"):
        rows = getattr(config, name)
        if rows and np.asarray(rows, dtype=float).shape != (config.num_demonstrations, 3):
            fail(name, f"need {config.num_demonstrations} rows of 3 (one per demonstration), got {rows}")
        if rows and np.abs(np.asarray(rows, dtype=float)).max() > 1.0:
            fail(name, f"offsets must be within 1 m, got {rows}")
    if config.profile not in PROFILES:
        fail("profile", f"'{config.profile}' is not one of {', '.join(PROFILES)}")
    if config.check_reachability not in ("all", "none"):
        fail("check_reachability", f"'{config.check_reachability}' is not all or none")
