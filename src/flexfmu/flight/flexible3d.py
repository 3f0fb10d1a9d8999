"""Flexible 3D multirotor: a free body with N arms whose elastic sections bend in flap and
lead-lag (thesis 3.4.2 taken to 3D, recommendation 7.3.3).

The equations of motion come from the Lagrangian in body-axis velocities (Boltzmann-Hamel
form), derived for one arm with sympy in :mod:`flexfmu.flight.derive3d` and committed as
:mod:`flexfmu.flight._flexible3d_eom`; this module rotates each arm's share into body
axes, adds the body's own terms and solves the (6 + 2N) system

    [ A    B_1 ... B_N ] [ u' ]   [ h_b ]
    [ B_i^T  C_i       ] [ theta_i'' ] = [ h_i ]

by its block-arrow structure: theta_i'' = C_i^-1 (h_i - B_i^T u'), and the 6x6 Schur
complement (A - sum B_i C_i^-1 B_i^T) u' = h_b - sum B_i C_i^-1 h_i.

Conventions (docs/multirotor-3d.md): world W z up, body B FLU, quaternion (qw, qx, qy, qz)
Hamilton scalar-first rotating body vectors into the world, angular velocity in body axes;
arm i at azimuth psi_i = psi0 + (i-1) 2 pi / N, tilt alpha_i = (-1)^(i+1) alpha about the
arm, spin s_i = (-1)^(i+1), drag torque -s_i kappa f_i n_i.

State vector: (x, y, z, qw, qx, qy, qz, beta_1..N, gamma_1..N, v_B (3), w_B (3),
beta'_1..N, gamma'_1..N); ``v_B`` is the body centre's velocity in body axes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np
from scipy.linalg.lapack import dgesv as _gesv
from scipy.optimize import least_squares

from flexfmu import _checks
from flexfmu.errors import FlexError, SimulationError
from flexfmu.flight import _flexible3d_eom as eom
from flexfmu.flight import multirotor as mr
from flexfmu.flight.integrate import substeps_per_step
from flexfmu.flight.params import C_CONSISTENT, C_THESIS, K_MEASURED
from flexfmu.sensing import beam
from flexfmu.sensing.beam import SensorDesign


def lag_stiffness(K_flap: float, section: SensorDesign | None = None) -> float:
    """Lead-lag stiffness [N m/rad] of an arm section from its flap stiffness. Both follow
    Eq. 3.20, K = lever / slope with the slope proportional to 1 / (E I), so
    K_lag / K_flap = I_lag / I_flap, the second moments (Eq. 3.3) of the section (width b
    across the arm, height d in the plane of thrust) about its two principal axes:
    second_moment(d, b) / second_moment(b, d) = (b / d)^2. The thesis' design 2
    (``sensing/beam.py``) is square (b = d = 13 mm): K_lag = K_flap."""
    s = beam.design("design2") if section is None else section
    return float(K_flap * beam.second_moment(s.d, s.b) / beam.second_moment(s.b, s.d))


def _body_inertia(mp: mr.MultirotorParams) -> tuple:
    """The body's own inertia (the craft's, :attr:`MultirotorParams.J`, minus each arm's
    motor mass at its hub and J_a) [kg m2], diagonal."""
    J = mp.J.copy()
    for r in mr.rotor_positions(mp):
        J -= mp.m_a * (np.dot(r, r) * np.eye(3) - np.outer(r, r)) + mp.J_a * np.eye(3)
    return tuple(float(v) for v in np.diag(J))


_FX = mr.FIBERTHEX


@dataclass(frozen=True)
class Flexible3DParams:
    """Flexible N-arm multirotor (all arms alike). Defaults: the Fiberthex-like hexarotor of
    :mod:`flexfmu.flight.multirotor` (its sources there) with the thesis' arm (Table 6.1:
    motor-and-arm mass at the motor, lever l_a, measured stiffness 83.9 N m/rad and damping
    0.606 N m s/rad in both directions; square design-2 section so K_l = K_f). As K grows
    it becomes that rigid craft (:func:`from_multirotor` builds one from any rigid set)."""

    N: int = _FX.n                        # number of arms [-]
    m_b: float = _FX.m_body               # body mass (total minus the arms') [kg]
    J_b: tuple = _body_inertia(_FX)       # body inertia about its centre, body axes [kg m2]
    m_a: float = _FX.m_a                  # arm mass lumped at the motor [kg]
    J_a: float = _FX.J_a                  # arm inertia about the motor point (isotropic) [kg m2]
    l_h: float = _FX.L - _FX.l_a          # body centre to hinge [m]
    l_a: float = _FX.l_a                  # hinge to motor [m]
    K_f: float = K_MEASURED               # flap stiffness [N m/rad]
    K_l: float = lag_stiffness(K_MEASURED)  # lead-lag stiffness [N m/rad]
    c_f: float = C_THESIS                 # flap damping [N m s/rad]
    c_l: float = C_THESIS                 # lead-lag damping [N m s/rad]
    alpha: float = _FX.alpha              # rotor tilt about the arm, alternating [rad]
    kappa: float = _FX.kappa              # drag-to-thrust ratio [m]
    psi0: float = _FX.psi0                # azimuth of arm 1 from +x_B [rad]
    g: float = _FX.g                      # gravity [m/s2]
    spins: tuple | None = field(default=None)   # s_i (+1 ccw seen from above); None: (-1)^(i+1)
    def __post_init__(self):
        if not (isinstance(self.N, int) and self.N >= 2):
            raise FlexError(f"parameter N = {self.N!r} must be an integer >= 2")
        for n in ("m_b", "m_a", "l_h", "l_a", "K_f", "K_l", "g"):
            v = getattr(self, n)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise FlexError(f"parameter {n} = {v!r} must be a positive finite number")
        for n in ("J_a", "c_f", "c_l", "kappa"):
            v = getattr(self, n)
            if not (math.isfinite(v) and v >= 0):
                raise FlexError(f"parameter {n} = {v!r} must be a non-negative finite number")
        if len(self.J_b) != 3 or not all(math.isfinite(j) and j > 0 for j in self.J_b):
            raise FlexError(f"parameter J_b = {self.J_b!r} must be three positive inertias")
        if self.spins is not None and len(self.spins) != self.N:
            raise FlexError(f"parameter spins has {len(self.spins)} entries for N = {self.N} arms")

    @property
    def psi(self) -> np.ndarray:
        return self.psi0 + 2 * np.pi * np.arange(self.N) / self.N

    @property
    def alphas(self) -> np.ndarray:
        return self.alpha * (-1.0) ** np.arange(self.N)

    @property
    def spin(self) -> np.ndarray:
        return np.asarray(self.spins, float) if self.spins is not None else (-1.0) ** np.arange(self.N)

    @property
    def total_mass(self) -> float:
        return self.m_b + self.N * self.m_a

    def with_(self, **kw) -> "Flexible3DParams":
        return replace(self, **kw)

    @property
    def L(self) -> float:
        """Centre-to-motor distance of the undeformed arm [m]."""
        return self.l_h + self.l_a


@dataclass(frozen=True)
class Hinges3D:
    """The hinge parameters of the flexible 3D airframe FMUs (all arms alike; the rest of
    :class:`Flexible3DParams` comes from the craft, :func:`from_multirotor`)."""

    K_flap: float = _checks.param(K_MEASURED, "N.m/rad", "flap hinge stiffness (thesis 5.2.2: 83.9 measured)",
                                  positive=True)
    K_lag: float = _checks.param(lag_stiffness(K_MEASURED), "N.m/rad", "lead-lag hinge stiffness (design 2 "
                                 "is square: = K_flap; a b x d section: K_flap (b/d)^2)", positive=True)
    c_flap: float = _checks.param(C_THESIS, "N.m.s/rad", f"flap hinge damping (thesis {C_THESIS}; consistent "
                                  f"with 21.3 Hz and decrement 0.1094: {C_CONSISTENT:.4f})", nonneg=True)
    c_lag: float = _checks.param(C_THESIS, "N.m.s/rad", "lead-lag hinge damping", nonneg=True)
    start_at_hover: bool = _checks.param(True, "1", "start the hinges at the static deflection of the hover "
                                         "at the initial attitude (else undeformed)")

    def __post_init__(self):
        _checks.check_params(self)


def from_multirotor(mp: mr.MultirotorParams = mr.FIBERTHEX, K_f: float = K_MEASURED,
                    K_l: float | None = None, c_f: float = C_THESIS, c_l: float | None = None
                    ) -> Flexible3DParams:
    """The flexible craft whose rigid limit (K -> inf) is the rigid set ``mp``: same
    geometry, tilt, spins, drag ratio, mass and inertia, with each arm's hinge l_a before
    its hub. ``K_l`` None: :func:`lag_stiffness` of design 2; ``c_l`` None: ``c_f``."""
    if mp.h_r != 0.0:
        raise FlexError(f"flexible airframe: rotor height h_r = {mp.h_r} m is not modelled "
                        f"(hinges and motors lie in the body xy plane); use h_r = 0")
    if not mp.L > mp.l_a:
        raise FlexError(f"flexible airframe: the hinge-to-motor distance l_a = {mp.l_a} m must be "
                        f"shorter than the arm L = {mp.L} m")
    return Flexible3DParams(
        N=mp.n, m_b=mp.m_body, J_b=_body_inertia(mp), m_a=mp.m_a, J_a=mp.J_a, l_h=mp.L - mp.l_a,
        l_a=mp.l_a, K_f=K_f, K_l=lag_stiffness(K_f) if K_l is None else K_l, c_f=c_f,
        c_l=c_f if c_l is None else c_l, alpha=mp.alpha, kappa=mp.kappa, psi0=mp.psi0, g=mp.g,
        spins=tuple(float(v) for v in mr.spins(mp)))


# ------------------------------------------------------------------ kinematics

def rotation(q) -> np.ndarray:
    """R(q), body to world, of a unit quaternion (qw, qx, qy, qz) (Hamilton, scalar first)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quat_rate(q, w_b):
    """q' = q (x) (0, w_B) / 2."""
    qw, qx, qy, qz = q
    wx, wy, wz = w_b
    return 0.5 * np.array([-qx * wx - qy * wy - qz * wz, qw * wx + qy * wz - qz * wy,
                           qw * wy - qx * wz + qz * wx, qw * wz + qx * wy - qy * wx])


