"""IbvsController: image-based visual servoing, ``v = -lambda L_hat^+ (s - s*)``.

.. pydrake_system::

    name: IbvsController
    input_ports:
    - features
    - depths
    - desired_features
    - desired_depths
    - feature_valid (optional)
    - desired_feature_velocity (tracking)
    - gain (tracking)
    output_ports:
    - camera_twist
    - feature_error
    - interaction_condition
    - sample_time

Inputs (normalized image coordinates interleaved ``x0, y0, x1, y1, ...``; depths in metres):

* ``features`` s (2N), ``depths`` Z (N): the current measurement;
* ``desired_features`` s* (2N), ``desired_depths`` Z* (N): the goal (ports, so a trajectory
  can drive them);
* ``feature_valid`` (N, optional): 1.0 for a usable feature, 0.0 for a lost one.  When
  connected, only valid features enter the law (at least 3 are needed);
* with ``tracking=True`` (seed 001 section 6.5's tracking law with feed-forward,
  ``v = L_hat^+ (xi_dot - lambda (s - xi))``): ``desired_feature_velocity`` xi_dot (2N,
  normalized coordinates per second; the desired features s* = xi(t) then come from a
  trajectory) and ``gain`` lambda (1, in 1/s, replacing ``parameters.gain``, so a schedule can
  drive it).  Both must be connected.  A regulating controller (the default) has neither port.

Outputs: ``camera_twist`` ``V_C = [v; w]`` (6: m/s and rad/s of the camera frame C relative
to the target, expressed in C), ``feature_error`` ``s - s*`` (2N, lost features report 0),
``interaction_condition`` (1: the condition number of the inverted matrix L_hat, inf when it
lost rank; for a sampled law, that of the held sample) and ``sample_time`` (1: the time of the
held sample, NaN before the first; a continuous law reports the current time).

Timing:

* ``period = 0``: continuous-time law, direct feedthrough from the features (the textbook ODE);
* ``period = T > 0``: sampled law.  A periodic discrete update at ``k T`` computes the twist
  from the features measured at ``k T`` and holds it, with its sample time, until the next
  sample (zero-order hold, like a camera at 1/T frames per second).  The twist output is the
  held state, so it does not depend on the inputs directly and closes loops without algebraic
  loops; a log of (sample_time, camera_twist) is the record of what each sample commanded.
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs import kernels
from drake_vs.control_law import MIN_FEATURES, IbvsParameters, ibvs_twist
from drake_vs.se3 import TWIST_SIZE, scalar_value
from drake_vs.systems.sampled_law import SampledLawState


@TemplateSystem.define("IbvsController_", T_list=[float, AutoDiffXd], scope=sys.modules[__name__])
def IbvsController_(T):
    class Impl(SampledLawState, LeafSystem_[T]):
        """See the module docstring."""

        def _construct(self, num_points: int, parameters: IbvsParameters, tracking: bool = False, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            if num_points < MIN_FEATURES:
                raise ValueError(f"IbvsController: needs at least {MIN_FEATURES} points, got {num_points}")
            self.num_points = n = int(num_points)
            self.parameters = parameters
            self.tracking = bool(tracking)
            self.features_input = self.DeclareVectorInputPort("features", 2 * n)
            self.depths_input = self.DeclareVectorInputPort("depths", n)
            self.desired_features_input = self.DeclareVectorInputPort("desired_features", 2 * n)
            self.desired_depths_input = self.DeclareVectorInputPort("desired_depths", n)
            self.feature_valid_input = self.DeclareVectorInputPort("feature_valid", n)
            self.desired_feature_velocity_input = self.gain_input = None
            law_inputs = [self.features_input, self.depths_input, self.desired_features_input,
                          self.desired_depths_input, self.feature_valid_input]
            if self.tracking:
                self.desired_feature_velocity_input = self.DeclareVectorInputPort("desired_feature_velocity", 2 * n)
                self.gain_input = self.DeclareVectorInputPort("gain", 1)
                law_inputs += [self.desired_feature_velocity_input, self.gain_input]
            # The compiled law (float, regulating law only): one call per sample on views of the
            # inputs.  It runs SciPy's own LAPACK and BLAS (drake_vs.kernels), so it computes the
            # Python law's bits; the Python law stays the reference (and AutoDiffXd's path).
            self._law_kernel = None
            if T is float and not self.tracking and kernels.active() is not None:
                self._law_kernel = kernels.ibvs_law(n, parameters)
            if parameters.sampled:
                self._declare_sampled_law(parameters.period)
            else:
                inputs = {self.input_port_ticket(port.get_index()) for port in law_inputs}
                calc = self._calc_law if self._law_kernel is None else self._calc_law_kernel
                self._law_cache = self.DeclareCacheEntry(
                    "ibvs_law", ValueProducer(allocate=lambda: Value[object](()), calc=calc), inputs)
                self.camera_twist_output = self.DeclareVectorOutputPort(
                    "camera_twist", TWIST_SIZE,
                    lambda context, out: out.SetFromVector(self._law_cache.Eval(context)[0]),
                    {self._law_cache.ticket()})
                self.interaction_condition_output = self.DeclareVectorOutputPort(
                    "interaction_condition", 1,
                    lambda context, out: out.SetAtIndex(0, self._law_cache.Eval(context)[1]),
                    {self._law_cache.ticket()})
                self.sample_time_output = self.DeclareVectorOutputPort(
                    "sample_time", 1, lambda context, out: out.SetAtIndex(0, context.get_time()),
                    {self.time_ticket()})
            self.feature_error_output = self.DeclareVectorOutputPort(
                "feature_error", 2 * n, self._calc_error)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.num_points, other.parameters, other.tracking, converter=converter)

        def _valid_mask(self, context):
            """Features flagged valid and with a finite depth (a measured depth may be missing)."""
            if not self.feature_valid_input.HasValue(context):
                return None
            valid = np.asarray([scalar_value(v) for v in self.feature_valid_input.Eval(context)]) > 0.5
            valid &= np.isfinite(np.asarray([scalar_value(z) for z in self.depths_input.Eval(context)]))
            return None if valid.all() else valid

        def compute_law(self, context):
            """``(twist, condition_number)`` of the law on the inputs in ``context``.

            Lost features (``feature_valid`` 0) are dropped; with fewer than 3 left the
            twist is zero (the camera stops), the condition is inf, and the run's monitor
            reports the loss.
            """
            feature_velocity = gain = None
            if self.tracking:
                feature_velocity = self.desired_feature_velocity_input.Eval(context)
                gain = self.gain_input.Eval(context)[0]
            return self.law_on(self.features_input.Eval(context), self.depths_input.Eval(context),
                               self.desired_features_input.Eval(context), self.desired_depths_input.Eval(context),
                               self._valid_mask(context), feature_velocity, gain)

        def law_on(self, s, Z, s_star, Z_star, valid=None, feature_velocity=None, gain=None):
            """``(twist, condition)`` of this controller's law on given measurements (``valid``:
            a boolean mask of usable features, or None for all; ``feature_velocity`` xi_dot (2N,
            per second) and ``gain`` (1/s) for the tracking law, None for the regulating one and
            ``parameters.gain``)."""
            p = self.parameters
            if valid is not None:
                if valid.sum() < MIN_FEATURES:
                    return np.zeros(TWIST_SIZE, dtype=s.dtype), float("inf")
                rows = np.repeat(valid, 2)
                s, s_star, Z, Z_star = s[rows], s_star[rows], Z[valid], Z_star[valid]
                if feature_velocity is not None:
                    feature_velocity = feature_velocity[rows]
            return ibvs_twist(s, Z, s_star, Z_star, p.gain if gain is None else gain, p.depth_mode, p.pseudo_inverse,
                              p.damping, p.max_linear_speed, p.max_angular_speed, p.constant_depth, feature_velocity)

        def _calc_law(self, context, value):
            value.set_value(self.compute_law(context))

        def _kernel_inputs(self, context):
            """The law's inputs as views of their values (``EvalBasicVector``: no copy; the
            compiled law only reads them); ``feature_valid`` None when unconnected."""
            valid = self.feature_valid_input
            return (self.features_input.EvalBasicVector(context).get_value(),
                    self.depths_input.EvalBasicVector(context).get_value(),
                    self.desired_features_input.EvalBasicVector(context).get_value(),
                    self.desired_depths_input.EvalBasicVector(context).get_value(),
                    valid.EvalBasicVector(context).get_value() if valid.HasValue(context) else None)

        def _calc_law_kernel(self, context, value):
            value.set_value(self._law_kernel(*self._kernel_inputs(context)))

        def _calc_error(self, context, output):
            e = self.features_input.Eval(context) - self.desired_features_input.Eval(context)
            valid = self._valid_mask(context)
            if valid is not None:
                e = e * np.repeat(valid, 2)
            output.SetFromVector(e)

    return Impl


#: The double-precision IbvsController.
IbvsController = IbvsController_[None]
