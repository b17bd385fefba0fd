"""ServoController: one visual-servo controller for every law (ibvs, pbvs, hybrid, partitioned).

.. pydrake_system::

    name: ServoController
    input_ports:
    - features
    - depths
    - desired_features
    - desired_depths
    - feature_valid
    - pose_CO (pbvs, hybrid)
    - pose_valid (pbvs, hybrid)
    - desired_pose_CO (pbvs, hybrid)
    - desired_feature_velocity (tracking)
    - gain (tracking)
    output_ports:
    - camera_twist
    - feature_error
    - interaction_condition
    - sample_time

Inputs (normalized image coordinates interleaved ``x0, y0, x1, y1, ...``; depths in metres):

* ``features`` s (2N), ``depths`` Z (N), ``desired_features`` s* (2N), ``desired_depths`` Z*
  (N), ``feature_valid`` (N, optional): exactly as ``IbvsController``'s (only valid points
  with a finite depth enter the point-based laws, at least 3 are needed);
* laws that use a pose (pbvs, hybrid) also have ``pose_CO`` (7: the pose vector
  ``[qw, qx, qy, qz, px, py, pz]`` of the target frame O in the camera frame C, estimated by a
  ``PoseEstimator`` or the true one), ``pose_valid`` (1, optional: 1.0 usable, 0.0 not) and
  ``desired_pose_CO`` (7: ``X_C*O``, the pose of O in the desired camera frame C*);
* with ``tracking=True`` (law ibvs only: seed 001 section 6.5's tracking law with feed-forward,
  ``v = L_hat^+ (xi_dot - lambda (s - xi))``), ``desired_feature_velocity`` xi_dot (2N,
  normalized coordinates per second) and ``gain`` lambda (1, 1/s, replacing
  ``parameters.gain``), exactly as ``IbvsController(..., tracking=True)``'s.

The desired pose is a port, like s* and Z*, for two reasons: a planned or demonstrated
trajectory drives it the same way it drives s*; and on a real robot the desired pose is
itself estimated from the desired image with the believed intrinsics (a ``PoseEstimator`` on a
constant source of the desired pixels), so a calibration error enters X_C*O and X_CO alike.

Outputs: ``camera_twist`` ``[v; w]`` (6: m/s and rad/s of C, expressed in C);
``feature_error`` (the law's error e: 2N for ibvs, 6 for pbvs and hybrid, 2N + 2 for
partitioned; entries of lost points and of a law that cannot act are 0); and
``interaction_condition`` (1: cond(L_hat), inf when the law cannot act; for a sampled law,
that of the last sample); ``sample_time`` (1: the time of the held sample, NaN before the
first; a continuous law reports the current time), as ``IbvsController``'s.  A law that cannot act (fewer than 3 usable points, an invalid pose)
commands a zero twist; :meth:`stop_reason` says why.

Timing, exactly as ``IbvsController``: ``period = 0`` is the continuous law with direct
feedthrough; ``period = T > 0`` computes the twist at ``k T`` (a periodic discrete update, plus
one at initialization) and holds it (zero-order hold); the twist output is then the held state.
For law ``ibvs`` the twists are bit-identical to ``IbvsController``'s (the same function with
the same arguments).

With the compiled kernels active at construction (float, not tracking), each sample is one call
of a compiled law on views of the inputs (``IbvsLaw``, ``PoseLaw`` for the closed forms of pbvs
and hybrid, ``PartitionedLaw``; see :mod:`drake_vs.kernels`), which computes the Python law's
bits (tests/test_servo_law_kernels.py); the Python law stays the reference, AutoDiffXd's path,
the generic ``form: pseudo_inverse`` forms' path and the writer of :meth:`stop_reason`.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs import kernels
from drake_vs.features import Goal, Law, Measurement, ServoParameters, feature_set_for, servo_law
from drake_vs.features.base import FeatureUnavailable
from drake_vs.features.points import MIN_POINTS
from drake_vs.se3 import POSE_VECTOR_SIZE, TWIST_SIZE, scalar_value
from drake_vs.systems.sampled_law import SampledLawState


def error_size(num_points: int, law: Law) -> int:
    """Size of the ``feature_error`` output of a law."""
    return {Law.IBVS: 2 * num_points, Law.PARTITIONED: 2 * num_points + 2}.get(Law(law), 6)


@TemplateSystem.define("ServoController_", T_list=[float, AutoDiffXd])
def ServoController_(T):
    class Impl(SampledLawState, LeafSystem_[T]):
        """See the module docstring."""

        def _construct(self, num_points: int, parameters: ServoParameters, target_points=None, tracking: bool = False,
                       converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            if num_points < MIN_POINTS:
                raise ValueError(f"ServoController: needs at least {MIN_POINTS} points, got {num_points}")
            if tracking and parameters.law is not Law.IBVS:
                raise ValueError(f"ServoController: tracking (a feed-forward feature velocity and a scheduled gain) is "
                                 f"defined for law ibvs only, got law {parameters.law.value}")
            self.tracking = bool(tracking)
            if parameters.law is Law.HYBRID and target_points is None:
                raise ValueError("ServoController: law hybrid needs target_points (N x 3, m, in O) for its reference point")
            self.num_points = n = int(num_points)
            self.parameters = parameters
            self.target_points = None if target_points is None else np.array(target_points, dtype=float)
            if self.target_points is not None and self.target_points.shape != (n, 3):
                raise ValueError(f"ServoController: target_points must be {n} x 3, got shape {self.target_points.shape}")
            self._fixed_set = (feature_set_for(parameters, None, None, self.target_points)
                               if parameters.law in (Law.PBVS, Law.HYBRID) else None)
            self._declare_inputs(n)
            # The compiled law (float, not tracking: ibvs, the closed forms of pbvs and hybrid, the
            # partitioned law; see kernels.pose_law, partitioned_law): one call per sample on
            # views of the inputs, computing the Python law's bits.  The Python law stays the
            # reference, AutoDiffXd's path, the generic forms' and the writer of stop reasons.
            self._law_kernel = None
            if T is float and not self.tracking and kernels.active() is not None:
                if parameters.law is Law.IBVS:  # IbvsController's compiled law (the same bits)
                    self._law_kernel = kernels.ibvs_law(n, parameters)
                elif parameters.uses_pose:
                    self._law_kernel = kernels.pose_law(n, parameters, self.target_points)
                else:
                    self._law_kernel = kernels.partitioned_law(n, parameters)
            # The (Measurement, Goal) of the inputs, computed once per change of the inputs: the
            # law (update or cache) and the feature_error output both read it.
            inputs = {self.input_port_ticket(port.get_index()) for port in self._used_inputs}
            self._measurement_cache = self.DeclareCacheEntry(
                "measurement", ValueProducer(allocate=lambda: Value[object](()),
                                             calc=lambda context, value: value.set_value(self.measurement(context))),
                inputs)
            self._declare_law_outputs()
            if self._law_kernel is None:
                self.feature_error_output = self.DeclareVectorOutputPort(
                    "feature_error", error_size(n, parameters.law), self._calc_error, {self._measurement_cache.ticket()})
            else:
                self.feature_error_output = self.DeclareVectorOutputPort(
                    "feature_error", error_size(n, parameters.law), self._calc_error_kernel, inputs)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.num_points, other.parameters, other.target_points, other.tracking,
                            converter=converter)

        def _declare_inputs(self, n):
            self.features_input = self.DeclareVectorInputPort("features", 2 * n)
            self.depths_input = self.DeclareVectorInputPort("depths", n)
            self.desired_features_input = self.DeclareVectorInputPort("desired_features", 2 * n)
            self.desired_depths_input = self.DeclareVectorInputPort("desired_depths", n)
            self.feature_valid_input = self.DeclareVectorInputPort("feature_valid", n)
            self._used_inputs = [self.features_input, self.depths_input, self.desired_features_input,
                                 self.desired_depths_input, self.feature_valid_input]
            self.pose_input = self.pose_valid_input = self.desired_pose_input = None
            if self.parameters.uses_pose:
                self.pose_input = self.DeclareVectorInputPort("pose_CO", POSE_VECTOR_SIZE)
                self.pose_valid_input = self.DeclareVectorInputPort("pose_valid", 1)
                self.desired_pose_input = self.DeclareVectorInputPort("desired_pose_CO", POSE_VECTOR_SIZE)
                self._used_inputs += [self.pose_input, self.pose_valid_input, self.desired_pose_input]
            self.desired_feature_velocity_input = self.gain_input = None
            if self.tracking:
                self.desired_feature_velocity_input = self.DeclareVectorInputPort("desired_feature_velocity", 2 * n)
                self.gain_input = self.DeclareVectorInputPort("gain", 1)
                self._used_inputs += [self.desired_feature_velocity_input, self.gain_input]

        def _declare_law_outputs(self):
            if self.parameters.sampled:
                self._declare_sampled_law(self.parameters.period)
                return
            inputs = {self.input_port_ticket(port.get_index()) for port in self._used_inputs}
            calc = self._calc_law if self._law_kernel is None else self._calc_law_kernel
            self._law_cache = self.DeclareCacheEntry(
                "servo_law", ValueProducer(allocate=lambda: Value[object](()), calc=calc), inputs)
            self.camera_twist_output = self.DeclareVectorOutputPort(
                "camera_twist", TWIST_SIZE,
                lambda context, out: out.SetFromVector(self._law_cache.Eval(context)[0]),
                {self._law_cache.ticket()})
            self.interaction_condition_output = self.DeclareVectorOutputPort(
                "interaction_condition", 1,
                lambda context, out: out.SetAtIndex(0, self._law_cache.Eval(context)[1]),
                {self._law_cache.ticket()})
            self.sample_time_output = self.DeclareVectorOutputPort(
                "sample_time", 1, lambda context, out: out.SetAtIndex(0, context.get_time()), {self.time_ticket()})

        # -- measurement
        def measurement(self, context) -> tuple[Measurement, Goal]:
            """The ``(Measurement, Goal)`` the law sees in ``context``."""
            valid = None
            if self.feature_valid_input.HasValue(context):
                valid = np.asarray([scalar_value(v) for v in self.feature_valid_input.Eval(context)]) > 0.5
            pose = desired_pose = None
            pose_valid = True
            if self.pose_input is not None:
                pose, desired_pose = self.pose_input.Eval(context), self.desired_pose_input.Eval(context)
                if self.pose_valid_input.HasValue(context):
                    pose_valid = scalar_value(self.pose_valid_input.Eval(context)[0]) > 0.5
            m = Measurement(self.features_input.Eval(context), self.depths_input.Eval(context), valid, pose, pose_valid)
            xi_dot = self.desired_feature_velocity_input.Eval(context) if self.tracking else None
            g = Goal(self.desired_features_input.Eval(context), self.desired_depths_input.Eval(context), desired_pose,
                     xi_dot)
            return m, g

        def _gain(self, context):
            """The scheduled gain (1/s) of a tracking controller, None for ``parameters.gain``."""
            return self.gain_input.Eval(context)[0] if self.tracking else None

        def law_on(self, s, Z, s_star, Z_star, valid=None, pose_CO=None, desired_pose_CO=None, pose_valid=True,
                   feature_velocity=None, gain=None):
            """``(twist, condition)`` of this controller's law on given measurements (the first
            five arguments as ``IbvsController.law_on``; ``valid`` a boolean mask or None;
            ``feature_velocity`` and ``gain`` those of the tracking law, or None)."""
            m = Measurement(s, Z, valid, pose_CO, pose_valid)
            return self.evaluate(m, Goal(s_star, Z_star, desired_pose_CO, feature_velocity), gain)[:2]

        def evaluate(self, m: Measurement, g: Goal, gain=None):
            """``(twist, condition, reason)`` of the law on a measurement and goal (``gain``:
            a tracking controller's scheduled gain, None for ``parameters.gain``)."""
            return servo_law(self.parameters, m, g, self.target_points, self._fixed_set, gain)

        def compute_law(self, context):
            """``(twist, condition)`` of the law on the inputs in ``context``."""
            return self.evaluate(*self._measurement_cache.Eval(context), self._gain(context))[:2]

        def compute_twist(self, context):
            return self.compute_law(context)[0]

        def stop_reason(self, context) -> str | None:
            """None, or why the law on the inputs in ``context`` commands a zero twist."""
            return self.evaluate(*self._measurement_cache.Eval(context), self._gain(context))[2]

        def _calc_law(self, context, value):
            value.set_value(self.compute_law(context))

        # -- the compiled law (ibvs, pbvs, hybrid, partitioned)
        def _kernel_inputs(self, context):
            """The compiled law's inputs as views of their values (``EvalBasicVector``: no copy;
            the kernel only reads them); the optional validity flags None when unconnected.
            IbvsLaw's and PartitionedLaw's ``(s, Z, s*, Z*, feature_valid)``, PoseLaw's ``(s,
            s*, feature_valid, pose_CO, pose_valid, X_C*O)``."""
            valid, pose_valid = self.feature_valid_input, self.pose_valid_input
            if pose_valid is None:  # ibvs and partitioned
                return (self.features_input.EvalBasicVector(context).get_value(),
                        self.depths_input.EvalBasicVector(context).get_value(),
                        self.desired_features_input.EvalBasicVector(context).get_value(),
                        self.desired_depths_input.EvalBasicVector(context).get_value(),
                        valid.EvalBasicVector(context).get_value() if valid.HasValue(context) else None)
            return (self.features_input.EvalBasicVector(context).get_value(),
                    self.desired_features_input.EvalBasicVector(context).get_value(),
                    valid.EvalBasicVector(context).get_value() if valid.HasValue(context) else None,
                    self.pose_input.EvalBasicVector(context).get_value(),
                    pose_valid.EvalBasicVector(context).get_value() if pose_valid.HasValue(context) else None,
                    self.desired_pose_input.EvalBasicVector(context).get_value())

        def _calc_law_kernel(self, context, value):
            value.set_value(self._law_kernel(*self._kernel_inputs(context))[:2])

        def _calc_error_kernel(self, context, output):
            if self.parameters.law is Law.IBVS:  # s - s* with lost points' rows zeroed
                s, Z, s_star, _, valid = self._kernel_inputs(context)
                output.SetFromVector(self._law_kernel.feature_error(s, s_star, Z, valid))
            else:
                self._law_kernel.error_into(*self._kernel_inputs(context), output.get_mutable_value())

        def _calc_error(self, context, output):
            output.SetFromVector(self.error_on(*self._measurement_cache.Eval(context)))

        def error_on(self, m: Measurement, g: Goal) -> np.ndarray:
            """The ``feature_error`` output for a measurement: e with zeros for lost points (and
            everywhere when the law cannot act)."""
            law = self.parameters.law
            if law is Law.IBVS:  # exactly IbvsController's
                e = m.features - g.features
                return e if m.valid is None else e * np.repeat(_usable(m), 2)
            size = error_size(self.num_points, law)
            try:
                if law is not Law.PARTITIONED and not m.pose_valid:
                    raise FeatureUnavailable("the pose is not valid")
                fs = self._fixed_set or feature_set_for(self.parameters, m, g, self.target_points)
                e = fs.error(fs.value(m, g), fs.desired(g))
            except FeatureUnavailable:
                return np.zeros(size, dtype=m.features.dtype)
            if law is Law.PARTITIONED and fs.valid is not None:
                full = np.zeros(size, dtype=e.dtype)
                full[np.flatnonzero(np.append(np.repeat(fs.valid, 2), [True, True]))] = e
                return full
            return e

    return Impl


def _usable(m: Measurement):
    valid = np.asarray(m.valid, dtype=bool)
    if m.depths.dtype == object:
        return valid & np.isfinite(np.array([scalar_value(z) for z in m.depths]))
    return valid & np.isfinite(m.depths)


#: The double-precision ServoController.
ServoController = ServoController_[None]