def euler_zyx(q):
    """(roll, pitch, yaw) [rad], ZYX, of a unit quaternion (display only)."""
    qw, qx, qy, qz = q
    roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (qw * qy - qz * qx))))
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def quat_from_euler(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


@lru_cache(maxsize=32)
def _frames(p: Flexible3DParams):
    """Per arm: P_i = Rz(psi_i) (local to body) as an (N, 3, 3) array, and the arm
    parameter tuples of the generated functions."""
    c, s = np.cos(p.psi), np.sin(p.psi)
    P = np.zeros((p.N, 3, 3))
    P[:, 0, 0], P[:, 0, 1], P[:, 1, 0], P[:, 1, 1], P[:, 2, 2] = c, -s, s, c, 1.0
    P.flags.writeable = False
    par = [(p.m_a, p.J_a, p.l_h, p.l_a, p.K_f, p.K_l, p.c_f, p.c_l, float(a), float(sg), p.kappa)
           for a, sg in zip(p.alphas, p.spin)]
    return P, par


_IU = np.triu_indices(8)


def _arm_mass(b, g, p):
    m = np.empty((8, 8))
    m[_IU] = eom.arm_mass(b, g, p.m_a, p.J_a, p.l_h, p.l_a)
    m.T[_IU] = m[_IU]
    return m


#: positions of the diagonal in a row-major 6x6 upper triangle
_DIAG = (0, 6, 11, 15, 18, 20)
_UPPER6 = [(i, j) for i in range(6) for j in range(i, 6)]
_FULL6 = [[(min(i, j), max(i, j)) for j in range(6)] for i in range(6)]
_FULL6 = [[_UPPER6.index(ij) for ij in row] for row in _FULL6]


def accelerations(state, f, p: Flexible3DParams, ext=None):
    """(v_B', w_B', beta'', gamma'') [m/s2, rad/s2, rad/s2 (N each)] at ``state`` with the
    thrusts ``f`` (N,) [N]; ``ext`` = (fx, fy, fz, mx, my, mz): a force on the body centre and
    a moment on the body, both in world axes [N, N m] (as :mod:`flexfmu.flight.rigid3d`;
    None: none). Plain floats: each arm's share of the Schur complement comes condensed
    from the generated ``arm_condensed`` (module docstring), one 6x6 LAPACK solve."""
    N = p.N
    if not isinstance(state, list):
        state = [float(v) for v in state]
    f = [float(v) for v in f]
    qw, qx, qy, qz = state[3], state[4], state[5], state[6]
    R = _rot(qw, qx, qy, qz)
    o = 7 + 2 * N
    vx, vy, vz, wx, wy, wz = (float(state[o + k]) for k in range(6))
    g = p.g
    Gx, Gy, Gz = -g * R[2][0], -g * R[2][1], -g * R[2][2]
    arms = _arms(p)
    outs = np.array([eom.arm_condensed(vx, vy, vz, wx, wy, wz, state[7 + i], state[7 + N + i],
                                       state[o + 6 + i], state[o + 6 + N + i], Gx, Gy, Gz, f[i],
                                       cps, sps, *par)
                     for i, (cps, sps, par) in enumerate(arms)])
    tot = outs.sum(axis=0)
    A = tot[_FULL6_IDX] + _body_mass(p)
    mb = p.m_b
    Jx, Jy, Jz = p.J_b
    r = tot[21:27]
    r[0] += mb * (Gx - (wy * vz - wz * vy))
    r[1] += mb * (Gy - (wz * vx - wx * vz))
    r[2] += mb * (Gz - (wx * vy - wy * vx))
    r[3] -= wy * Jz * wz - wz * Jy * wy
    r[4] -= wz * Jx * wx - wx * Jz * wz
    r[5] -= wx * Jy * wy - wy * Jx * wx
    if ext is not None:
        fx, fy, fz, mx, my, mz = ext
        for k in range(3):
            r[k] += R[0][k] * fx + R[1][k] * fy + R[2][k] * fz
            r[3 + k] += R[0][k] * mx + R[1][k] * my + R[2][k] * mz
    _, _, ud, info = _gesv(A, r)
    if info != 0:
        raise SimulationError(f"flexible 3D airframe: singular mass matrix (LAPACK info {info}) "
                              f"at hinge angles {list(state[7:7 + 2 * N])}")
    bdd = outs[:, 27] - outs[:, 29:35] @ ud       # theta_k'' = h_k / c_k - (b_k / c_k) . u'
    gdd = outs[:, 28] - outs[:, 35:41] @ ud
    return ud.tolist(), bdd.tolist(), gdd.tolist()


_FULL6_IDX = np.array(_FULL6)


@lru_cache(maxsize=32)
def _body_mass(p: Flexible3DParams) -> np.ndarray:
    """The central body's own 6x6 mass matrix (m_b, J_b) in body axes."""
    M = np.diag([p.m_b] * 3 + list(p.J_b))
    M.flags.writeable = False
    return M


def _rot(qw, qx, qy, qz):
    return ((1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)),
            (2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)),
            (2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)))


