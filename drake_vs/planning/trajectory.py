"""A plan (or its Kalman reference) as Drake trajectory sources for the tracking controller.

The tracking law of seed 001 section 6.5 is ``v = L_hat^+ (xi_dot - lambda e)``, ``e = s - xi(t)``:
the controller needs the desired features ``xi(t)`` and, as feed-forward, their rate
``xi_dot(t)``.  The plan's features are joined by straight segments (Drake's first-order-hold
``PiecewisePolynomial``); the feed-forward is the plan's own per-step rate
``(xi_{k+1} - xi_k) / dt``, the rate of the step the plan's twist is held over.  It is a
zero-order hold whose steps change half-way between knots, on [t_k - dt/2, t_k+1 - dt/2): a law
sampled at the knots (the arm loop samples every frame, and the plan's period is the frame
period) gets step k's rate at t_k whichever side of the knot its floating-point sample time
falls (the exact derivative of the first-order hold switches at the knot itself, so a sample one
ulp early would get step k-1's).  After the last knot the value is held and the rate is zero.

The gain schedule (lambda = 0.75 for the first 4/5 of the plan, 0.1 after; seed 001 Exp. 1) is a
zero-order-hold trajectory on its own output, in 1/s (the project's ``controller.gain`` unit).
The seed's values are per control sample (docs/planning.md, "The gain's unit": measured both
ways), so at a control period T the law's gains are ``0.75 / T`` and ``0.1 / T`` per second
(:func:`seed_gains`; 22.5 and 3 /s at 30 fps).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_vs.intrinsics import CameraIntrinsics

SOURCES = ("plan", "reference")
UNITS = ("normalized", "pixels")
#: The seed's gain schedule, per control sample: the fraction of the error the law removes
#: in one period (seed 001 section 6.5, Exp. 1).
SEED_GAINS_PER_SAMPLE = (0.75, 0.1)


def seed_gains(period: float, per_sample=SEED_GAINS_PER_SAMPLE) -> tuple[float, float]:
    """The seed's per-sample gains as the law's gains in 1/s at control period ``period`` (s)."""
    if not period > 0:
        raise ValueError(f"period must be positive (s), got {period}")
    return per_sample[0] / period, per_sample[1] / period


def feature_trajectory(plan, units: str = "normalized", source: str = "plan",
                       intrinsics: CameraIntrinsics | None = None) -> PiecewisePolynomial:
    """First-order hold through the plan's (or reference's) features, interleaved
    ``x0, y0, x1, ...`` in normalized coordinates (``units='normalized'``) or ``u0, v0, ...`` px."""
    if source not in SOURCES:
        raise ValueError(f"source '{source}' is not one of {', '.join(SOURCES)}")
    if units not in UNITS:
        raise ValueError(f"units '{units}' is not one of {', '.join(UNITS)}")
    pixels = plan.features if source == "plan" else plan.reference_features
    if units == "normalized":
        intrinsics = intrinsics or plan.workcell.intrinsics
        values = intrinsics.pixel_to_normalized(pixels)
    else:
        values = pixels
    K = len(plan.t)
    return PiecewisePolynomial.FirstOrderHold(plan.t, values.reshape(K, -1).T)


def feed_forward_trajectory(xi: PiecewisePolynomial) -> PiecewisePolynomial:
    """The per-step rates of the first-order hold ``xi``, held on [t_k - dt_k-1/2, t_k+1 - dt_k/2)
    (step 0 from t_0, zero from half-way into the last step; see the module docstring)."""
    t = np.asarray(xi.get_segment_times())
    values = np.column_stack([xi.value(tk).ravel() for tk in t])
    rates = np.diff(values, axis=1) / np.diff(t)
    breaks = np.r_[t[0], 0.5 * (t[:-1] + t[1:]), t[-1]]
    zeros = np.zeros((values.shape[0], 2))
    return PiecewisePolynomial.ZeroOrderHold(breaks, np.hstack([rates, zeros]))


def gain_schedule(duration: float, gains=(22.5, 3.0), switch_fraction: float = 0.8, start: float = 0.0
                  ) -> PiecewisePolynomial:
    """Zero-order hold: ``gains[0]`` on [start, start + switch_fraction duration), then ``gains[1]``
    (1/s; the default is the seed's schedule at 30 fps)."""
    if not 0.0 < switch_fraction < 1.0:
        raise ValueError(f"switch_fraction must be in (0, 1), got {switch_fraction}")
    if not duration > 0:
        raise ValueError(f"duration must be positive, got {duration}")
    breaks = [start, start + switch_fraction * duration, start + duration]
    return PiecewisePolynomial.ZeroOrderHold(breaks, np.array([[gains[0], gains[1], gains[1]]]))


def plan_trajectory_source(plan, units: str = "normalized", source: str = "plan",
                           intrinsics: CameraIntrinsics | None = None, gains=None,
                           switch_fraction: float = 0.8) -> Diagram:
    """A diagram with the plan as outputs for the tracking controller.

    .. pydrake_system::

        name: PlanTrajectorySource
        output_ports:
        - desired_features
        - desired_feature_velocities
        - desired_depths
        - gain

    ``desired_features`` (2N) and ``desired_feature_velocities`` (2N, per second) in ``units``;
    ``desired_depths`` (N, m) the plan's feature depths (first-order hold; for
    ``source='reference'`` the plan's too, the reference has none); ``gain`` the scalar schedule
    (1/s): ``gains`` before and after ``switch_fraction`` of the plan, by default the seed's
    per-sample gains at the plan's period (:func:`seed_gains`; pass ``seed_gains(T)`` for a
    control period T other than the plan's).  ``intrinsics``: the controller's (believed) ones
    for normalized units; default the plan's camera.
    """
    gains = seed_gains(plan.period) if gains is None else gains
    xi = feature_trajectory(plan, units, source, intrinsics)
    builder = DiagramBuilder()
    features = builder.AddNamedSystem("features", TrajectorySource(xi))
    builder.ExportOutput(features.get_output_port(), "desired_features")
    rates = builder.AddNamedSystem("feature_velocities", TrajectorySource(feed_forward_trajectory(xi)))
    builder.ExportOutput(rates.get_output_port(), "desired_feature_velocities")
    depths = builder.AddNamedSystem("depths", TrajectorySource(PiecewisePolynomial.FirstOrderHold(plan.t, plan.depths.T)))
    builder.ExportOutput(depths.get_output_port(), "desired_depths")
    gain = builder.AddNamedSystem("gain", TrajectorySource(gain_schedule(plan.duration, gains, switch_fraction,
                                                                         float(plan.t[0]))))
    builder.ExportOutput(gain.get_output_port(), "gain")
    diagram = builder.Build()
    diagram.set_name("PlanTrajectorySource")
    return diagram
