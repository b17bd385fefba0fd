"""FreeCamera: a camera whose velocity is the input (the textbook kinematic model).

.. pydrake_system::

    name: FreeCamera
    input_ports:
    - camera_twist
    output_ports:
    - camera_pose

State: the pose of the camera frame C in the world W.  Input: the commanded camera twist
``[v; w]`` (m/s, rad/s) of C expressed in C.  Output: the pose vector of C in W,
``[qw, qx, qy, qz, px, py, pz]``.

Two propagation methods:

* ``hold_period=None`` (continuous): continuous state ``[q_WC; p_WC]`` (7) and the ODE

      d/dt p_WC = R_WC v,      d/dt q_WC = 1/2 q_WC ⊗ (0, w) + k (1 - |q|^2) q_WC,

  integrated by the Simulator's integrator.  The last term (``k = QUATERNION_NORM_GAIN``)
  pulls the quaternion back to unit norm against integrator drift; it vanishes on exact
  solutions.  The rotation uses ``q / |q|``.
* ``hold_period=T`` (exact zero-order hold): when the twist input only changes at the
  instants ``k T`` (it comes from a controller sampled at T), the pose has the closed form
  ``X_WC(t) = X_WC(t_k) exp((t - t_k) twist^)``.  The discrete state ``[q; p; t_k]`` (8) is
  refreshed at every ``k T`` and the output evaluates the exponential at the current time.
  Exact, and far cheaper than integrating.  Not valid for a twist that varies in between.
  The double-precision system evaluates the hold with the compiled kernel
  (``drake_vs.kernels`` ``held_pose_at``) when the kernels are active at construction; the
  Python path (AutoDiffXd, ``DRAKE_VS_KERNELS=python``) is the reference it agrees with.
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs import kernels
from drake_vs.se3 import (
    POSE_VECTOR_SIZE,
    TWIST_SIZE,
    compose_pose_with_increment,
    hamilton_product,
    rotation_matrix_from_quaternion,
    scalar_math,
    scalar_value,
    se3_exp_pose_increment,
)

#: Gain (1/s) of the term that keeps the integrated quaternion at unit norm.
QUATERNION_NORM_GAIN = 1.0


@TemplateSystem.define("FreeCamera_", T_list=[float, AutoDiffXd], scope=sys.modules[__name__])
def FreeCamera_(T):
    class Impl(LeafSystem_[T]):
        """See the module docstring.  Ports: input ``camera_twist`` (6), output
        ``camera_pose`` (7, pose vector of C in W)."""

        def _construct(self, initial_pose_WC, hold_period=None, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self.initial_pose_WC = np.asarray(initial_pose_WC, dtype=float).copy()
            if self.initial_pose_WC.shape != (POSE_VECTOR_SIZE,):
                raise ValueError(f"FreeCamera: initial_pose_WC must have 7 entries, got shape {self.initial_pose_WC.shape}")
            self.initial_pose_WC[:4] /= np.linalg.norm(self.initial_pose_WC[:4])
            if hold_period is not None and not hold_period > 0:
                raise ValueError(f"FreeCamera: hold_period must be positive or None, got {hold_period}")
            self.hold_period = hold_period
            self.camera_twist_input = self.DeclareVectorInputPort("camera_twist", TWIST_SIZE)
            if hold_period is None:
                self._state_index = self.DeclareContinuousState(BasicVector_[T](self.initial_pose_WC))
                self.camera_pose_output = self.DeclareVectorOutputPort(
                    "camera_pose", POSE_VECTOR_SIZE, self._calc_pose_continuous,
                    prerequisites_of_calc={self.all_state_ticket()},
                )
            else:
                self._state_index = self.DeclareDiscreteState(np.concatenate([self.initial_pose_WC, [0.0]]))
                native = kernels.active() if T is float else None
                self._held_pose_at = None if native is None else native.held_pose_at_into
                self.DeclarePeriodicDiscreteUpdateEvent(
                    hold_period, 0.0, self._update_hold if native is None else self._update_hold_in_place)
                self.camera_pose_output = self.DeclareVectorOutputPort(
                    "camera_pose", POSE_VECTOR_SIZE,
                    self._calc_pose_hold if native is None else self._calc_pose_hold_kernel,
                    prerequisites_of_calc={self.all_state_ticket(), self.time_ticket(),
                                           self.camera_twist_input.ticket()},
                )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.initial_pose_WC, other.hold_period, converter=converter)

        # -- continuous
        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            twist = self.camera_twist_input.Eval(context)
            q = x[:4]
            v = twist[:3]
            w = twist[3:]
            correction = QUATERNION_NORM_GAIN * (1.0 - q @ q)
            qdot = 0.5 * np.array(hamilton_product(*q, 0.0, *w)) + correction * q
            pdot = rotation_matrix_from_quaternion(q) @ v
            derivatives.get_mutable_vector().SetFromVector(np.concatenate([qdot, pdot]))

        def _calc_pose_continuous(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            q = x[:4]
            n = scalar_math(q[0]).sqrt(q @ q)
            output.SetFromVector(np.concatenate([q / n, x[4:]]))

        # -- exact zero-order hold
        def _pose_at(self, context):
            held = context.get_discrete_state(self._state_index).get_value()
            dt = context.get_time() - held[7]
            if scalar_value(dt) == 0.0:
                return held[:7]
            q_inc, p_inc = se3_exp_pose_increment(self.camera_twist_input.Eval(context), dt)
            return compose_pose_with_increment(held, q_inc, p_inc)

        def _calc_pose_hold(self, context, output):
            output.SetFromVector(self._pose_at(context))

        def _update_hold(self, context, discrete_state):
            pose = self.camera_pose_output.Eval(context)  # cached: the loggers saw it already
            discrete_state.get_mutable_vector(self._state_index).SetFromVector(
                np.append(np.asarray(pose), context.get_time()))

        def _calc_pose_hold_kernel(self, context, output):
            """The same pose from the compiled kernel, written into the output in place (the
            inputs read as views of their values, without the copies ``Eval`` makes)."""
            self._held_pose_at(context.get_discrete_state().get_value(self._state_index),
                               self.camera_twist_input.EvalBasicVector(context).get_value(), context.get_time(),
                               output.get_mutable_value())

        def _update_hold_in_place(self, context, discrete_state):
            held = discrete_state.get_mutable_value(self._state_index)
            held[:7] = self.camera_pose_output.EvalBasicVector(context).get_value()
            held[7] = context.get_time()

        # -- helpers for callers
        def set_pose(self, context, pose_WC):
            """Set the camera pose vector ``[q; p]`` of C in W in this system's context."""
            pose_WC = np.asarray(pose_WC, dtype=float)
            if self.hold_period is None:
                context.SetContinuousState(pose_WC)
            else:
                context.SetDiscreteState(self._state_index, np.concatenate([pose_WC, [context.get_time()]]))

    return Impl


#: The double-precision FreeCamera.
FreeCamera = FreeCamera_[None]
