"""PoseEstimator: the pose of the target in the camera, estimated from its pixels.

.. pydrake_system::

    name: PoseEstimator
    input_ports:
    - pixels
    - valid
    output_ports:
    - pose_CO
    - pose_valid
    - reprojection_rms
    - estimate_reason

Inputs: ``pixels`` (2N, ``u0, v0, u1, ...`` of the target points in pixels) and ``valid`` (N,
optional: 1.0 usable, 0.0 lost).  Parameters: the target points ``p_OP`` (N x 3, m, in O) and
the intrinsics to interpret the pixels with: give the controller's *believed* intrinsics, so a
calibration error reaches the pose as on a real robot.

Outputs: ``pose_CO`` (7: the pose vector ``[qw, qx, qy, qz, px, py, pz]`` of O in C, ``qw >= 0``),
``pose_valid`` (1: 1.0 or 0.0), ``reprojection_rms`` (1: px, inf when invalid) and
``estimate_reason`` (abstract ``str``: "" when valid, else why not).  An invalid estimate
never carries NaN: its pose is the last valid one (sampled) or the identity.

Timing:

* ``period = 0``: direct feedthrough; every evaluation is a cold start (linear solution, then
  Gauss-Newton): the estimate of the pixels at that instant.
* ``period = T > 0``: sampled at ``k T`` (and at initialization); the estimate is state, held
  between samples and used as the warm start of the next one (as a tracker does).  Sampled at
  the same instants as a sampled controller, the controller sees the previous sample's
  estimate (Drake's discrete updates read the state before the update): one period of delay,
  as a pipelined camera has.  For the textbook loop without delay use ``period = 0``.

Scalar-templated (float, AutoDiffXd).  With AutoDiffXd pixels, the estimate is solved on their
values and one Gauss-Newton step in AutoDiffXd gives its derivatives
(:mod:`drake_vs.pose.derivatives`), so ``Linearize`` sees through the estimator.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.pose import EstimatorOptions, PoseEstimate, PoseTarget, estimate_pose
from drake_vs.pose.derivatives import pose_vector_with_derivatives
from drake_vs.se3 import POSE_VECTOR_SIZE, scalar_value

_STATE_SIZE = POSE_VECTOR_SIZE + 2  # pose, valid flag, rms


@TemplateSystem.define("PoseEstimator_", T_list=[float, AutoDiffXd])
def PoseEstimator_(T):
    class Impl(LeafSystem_[T]):
        """See the module docstring."""

        def _construct(self, p_OP, intrinsics: CameraIntrinsics, period: float = 0.0,
                       options: EstimatorOptions = EstimatorOptions(), converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self.target = PoseTarget(p_OP)
            self.intrinsics = intrinsics
            if not period >= 0:
                raise ValueError(f"PoseEstimator: period must be 0 (direct feedthrough) or positive, got {period}")
            self.period = float(period)
            self.options = options
            n = self.target.num_points
            self.pixels_input = self.DeclareVectorInputPort("pixels", 2 * n)
            self.valid_input = self.DeclareVectorInputPort("valid", n)
            if self.period > 0:
                self._declare_sampled()
            else:
                self._declare_direct()
            self.estimate_reason_output = self.DeclareAbstractOutputPort(
                "estimate_reason", lambda: Value[str](""), self._calc_reason, self._output_prerequisites)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.target.p_OP, other.intrinsics, other.period, other.options, converter=converter)

        def _declare_direct(self):
            inputs = {self.input_port_ticket(p.get_index()) for p in (self.pixels_input, self.valid_input)}
            self._estimate_cache = self.DeclareCacheEntry(
                "pose_estimate", ValueProducer(allocate=lambda: Value[object](()), calc=self._calc_estimate), inputs)
            self._output_prerequisites = {self._estimate_cache.ticket()}
            vector = lambda c: self._estimate_cache.Eval(c)[0]
            self._declare_vector_outputs(vector)

        def _declare_sampled(self):
            self._state_index = self.DeclareDiscreteState(np.array([1.0] + [0.0] * 6 + [0.0, np.inf]))
            self._reason_index = self.DeclareAbstractState(Value[str]("not estimated yet"))
            self.DeclarePeriodicUnrestrictedUpdateEvent(self.period, 0.0, self._update)
            self.DeclareInitializationUnrestrictedUpdateEvent(self._update)
            self._output_prerequisites = {self.all_state_ticket()}
            self._declare_vector_outputs(lambda c: c.get_discrete_state(self._state_index).get_value())

        def _declare_vector_outputs(self, vector):
            deps = self._output_prerequisites
            self.pose_output = self.DeclareVectorOutputPort(
                "pose_CO", POSE_VECTOR_SIZE, lambda c, out: out.SetFromVector(vector(c)[:POSE_VECTOR_SIZE]), deps)
            self.pose_valid_output = self.DeclareVectorOutputPort(
                "pose_valid", 1, lambda c, out: out.SetAtIndex(0, vector(c)[POSE_VECTOR_SIZE]), deps)
            self.reprojection_rms_output = self.DeclareVectorOutputPort(
                "reprojection_rms", 1, lambda c, out: out.SetAtIndex(0, vector(c)[POSE_VECTOR_SIZE + 1]), deps)

        # -- the estimate
        def estimate(self, context, initial_pose=None) -> PoseEstimate:
            """The float estimate from the inputs in ``context`` (warm-started from
            ``initial_pose``, a pose vector, if given)."""
            pixels = self.pixels_input.Eval(context)
            values = np.array([scalar_value(u) for u in pixels]) if pixels.dtype == object else pixels
            valid = None
            if self.valid_input.HasValue(context):
                valid = np.array([scalar_value(v) for v in self.valid_input.Eval(context)])
            return estimate_pose(values, valid, self.target, self.intrinsics, initial_pose, self.options)

        def _vector_of(self, estimate: PoseEstimate, context):
            """[pose (7), valid, rms] in this system's scalar type."""
            pixels = self.pixels_input.Eval(context)
            pose = estimate.pose_CO
            if estimate.valid and pixels.dtype == object:
                pose = pose_vector_with_derivatives(estimate, pixels)
            return np.concatenate([pose, [1.0 if estimate.valid else 0.0, estimate.rms]])

        def _calc_estimate(self, context, value):
            estimate = self.estimate(context)
            value.set_value((self._vector_of(estimate, context), estimate.reason or ""))

        def _update(self, context, state):
            held = context.get_discrete_state(self._state_index).get_value()
            held_pose = np.array([scalar_value(v) for v in held[:POSE_VECTOR_SIZE]])
            warm = held_pose if scalar_value(held[POSE_VECTOR_SIZE]) > 0.5 else None
            estimate = self.estimate(context, warm)
            vector = self._vector_of(estimate, context)
            if not estimate.valid:  # hold the last valid pose rather than the identity
                vector[:POSE_VECTOR_SIZE] = held[:POSE_VECTOR_SIZE]
            state.get_mutable_discrete_state().get_mutable_vector(self._state_index).SetFromVector(vector)
            state.get_mutable_abstract_state(self._reason_index).set_value(estimate.reason or "")

        def _calc_reason(self, context, output):
            if self.period > 0:
                output.set_value(context.get_abstract_state(self._reason_index).get_value())
            else:
                output.set_value(self._estimate_cache.Eval(context)[1])

        def reason(self, context) -> str:
            """"" when the estimate in ``context`` is valid, else why it is not."""
            return self.estimate_reason_output.Eval(context)

    return Impl


#: The double-precision PoseEstimator.
PoseEstimator = PoseEstimator_[None]
