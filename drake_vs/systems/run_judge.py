"""RunJudge: decides, where the information is produced, whether a run is over and why.

.. pydrake_system::

    name: RunJudge
    input_ports:
    - features
    - depths
    - valid
    - desired_features
    - camera_twist
    - interaction_condition
    - detections (optional)
    - robot_state (optional)
    - ik_stuck_since (optional)
    - ik_scaling (optional)
    - commanded_position (optional)
    - law_error (optional)
    - pose_valid (optional)
    - pose_reason (optional)

A publish event (periodic at the controller's rate, or at every integrator step when the loop
integrates between samples) judges the sample and returns
``EventStatus.ReachedTermination`` with the message ``"<verdict>: <reason>"`` when a stop
condition holds; the Simulator then stops there.  No Python runs between the judged instants.

Visual checks, in this order: non-finite values, lost features, camera retreat (a depth beyond
the ``depth_limit`` parameter), an invalid pose estimate (pose-based laws: ``pose_invalid``
with the estimator's reason), convergence (``||s - s*|| <`` tolerance, or the law's own error
``||e|| <`` tolerance when ``law_error`` is given: pbvs, hybrid, partitioned), local minimum (the
twist vanished while the error did not; IBVS only), singular interaction matrix.  A tracking
run (``JudgeRules.converge_after``: the plan's end) judges neither convergence nor a local
minimum before the plan ends.  An arm loop
first checks its robot state for non-finite values and its differential IK for a stall longer
than ``stuck_time`` (``limit_reached``, naming the joints at a limit).

Inputs: the measurement (``features`` 2N normalized, ``depths`` N m, ``valid`` N 0/1), the goal
``desired_features`` (2N), the controller's ``camera_twist`` (6) and
``interaction_condition`` (1); optionally the extractor's ``detections`` (the reasons a dot
is invalid), and for an arm its ``robot_state`` ``[q; v]``, the IK's ``ik_stuck_since`` (s,
NaN when not stuck) and ``ik_scaling`` (alpha), and the ``commanded_position`` q_d (rad); for
a law other than ibvs its error ``law_error`` (the ServoController's ``feature_error``), and
for an estimated pose the estimator's ``pose_valid`` (1) and ``pose_reason`` (abstract str).
Numeric parameter: ``depth_limit`` (m), set per run with :meth:`set_depth_limit`.

With the compiled kernels active at construction, the visual checks run in one kernel call
(``drake_vs.kernels`` ``StopCheck``, the same rules in the same order); the message of a stop
is then written by the Python checks, which remain the reference.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector_, EventStatus, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_vs import kernels
from drake_vs.control_law import MIN_FEATURES
from drake_vs.verdicts import Verdict

#: The interaction matrix counts as singular beyond this condition number.
SINGULAR_CONDITION = 1e8
#: Local minimum: the twist has fallen below this fraction of gain * ||e|| (the law no longer
#: acts on the error: ``L_hat^+ e ~ 0`` while ``e != 0``).
LOCAL_MINIMUM_RATIO = 1e-4
#: Distance (rad) from a position limit at which a stalled IK's joint is named as at the limit.
STALLED_AT_LIMIT = 1e-2


@dataclass(frozen=True)
class JudgeTiming:
    """When the judge looks: every integrator step (``period`` None), or at ``k period + offset``."""

    period: float | None
    offset: float = 0.0


@dataclass(frozen=True)
class JudgeRules:
    """The stop conditions' parameters.

    Attributes:
        tolerance: converged once ||s - s*|| is below this (normalized units).
        stop_on_loss: a lost feature ends the run (else it ends with fewer than 3 left).
        gain: the law's lambda (1/s), for the local-minimum test.
        local_minimum: apply the local-minimum test (point IBVS).
        min_depth: the point camera's smallest depth (m), to say "behind the camera".
        converge_after: no convergence (nor local-minimum) verdict before this time (s): a
            tracking run's desired features move until the plan's end, and a small tracking
            error before it is not the end of the task.
    """

    tolerance: float
    stop_on_loss: bool
    gain: float
    local_minimum: bool
    min_depth: float
    converge_after: float = 0.0


@dataclass(frozen=True)
class ArmRules:
    """An arm loop's extra stop conditions: the IK stalled for ``stuck_time`` (s); joint
    ``limits`` (n x 2, rad) name the joints it stalled at; ``arm`` (an ArmModel) gives the
    camera Jacobian's condition when no joint is at a limit."""

    stuck_time: float
    limits: np.ndarray
    arm: object