@lru_cache(maxsize=32)
def _arms(p: Flexible3DParams):
    """Per arm (cos psi, sin psi, parameter tuple of the generated functions), floats."""
    _, par = _frames(p)
    return [(math.cos(ps), math.sin(ps), pr) for ps, pr in zip(p.psi.tolist(), par)]


def derivatives(state, f, p: Flexible3DParams, ext=None) -> np.ndarray:
    """d state / dt (module docstring for the layout)."""
    N = p.N
    state = [float(v) for v in state]
    qw, qx, qy, qz = state[3:7]
    o = 7 + 2 * N
    vx, vy, vz, wx, wy, wz = (float(v) for v in state[o:o + 6])
    R = _rot(qw, qx, qy, qz)
    ud, bdd, gdd = accelerations(state, f, p, ext)
    pos_d = [R[k][0] * vx + R[k][1] * vy + R[k][2] * vz for k in range(3)]
    q_d = [-0.5 * (qx * wx + qy * wy + qz * wz), 0.5 * (qw * wx + qy * wz - qz * wy),
           0.5 * (qw * wy - qx * wz + qz * wx), 0.5 * (qw * wz + qx * wy - qy * wx)]
    return np.array(pos_d + q_d + list(state[o + 6:]) + ud + bdd + gdd)


