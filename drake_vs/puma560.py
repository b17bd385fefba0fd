"""The Unimation Puma 560 as a Drake ``MultibodyPlant`` model, with every number traceable.

This module holds the Puma 560's parameters as plain data (each with the source it comes
from), generates the URDF ``models/puma560.urdf`` from them, loads it into a plant, and gives
an independent plain-numpy forward kinematics and geometric Jacobian from the same
Denavit-Hartenberg table, so tests (and users) can check the plant against it.

Regenerate the committed model with::

    python -m drake_vs.puma560 models/puma560.urdf

Sources (abbreviations used in the comments below)
--------------------------------------------------
* **RTB** -- P. Corke, Robotics Toolbox, model ``Puma560`` (standard DH): MATLAB RTB 10
  ``models/mdl_puma560.m`` and robotics-toolbox-python ``roboticstoolbox/models/DH/Puma560.py``.
  Their kinematic and dynamic numbers are those of
* **CAH94** -- P. Corke and B. Armstrong-Helouvry, "A search for consensus among model
  parameters reported for the PUMA 560 robot", Proc. IEEE ICRA 1994, pp. 1608-1613, which
  compiles
* **AKB86** -- B. Armstrong, O. Khatib, J. Burdick, "The explicit dynamic model and inertial
  parameters of the PUMA 560 arm", Proc. IEEE ICRA 1986, pp. 510-518 (measured link masses,
  centres of mass, inertias, motor rotor inertias; modified DH; RTB ``mdl_puma560akb``).
* **WC91** -- Wang & Chen, "A combined optimization method for solving the inverse kinematics
  problem", IEEE Trans. RA 7(4), 1991 (joint limits, as used by RTB ``mdl_puma560.m``).
* **C96** -- P. Corke, *Visual Control of Robots: High-Performance Visual Servoing*, Research
  Studies Press, 1996, chapter 2 (Puma 560 kinematics, motor and drive measurements).

Conventions
-----------
* **Standard (distal) DH**, as RTB: ``X_{D(i-1) D(i)} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
  where ``D(i)`` is DH frame i (attached to the distal end of link i).  No joint offsets:
  ``theta_i = q_i``.
* **Frames**: ``B`` = ``puma_base``, the robot's mounting surface (floor of the pedestal), z up,
  welded to the world at ``X_WB`` by :func:`add_puma560`.  DH frame 0 is ``X_BD0 = Tz(BASE_HEIGHT)``
  (:data:`X_BD0`).  ``E`` = ``puma_flange`` = DH frame 6 (RTB's tool frame with d6 = 0: the
  wrist centre, z along the joint-6 axis).  The physical tool-mounting face is
  :data:`FLANGE_SURFACE_OFFSET` further along z_E; a camera mounted on the arm should be placed
  at ``X_EC`` beyond it (the wrist visuals surround E itself).
* **URDF link frames**: URDF link ``puma_link{i}`` (i = 1..6) has the frame ``L(i)`` = DH frame
  i-1 rotated by ``q_i`` about its z axis, so ``X_{D(i-1) L(i)} = Rz(q_i)`` and the URDF joint i
  rotates about ``z`` of ``L(i)`` (``<axis xyz="0 0 1"/>``).  The fixed part of the DH step is
  then ``X_{L(i) D(i)} = Tz(d_i) Tx(a_i) Rx(alpha_i)`` (:func:`dh_fixed_transform`), which is the
  ``<origin>`` of URDF joint i+1 (parent ``puma_link{i}``) and, for i = 6, of the fixed joint to
  ``puma_flange``.  Joint 1's origin is ``X_BD0``.  At q = 0, ``L(i)`` coincides with DH frame i-1.
* **Inertias**: the RTB/AKB86 COM ``r_i`` and principal central inertias are given in DH frame i.
  In the URDF each ``<inertial><origin>`` is the frame ``X_{L(i) D(i)} * Trans(r_i)``: position
  ``(a_i, 0, d_i) + Rx(alpha_i) r_i`` and ``rpy = (alpha_i, 0, 0)``; the ``ixx, iyy, izz`` are then
  exactly the tabulated ones (axes of DH frame i, about the COM).
* **Motor inertia** ``Jm`` (motor side) and gear ratio ``G`` go into Drake's actuator as
  ``<drake:rotor_inertia>`` and ``<drake:gear_ratio>``; Drake adds the reflected inertia
  ``G^2 Jm`` to the diagonal of the mass matrix.  Motor-side viscous friction ``B`` becomes link
  side joint damping ``G^2 B`` (the RTB friction model ``tau = -G^2 B qd``).  Coulomb friction
  ``Tc`` is not modelled.
* **Jacobian**: :func:`dh_geometric_jacobian` returns the 6x6 geometric Jacobian of frame E,
  ordered ``[v; w]`` (linear velocity of E's origin first, then angular velocity of E), both
  expressed in ``B`` (= world when ``X_WB`` is the identity; Drake's ``SpatialVelocity`` and
  ``CalcJacobianSpatialVelocity`` are ``[w; v]``).

What is approximate or modified (see the comments at each number)
-----------------------------------------------------------------
* Link 1 has mass 0 in RTB/AKB86 (never measured); Drake needs a positive mass for a body with
  rotational inertia (given mass 0 its parser warns and substitutes 1 kg), so it gets :data:`LINK1_MASS` = 1e-3 kg at its DH-frame origin, which lies
  on the (fixed, vertical) joint-1 axis: it contributes nothing to M(q) or to gravity.  Only its
  ``Iyy`` (about the joint-1 axis) is measured; ``Ixx = Izz`` are set so the tensor is physical
  and are dynamically invisible (link 1's angular velocity is always along its y axis).
* Link 3's tabulated principal inertias (0.066, 0.086, 0.0125) violate the triangle inequality
  (0.066 + 0.0125 < 0.086), which no rigid body can have; Drake's parser only warns and
  substitutes another inertia (a strict parser, as :func:`add_puma560` uses, refuses the file).
  :data:`PRINCIPAL_INERTIA` moves Ixx and Iyy towards each other by 0.004 each (to
  0.070 and 0.082, trace kept) -- the smallest round change that makes it physical.
* Torque limits (AKB86) and velocity limits (C96) are quoted second hand (see below).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser

from drake_vs.package_data import models_folder

# --------------------------------------------------------------------------- names

MODEL_NAME = "puma560"
BASE_LINK = "puma_base"
FLANGE_LINK = "puma_flange"
LINK_NAMES = tuple(f"puma_link{i}" for i in range(1, 7))
JOINT_NAMES = tuple(f"puma_joint{i}" for i in range(1, 7))
ACTUATOR_NAMES = tuple(f"puma_motor{i}" for i in range(1, 7))
NUM_JOINTS = 6

#: The committed model file (``<repo>/models/puma560.urdf``, installed in the package
#: ``drake_vs.models``).
URDF_PATH = models_folder() / "puma560.urdf"

INCH = 0.0254  # m, exact by definition


def _frozen(x) -> np.ndarray:
    a = np.array(x, dtype=float)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------- kinematics

# Standard DH table, RTB Puma560 (both the MATLAB and the Python toolbox), SI units.
# d3 = 150.05 mm per RTB's 2/8/95 note ("closer to data from Lee, AKB86 and Tarn"); a2 = d4 =
# 431.8 mm = 17.0 in and a3 = 20.3 mm (CAH94 consensus).  alpha = Paul's signs (RTB 14/2/91).
#            link:   1            2         3           4           5           6
DH_A = _frozen([0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0])  # a_i, m
DH_D = _frozen([0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0])  # d_i, m
DH_ALPHA = _frozen([math.pi / 2, 0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, 0.0])  # rad

# Height of the shoulder (DH frame 0) above the mounting surface: robotics-toolbox-python
# Puma560 sets ``base = SE3(0, 0, 26.45*inch)  # pedestal`` (= 0.67183 m); its earlier
# version put ``base = 0.672  # from mounting surface to shoulder axis`` into d1.  The two
# agree to 0.17 mm; the inch figure is used.
BASE_HEIGHT = 26.45 * INCH  # m

#: Pose of DH frame 0 in the base frame B (``puma_base``): a pure translation up.
X_BD0 = _frozen([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, BASE_HEIGHT], [0, 0, 0, 1]])

# Wrist centre to the tool-mounting face along z6: d6 = 56.25 mm in C96 Table 2.1 (attributed
# there to Lee), quoted second hand; RTB uses d6 = 0, so E (DH frame 6) is the wrist centre and
# this offset is only used for the flange visual.  Mount tools/cameras at X_EC beyond it.
FLANGE_SURFACE_OFFSET = 0.05625  # m

# Joint position limits, deg: RTB mdl_puma560.m (and robotics-toolbox-python up to its
# ARTE-based revision), "joint angle limits from Wang & Chen (WC91)", in RTB's zero convention.
# Sources disagree: robotics-toolbox-python's current Puma560 uses ARTE's
# [±160, ±110, ±135, ±266, ±100, ±266] (with which Corke's qn is out of range), and C96
# Table 2.1 lists yet another set.  WC91 is kept: it matches the Unimation ranges
# (320, 270, 270, 280, 200, 532 deg) and contains all of RTB's named poses (qn after wrapping).
QLIM_DEG = _frozen([[-160, 160], [-45, 225], [-225, 45], [-110, 170], [-100, 100], [-266, 266]])
QLIM = _frozen(np.deg2rad(QLIM_DEG))  # (6, 2) rad, [lower, upper]
Q_LOWER = _frozen(QLIM[:, 0])
Q_UPPER = _frozen(QLIM[:, 1])

# --------------------------------------------------------------------------- drives

# Gear ratios G (motor turns per joint turn), RTB (from CAH94).  The sign encodes the motor's
# direction relative to the joint; only G^2 enters the dynamics, so the URDF stores |G|.
GEAR_RATIO = _frozen([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])

# Motor rotor (armature) inertia Jm, kg m^2 at the motor, RTB (CAH94).  AKB86 reports
# different rotor values (RTB mdl_puma560akb: 291e-6, 409e-6, 299e-6, 35e-6, 35e-6, 35e-6).
ROTOR_INERTIA = _frozen([200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6])

# Viscous friction B, N m s/rad at the motor, RTB (CAH94).
MOTOR_VISCOUS_FRICTION = _frozen([1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6])

#: Reflected rotor inertia at the joint, G^2 Jm (kg m^2): what Drake adds to diag M(q).
REFLECTED_INERTIA = _frozen(GEAR_RATIO**2 * ROTOR_INERTIA)
#: Joint-side viscous damping G^2 B (N m s/rad): the URDF ``<dynamics damping>``.
JOINT_DAMPING = _frozen(GEAR_RATIO**2 * MOTOR_VISCOUS_FRICTION)

# Peak joint torques, N m: AKB86 Table 7 "Maximum Torque (N-m)", as quoted by several public
# Puma 560 codes (the primary table was not available to check here; treat as approximate).
TORQUE_LIMIT = _frozen([97.6, 186.4, 89.4, 24.2, 20.1, 21.3])

# Motor speed limits, rad/s at the motor: C96 Table 2.18 (measured back-EMF / voltage
# saturation), quoted second hand.  Divided by |G| they give the joint limits below, which C96
# Table 2.21 prints rounded as 1.92, 1.51, 2.40, 5.34, 5.09, 5.74 rad/s.  No Unimation joint
# speed specification was found; these are performance limits of the drives, not hard limits.
MOTOR_SPEED_LIMIT = _frozen([120.0, 163.0, 129.0, 406.0, 366.0, 440.0])
VELOCITY_LIMIT = _frozen(MOTOR_SPEED_LIMIT / np.abs(GEAR_RATIO))  # rad/s at the joint

# --------------------------------------------------------------------------- link inertia

# Link masses, kg: RTB = AKB86 ([0, 17.4, 4.8, 0.82, 0.34, 0.09]).  m1 = 0 in the table
# ("Armstrong found no value for it and it does not appear in the equation for tau1", RTB);
# Drake needs m > 0 for a body with inertia, see LINK1_MASS.
MASS_TABLE = _frozen([0.0, 17.4, 4.8, 0.82, 0.34, 0.09])
LINK1_MASS = 1e-3  # kg, engineering value; COM on the joint-1 axis, dynamically invisible
MASS = _frozen([LINK1_MASS, *MASS_TABLE[1:]])

# Centre of mass r_i of link i in DH frame i, m: RTB (AKB86 values moved to standard DH; the
# 8/95 fix of links 2 and 3 included).
COM_DH = _frozen([
    [0.0, 0.0, 0.0],
    [-0.3638, 0.006, 0.2275],
    [-0.0203, -0.0141, 0.070],
    [0.0, 0.019, 0.0],
    [0.0, 0.0, 0.0],
    [0.0, 0.0, 0.032],
])

# Principal inertias about the COM, along the axes of DH frame i, kg m^2 (products are 0):
# RTB ``I = [Ixx, Iyy, Izz, 0, 0, 0]`` (AKB86 with y and z swapped for links 3-5).
PRINCIPAL_INERTIA_TABLE = _frozen([
    [0.0, 0.35, 0.0],
    [0.13, 0.524, 0.539],
    [0.066, 0.086, 0.0125],
    [1.8e-3, 1.3e-3, 1.8e-3],
    [0.3e-3, 0.4e-3, 0.3e-3],
    [0.15e-3, 0.15e-3, 0.04e-3],
])
# The inertias used in the model (see the module docstring):
# * link 1: Iyy = 0.35 (about the joint-1 axis) as tabulated; Ixx = Izz = 0.2 so that the tensor
#   satisfies the triangle inequality; they never enter the dynamics.
# * link 3: (0.066, 0.086, 0.0125) is not physical (0.066 + 0.0125 < 0.086); Ixx and Iyy are
#   moved 0.004 towards each other (trace kept), giving (0.070, 0.082, 0.0125).
PRINCIPAL_INERTIA = _frozen([
    [0.2, 0.35, 0.2],
    [0.13, 0.524, 0.539],
    [0.070, 0.082, 0.0125],
    [1.8e-3, 1.3e-3, 1.8e-3],
    [0.3e-3, 0.4e-3, 0.3e-3],
    [0.15e-3, 0.15e-3, 0.04e-3],
])

# --------------------------------------------------------------------------- configurations

# RTB's named poses.  qr is RTB's vertical "READY" pose (arm straight up: elbow and wrist
# singular); qn is RTB's "nominal non-singular" table-top pose, written with q3 = +pi, which is
# outside WC91's joint-3 range [-225, 45] deg; Q_READY is the same pose with q3 = -pi.
Q_ZERO = _frozen([0, 0, 0, 0, 0, 0])  # RTB qz, 'L' shape
Q_UP = _frozen([0, math.pi / 2, -math.pi / 2, 0, 0, 0])  # RTB qr, singular
Q_STRETCH = _frozen([0, 0, -math.pi / 2, 0, 0, 0])  # RTB qs, singular (arm straight)
Q_NOMINAL_RTB = _frozen([0, math.pi / 4, math.pi, 0, math.pi / 4, 0])  # RTB qn, as written
#: Non-singular "ready" pose inside the joint limits (RTB qn with q3 wrapped to -pi).
Q_READY = _frozen([0, math.pi / 4, -math.pi, 0, math.pi / 4, 0])

NAMED_CONFIGURATIONS = {
    "qz": Q_ZERO,
    "qr": Q_UP,
    "qs": Q_STRETCH,
    "qn": Q_NOMINAL_RTB,
    "ready": Q_READY,
}

# --------------------------------------------------------------------------- DH (plain numpy)


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def dh_fixed_transform(i: int) -> np.ndarray:
    """``X_{L(i) D(i)} = Tz(d_i) Tx(a_i) Rx(alpha_i)`` (4x4) for link i = 1..6."""
    k = i - 1
    T = np.eye(4)
    T[:3, :3] = _rot_x(DH_ALPHA[k])
    T[:3, 3] = [DH_A[k], 0.0, DH_D[k]]
    return T


def dh_link_transform(i: int, q_i: float) -> np.ndarray:
    """Standard DH step ``X_{D(i-1) D(i)} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` (4x4)."""
    Rz = np.eye(4)
    Rz[:3, :3] = _rot_z(q_i)
    return Rz @ dh_fixed_transform(i)


def dh_frames(q, X_BD0=X_BD0) -> np.ndarray:
    """Poses ``X_BD(i)`` of DH frames i = 0..6 in the base frame B, shape (7, 4, 4)."""
    q = np.asarray(q, dtype=float).reshape(NUM_JOINTS)
    T = np.empty((NUM_JOINTS + 1, 4, 4))
    T[0] = np.asarray(X_BD0, dtype=float)
    for i in range(1, NUM_JOINTS + 1):
        T[i] = T[i - 1] @ dh_link_transform(i, q[i - 1])
    return T


def dh_forward_kinematics(q, X_BD0=X_BD0) -> np.ndarray:
    """Flange pose ``X_BE`` (4x4; E = DH frame 6) in the base frame B, by the DH table."""
    return dh_frames(q, X_BD0)[-1]


def dh_geometric_jacobian(q, X_BD0=X_BD0) -> np.ndarray:
    """Geometric Jacobian of the flange E, 6x6, rows ``[v; w]`` expressed in B.

    ``[v_BE_B; w_BE_B] = J(q) qdot`` with ``v`` the velocity of E's origin: column i is
    ``[z_{i-1} x (p_E - p_{i-1}); z_{i-1}]`` with z, p the axis and origin of DH frame i-1.
    """
    T = dh_frames(q, X_BD0)
    p_E = T[-1, :3, 3]
    J = np.empty((6, NUM_JOINTS))
    for i in range(NUM_JOINTS):
        z, p = T[i, :3, 2], T[i, :3, 3]
        J[:3, i] = np.cross(z, p_E - p)
        J[3:, i] = z
    return J


# --------------------------------------------------------------------------- URDF generation


def _num(x: float) -> str:
    """Shortest round-trip text of a float (``repr``), with -0 and tiny residues as 0."""
    x = float(x)
    if abs(x) < 1e-15:
        return "0"
    return repr(x)


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def _rpy_from_rotation(R: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw with ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[2, 1], R[2, 2]))
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def _rotation_z_to(u) -> np.ndarray:
    """A rotation taking +z to the unit vector ``u`` (Rodrigues)."""
    u = np.asarray(u, float) / np.linalg.norm(u)
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ u)
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return _rot_x(math.pi)
    k = np.cross(z, u)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


_COLOURS = {
    "pedestal": (0.25, 0.25, 0.27, 1.0),
    "arm": (0.90, 0.87, 0.78, 1.0),
    "wrist": (0.20, 0.20, 0.22, 1.0),
    "flange": (0.95, 0.55, 0.10, 1.0),
    "marker": (0.85, 0.10, 0.10, 1.0),
}


def _visual_xml(name: str, geometry: str, xyz, rpy, colour: str) -> str:
    rgba = _vec(_COLOURS[colour])
    return (
        f'    <visual name="{name}">\n'
        f'      <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>\n'
        f"      <geometry>{geometry}</geometry>\n"
        f'      <material name="{colour}"><color rgba="{rgba}"/></material>\n'
        f"    </visual>\n"
    )


def _segment(name: str, p0, p1, radius: float, colour: str) -> str:
    """A cylinder from point p0 to point p1 (link frame)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    length = float(np.linalg.norm(p1 - p0))
    rpy = _rpy_from_rotation(_rotation_z_to(p1 - p0))
    geometry = f'<cylinder radius="{_num(radius)}" length="{_num(round(length, 9))}"/>'
    return _visual_xml(name, geometry, np.round((p0 + p1) / 2, 12), rpy, colour)


def _box(name: str, centre, size, colour: str) -> str:
    return _visual_xml(name, f'<box size="{_vec(size)}"/>', centre, (0, 0, 0), colour)


def _sphere(name: str, centre, radius: float, colour: str) -> str:
    return _visual_xml(name, f'<sphere radius="{_num(radius)}"/>', centre, (0, 0, 0), colour)


def _link_visuals() -> dict[str, str]:
    """Simple visual geometry, in each URDF link frame L(i) (see the module docstring)."""
    a2, a3, d3, d4 = DH_A[1], DH_A[2], DH_D[2], DH_D[3]
    h = BASE_HEIGHT
    return {
        BASE_LINK: (
            _box("base_plate", (0, 0, 0.02), (0.40, 0.40, 0.04), "pedestal")
            + _segment("pedestal", (0, 0, 0.04), (0, 0, h - 0.24), 0.11, "pedestal")
        ),
        # Rotating trunk; joint-2 axis along -y of L1 through the origin.
        "puma_link1": (
            _segment("trunk", (0, 0, -0.24), (0, 0, 0), 0.10, "arm")
            + _segment("shoulder", (0, 0.02, 0), (0, 0.20, 0), 0.11, "arm")
        ),
        # Upper arm: joint-2 axis = z, elbow (joint-3 axis) at (a2, 0, 0).
        "puma_link2": (
            _segment("shoulder_hub", (0, 0, -0.02), (0, 0, 0.07), 0.09, "arm")
            + _box("upper_arm", (a2 / 2, 0, 0.025), (a2 + 0.10, 0.12, 0.09), "arm")
            + _segment("elbow_hub", (a2, 0, 0.0), (a2, 0, 0.07), 0.07, "arm")
        ),
        # Forearm: joint-3 axis = z; DH frame 3 at (a3, 0, d3) with z3 = +y.
        "puma_link3": (
            _segment("elbow", (0, 0, 0.07), (0, 0, d3 + 0.05), 0.065, "arm")
            + _segment("forearm", (a3, -0.08, d3), (a3, d4 - 0.07, d3), 0.05, "arm")
        ),
        # Wrist roll housing: z = forearm axis, wrist centre at (0, 0, d4), joint-5 axis = -y.
        "puma_link4": (
            _segment("wrist_roll", (0, 0, d4 - 0.08), (0, 0, d4 - 0.045), 0.045, "wrist")
            + _segment("wrist_yoke", (0, 0.05, d4), (0, -0.05, d4), 0.04, "wrist")
        ),
        # Wrist bend: origin at the wrist centre, joint-6 axis = +y.
        "puma_link5": _segment("wrist_bend", (0, 0, 0), (0, 0.045, 0), 0.035, "wrist"),
        # Tool flange: z = joint-6 axis; the mounting face is at FLANGE_SURFACE_OFFSET.
        "puma_link6": (
            _segment("flange", (0, 0, 0.045), (0, 0, FLANGE_SURFACE_OFFSET), 0.03, "flange")
            + _box("flange_x_marker", (0.025, 0, FLANGE_SURFACE_OFFSET - 0.004),
                   (0.02, 0.006, 0.008), "marker")
        ),
    }


def _inertial_xml(i: int) -> str:
    """``<inertial>`` of link i in L(i): origin = X_{L(i) D(i)} Trans(r_i), axes of DH frame i."""
    k = i - 1
    X_LD = dh_fixed_transform(i)
    p = X_LD[:3, :3] @ COM_DH[k] + X_LD[:3, 3]
    ixx, iyy, izz = PRINCIPAL_INERTIA[k]
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_vec(np.round(p, 12))}" rpy="{_num(DH_ALPHA[k])} 0 0"/>\n'
        f'      <mass value="{_num(MASS[k])}"/>\n'
        f'      <inertia ixx="{_num(ixx)}" iyy="{_num(iyy)}" izz="{_num(izz)}"'
        ' ixy="0" ixz="0" iyz="0"/>\n'
        "    </inertial>\n"
    )


def _origin_xml(X: np.ndarray) -> str:
    return f'<origin xyz="{_vec(np.round(X[:3, 3], 12))}" rpy="{_vec(_rpy_from_rotation(X[:3, :3]))}"/>'


def urdf_text() -> str:
    """The Puma 560 URDF, generated from this module's parameters (deterministic text)."""
    visuals = _link_visuals()
    out = [
        '<?xml version="1.0"?>\n',
        "<!-- Unimation Puma 560. GENERATED by `python -m drake_vs.puma560 models/puma560.urdf`\n",
        "     from drake_vs/puma560.py, which documents the source of every number and the\n",
        "     frame conventions (standard DH, Corke's Robotics Toolbox Puma560). Do not edit. -->\n",
        f'<robot name="{MODEL_NAME}" xmlns:drake="http://drake.mit.edu">\n',
        f'  <link name="{BASE_LINK}">\n{visuals[BASE_LINK]}  </link>\n',
    ]
    parent = BASE_LINK
    X_parent_joint = np.asarray(X_BD0, float)
    for i in range(1, NUM_JOINTS + 1):
        k = i - 1
        link, joint = LINK_NAMES[k], JOINT_NAMES[k]
        out.append(f'  <link name="{link}">\n{_inertial_xml(i)}{visuals[link]}  </link>\n')
        out.append(
            f'  <joint name="{joint}" type="revolute">\n'
            f'    <parent link="{parent}"/>\n'
            f'    <child link="{link}"/>\n'
            f"    {_origin_xml(X_parent_joint)}\n"
            '    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{_num(Q_LOWER[k])}" upper="{_num(Q_UPPER[k])}"'
            f' effort="{_num(TORQUE_LIMIT[k])}" velocity="{_num(VELOCITY_LIMIT[k])}"/>\n'
            f'    <dynamics damping="{_num(JOINT_DAMPING[k])}"/>\n'
            "  </joint>\n"
        )
        parent = link
        X_parent_joint = dh_fixed_transform(i)
    out.append(f'  <link name="{FLANGE_LINK}"/>\n')
    out.append(
        f'  <joint name="puma_flange_weld" type="fixed">\n'
        f'    <parent link="{LINK_NAMES[-1]}"/>\n'
        f'    <child link="{FLANGE_LINK}"/>\n'
        f"    {_origin_xml(X_parent_joint)}\n"
        "  </joint>\n"
    )
    for k in range(NUM_JOINTS):
        out.append(
            f'  <transmission name="puma_transmission{k + 1}">\n'
            "    <type>transmission_interface/SimpleTransmission</type>\n"
            f'    <joint name="{JOINT_NAMES[k]}">\n'
            "      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>\n"
            "    </joint>\n"
            f'    <actuator name="{ACTUATOR_NAMES[k]}">\n'
            f'      <drake:rotor_inertia value="{_num(ROTOR_INERTIA[k])}"/>\n'
            f'      <drake:gear_ratio value="{_num(abs(GEAR_RATIO[k]))}"/>\n'
            "    </actuator>\n"
            "  </transmission>\n"
        )
    out.append("</robot>\n")
    return "".join(out)


def write_urdf(path=URDF_PATH) -> Path:
    """Write :func:`urdf_text` to ``path`` (default: the committed ``models/puma560.urdf``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(urdf_text())
    return path


# --------------------------------------------------------------------------- Drake loading


def add_puma560(plant, X_WB: RigidTransform | None = None, *, urdf_path=None,
                default_q=Q_READY):
    """Parse the Puma 560 into ``plant`` (before ``Finalize``), weld its base, return its model.

    ``X_WB`` is the pose of ``puma_base`` (the mounting surface) in the world (identity by
    default).  The model is read from ``urdf_path`` (default :data:`URDF_PATH`; if that file is
    absent, e.g. in a non-editable install, from :func:`urdf_text`), with strict parsing, so a
    parser warning is an error; a second arm in the same plant is renamed automatically.
    ``default_q`` (or ``None``) sets the joints' default angles.  Works with or without a
    registered ``SceneGraph`` (visuals only in the former case).
    """
    parser = Parser(plant)
    parser.SetStrictParsing()
    parser.SetAutoRenaming(True)
    path = Path(urdf_path) if urdf_path is not None else URDF_PATH
    if urdf_path is None and not path.exists():
        (model,) = parser.AddModelsFromString(urdf_text(), "urdf")
    else:
        (model,) = parser.AddModels(str(path))
    X_WB = RigidTransform() if X_WB is None else X_WB
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_LINK, model), X_WB)
    if default_q is not None:
        q = np.asarray(default_q, float).reshape(NUM_JOINTS)
        for name, q_i in zip(JOINT_NAMES, q):
            plant.GetJointByName(name, model).set_default_angle(float(q_i))
    return model


def flange_frame(plant, model_instance):
    """The flange frame E (``puma_flange``) of the given Puma model instance."""
    return plant.GetFrameByName(FLANGE_LINK, model_instance)


def joint_actuators(plant, model_instance) -> list:
    """The six ``JointActuator`` objects, joint 1 first."""
    return [plant.GetJointActuatorByName(n, model_instance) for n in ACTUATOR_NAMES]


def calc_dh_frame_pose(plant, context, i: int, model_instance) -> RigidTransform:
    """Pose ``X_WD(i)`` of DH frame i (0..6) in the world, from the plant's state.

    DH frame 0 is ``X_WB X_BD0``; DH frame i >= 1 is ``X_WL(i) X_{L(i) D(i)}`` with ``L(i)`` the
    body frame of ``puma_link{i}`` (DH frame 6 is also the flange frame E).
    """
    if not 0 <= i <= NUM_JOINTS:
        raise ValueError(f"DH frame index must be 0..6, got {i}")
    if i == 0:
        body, X_BD = plant.GetBodyByName(BASE_LINK, model_instance), np.asarray(X_BD0, float)
    else:
        body, X_BD = plant.GetBodyByName(LINK_NAMES[i - 1], model_instance), dh_fixed_transform(i)
    return plant.EvalBodyPoseInWorld(context, body) @ RigidTransform(X_BD)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) > 1 or (argv and argv[0] in ("-h", "--help")):
        print("usage: python -m drake_vs.puma560 [OUTPUT.urdf]   (default: models/puma560.urdf)")
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    path = write_urdf(argv[0] if argv else URDF_PATH)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
