"""Prototype wiring of the compiled kernels into the kinematic loop, for the benchmarks only.

``patch_systems()`` replaces, on the classes, the float callbacks of PointCamera, IbvsController
and FreeCamera with versions that call drake_vs.kernels (the systems themselves are not edited;
call it before building a loop, the callbacks are bound when a system is constructed).
``Judge`` is the stop monitor as a LeafSystem: a periodic publish at the controller's rate that
returns ``EventStatus.ReachedTermination``, with the visual checks of StopMonitor._judge in one
kernel call.  ``add_judge`` rebuilds a loop's diagram with one.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem

from drake_vs import kernels
from drake_vs.systems import FreeCamera, IbvsController, PointCamera

_ORIGINAL = {}


def _kernel(system, name, make):
    try:
        return system.__dict__[name]
    except KeyError:
        system.__dict__[name] = value = make()
        return value


# ---------------------------------------------------------------- PointCamera


def _calc_projection(self, context, value):
    projector = _kernel(self, "_k_projector", lambda: kernels.point_projector(
        self.p_OP, self.intrinsics, self.min_depth, self.image_margin, self.believed_intrinsics))
    value.set_value(projector.project(self.camera_pose_input.Eval(context), self.target_pose_input.Eval(context)))


# ---------------------------------------------------------------- IbvsController


def _compute_law(self, context):
    law = _kernel(self, "_k_law", lambda: kernels.ibvs_law(self.num_points, self.parameters))
    valid = self.feature_valid_input.Eval(context) if self.feature_valid_input.HasValue(context) else None
    return law(self.features_input.Eval(context), self.depths_input.Eval(context),
               self.desired_features_input.Eval(context), self.desired_depths_input.Eval(context), valid)


def _update_twist(self, context, discrete_state):
    stop = self.__dict__.get("_k_stop")
    if stop is not None and self.__dict__.get("_k_initialized"):
        return _update_twist_and_judge(self, context, discrete_state, stop)
    # The initialization update (the first call) computes the first twist without judging: the
    # monitor's first check sees that twist, and the periodic update at t = 0 judges with it.
    self.__dict__["_k_initialized"] = True
    twist, condition = _compute_law(self, context)
    discrete_state.get_mutable_vector(self._twist_state).SetFromVector(twist)
    discrete_state.get_mutable_vector(self._condition_state).SetAtIndex(0, condition)


def _update_twist_and_judge(self, context, discrete_state, stop):
    """The law, and the monitor's verdict on this sample (the twist and condition held from the
    previous sample, as the monitor sees them at t_k), from the inputs read once."""
    law = self.__dict__["_k_law"]
    s, Z = self.features_input.Eval(context), self.depths_input.Eval(context)
    s_star = self.desired_features_input.Eval(context)
    valid = self.feature_valid_input.Eval(context) if self.feature_valid_input.HasValue(context) else None
    held_twist = context.get_discrete_state(self._twist_state).get_value()
    held_condition = context.get_discrete_state(self._condition_state).get_value()[0]
    code, error2 = stop.check(s, s_star, Z, self.__dict__["_k_visible"](), held_twist, held_condition)[:2]
    twist, condition = law(s, Z, s_star, self.desired_depths_input.Eval(context), valid)
    discrete_state.get_mutable_vector(self._twist_state).SetFromVector(twist)
    discrete_state.get_mutable_vector(self._condition_state).SetAtIndex(0, condition)
    if code == 0:
        return EventStatus.Succeeded()
    self.__dict__["verdict"], self.__dict__["verdict_time"] = kernels.STOP_CODES[code], context.get_time()
    return EventStatus.ReachedTermination(self, f"{kernels.STOP_CODES[code]}: ||e|| = {math.sqrt(error2):.3g}")


def judge_in_controller(loop, simulator, tolerance, max_depth, stop_on_loss=False):
    """Make the (patched) controller of a built kinematic loop judge each sample in its update.
    Visibility is read from the camera's ``visible`` output in the simulator's context (a real
    system would take it through an input port)."""
    controller, camera = loop.controller, loop.point_camera
    controller.__dict__["_k_law"] = kernels.ibvs_law(controller.num_points, controller.parameters)
    controller.__dict__["_k_stop"] = kernels.native.StopCheck(
        controller.num_points, tolerance, max_depth, (1e-4 * controller.parameters.gain) ** 2, True, stop_on_loss, 1e8)
    camera_context = camera.GetMyContextFromRoot(simulator.get_context())
    controller.__dict__["_k_visible"] = lambda: camera.visible_output.Eval(camera_context)


# ---------------------------------------------------------------- FreeCamera (exact hold)


def _calc_pose_hold(self, context, output):
    held = context.get_discrete_state(self._state_index).get_value()
    output.SetFromVector(kernels.native.held_pose_at(held, self.camera_twist_input.Eval(context), context.get_time()))


def _update_hold(self, context, discrete_state):
    held = discrete_state.get_mutable_vector(self._state_index).get_mutable_value()
    held[:7] = self.camera_pose_output.Eval(context)
    held[7] = context.get_time()


PATCHES = [
    (PointCamera, "_calc_projection", _calc_projection),
    (IbvsController, "compute_law", _compute_law),
    (IbvsController, "_update_twist", _update_twist),
    (FreeCamera, "_calc_pose_hold", _calc_pose_hold),
    (FreeCamera, "_update_hold", _update_hold),
]


def patch_systems() -> None:
    """Float PointCamera / IbvsController / FreeCamera built after this call use the kernels."""
    if kernels.active() is None:
        raise RuntimeError("the compiled kernels are not active")
    for cls, name, fn in PATCHES:
        _ORIGINAL.setdefault((cls, name), cls.__dict__[name])
        setattr(cls, name, fn)


def unpatch_systems() -> None:
    for (cls, name), fn in _ORIGINAL.items():
        setattr(cls, name, fn)


# ---------------------------------------------------------------- the judge


class Judge(LeafSystem):
    """Ends the run at the first controller sample where a visual stop condition holds.

    Inputs ``features``, ``depths``, ``visible`` (of the measurement), ``camera_twist`` and
    ``interaction_condition`` (of the controller).  A periodic publish at ``period`` (and one
    at initialization) checks them with ``kernels.native.StopCheck`` and returns
    ``EventStatus.ReachedTermination`` with the monitor's verdict text.
    """

    def __init__(self, num_points, desired_features, period, tolerance, max_depth, gain, stop_on_loss,
                 check_local_minimum=True, singular_condition=1e8, local_minimum_ratio=1e-4):
        super().__init__()
        n = num_points
        self.features_input = self.DeclareVectorInputPort("features", 2 * n)
        self.depths_input = self.DeclareVectorInputPort("depths", n)
        self.visible_input = self.DeclareVectorInputPort("visible", n)
        self.twist_input = self.DeclareVectorInputPort("camera_twist", 6)
        self.condition_input = self.DeclareVectorInputPort("interaction_condition", 1)
        self._s_star = np.asarray(desired_features, dtype=float)
        self._check = kernels.native.StopCheck(n, tolerance, max_depth, (local_minimum_ratio * gain) ** 2,
                                               check_local_minimum, stop_on_loss, singular_condition)
        self.verdict = None
        self.time = None
        self.DeclarePeriodicPublishEvent(period, 0.0, self._judge)
        self.DeclareInitializationPublishEvent(self._judge)

    def _judge(self, context):
        code, error2, twist2, depth_max, deepest, visible = self._check.check(
            self.features_input.Eval(context), self._s_star, self.depths_input.Eval(context),
            self.visible_input.Eval(context), self.twist_input.Eval(context), self.condition_input.Eval(context)[0])
        if code == 0:
            return EventStatus.Succeeded()
        self.verdict, self.time = kernels.STOP_CODES[code], context.get_time()
        return EventStatus.ReachedTermination(self, f"{self.verdict}: ||e|| = {math.sqrt(error2):.3g}")


def build_judged_loop(scenario, tolerance, max_depth, stop_on_loss=False):
    """The scenario's kinematic loop, built by drake_vs.builder as usual, with a Judge added
    and wired (by system name) just before the diagram is built.  Returns (loop, judge)."""
    import drake_vs.builder as builder_module
    from drake_vs.simulation import build_loop

    made = {}

    class JudgedBuilder(DiagramBuilder):
        def Build(self):
            camera = self.GetSubsystemByName("point_camera")
            controller = self.GetSubsystemByName("ibvs_controller")
            judge = made["judge"] = self.AddNamedSystem("judge", Judge(
                camera.num_points, made["s_star"], scenario.controller.period, tolerance, max_depth,
                scenario.controller.gain, stop_on_loss))
            for source, sink in ((camera.features_output, judge.features_input),
                                 (camera.depths_output, judge.depths_input),
                                 (camera.visible_output, judge.visible_input),
                                 (controller.camera_twist_output, judge.twist_input),
                                 (controller.interaction_condition_output, judge.condition_input)):
                self.Connect(source, sink)
            return super().Build()

    original_builder, original_desired = builder_module.DiagramBuilder, builder_module.desired_measurement

    def desired(*args, **kwargs):
        made["s_star"], Z_star = original_desired(*args, **kwargs)
        return made["s_star"], Z_star

    builder_module.DiagramBuilder, builder_module.desired_measurement = JudgedBuilder, desired
    try:
        loop = build_loop(scenario)
    finally:
        builder_module.DiagramBuilder, builder_module.desired_measurement = original_builder, original_desired
    return loop, made["judge"]