def energy(state, p: Flexible3DParams) -> float:
    """Kinetic + gravitational + spring energy [J] (the Lagrangian's T + U)."""
    N = p.N
    pos, q = state[:3], state[3:7]
    th = state[7:7 + 2 * N]
    V = state[7 + 2 * N:13 + 2 * N]
    thd = state[13 + 2 * N:]
    R = rotation(q)
    v, w = V[:3], V[3:]
    P, _ = _frames(p)
    E = 0.5 * p.m_b * v @ v + 0.5 * w @ (np.asarray(p.J_b) * w) + p.g * p.m_b * pos[2]
    for i in range(N):
        b, g, bd, gd = th[i], th[N + i], thd[i], thd[N + i]
        vl, wl = P[i].T @ v, P[i].T @ w
        E += eom.arm_kinetic(*vl, *wl, b, g, bd, gd, p.m_a, p.J_a, p.l_h, p.l_a)[0]
        r_w = pos + R @ (P[i] @ np.asarray(eom.arm_motor(b, g, p.l_h, p.l_a)))
        E += p.g * p.m_a * r_w[2] + 0.5 * (p.K_f * b * b + p.K_l * g * g)
    return float(E)


def motor_positions(state, p: Flexible3DParams) -> np.ndarray:
    """World positions of the N motors (N, 3) [m]."""
    N = p.N
    pos, R = state[:3], rotation(state[3:7])
    P, _ = _frames(p)
    return np.array([pos + R @ (P[i] @ np.asarray(eom.arm_motor(state[7 + i], state[7 + N + i], p.l_h, p.l_a)))
                     for i in range(N)])


