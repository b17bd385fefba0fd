"""Eye-to-hand kinematics of the planner: how the object's twist moves its image features
(constraint I-1) and how it maps to joint rates through the rigid grasp (R-1).

The *object twist* ``v_o = [upsilon; omega]`` (seed 001 eq. 6.13) is the velocity of the object
frame's origin and the object's angular velocity, both expressed in the world-fixed camera
frame C: ``d/dt p_CO = upsilon`` (C-1) and ``d/dt R_CO = [omega]x R_CO``.  A point P of the
object with ``r_i = p_CP - p_CO = R_CO p_OP`` moves with ``d/dt p_CP = upsilon + omega x r_i``
and its normalized image point ``(x, y) = (X/Z, Y/Z)`` with

    d(x, y)/dt = (1/Z) [[1, 0, -x], [0, 1, -y]] [I3, -[r_i]x] v_o           (I-1)

(the notes' [R] form; in pixels it is premultiplied by ``[[fx, skew], [0, fy]]``).  This is the
camera's interaction matrix seen from the other side: for a static camera the same image
motion is produced by the camera twist ``[-upsilon + omega x p_CO; -omega]``.

R-1: with the object rigidly held, ``v_o = J_o(q) qdot`` where ``J_o`` (6 x 6) is the Jacobian of
O's origin velocity and angular velocity, expressed in C (Drake's spatial Jacobian of frame O
measured in W, expressed in C, reordered to ``[v; w]``).  The seed writes the same map through
the flange Jacobian J(q) (eq. 6.33): ``qdot = J^+ [[I, [R_BE r_EO]x], [0, I]] blockdiag(R_BC, R_BC) v_o``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.se3 import theta_u_from_rotation_matrix


def object_interaction_matrix_pixels(uv, Z, r_C, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Stacked (2N, 6) pixel interaction matrix of the object twist: ``d(u, v)/dt = L v_o``.

    Args:
        uv: (N, 2) pixels of the points.
        Z: (N,) their depths in C (m).
        r_C: (N, 3) ``R_CO p_OP``, each point relative to the object's origin, in C (m).
        intrinsics: the camera's.
    """
    xy = intrinsics.pixel_to_normalized(np.asarray(uv, dtype=float))
    Z = np.asarray(Z, dtype=float)
    r = np.asarray(r_C, dtype=float)
    n = len(Z)
    inv_z = 1.0 / Z
    A = np.zeros((n, 2, 3))
    A[:, 0, 0] = A[:, 1, 1] = inv_z
    A[:, 0, 2] = -xy[:, 0] * inv_z
    A[:, 1, 2] = -xy[:, 1] * inv_z
    # -A [r]x = A [[0, rz, -ry], [-rz, 0, rx], [ry, -rx, 0]]
    minus_skew = np.zeros((n, 3, 3))
    minus_skew[:, 0, 1], minus_skew[:, 0, 2] = r[:, 2], -r[:, 1]
    minus_skew[:, 1, 0], minus_skew[:, 1, 2] = -r[:, 2], r[:, 0]
    minus_skew[:, 2, 0], minus_skew[:, 2, 1] = r[:, 1], -r[:, 0]
    L = np.concatenate([A, A @ minus_skew], axis=2)
    return np.einsum("ij,njk->nik", intrinsics.pixel_jacobian, L).reshape(-1, 6)


def object_jacobian(arm, context) -> np.ndarray:
    """``J_o(q)`` (6 x nv): the object twist ``[upsilon; omega]`` in C is ``J_o qdot``."""
    plant = arm.plant
    J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, arm.target_frame, np.zeros(3),
                                          plant.world_frame(), arm.camera_frame)
    return np.vstack([J[3:], J[:3]])  # Drake's [w; v] -> [v; w]


@dataclass(frozen=True)
class ObjectState:
    """What the arm at joint angles q shows the camera.

    Attributes:
        q: (6,) joint angles (rad).
        X_CO: the object's pose in the camera frame.
        pixels: (N, 2) feature pixels.
        depths: (N,) feature depths Z in C (m).
        r_C: (N, 3) ``R_CO p_OP`` (m).
        J_o: (6, 6) object Jacobian (see :func:`object_jacobian`).
    """

    q: np.ndarray
    X_CO: RigidTransform
    pixels: np.ndarray
    depths: np.ndarray
    r_C: np.ndarray
    J_o: np.ndarray

    @property
    def p_CO(self) -> np.ndarray:
        return self.X_CO.translation()

    @property
    def theta_u_CO(self) -> np.ndarray:
        return theta_u_from_rotation_matrix(self.X_CO.rotation().matrix())

    def interaction_matrix(self, intrinsics: CameraIntrinsics) -> np.ndarray:
        return object_interaction_matrix_pixels(self.pixels, self.depths, self.r_C, intrinsics)


class ObjectKinematics:
    """Evaluates :class:`ObjectState` for joint angles, reusing one plant context."""

    def __init__(self, arm, intrinsics: CameraIntrinsics, points_O):
        self.arm = arm
        self.intrinsics = intrinsics
        self.points_O = np.asarray(points_O, dtype=float)
        self._context = arm.plant.CreateDefaultContext()

    def state(self, q) -> ObjectState:
        q = np.asarray(q, dtype=float)
        self.arm.plant.SetPositions(self._context, q)
        X_CO = self.arm.X_CO(self._context)
        r_C = self.points_O @ X_CO.rotation().matrix().T
        p_CP = r_C + X_CO.translation()
        Z = p_CP[:, 2]
        if np.any(Z <= 1e-6):
            raise ValueError(f"object point(s) {np.flatnonzero(Z <= 1e-6).tolist()} at or behind the camera "
                             f"at q = {np.degrees(q).round(3).tolist()} deg")
        pixels = self.intrinsics.normalized_to_pixel(p_CP[:, :2] / Z[:, None])
        return ObjectState(q=q.copy(), X_CO=X_CO, pixels=pixels, depths=Z, r_C=r_C,
                           J_o=object_jacobian(self.arm, self._context))


def solve_object_configuration(kinematics: ObjectKinematics, X_CO_target: RigidTransform, q_start,
                               tolerance: float = 1e-11, max_iterations: int = 50) -> np.ndarray:
    """Joint angles holding the object at ``X_CO_target``, by Newton steps on the object
    Jacobian from ``q_start``: ``q += J_o^+ [p* - p_CO; theta_u(R* R_CO^T)]`` (the position and
    rotation errors in C, which ``J_o`` maps joint steps to to first order).

    The same solution as :func:`drake_vs.arm_model.solve_configuration` (tests compare them)
    at a fraction of its cost (no matrix logarithm).  Raises RuntimeError without convergence.
    """
    q = np.array(q_start, dtype=float)
    p_target = X_CO_target.translation()
    R_target = X_CO_target.rotation().matrix()
    for _ in range(max_iterations):
        state = kinematics.state(q)
        error = np.r_[p_target - state.p_CO,
                      theta_u_from_rotation_matrix(R_target @ state.X_CO.rotation().matrix().T)]
        if np.linalg.norm(error) < tolerance:
            return q
        q = q + np.linalg.lstsq(state.J_o, error, rcond=None)[0]
    raise RuntimeError(f"solve_object_configuration: no convergence from {np.degrees(q_start).round(3).tolist()} deg "
                       f"(remaining error {np.linalg.norm(error):.3g})")
