"""The goal of a tracking run: a plan (or its raw Kalman reference) as trajectory sources on the
law's desired-feature, feed-forward and gain ports (seed 001 section 6.5, issue 10).

::

    plan_trajectory_source ─desired_features xi(t), desired_depths─► ibvs_controller, run_judge
                           ─desired_feature_velocities xi_dot(t)──► ibvs_controller.desired_feature_velocity
                           ─gain (1/s)─────────────────────────────► ibvs_controller.gain

xi(t) is in normalized coordinates through the controller's believed intrinsics (the plan's
pixels are what the camera should see; the controller converts them as it converts its
measurements).  The gain schedule is the scenario's ``planning.tracking_gains`` (per control
sample) divided by ``controller.period``, switching after ``planning.tracking_switch_fraction``
of the plan.  The run judge declares convergence only after the plan's end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.loops.protocol import Goal
from drake_vs.scenario import Scenario, planning_config, tracks


@dataclass(frozen=True)
class TrackingParts:
    """What a tracking run adds to its loop.

    Attributes:
        plan: the :class:`~drake_vs.planning.Plan` executed.
        source: ``plan`` or ``reference`` (which of the plan's paths is tracked).
        trajectory: the PlanTrajectorySource diagram in the loop.
        features, feature_velocity, depths, gain: its output ports (xi normalized 2N, xi_dot 2N
            per second, Z* N m, lambda 1 in 1/s).
        gains: the law's gains (1/s) before and after the switch; switch_fraction: when.
        end_time: the plan's last time (s): no convergence before it.
    """

    plan: object
    source: str
    trajectory: object
    features: OutputPort
    feature_velocity: OutputPort
    depths: OutputPort
    gain: OutputPort
    gains: tuple[float, float]
    switch_fraction: float
    end_time: float


def add_plan_goal(builder: DiagramBuilder, scenario: Scenario, believed: CameraIntrinsics) -> tuple[Goal, TrackingParts]:
    """The plan of a tracking scenario (:func:`drake_vs.scenario_planning.tracking_plan`: its
    ``planning.plan_file`` or planned now) as the loop's goal.  ``Goal.features`` and
    ``Goal.depths`` are the tracked path's end (the run's final goal)."""
    from drake_vs.planning.trajectory import plan_trajectory_source, seed_gains
    from drake_vs.scenario_planning import tracking_plan

    source = tracks(scenario)
    config = planning_config(scenario)
    plan = tracking_plan(scenario)
    T = scenario.controller.period
    gains = seed_gains(T, tuple(config.tracking_gains))
    trajectory = builder.AddNamedSystem("plan_trajectory", plan_trajectory_source(
        plan, units="normalized", source=source, intrinsics=believed, gains=gains,
        switch_fraction=config.tracking_switch_fraction))
    pixels = plan.features if source == "plan" else plan.reference_features
    features = believed.pixel_to_normalized(pixels[-1]).reshape(-1)
    goal = Goal(features, np.array(plan.depths[-1], dtype=float), trajectory.GetOutputPort("desired_features"),
                trajectory.GetOutputPort("desired_depths"))
    parts = TrackingParts(plan=plan, source=source, trajectory=trajectory,
                          features=trajectory.GetOutputPort("desired_features"),
                          feature_velocity=trajectory.GetOutputPort("desired_feature_velocities"),
                          depths=trajectory.GetOutputPort("desired_depths"), gain=trajectory.GetOutputPort("gain"),
                          gains=gains, switch_fraction=config.tracking_switch_fraction, end_time=float(plan.t[-1]))
    return goal, parts


def connect_tracking(builder: DiagramBuilder, controller, tracking: TrackingParts) -> None:
    """The feed-forward and the gain schedule into a tracking controller."""
    builder.Connect(tracking.feature_velocity, controller.desired_feature_velocity_input)
    builder.Connect(tracking.gain, controller.gain_input)