def rotor_axes(state, p: Flexible3DParams) -> np.ndarray:
    """World unit rotor axes n_i (N, 3) with the arms' deflection."""
    N = p.N
    R = rotation(state[3:7])
    P, _ = _frames(p)
    return np.array([R @ (P[i] @ np.asarray(eom.arm_axis(state[7 + i], state[7 + N + i], float(a))))
                     for i, a in enumerate(p.alphas)])


def hinge_moments(state, p: Flexible3DParams):
    """Flap and lead-lag moments carried by each hinge, K beta + c beta' and
    K_l gamma + c_l gamma' [N m] (Eq. 3.44 + spring, per direction); arrays (N,)."""
    N = p.N
    b, g = state[7:7 + N], state[7 + N:7 + 2 * N]
    bd, gd = state[13 + 2 * N:13 + 3 * N], state[13 + 3 * N:]
    return p.K_f * b + p.c_f * bd, p.K_l * g + p.c_l * gd


def make_state(p: Flexible3DParams, pos=(0.0, 0.0, 1.0), q=(1.0, 0.0, 0.0, 0.0), beta=None, gamma=None,
               v_world=(0.0, 0.0, 0.0), w_body=(0.0, 0.0, 0.0), beta_dot=None, gamma_dot=None):
    N = p.N
    z = np.zeros(N)
    q = np.asarray(q, float) / np.linalg.norm(q)
    v_b = rotation(q).T @ np.asarray(v_world, float)
    return np.concatenate([pos, q, z if beta is None else beta, z if gamma is None else gamma,
                           v_b, w_body, z if beta_dot is None else beta_dot,
                           z if gamma_dot is None else gamma_dot]).astype(float)


def hover_equilibrium(p: Flexible3DParams, q=(1.0, 0.0, 0.0, 0.0), f_guess=None):
    """Thrusts f (N,) [N] and hinge angles beta, gamma (N,) [rad] with which the craft rests
    at attitude ``q`` (all accelerations zero at zero velocity): the 6 + 2N equations in the
    3N unknowns solved by least squares from the rigid guess. A FlexError if the residual
    does not vanish (the attitude cannot be held, e.g. a tilted hover of a quadrotor)."""
    N = p.N
    f0 = np.full(N, p.total_mass * p.g / (N * math.cos(p.alpha))) if f_guess is None else np.asarray(f_guess)
    scale = p.total_mass * p.g

    def res(x):
        s = make_state(p, q=q, beta=x[N:2 * N], gamma=x[2 * N:])
        ud, bdd, gdd = (np.asarray(a) for a in accelerations(s, x[:N], p))
        return np.concatenate([ud[:3] * p.total_mass, ud[3:] * 0.1, bdd * 0.01, gdd * 0.01]) / scale

    x0 = np.concatenate([f0, np.full(N, f0.mean() * p.l_a / p.K_f), np.zeros(N)])
    sol = least_squares(res, x0, xtol=1e-15, ftol=1e-15, gtol=1e-15, method="lm")
    if np.max(np.abs(sol.fun)) > 1e-10:
        raise FlexError(f"no static hover of the flexible {N}-arm craft at q = {tuple(q)}: "
                        f"residual {np.max(np.abs(sol.fun)):.2e} (the attitude cannot be held)")
    x = sol.x
    return x[:N], x[N:2 * N], x[2 * N:]


