"""How a run ended: the verdict vocabulary shared by simulations and analyses."""

from __future__ import annotations

from enum import Enum


class RunError(RuntimeError):
    """Raised by a system that refuses its input mid-run (e.g. a camera image no working camera
    could produce): the simulation ends with the verdict ``error`` and this message, and the log
    keeps every sample before it."""


class Verdict(str, Enum):
    """Why a run stopped.

    * ``converged``: ||s - s*|| fell below the stop tolerance.
    * ``diverged``: the camera ran away (a depth beyond the limit: camera retreat) or a value
      became non-finite.
    * ``local_minimum``: the twist vanished while the error stayed above tolerance
      (``L_hat^+ e ~ 0`` with ``e != 0``).
    * ``singular``: the interaction matrix lost rank (condition number beyond the limit).
    * ``features_lost``: a feature left the image or went behind the camera.
    * ``pose_invalid``: a pose-based law's pose estimate became invalid (too few points, a
      degenerate configuration, the target behind the camera); the reason is the estimator's.
    * ``limit_reached``: a joint or torque limit stopped the robot (arm scenarios).
    * ``time_out``: the duration elapsed without any of the above.
    * ``error``: a system refused its input mid-run (e.g. an all-black camera image) or the
      simulation failed; the reason is its message, and the log holds every row before it.
    * ``interrupted``: stopped from outside (Ctrl-C, SIGTERM, the wall-clock limit); the log
      holds every row before it.
    """

    CONVERGED = "converged"
    DIVERGED = "diverged"
    LOCAL_MINIMUM = "local_minimum"
    SINGULAR = "singular"
    FEATURES_LOST = "features_lost"
    POSE_INVALID = "pose_invalid"
    LIMIT_REACHED = "limit_reached"
    TIME_OUT = "time_out"
    ERROR = "error"
    INTERRUPTED = "interrupted"
