"""What the two sampled controllers (IbvsController, ServoController) share: the state a sampled
law holds between its samples, its update events and its state outputs.

A sampled law holds the twist it computed at its last sample (6, camera frame, m/s and rad/s),
that sample's interaction-matrix condition number (1) and time (1, s; NaN before the first
sample).  It updates at initialization and every ``period`` seconds from t = 0, and outputs the
three as ``camera_twist``, ``interaction_condition`` and ``sample_time``.
"""

from __future__ import annotations

import numpy as np

from drake_vs.se3 import TWIST_SIZE


class SampledLawState:
    """Mixin for a LeafSystem whose law is ``compute_law(context) -> (twist, condition)`` and,
    when compiled, ``_law_kernel.update(*_kernel_inputs(context), twist_out) -> condition``."""

    def _declare_sampled_law(self, period: float) -> None:
        """Declare the held state, the updates (the compiled one when ``_law_kernel`` is set)
        and the three state outputs."""
        self._twist_state = self.DeclareDiscreteState(TWIST_SIZE)
        self._condition_state = self.DeclareDiscreteState(1)
        self._sample_time_state = self.DeclareDiscreteState(np.full(1, np.nan))
        update = self._update_twist if self._law_kernel is None else self._update_twist_kernel
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, update)
        self.DeclareInitializationDiscreteUpdateEvent(update)
        self.camera_twist_output = self.DeclareStateOutputPort("camera_twist", self._twist_state)
        self.interaction_condition_output = self.DeclareStateOutputPort("interaction_condition", self._condition_state)
        self.sample_time_output = self.DeclareStateOutputPort("sample_time", self._sample_time_state)

    def _update_twist(self, context, discrete_state):
        twist, condition = self.compute_law(context)
        discrete_state.get_mutable_vector(self._twist_state).SetFromVector(twist)
        discrete_state.get_mutable_vector(self._condition_state).SetAtIndex(0, condition)
        discrete_state.get_mutable_vector(self._sample_time_state).SetAtIndex(0, context.get_time())

    def _update_twist_kernel(self, context, discrete_state):
        """:meth:`_update_twist` through the compiled law, the twist written into the state
        in place."""
        condition = self._law_kernel.update(
            *self._kernel_inputs(context), discrete_state.get_mutable_value(self._twist_state))
        discrete_state.get_mutable_vector(self._condition_state).SetAtIndex(0, condition)
        discrete_state.get_mutable_vector(self._sample_time_state).SetAtIndex(0, context.get_time())
