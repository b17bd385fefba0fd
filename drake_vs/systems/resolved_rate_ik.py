"""ResolvedRateIK: the commanded camera twist to joint velocities, within limits.

.. pydrake_system::

    name: ResolvedRateIK
    input_ports:
    - camera_twist
    - commanded_position
    output_ports:
    - joint_velocity_command
    - ik_status
    - ik_scaling
    - commanded_twist
    - stuck_since
    - sample_time

Input ``camera_twist`` ``V_C = [v; w]`` (6; m/s, rad/s): the motion of the camera relative to
the target, in the camera frame C, as commanded by IBVS.  Input ``commanded_position`` ``q_d``
(n, rad): the integral of this system's own output (see below).

Every period T (the camera's frame period, at ``offset`` after each frame: the image
processing latency) the system solves Drake's differential inverse kinematics
(``DoDifferentialInverseKinematics``, a QP) for joint velocities ``qdot_d`` with
``J_rel(q_d) qdot_d = alpha * twist``, ``0 <= alpha <= 1`` (the direction is kept, the speed
scaled down when a limit binds), the joint position limits (``q_d + T qdot_d`` inside them)
and the joint velocity limits.  ``J_rel`` is the relative-twist Jacobian of
:mod:`drake_vs.arm_model` (eye-in-hand or eye-to-hand), held with the plant context in cache
entries of this system's context.  It then holds ``qdot_d`` for the period.

The commanded configuration ``q_d`` is the integral of ``qdot_d`` (a Drake integrator in the
arm diagram, exact for a held rate), so the desired joint state ``[q_d; qdot_d]`` of the
inverse-dynamics controller is a ramp between samples, and all of it is evaluated in C++
between frames.  As in Drake's DifferentialInverseKinematicsIntegrator the command is
integrated from the commanded, not the measured, configuration; the visual loop closes the
rest.

Outputs (all held state, the record of the last sample): ``joint_velocity_command`` (n,
rad/s), ``ik_status`` (1: 0 solution found, 1 stuck (alpha ~ 0: a limit or a singularity
blocks the commanded direction), 2 no solution), ``ik_scaling`` (alpha), ``commanded_twist``
(6: the twist that sample realized), ``stuck_since`` (1: the time of the first of the
consecutive samples at which the IK was stuck, NaN when the last one was not) and
``sample_time`` (1: NaN before the first sample).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)
from pydrake.systems.framework import LeafSystem

from drake_vs.arm_model import ArmModel
from drake_vs.se3 import TWIST_SIZE
from drake_vs.systems.plant_cache import declare_plant_context, declare_relative_jacobian

IK_OK, IK_STUCK, IK_NO_SOLUTION = 0.0, 1.0, 2.0
_STATUS = {
    DifferentialInverseKinematicsStatus.kSolutionFound: IK_OK,
    DifferentialInverseKinematicsStatus.kStuck: IK_STUCK,
    DifferentialInverseKinematicsStatus.kNoSolutionFound: IK_NO_SOLUTION,
}
#: The differential IK counts as stuck when it scales the commanded twist below this.
IK_STUCK_SCALING = 0.01


class ResolvedRateIK(LeafSystem):
    """See the module docstring."""

    def __init__(self, arm: ArmModel, period: float, velocity_limit_scale: float = 1.0, offset: float = 0.0):
        super().__init__()
        if not period > 0:
            raise ValueError(f"ResolvedRateIK: period must be positive, got {period}")
        self.arm = arm
        self.period = period
        self.offset = offset
        n = self.num_joints = arm.num_joints
        params = DifferentialInverseKinematicsParameters(n, n)
        params.set_time_step(period)
        params.set_joint_position_limits((arm.joint_limits[:, 0], arm.joint_limits[:, 1]))
        vmax = velocity_limit_scale * arm.velocity_limits
        params.set_joint_velocity_limits((-vmax, vmax))
        self.parameters = params
        self.camera_twist_input = self.DeclareVectorInputPort("camera_twist", TWIST_SIZE)
        self.commanded_position_input = self.DeclareVectorInputPort("commanded_position", n)
        plant_context = declare_plant_context(self, arm.plant, self.commanded_position_input, n, False,
                                              "plant_context")
        self._jacobian = declare_relative_jacobian(self, arm.plant, plant_context, arm.camera_frame,
                                                   arm.target_frame, arm.mount.kind, "relative_twist_jacobian")
        self._rate = self.DeclareDiscreteState(n)
        self._status = self.DeclareDiscreteState(1)
        self._scaling = self.DeclareDiscreteState(np.ones(1))
        self._twist = self.DeclareDiscreteState(TWIST_SIZE)
        self._stuck_since = self.DeclareDiscreteState(np.full(1, np.nan))
        self._sample_time = self.DeclareDiscreteState(np.full(1, np.nan))
        self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._update)
        self.joint_velocity_command_output = self.DeclareStateOutputPort("joint_velocity_command", self._rate)
        self.ik_status_output = self.DeclareStateOutputPort("ik_status", self._status)
        self.ik_scaling_output = self.DeclareStateOutputPort("ik_scaling", self._scaling)
        self.commanded_twist_output = self.DeclareStateOutputPort("commanded_twist", self._twist)
        self.stuck_since_output = self.DeclareStateOutputPort("stuck_since", self._stuck_since)
        self.sample_time_output = self.DeclareStateOutputPort("sample_time", self._sample_time)

    def set_joint_velocity_command(self, context, qdot) -> None:
        """Set the held joint rate in this system's context (e.g. to start from a chosen state)."""
        context.SetDiscreteState(self._rate, np.asarray(qdot, dtype=float))

    def solve(self, q, qdot_previous, V_C, J=None):
        """``(qdot, status, alpha)`` of the differential IK realizing the camera twist ``V_C``
        (``[v; w]`` of C relative to the target, in C) at configuration q (``J``: J_rel(q) if
        known)."""
        if J is None:
            J = self.arm.relative_twist_jacobian(self.arm.context_at(q))
        twist = np.asarray(V_C, dtype=float)
        speed = float(np.linalg.norm(twist))
        if speed == 0.0:
            return np.zeros(self.num_joints), IK_OK, 1.0
        result = DoDifferentialInverseKinematics(q, qdot_previous, twist, J, self.parameters)
        status = _STATUS[result.status]
        if result.joint_velocities is None:
            return np.zeros(self.num_joints), status, 0.0
        qdot = np.asarray(result.joint_velocities).reshape(-1)
        alpha = float((J @ qdot) @ twist) / (speed * speed)
        return qdot, status, alpha

    def _update(self, context, discrete_state):
        t = context.get_time()
        twist = self.camera_twist_input.Eval(context)
        previous = context.get_discrete_state(self._rate).get_value()
        qdot, status, alpha = self.solve(self.commanded_position_input.Eval(context), previous, twist,
                                         self._jacobian.Eval(context))
        stuck = status != IK_OK or alpha < IK_STUCK_SCALING
        since = context.get_discrete_state(self._stuck_since).get_value()[0]
        discrete_state.get_mutable_vector(self._rate).SetFromVector(qdot)
        discrete_state.get_mutable_vector(self._status).SetAtIndex(0, status)
        discrete_state.get_mutable_vector(self._scaling).SetAtIndex(0, alpha)
        discrete_state.get_mutable_vector(self._twist).SetFromVector(twist)
        discrete_state.get_mutable_vector(self._stuck_since).SetAtIndex(
            0, (since if np.isfinite(since) else t) if stuck else np.nan)
        discrete_state.get_mutable_vector(self._sample_time).SetAtIndex(0, t)