def hover_mass_matrix(p: Flexible3DParams, beta=None, gamma=None) -> np.ndarray:
    """The full (6 + 2N) mass matrix over (v, w, beta'', gamma'') at given hinge angles
    (body axes; zeros: the undeformed craft), assembled as in :func:`accelerations`."""
    N = p.N
    beta = np.zeros(N) if beta is None else beta
    gamma = np.zeros(N) if gamma is None else gamma
    P, _ = _frames(p)
    n = 6 + 2 * N
    M = np.zeros((n, n))
    M[:3, :3] = np.eye(3) * p.m_b
    M[3:6, 3:6] = np.diag(p.J_b)
    T6 = np.zeros((6, 6))
    for i in range(N):
        Mu = _arm_mass(beta[i], gamma[i], p)
        T6[:3, :3] = T6[3:, 3:] = P[i]
        M[:6, :6] += T6 @ Mu[:6, :6] @ T6.T
        idx = [6 + i, 6 + N + i]
        M[:6, idx] = T6 @ Mu[:6, 6:]
        M[idx, :6] = M[:6, idx].T
        M[np.ix_(idx, idx)] = Mu[6:, 6:]
    return M


def fastest_rates(p: Flexible3DParams, beta=None, gamma=None):
    """Fastest modal rates [1/s] of the linearised hinges of the free craft: the oscillation
    rate sqrt(max eig(M^-1 K)) and the decay rate max eig(M^-1 C), K and C diagonal over
    the hinge coordinates (K_f, K_l; c_f, c_l)."""
    N = p.N
    M = hover_mass_matrix(p, beta, gamma)
    Kd = np.zeros(6 + 2 * N)
    Cd = np.zeros(6 + 2 * N)
    Kd[6:6 + N], Kd[6 + N:] = p.K_f, p.K_l
    Cd[6:6 + N], Cd[6 + N:] = p.c_f, p.c_l
    Mi = np.linalg.inv(M)
    om = math.sqrt(np.linalg.eigvals(Mi * Kd).real.max())
    sig = np.linalg.eigvals(Mi * Cd).real.max()
    return om, float(sig)


def hinge_modes(p: Flexible3DParams, beta=None, gamma=None):
    """Undamped hinge-mode frequencies [rad/s] of the free craft (body accelerations
    eliminated: I_eff = M_hh - M_hb M_bb^-1 M_bh, then eig(I_eff^-1 K)), sorted; the
    spring-only stiffness: thrust and gravity on the deflected arms shift the modes of the
    full linearisation by less than 1 % (tests/test_flexible3d.py)."""
    N = p.N
    M = hover_mass_matrix(p, beta, gamma)
    I_eff = M[6:, 6:] - M[6:, :6] @ np.linalg.solve(M[:6, :6], M[:6, 6:])
    K = np.diag(np.r_[np.full(N, p.K_f), np.full(N, p.K_l)])
    lam = np.linalg.eigvals(np.linalg.solve(I_eff, K)).real
    return np.sort(np.sqrt(lam))


@lru_cache(maxsize=8)
def _arm_names(N: int):
    return [(f"beta{i}", f"beta{i}_dot", f"moment{i}", f"gamma{i}", f"gamma{i}_dot", f"moment_lag{i}")
            for i in range(1, N + 1)]


