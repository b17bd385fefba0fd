"""The robot side of arm scenarios: a Puma 560 MultibodyPlant with a camera frame C and a
target frame O, and the relative-twist Jacobian that maps joint velocities to the motion the
camera sees.

Mounts (frames: W world, E flange, C camera, O target):

* ``eye_in_hand``: C is fixed to the flange at ``X_EC``; O is fixed in the world at ``X_WO``.
* ``eye_to_hand``: C is fixed in the world at ``X_WC``; O (the object) is held by the flange
  at ``X_EO``.

In both cases the features depend on ``X_CO`` only.  The *relative twist* ``xi = [v; w]`` is
the body twist of C relative to O, expressed in C: the twist a free camera would need to
produce the same change of ``X_CO`` (what the IBVS law commands).  ``xi = J_rel(q) qdot`` with

* eye-in-hand: ``J_rel = J_C``, the camera frame's body Jacobian in C;
* eye-to-hand: ``J_rel = -Ad(X_CO) J_O``, with J_O the object frame's body Jacobian in O:
  when the object moves with body twist eta, the camera sees itself move by
  ``-Ad(X_CO) eta`` (Chaumette & Hutchinson 2007, eq. 6, the sign change of eye-to-hand).

The feature Jacobian is then ``J_s = L(s, Z) J_rel(q)``: ``ds/dt = J_s qdot``.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, JacobianWrtVariable

from drake_vs import puma560

# The mount's constants and dataclass live in drake_vs.camera_mount (light: a scenario's schema
# imports them); re-exported here.
from drake_vs.camera_mount import CAMERA_FRAME, EYE_IN_HAND, EYE_TO_HAND, TARGET_FRAME, Mount  # noqa: E402,F401
from drake_vs.se3 import twist_transformation


def add_arm_with_frames(plant: MultibodyPlant, mount: Mount, joint_limits: np.ndarray | None = None):
    """Add the Puma 560 and the frames C ('camera') and O ('target') to ``plant`` (not yet
    finalized).  Returns ``(model_instance, camera_frame, target_frame)``.

    ``joint_limits`` (6 x 2, rad) overrides the URDF position limits (used by the IK and, for
    a discrete plant, enforced by it)."""
    model = puma560.add_puma560(plant)
    flange = puma560.flange_frame(plant, model)
    world = plant.world_frame()
    if mount.kind == EYE_IN_HAND:
        camera = plant.AddFrame(FixedOffsetFrame(CAMERA_FRAME, flange, mount.X_parent_C))
        target = plant.AddFrame(FixedOffsetFrame(TARGET_FRAME, world, mount.X_parent_O))
    else:
        camera = plant.AddFrame(FixedOffsetFrame(CAMERA_FRAME, world, mount.X_parent_C))
        target = plant.AddFrame(FixedOffsetFrame(TARGET_FRAME, flange, mount.X_parent_O))
    if joint_limits is not None:
        limits = np.asarray(joint_limits, dtype=float)
        for name, (lo, hi) in zip(puma560.JOINT_NAMES, limits):
            joint = plant.GetJointByName(name, model)
            joint.set_position_limits([lo], [hi])
    return model, camera, target


class ArmModel:
    """A finalized control plant (no SceneGraph) with the arm, C and O; the controllers'
    own model of the robot (as Drake's InverseDynamicsController keeps one)."""

    def __init__(self, mount: Mount, joint_limits: np.ndarray | None = None):
        self.mount = mount
        self.plant = MultibodyPlant(time_step=0.0)
        self.model, self.camera_frame, self.target_frame = add_arm_with_frames(self.plant, mount, joint_limits)
        self.plant.Finalize()
        self.num_joints = self.plant.num_positions()
        self.joint_limits = np.column_stack([self.plant.GetPositionLowerLimits(), self.plant.GetPositionUpperLimits()])
        self.velocity_limits = self.plant.GetVelocityUpperLimits()
        self.torque_limits = np.array([a.effort_limit() for a in puma560.joint_actuators(self.plant, self.model)])

    def context_at(self, q, v=None):
        context = self.plant.CreateDefaultContext()
        self.set_state(context, q, v)
        return context

    def set_state(self, context, q, v=None):
        self.plant.SetPositions(context, np.asarray(q, dtype=float))
        self.plant.SetVelocities(context, np.zeros(self.num_joints) if v is None else np.asarray(v, dtype=float))

    def X_WC(self, context) -> RigidTransform:
        return self.camera_frame.CalcPoseInWorld(context)

    def X_WO(self, context) -> RigidTransform:
        return self.target_frame.CalcPoseInWorld(context)

    def X_CO(self, context) -> RigidTransform:
        return self.target_frame.CalcPose(context, self.camera_frame)

    def body_jacobian(self, context, frame) -> np.ndarray:
        """6 x nv body Jacobian ``[v; w]`` of ``frame``, expressed in ``frame``."""
        return body_jacobian(self.plant, context, frame)

    def relative_twist_jacobian(self, context) -> np.ndarray:
        """``J_rel(q)``: 6 x nv, ``xi = J_rel qdot`` (see the module docstring)."""
        return relative_twist_jacobian(self.plant, context, self.camera_frame, self.target_frame, self.mount.kind)


def body_jacobian(plant, context, frame) -> np.ndarray:
    """6 x nv body Jacobian ``[v; w]`` of ``frame`` expressed in ``frame`` (any scalar type)."""
    J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, np.zeros(3), plant.world_frame(), frame)
    return np.vstack([J[3:], J[:3]])  # Drake's [w; v] -> [v; w]


def relative_twist_jacobian(plant, context, camera_frame, target_frame, kind: str) -> np.ndarray:
    """``J_rel(q)`` of the module docstring for a plant of any scalar type."""
    if kind == EYE_IN_HAND:
        return body_jacobian(plant, context, camera_frame)
    X_CO = target_frame.CalcPose(context, camera_frame)
    return -twist_transformation(X_CO) @ body_jacobian(plant, context, target_frame)


def solve_configuration(arm: "ArmModel", X_CO_target: RigidTransform, q_start, tolerance: float = 1e-12,
                        max_iterations: int = 100) -> np.ndarray:
    """Joint angles with ``X_CO(q) = X_CO_target``, by Gauss-Newton on the relative twist
    from ``q_start`` (the solution nearest to it in practice).  Raises if it does not converge."""
    q = np.array(q_start, dtype=float)
    for _ in range(max_iterations):
        context = arm.context_at(q)
        # X_CO(q) X_CO_target^-1 = exp(xi^) in the camera frame: the remaining relative motion.
        import scipy.linalg  # on first use (start-up time)

        M = np.real(scipy.linalg.logm((arm.X_CO(context) @ X_CO_target.inverse()).GetAsMatrix4()))
        xi = np.r_[M[:3, 3], M[2, 1], M[0, 2], M[1, 0]]
        if np.linalg.norm(xi) < tolerance:
            return q
        q = q + np.linalg.lstsq(arm.relative_twist_jacobian(context), xi, rcond=None)[0]
    raise RuntimeError(f"solve_configuration: no convergence from {np.degrees(q_start)} deg")