@TemplateSystem.define("RunJudge_", T_list=[float, AutoDiffXd], scope=sys.modules[__name__])
def RunJudge_(T):
    class Impl(LeafSystem_[T]):
        """See the module docstring.  Scalar-templated only so that a loop containing it can be
        linearized (Drake converts the whole diagram); the judging runs on doubles."""

        def _construct(self, num_points: int, rules: JudgeRules, timing: JudgeTiming, arm: ArmRules | None = None,
                       num_joints: int = 0, with_detections: bool = False, law_error_size: int | None = None,
                       with_pose: bool = False, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            n = self.num_points = int(num_points)
            self.rules, self.timing, self.arm, self.num_joints = rules, timing, arm, num_joints
            self.with_detections = with_detections
            self.law_error_size, self.with_pose = law_error_size, with_pose
            self.features_input = self.DeclareVectorInputPort("features", 2 * n)
            self.depths_input = self.DeclareVectorInputPort("depths", n)
            self.valid_input = self.DeclareVectorInputPort("valid", n)
            self.desired_features_input = self.DeclareVectorInputPort("desired_features", 2 * n)
            self.camera_twist_input = self.DeclareVectorInputPort("camera_twist", 6)
            self.interaction_condition_input = self.DeclareVectorInputPort("interaction_condition", 1)
            self.detections_input = (self.DeclareAbstractInputPort("detections", Value[object]())
                                     if with_detections else None)
            self.law_error_input = (self.DeclareVectorInputPort("law_error", law_error_size)
                                    if law_error_size is not None else None)
            self.pose_valid_input = self.pose_reason_input = None
            if with_pose:
                self.pose_valid_input = self.DeclareVectorInputPort("pose_valid", 1)
                self.pose_reason_input = self.DeclareAbstractInputPort("pose_reason", Value[str](""))
            if arm is not None:
                self.robot_state_input = self.DeclareVectorInputPort("robot_state", 2 * num_joints)
                self.ik_stuck_since_input = self.DeclareVectorInputPort("ik_stuck_since", 1)
                self.ik_scaling_input = self.DeclareVectorInputPort("ik_scaling", 1)
                self.commanded_position_input = self.DeclareVectorInputPort("commanded_position", num_joints)
            self._depth_limit = self.DeclareNumericParameter(BasicVector_[T]([math.inf]))
            self._factor2 = (LOCAL_MINIMUM_RATIO * rules.gain) ** 2
            if T is not float:
                return
            native = kernels.active()
            # The compiled check knows every visual rule but a tracking run's late convergence,
            # which is judged in Python at every sample.
            self._stop_check = None if native is None or rules.converge_after > 0.0 else native.StopCheck(
                n, rules.tolerance, math.inf, self._factor2, rules.local_minimum, rules.stop_on_loss, SINGULAR_CONDITION)
            if timing.period is None:
                self.DeclarePerStepPublishEvent(self._judge)
            else:
                self.DeclarePeriodicPublishEvent(timing.period, timing.offset, self._judge)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.num_points, other.rules, other.timing, other.arm, other.num_joints,
                            other.with_detections, other.law_error_size, other.with_pose, converter=converter)

        def set_depth_limit(self, context, depth_limit: float) -> None:
            """The camera-retreat bound (m) of this run."""
            context.get_mutable_numeric_parameter(self._depth_limit).SetAtIndex(0, float(depth_limit))

        def depth_limit(self, context) -> float:
            return float(context.get_numeric_parameter(self._depth_limit).GetAtIndex(0))

        def _judge(self, context) -> EventStatus:
            verdict, reason = None, ""
            if self.arm is not None:
                verdict, reason = self._judge_arm(context)
            if verdict is None:
                verdict, reason = self._judge_visual(context)
            if verdict is None:
                return EventStatus.Succeeded()
            return EventStatus.ReachedTermination(self, f"{verdict.value}: {reason}")

        def _judge_arm(self, context):
            x = self.robot_state_input.Eval(context)
            if not math.isfinite(float(x @ x)):
                return Verdict.DIVERGED, "the robot state became non-finite (NaN or inf)"
            if not self.ik_stuck_since_input.HasValue(context):
                return None, ""
            since = self.ik_stuck_since_input.Eval(context)[0]
            t = context.get_time()
            if not (math.isfinite(since) and t - since >= self.arm.stuck_time - 1e-9):
                return None, ""
            alpha = self.ik_scaling_input.Eval(context)[0]
            q_d = self.commanded_position_input.Eval(context)
            lo, hi = self.arm.limits[:, 0], self.arm.limits[:, 1]
            near = np.flatnonzero((q_d <= lo + STALLED_AT_LIMIT) | (q_d >= hi - STALLED_AT_LIMIT))
            if near.size:
                why = ", ".join(f"joint {j + 1} at its {'lower' if q_d[j] <= lo[j] + STALLED_AT_LIMIT else 'upper'} limit "
                                f"({np.degrees(q_d[j]):.1f} deg)" for j in near)
            else:
                J = self.arm.arm.relative_twist_jacobian(self.arm.arm.context_at(q_d))
                why = (f"no joint at a limit; the camera Jacobian's condition number is {np.linalg.cond(J):.3g} "
                       "(near-singular arm) or the velocity limits bind")
            return (Verdict.LIMIT_REACHED,
                    f"differential IK stuck for {t - since:.2f} s (twist scaled by {alpha:.2g}): {why}")

        def _judge_visual(self, context):
            if self._stop_check is not None:
                def view(port):  # the input's value without the copy Eval makes (the kernel reads it)
                    return port.EvalBasicVector(context).get_value()

                law_error, pose_valid = self.law_error_input, self.pose_valid_input
                code = self._stop_check.check(
                    view(self.features_input), view(self.desired_features_input), view(self.depths_input),
                    view(self.valid_input), view(self.camera_twist_input),
                    self.interaction_condition_input.EvalBasicVector(context).GetAtIndex(0), self.depth_limit(context),
                    None if law_error is None else view(law_error), None if pose_valid is None else view(pose_valid))[0]
                if code == 0:
                    return None, ""
            return self._judge_visual_python(context)

        def _judge_visual_python(self, context):
            """The visual checks in Python: the reference, and the messages."""
            rules = self.rules

            def view(port):  # the input's value without the copy Eval makes (only read here)
                return port.EvalBasicVector(context).get_value()

            s = view(self.features_input)
            Z = view(self.depths_input)
            twist = view(self.camera_twist_input)
            e = s - view(self.desired_features_input)
            error2 = float(e @ e)
            twist2 = float(twist @ twist)
            depth_max = float(np.nanmax(Z)) if np.isfinite(Z).any() else 0.0  # measured depths may be NaN
            if not math.isfinite(error2 + twist2 + depth_max):
                return Verdict.DIVERGED, "a feature, depth or twist became non-finite (NaN or inf)"
            visible = view(self.valid_input)
            if rules.local_minimum:  # IBVS drops a valid feature whose measured depth is missing
                visible = np.where(np.isfinite(Z), visible, 0.0)
            if visible.min() < 0.5:
                n_visible = int(visible.sum())
                if rules.stop_on_loss or n_visible < MIN_FEATURES:
                    return Verdict.FEATURES_LOST, self._loss_reason(context, visible, Z, n_visible)
                e = e * np.repeat(visible, 2)
                error2 = float(e @ e)
            depth_limit = self.depth_limit(context)
            if depth_max > depth_limit:
                i = deepest_point(Z)
                return Verdict.DIVERGED, f"camera retreat: point {i} at depth {Z[i]:.3g} m beyond the limit {depth_limit:.3g} m"
            settled = rules.converge_after <= 0.0 or context.get_time() >= rules.converge_after - 1e-9
            if self.pose_valid_input is not None and view(self.pose_valid_input)[0] < 0.5:
                return Verdict.POSE_INVALID, f"the pose estimate is invalid: {self.pose_reason_input.Eval(context)}"
            if self.law_error_input is not None:  # a law with its own error (pbvs, hybrid, partitioned)
                law_error = view(self.law_error_input)
                law_error2 = float(law_error @ law_error)
                if not math.isfinite(law_error2):
                    return Verdict.DIVERGED, "the law's error became non-finite (NaN or inf)"
                # a law that cannot act reports a zero error and an infinite condition: not converged
                acting = math.isfinite(view(self.interaction_condition_input)[0])
                if settled and acting and law_error2 < rules.tolerance * rules.tolerance:
                    return (Verdict.CONVERGED, f"the law's error ||e|| = {math.sqrt(law_error2):.3g} < tolerance "
                            f"{rules.tolerance:.3g} (||s - s*|| = {math.sqrt(error2):.3g})")
            elif settled and error2 < rules.tolerance * rules.tolerance:
                return Verdict.CONVERGED, f"||s - s*|| = {math.sqrt(error2):.3g} < tolerance {rules.tolerance:.3g}"
            if settled and rules.local_minimum and twist2 < self._factor2 * error2:
                return (Verdict.LOCAL_MINIMUM,
                        f"twist {math.sqrt(twist2):.3g} ~ 0 while ||s - s*|| = {math.sqrt(error2):.3g} (L_hat^+ e ~ 0)")
            condition = view(self.interaction_condition_input)[0]
            if not condition < SINGULAR_CONDITION:
                return Verdict.SINGULAR, f"interaction matrix condition number {condition:.3g} > {SINGULAR_CONDITION:.0e}"
            return None, ""

        def _loss_reason(self, context, visible, Z, n_visible) -> str:
            lost = np.flatnonzero(visible < 0.5)
            if self.detections_input is not None:  # the extractor says why
                reasons = self.detections_input.Eval(context).reasons
                where = ", ".join(f"dot {i} ({reasons[i]})" for i in lost)
            else:
                min_depth = self.rules.min_depth
                where = ", ".join(
                    f"point {i} ({'behind the camera, Z = %.3g m' % Z[i] if Z[i] <= min_depth else 'outside the image'})"
                    for i in lost)
            policy = "stop at the first lost feature" if self.rules.stop_on_loss else "fewer than 3 features left"
            return f"{where}; {n_visible} of {len(visible)} valid ({policy})"

    return Impl


#: The double-precision RunJudge.
RunJudge = RunJudge_[None]


#: Depths within this relative distance of the largest count as equally deep (see deepest_point).
DEPTH_TIE = 1e-9


def deepest_point(Z) -> int:
    """The index of the deepest point of depths ``Z`` (m; NaN ignored) that a retreat message
    names: the first of those within :data:`DEPTH_TIE` (relative) of the largest, so that a
    symmetric target, whose points retreat together, is named the same way whatever the last
    bits of rounding say."""
    Z = np.asarray(Z, dtype=float)
    largest = np.nanmax(Z)
    return int(np.flatnonzero(Z >= largest - DEPTH_TIE * abs(largest))[0])


def verdict_of(message: str) -> tuple[Verdict, str]:
    """``(verdict, reason)`` from a RunJudge termination message ``"<verdict>: <reason>"``."""
    head, _, reason = message.partition(": ")
    return Verdict(head), reason