def rk4_step(f, y, h, n):
    """n classic RK4 substeps of h / n on y' = f(y) (numpy arrays)."""
    hs = h / n
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * hs * k1)
        k3 = f(y + 0.5 * hs * k2)
        k4 = f(y + hs * k3)
        y = y + hs / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def linear_hinge_operator(p: Flexible3DParams, beta=None, gamma=None) -> np.ndarray:
    """The stiff linear part A of the state equation, y' = A y + N(y): theta' feeds theta,
    and the springs and dampers' generalised forces -(K theta + C theta') accelerate the
    hinges and the body through the inverse mass matrix at the given hinge angles (the
    hover's). What is left, N = f - A y, holds the slow dynamics (thrust, gravity, the
    attitude, the velocity terms) and the spring forces' share of M(theta)^-1 - M_0^-1,
    which is O(theta) smaller than the hinge stiffness (docs/multirotor-3d.md)."""
    N = p.N
    n = 13 + 4 * N
    M = hover_mass_matrix(p, beta, gamma)
    Mi = np.linalg.inv(M)
    A = np.zeros((n, n))
    th = slice(7, 7 + 2 * N)
    thd = slice(13 + 2 * N, n)
    acc = slice(7 + 2 * N, n)                   # (u', theta'') rows
    A[th, thd] = np.eye(2 * N)
    Kd = np.r_[np.full(N, p.K_f), np.full(N, p.K_l)]
    Cd = np.r_[np.full(N, p.c_f), np.full(N, p.c_l)]
    A[acc, th] = -Mi[:, 6:] * Kd
    A[acc, thd] = -Mi[:, 6:] * Cd
    return A


def lawson_rk4_step(f, y, h, n, A, cache: dict):
    """n substeps of the integrating-factor (Lawson) RK4 scheme on y' = A y + N(y) with
    N = f - A y: the linear part exactly by exp(A h) (so the stiff hinge modes set no step
    limit), RK4 on the rest."""
    hs = h / n
    key = hs
    if key not in cache:
        from scipy.linalg import expm
        cache.clear()
        cache[key] = (expm(A * (hs / 2)), expm(A * hs))
    E, E2 = cache[key]

    def Nf(x):
        return f(x) - A @ x

    for _ in range(n):
        k1 = Nf(y)
        Ey = E @ y
        k2 = Nf(Ey + 0.5 * hs * (E @ k1))
        k3 = Nf(Ey + 0.5 * hs * k2)
        k4 = Nf(E2 @ y + hs * (E @ k3))
        y = E2 @ y + hs / 6.0 * (E2 @ k1 + 2.0 * (E @ (k2 + k3)) + k4)
    return y


#: integrators of :class:`Flexible3DAirframe`
METHODS = ("lawson", "rk4")
#: longest substep of the Lawson scheme [s]: the slow dynamics resolved to RK4 accuracy
LAWSON_MAX_STEP = 0.005
#: largest fastest-hinge-rate x substep of the Lawson scheme: the part of the spring forces
#: left in N (through M(theta)^-1 - M_0^-1) still oscillates at the hinge rate, which RK4
#: on N must resolve (stiffer arms: more substeps; the default arm at 5 ms: 2.85)
LAWSON_OMEGA_H = 3.0


