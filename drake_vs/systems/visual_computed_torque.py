"""VisualComputedTorque: image-space second-order dynamics through the arm's dynamics.

.. pydrake_system::

    name: VisualComputedTorque
    input_ports:
    - features
    - depths
    - desired_features
    - robot_state
    output_ports:
    - actuation
    - camera_twist
    - feature_error
    - interaction_condition

The task-space computed-torque law of the seeds (section 7.4), with the image features as
the task coordinates.  With ``e = s - s*``, the feature Jacobian ``J_s = L(s, Z) J_rel(q)``
(:mod:`drake_vs.arm_model`; ``de/dt = J_s qdot``) and gains ``Kp``, ``Kd``:

    qddot_d = J_s^+ (-Kd J_s qdot - Kp e - Jdot_s qdot)
    tau     = M(q) qddot_d + C(q, qdot) qdot - tau_g(q) + D qdot

so that, with an exact model, ``e'' + Kd e' + Kp e = 0`` (in the range of J_s).  M, C, tau_g
come from the controller's own copy of the plant (with the rotors' reflected inertia) and D is
the joints' viscous damping.  ``Jdot_s qdot`` is a forward difference along the motion: J_s at
``q + h qdot`` with the features and depths predicted to first order (``s + h J_s qdot``,
``Z + h dZ/dt`` from the point kinematics ``dp_C/dt = -v - w x p_C``).  The forward difference
amplifies rounding by 1/h: torques carry about 1e-9 relative noise.

Inputs: ``features`` (2N), ``depths`` (N), ``desired_features`` (2N), ``robot_state``
``[q; qdot]`` (2n).  Outputs: ``actuation`` (n, N m), ``camera_twist`` (6: the measured
relative twist ``V_C = J_rel qdot`` of the camera relative to the target, in C, logged where
IBVS logs its command), ``feature_error`` (2N) and ``interaction_condition`` (1: condition
number of J_s).  The plant contexts (at ``q`` and at ``q + h qdot``), ``J_rel`` at both and
the law's intermediate quantities are cache entries of this system's context.

``period = 0`` gives a continuous law (direct feedthrough; used for linearization);
``period = T`` computes the torque every T and holds it (a digital torque loop).
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import Value
from pydrake.math import inv
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs.arm_model import ArmModel
from drake_vs.interaction import interaction_matrix_from_features
from drake_vs.se3 import TWIST_SIZE
from drake_vs.systems.arm_frame_poses import condition_number
from drake_vs.systems.plant_cache import declare_plant_context, declare_relative_jacobian

#: Step (s) of the forward difference that estimates Jdot_s qdot.
JDOT_STEP = 1e-6


@TemplateSystem.define("VisualComputedTorque_", T_list=[float, AutoDiffXd], scope=sys.modules[__name__])
def VisualComputedTorque_(T):
    class Impl(LeafSystem_[T]):
        """See the module docstring."""

        def _construct(self, arm: ArmModel, num_points: int, kp: float, kd: float, period: float = 0.0,
                       converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self.arm, self.num_points, self.kp, self.kd, self.period = arm, int(num_points), float(kp), float(kd), period
            n = self.num_joints = arm.num_joints
            self._plant = plant = arm.plant if T is float else arm.plant.ToAutoDiffXd()
            camera = plant.GetFrameByName(arm.camera_frame.name())
            target = plant.GetFrameByName(arm.target_frame.name())
            self._damping = np.array([arm.plant.get_joint(j).default_damping()
                                      for j in arm.plant.GetJointIndices(arm.model)
                                      if arm.plant.get_joint(j).num_velocities() == 1])
            m = self.num_points
            self.features_input = self.DeclareVectorInputPort("features", 2 * m)
            self.depths_input = self.DeclareVectorInputPort("depths", m)
            self.desired_features_input = self.DeclareVectorInputPort("desired_features", 2 * m)
            self.robot_state_input = self.DeclareVectorInputPort("robot_state", 2 * n)
            self._plant_context = declare_plant_context(self, plant, self.robot_state_input, n, True, "plant_context")
            self._ahead_context = declare_plant_context(self, plant, self.robot_state_input, n, False,
                                                        "plant_context_ahead", step=JDOT_STEP)
            kind = arm.mount.kind
            self._jacobian = declare_relative_jacobian(self, plant, self._plant_context, camera, target, kind,
                                                       "relative_twist_jacobian")
            self._jacobian_ahead = declare_relative_jacobian(self, plant, self._ahead_context, camera, target, kind,
                                                             "relative_twist_jacobian_ahead")
            inputs = {self.input_port_ticket(p.get_index()) for p in (
                self.features_input, self.depths_input, self.robot_state_input)}
            self._feature_jacobian = self.DeclareCacheEntry(
                "feature_jacobian", ValueProducer(allocate=lambda: Value[object](()), calc=self._calc_feature_jacobian),
                inputs | {self._jacobian.ticket()})
            if period > 0:
                self._torque_state = self.DeclareDiscreteState(n)
                self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
                self.DeclareInitializationDiscreteUpdateEvent(self._update)
                self.actuation_output = self.DeclareStateOutputPort("actuation", self._torque_state)
            else:
                self.actuation_output = self.DeclareVectorOutputPort(
                    "actuation", n, lambda c, out: out.SetFromVector(self.compute_torque(c)))
            self.camera_twist_output = self.DeclareVectorOutputPort(
                "camera_twist", TWIST_SIZE, lambda c, out: out.SetFromVector(self._relative_twist(c)),
                {self._jacobian.ticket(), self.input_port_ticket(self.robot_state_input.get_index())})
            self.feature_error_output = self.DeclareVectorOutputPort(
                "feature_error", 2 * m,
                lambda c, out: out.SetFromVector(self.features_input.Eval(c) - self.desired_features_input.Eval(c)))
            self.interaction_condition_output = self.DeclareVectorOutputPort(
                "interaction_condition", 1,
                lambda c, out: out.SetAtIndex(0, condition_number(self._feature_jacobian.Eval(c))),
                {self._feature_jacobian.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.arm, other.num_points, other.kp, other.kd, other.period, converter=converter)

        def _relative_twist(self, context):
            return self._jacobian.Eval(context) @ self.robot_state_input.Eval(context)[self.num_joints:]

        def _calc_feature_jacobian(self, context, value):
            """J_s = L(s, Z) J_rel(q)."""
            L = interaction_matrix_from_features(self.features_input.Eval(context), self.depths_input.Eval(context))
            value.set_value(L @ self._jacobian.Eval(context))

        def compute_torque(self, context):
            """The law's joint torques (N m) on the inputs in ``context``."""
            n = self.num_joints
            x = self.robot_state_input.Eval(context)
            qdot = x[n:]
            s = self.features_input.Eval(context)
            Z = self.depths_input.Eval(context)
            e = s - self.desired_features_input.Eval(context)
            J_s = self._feature_jacobian.Eval(context)
            xi = self._jacobian.Eval(context) @ qdot
            e_dot = J_s @ qdot
            # Features and depths a step h along the motion, to first order.
            h = JDOT_STEP
            X, Y = s[0::2] * Z, s[1::2] * Z
            Z_dot = -xi[2] - xi[3] * Y + xi[4] * X
            J_s_next = interaction_matrix_from_features(s + h * e_dot, Z + h * Z_dot) @ self._jacobian_ahead.Eval(context)
            J_dot_qdot = (J_s_next - J_s) @ qdot / h
            a = -self.kd * e_dot - self.kp * e - J_dot_qdot
            if J_s.dtype == object:
                qddot = inv(J_s.T @ J_s) @ (J_s.T @ a)
            else:
                qddot = np.linalg.lstsq(J_s, a, rcond=None)[0]
            plant_context = self._plant_context.Eval(context)
            M = self._plant.CalcMassMatrix(plant_context)
            Cv = self._plant.CalcBiasTerm(plant_context)
            tau_g = self._plant.CalcGravityGeneralizedForces(plant_context)
            return M @ qddot + Cv - tau_g + self._damping * qdot

        def _update(self, context, discrete_state):
            discrete_state.get_mutable_vector(self._torque_state).SetFromVector(self.compute_torque(context))

    return Impl


VisualComputedTorque = VisualComputedTorque_[None]
