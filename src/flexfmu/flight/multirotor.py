"""Geometry and parameters of an N-rotor multirotor in 3D (thesis 1.3, 3.4.1, 7.3.3).

Conventions (``docs/multirotor-3d.md``):

* World frame W: x, y horizontal, z up, gravity (0, 0, -g). Body frame B: FLU
  (x forward, y left, z up); the untilted thrust is +z_B.
* Attitude: unit quaternion q = (qw, qx, qy, qz), Hamilton, scalar first,
  rotating body vectors into the world, v_W = R(q) v_B. Angular velocity in body axes.
* Arm i = 1..N at azimuth psi_i = psi_0 + (i-1) 2 pi / N from +x_B, counter-clockwise
  seen from above (psi_0 = 0; a quadrotor in X has psi_0 = pi/4). Hub at
  r_i = L e_r,i + h_r z_B with e_r,i = (cos psi_i, sin psi_i, 0),
  e_t,i = (-sin psi_i, cos psi_i, 0).
* Tilt: n_i = R(e_r,i, alpha_i) z_B (right-handed rotation about the arm),
  alpha_i = (-1)^(i+1) alpha, i.e. n_i = cos(alpha_i) z_B - sin(alpha_i) e_t,i: the
  tangential push of rotor i is f_i sin(alpha_i) toward -e_t,i.
* Spin: s_i = (-1)^(i+1) (+1: counter-clockwise seen from above); the reaction drag
  torque on the body is tau_i = -s_i kappa f_i n_i.

The body wrench (force and moment about the centre of mass, body axes) of the thrusts
f = (f_1..f_N) is W = A f with the 6 x N allocation matrix (the 3D form of thesis
Eqs. 3.34-3.35, with the drag torque the planar model neglects)

    A[:, i] = ( n_i ; r_i x n_i - s_i kappa n_i ).

Fiberthex-like defaults (:data:`FIBERTHEX`), each with its source:

* total mass 2.5 kg and span 1.12 m with propellers: thesis 1.3;
* 13 inch propeller (D = 0.3302 m) on an M3638 motor, 120 g with propeller: thesis 5.4;
  so the centre-to-motor distance is L = (1.12 - D) / 2 = 0.3949 m (opposite arms of a
  hexarotor are collinear: span = 2 L + D);
* arm from motor to its body attachment 308 mm (thesis 4.1.1), so the body's arm
  attachments sit at r_b = L - 0.308 = 0.0869 m;
* arm mass lumped at the motor m_a = 0.13 kg, its inertia about the motor point
  J_a = 0.00026 kg m2 and the hinge-to-motor distance l_a = 0.1542 m (Table 6.1, the
  planar flexible model; the arm section is sensor design 2, ``sensing/beam.py``);
* body (everything but the arms) m_b = 2.5 - 6 * 0.13 = 1.72 kg, taken as a uniform
  solid cylinder of radius r_b and height h_b = 0.10 m (assumed: the thesis gives no
  body inertia);
* tilt alpha = 20 deg: assumed. The thesis gives no tilt angle; 20 deg is the order of
  the Tilt-Hex of the thesis' reference 15 (a design value, not a measurement);
* lift coefficient c_f = 12.5e-4 N s2/rad2: Table 6.1 (the planar models' value, so
  the Rotors FMUs share one law);
* drag-to-thrust ratio kappa = 0.02 m: assumed, the order of C_P D / (2 pi C_T) for a
  13 inch propeller (C_T ~ 0.1, C_P ~ 0.04); the thesis neglects drag torque (3.4.1);
* thrust range 0 N (the planar controller's u_min = 0) to 14 N (near the maximum of the
  motor with this propeller, thesis 4.1.1). With the bench motor's idle thrust 0.33 N
  (16 Hz, thesis 5.3) as the lower limit the lateral-force cylinder at hover shrinks from
  4.46 N to 4.12 N, less than the 4.26 N a 10 deg tilted hover (7.3.3's case) needs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from flexfmu import _checks, thesis
from flexfmu.errors import FlexError
from flexfmu.flight.params import FlexibleParams, G
from flexfmu.flight.rotors import C_F

#: 13 inch propeller diameter (thesis 5.4) [m]
PROP_DIAMETER = 13 * 0.0254
#: span with propellers (thesis 1.3) [m]
SPAN = 1.12
#: motor centre to the arm's body attachment (thesis 4.1.1) [m]
ARM_LENGTH = 0.308
#: centre-to-motor distance of the Fiberthex-like hexarotor [m]
L_FIBERTHEX = (SPAN - PROP_DIAMETER) / 2.0
#: arm mass lumped at the motor, its inertia about the motor point, hinge to motor (Table 6.1)
M_ARM, J_ARM, L_HINGE_MOTOR = thesis.M_ARM, FlexibleParams().J_a, thesis.LEVER_TABLE61
#: total mass (thesis 1.3) [kg]
M_FIBERTHEX = 2.5
#: body mass: total minus six arms [kg]
M_BODY = M_FIBERTHEX - 6 * M_ARM
#: body taken as a solid cylinder: radius (arm attachments) and height (assumed) [m]
R_BODY, H_BODY = L_FIBERTHEX - ARM_LENGTH, 0.10
#: thrust range of one rotor: none (the planar u_min = 0) and maximum (4.1.1) [N]
F_MIN, F_MAX = 0.0, 14.0
#: idle thrust of the bench motor (thesis 5.3: 0.33 N at 16 Hz) [N], an optional f_min
F_IDLE = 0.33


def _finite(name, v, positive=False, nonneg=False):
    if not (isinstance(v, (int, float)) and math.isfinite(v)):
        raise FlexError(f"multirotor parameter {name} = {v!r} must be a finite number")
    if positive and not v > 0:
        raise FlexError(f"multirotor parameter {name} = {v!r} must be > 0")
    if nonneg and not v >= 0:
        raise FlexError(f"multirotor parameter {name} = {v!r} must be >= 0")


@dataclass(frozen=True)
class MultirotorParams:
    """A rigid N-rotor multirotor (module docstring for the conventions and sources)."""

    n: int = 6                       # number of rotors [-] (fixed by the FMU wrapper, not a port)
    L: float = _checks.param(L_FIBERTHEX, "m", "centre of mass to rotor hub, in the body xy plane",
                             positive=True)
    alpha: float = _checks.param(math.radians(20), "rad",
                                 "rotor tilt about the arm, alternating sign (arm 1 +alpha)")
    psi0: float = _checks.param(0.0, "rad", "azimuth of arm 1 from body x, counter-clockwise from above")
    # (psi0 = pi/4: a quadrotor in X)
    h_r: float = _checks.param(0.0, "m", "rotor hub height above the centre of mass along body z")
    m: float = _checks.param(M_FIBERTHEX, "kg", "total mass")          # > n m_a (checked below)
    # Jxx, Jyy, Jzz = 0, 0, 0: the lumped Fiberthex-like estimate (lumped_inertia)
    Jxx: float = _checks.param(0.0, "kg.m2", "inertia about body x through the centre of mass", nonneg=True)
    Jyy: float = _checks.param(0.0, "kg.m2", "inertia about body y through the centre of mass", nonneg=True)
    Jzz: float = _checks.param(0.0, "kg.m2", "inertia about body z through the centre of mass", nonneg=True)
    c_f: float = _checks.param(C_F, "N.s2/rad2", "lift coefficient f = c_f |w| w (Eq. 3.26)", positive=True)
    kappa: float = _checks.param(0.02, "m", "drag-torque-to-thrust ratio of a rotor", nonneg=True)
    g: float = _checks.param(G, "m/s2", "gravitational acceleration", positive=True)
    m_a: float = _checks.param(M_ARM, "kg", "arm mass lumped at the motor (hinge moments)", nonneg=True)
    J_a: float = _checks.param(J_ARM, "kg.m2", "arm inertia about the motor point (hinge moments)", nonneg=True)
    l_a: float = _checks.param(L_HINGE_MOTOR, "m", "hinge section to motor (hinge moments)", nonneg=True)
    f_min: float = _checks.param(F_MIN, "N", "lowest thrust of a rotor", nonneg=True)
    f_max: float = _checks.param(F_MAX, "N", "highest thrust of a rotor")       # > f_min (checked below)

    def __post_init__(self):
        if not (isinstance(self.n, int) and self.n >= 2):
            raise FlexError(f"multirotor parameter n = {self.n!r} must be an integer >= 2")
        _checks.check_params(self)
        if not self.f_max > self.f_min:
            raise FlexError(f"multirotor parameter f_max = {self.f_max} must exceed f_min = {self.f_min}")
        if self.n * self.m_a >= self.m:
            raise FlexError(f"multirotor parameter m = {self.m} kg must exceed the arms' "
                            f"n m_a = {self.n * self.m_a} kg")
        if (self.Jxx, self.Jyy, self.Jzz) == (0.0, 0.0, 0.0):
            J = lumped_inertia(self)
            object.__setattr__(self, "Jxx", float(J[0, 0]))
            object.__setattr__(self, "Jyy", float(J[1, 1]))
            object.__setattr__(self, "Jzz", float(J[2, 2]))
        for k in ("Jxx", "Jyy", "Jzz"):
            _finite(k, getattr(self, k), positive=True)

    @property
    def J(self) -> np.ndarray:
        """Inertia matrix in body axes about the centre of mass [kg m2] (principal axes)."""
        return np.diag([self.Jxx, self.Jyy, self.Jzz])

    @property
    def m_body(self) -> float:
        """Mass of everything but the arms [kg]."""
        return self.m - self.n * self.m_a

    def with_(self, **kw) -> "MultirotorParams":
        return replace(self, **kw)


def lumped_inertia(p: MultirotorParams, r_body: float = R_BODY, h_body: float = H_BODY) -> np.ndarray:
    """Inertia [kg m2] of a solid cylinder body (mass m - n m_a, radius ``r_body``, height
    ``h_body``) plus each arm's mass m_a at its hub with J_a about every axis (module
    docstring). The principal axes are the body axes for N >= 3 evenly spaced arms."""
    mb = p.m - p.n * p.m_a
    J = np.diag([mb * (3 * r_body**2 + h_body**2) / 12.0] * 2 + [mb * r_body**2 / 2.0])
    for r in rotor_positions(p):
        J += p.m_a * (np.dot(r, r) * np.eye(3) - np.outer(r, r)) + p.J_a * np.eye(3)
    return J


def azimuths(p: MultirotorParams) -> np.ndarray:
    """psi_i [rad] of arms 1..N."""
    return p.psi0 + np.arange(p.n) * 2 * math.pi / p.n


def signs(n: int) -> np.ndarray:
    """(-1)^(i+1) for i = 1..n: +1, -1, +1, ..."""
    return np.where(np.arange(n) % 2 == 0, 1.0, -1.0)


def tilts(p: MultirotorParams) -> np.ndarray:
    """alpha_i = (-1)^(i+1) alpha [rad]."""
    return signs(p.n) * p.alpha


def spins(p: MultirotorParams) -> np.ndarray:
    """s_i = (-1)^(i+1): +1 counter-clockwise seen from above."""
    return signs(p.n)


def radial_units(p: MultirotorParams) -> np.ndarray:
    """e_r,i (rows, body axes)."""
    a = azimuths(p)
    return np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])


def tangential_units(p: MultirotorParams) -> np.ndarray:
    """e_t,i (rows, body axes)."""
    a = azimuths(p)
    return np.column_stack([-np.sin(a), np.cos(a), np.zeros_like(a)])


def rotor_positions(p: MultirotorParams) -> np.ndarray:
    """r_i = L e_r,i + h_r z_B (rows, body axes) [m]."""
    r = p.L * radial_units(p)
    r[:, 2] = p.h_r
    return r


def rotor_axes(p: MultirotorParams) -> np.ndarray:
    """n_i = R(e_r,i, alpha_i) z_B = cos(alpha_i) z_B - sin(alpha_i) e_t,i (rows, unit)."""
    a = tilts(p)
    n = -np.sin(a)[:, None] * tangential_units(p)
    n[:, 2] += np.cos(a)
    return n


def allocation_matrix(p: MultirotorParams) -> np.ndarray:
    """6 x N matrix A: body force and moment about the centre of mass = A f (module docstring)."""
    r, n, s = rotor_positions(p), rotor_axes(p), spins(p)
    moment = np.cross(r, n) - (s * p.kappa)[:, None] * n
    return np.vstack([n.T, moment.T])


def hover_thrusts(p: MultirotorParams) -> np.ndarray:
    """Thrusts [N] that hold the craft level at rest: the least-norm solution of
    A f = (0, 0, m g, 0, 0, 0)."""
    w = np.array([0.0, 0.0, p.m * p.g, 0.0, 0.0, 0.0])
    return np.linalg.pinv(allocation_matrix(p)) @ w


# -- rotations (Hamilton, scalar first, body -> world) ---------------------------------------

def quat_to_rot(q) -> np.ndarray:
    """R(q) with v_W = R v_B, for a unit quaternion q = (qw, qx, qy, qz)."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rot_to_quat(R) -> np.ndarray:
    """Unit quaternion (qw >= 0) of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    i = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if i == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif i == 1:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif i == 2:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def euler_to_quat(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """q of the ZYX Euler angles: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def quat_to_euler(q) -> tuple:
    """(roll, pitch, yaw) [rad], ZYX, of a unit quaternion (for display and references)."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - x * z))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def rotation_angle(R_a, R_b) -> float:
    """Angle [rad] of the rotation R_a^T R_b (the attitude error between two attitudes)."""
    c = (np.trace(np.asarray(R_a).T @ np.asarray(R_b)) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


def fiberthex(**kw) -> MultirotorParams:
    """The Fiberthex-like hexarotor (module docstring), with overrides."""
    return MultirotorParams(**kw)


def quadrotor_x(**kw) -> MultirotorParams:
    """A quadrotor in X built of the same body and arms: four untilted rotors at
    psi = 45, 135, 225, 315 deg, mass M_BODY + 4 m_a (overrides in ``kw``)."""
    d = dict(n=4, alpha=0.0, psi0=math.pi / 4, m=M_BODY + 4 * M_ARM)
    d.update(kw)
    return MultirotorParams(**d)


#: the Fiberthex-like hexarotor and the quadrotor in X of the same parts
FIBERTHEX = fiberthex()
QUADROTOR = quadrotor_x()