class Flexible3DAirframe:
    """The flexible N-arm craft stepped with the thrusts held over each communication step,
    the quaternion renormalised per step. ``method`` "lawson" (default): the hinges' stiff
    linear part exactly, RK4 on the rest, substeps of at most :data:`LAWSON_MAX_STEP`;
    and of at most :data:`LAWSON_OMEGA_H` / (fastest hinge rate); "rk4": classic RK4 with
    substeps sized by :func:`fastest_rates` (the reference)."""

    def __init__(self, p: Flexible3DParams = Flexible3DParams(), pos=(0.0, 0.0, 1.0),
                 q=(1.0, 0.0, 0.0, 0.0), v_world=(0.0, 0.0, 0.0), w_body=(0.0, 0.0, 0.0),
                 start_at_hover: bool = True, h: float | None = None, method: str = "lawson"):
        """``start_at_hover``: the hinges start at the static deflection of the hover at the
        attitude ``q`` (:func:`hover_equilibrium`; where the craft cannot rest at ``q``, an
        under-actuated one tilted, that of the level hover), else undeformed."""
        if method not in METHODS:
            raise FlexError(f"flexible 3D airframe: method {method!r} unknown; choose from {METHODS}")
        self.p = p
        self.method = method
        beta = gamma = None
        if start_at_hover:
            try:
                _, beta, gamma = hover_equilibrium(p, q=tuple(np.asarray(q, float) / np.linalg.norm(q)))
            except FlexError:
                _, beta, gamma = hover_equilibrium(p)
        self.state = make_state(p, pos, q, beta, gamma, v_world, w_body)
        self._rates = fastest_rates(p, beta, gamma)
        self._A = linear_hinge_operator(p, beta, gamma) if method == "lawson" else None
        self._cache: dict = {}
        self.ext = None
        self.substeps = 1
        self._h = None
        if h is not None:
            self.set_step(h)

    def set_step(self, h: float) -> None:
        if h != self._h:
            self._h = h
            self.substeps = substeps_per_step(h, self.method == "rk4", self._rates, LAWSON_MAX_STEP,
                                              LAWSON_OMEGA_H)

    def step(self, f, h: float, t: float = float("nan")) -> None:
        f = [float(v) for v in f]
        if len(f) != self.p.N or not all(math.isfinite(v) for v in f):
            raise SimulationError(f"thrust input {f} at t={t:g} s: need {self.p.N} finite values")
        self.set_step(h)
        p, ext = self.p, self.ext
        rhs = lambda s: derivatives(s, f, p, ext)  # noqa: E731
        if self.method == "rk4":
            y = rk4_step(rhs, self.state, h, self.substeps)
        else:
            y = lawson_rk4_step(rhs, self.state, h, self.substeps, self._A, self._cache)
        if not np.all(np.isfinite(y)):
            raise SimulationError(f"flexible 3D airframe diverged (non-finite) during the step from "
                                  f"t={t:g} s with {self.substeps} substeps")
        y[3:7] /= np.linalg.norm(y[3:7])
        self.state = y

    def outputs(self, f=None) -> dict:
        """The port contract's values (docs/multirotor-3d.md) at the current state with the
        thrusts ``f`` held (the accelerations from the equations of motion). Plain floats."""
        p, N = self.p, self.p.N
        s = self.state.tolist()
        f = [0.0] * N if f is None else [float(v) for v in f]
        qw, qx, qy, qz = s[3:7]
        R = _rot(qw, qx, qy, qz)
        o = 7 + 2 * N
        vx, vy, vz, wx, wy, wz = s[o:o + 6]
        ud = accelerations(s, f, p, self.ext)[0]
        cx, cy, cz = ud[0] + wy * vz - wz * vy, ud[1] + wz * vx - wx * vz, ud[2] + wx * vy - wy * vx
        roll, pitch, yaw = euler_zyx((qw, qx, qy, qz))
        out = dict(x=s[0], y=s[1], z=s[2],
                   vx=R[0][0] * vx + R[0][1] * vy + R[0][2] * vz,
                   vy=R[1][0] * vx + R[1][1] * vy + R[1][2] * vz,
                   vz=R[2][0] * vx + R[2][1] * vy + R[2][2] * vz,
                   qw=qw, qx=qx, qy=qy, qz=qz, wx=wx, wy=wy, wz=wz, roll=roll, pitch=pitch, yaw=yaw,
                   ax=R[0][0] * cx + R[0][1] * cy + R[0][2] * cz,
                   ay=R[1][0] * cx + R[1][1] * cy + R[1][2] * cz,
                   az=R[2][0] * cx + R[2][1] * cy + R[2][2] * cz,
                   wx_dot=ud[3], wy_dot=ud[4], wz_dot=ud[5])
        Kf, Kl, cf, cl = p.K_f, p.K_l, p.c_f, p.c_l
        for i, (kb, kbd, km, kg, kgd, kml) in enumerate(_arm_names(N)):
            b, g, bd, gd = s[7 + i], s[7 + N + i], s[o + 6 + i], s[o + 6 + N + i]
            out[kb], out[kbd], out[km] = b, bd, Kf * b + cf * bd          # hinge_moments
            out[kg], out[kgd], out[kml] = g, gd, Kl * g + cl * gd
        return out

    def energy(self) -> float:
        return energy(self.state, self.p)
