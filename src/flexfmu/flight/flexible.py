"""Flexible 2D multirotor with elastic hinges, thesis Eqs. 3.37-3.45.

q = (x, z, phi, beta1, beta2); the equations of motion

    M(q) q'' = h(q, q') + B(q) f            (Eq. 3.45 rearranged)

come from the Lagrangian of Eq. 3.40 derived with sympy in
:mod:`flexfmu.flight.derive` and committed as :mod:`flexfmu.flight._flexible_eom`:
``h = -C - G + D`` holds Coriolis/centrifugal, gravity, hinge springs and the
hinge damping of Eq. 3.44, and ``B`` maps the two thrusts (perpendicular to
their arms at the motors) to generalised forces by virtual work.

The number of RK4 substeps per communication step follows from the fastest
linearised mode (hinge stiffness and damping against M), so any K the user
sets is integrated stably (:func:`fastest_rates`).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.linalg.lapack import dgesv as _gesv
from scipy.optimize import brentq

from flexfmu.errors import FlexError
from flexfmu.flight import _flexible_eom as eom
from flexfmu.flight.airframe import Airframe
from flexfmu.flight.integrate import substeps_for
from flexfmu.flight.params import FlexibleParams


def accelerations(q, qd, f, p: FlexibleParams | tuple, ext=None):
    """q'' of Eq. 3.45, M^-1 (h + B f + Q_ext), for one state (sequences of floats);
    ``p`` may be the parameters or their tuple ``p.as_tuple()``. ``ext`` = (fx, fz, m)
    [N, N, N m], a disturbance force in world axes at the body centre and a moment on the
    body (a gust), enters by virtual work as the generalised force (fx, fz, m, 0, 0)."""
    pt = p if isinstance(p, tuple) else p.as_tuple()
    M = eom.mass_matrix(*q, *pt)
    h = eom.bias(*q, *qd, *pt)
    B = eom.thrust_map(*q, *pt)
    rhs = [h[i] + B[i][0] * f[0] + B[i][1] * f[1] for i in range(5)]
    if ext is not None:
        rhs[0] += ext[0]
        rhs[1] += ext[1]
        rhs[2] += ext[2]
    # LAPACK's LU solve (what numpy.linalg.solve calls) without numpy's per-call wrapping: ~5x cheaper
    _, _, x, info = _gesv(M, rhs)
    if info != 0:
        raise FlexError(f"flexible airframe: singular mass matrix at q = {list(q)} (LAPACK info {info})")
    return x


def energy(q, qd, p: FlexibleParams) -> float:
    """Kinetic + gravitational + spring energy [J] (Eq. 3.40 with signs of T + U)."""
    return eom.energy(*q, *qd, *p.as_tuple())


def hinge_moments(beta, beta_dot, p: FlexibleParams):
    """Moment carried by each hinge, K beta + c beta' [N m] (Eq. 3.44 + spring)."""
    return (p.K * beta[0] + p.c * beta_dot[0], p.K * beta[1] + p.c * beta_dot[1])


def hover_equilibrium(p: FlexibleParams = FlexibleParams()):
    """Thrust per rotor [N] and hinge angle [rad] of the static hover (phi = 0).

    With f1 = f2 = f and beta1 = beta2 = b (symmetry), the z row of
    h(q, 0) + B(q) f = 0 gives f(b) and the hinge row leaves one equation in
    b, solved for its smallest root in [0, pi/2). For a soft hinge there is
    none (the thrust needed grows as the arms fold): a FlexError says so.
    """
    pt = p.as_tuple()

    def thrust(b):
        q = (0.0, 0.0, 0.0, b, b)
        h = eom.bias(*q, 0, 0, 0, 0, 0, *pt)
        B = eom.thrust_map(*q, *pt)
        return -h[1] / (B[1][0] + B[1][1])

    def res(b):
        q = (0.0, 0.0, 0.0, b, b)
        h = eom.bias(*q, 0, 0, 0, 0, 0, *pt)
        B = eom.thrust_map(*q, *pt)
        return h[3] + B[3][0] * thrust(b)

    grid = np.concatenate([[0.0], np.geomspace(1e-9, 1.5, 400)])
    vals = [res(b) for b in grid]
    for a, b, va, vb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if va == 0.0:
            return float(thrust(a)), float(a)
        if va * vb < 0:
            b_eq = brentq(res, a, b, xtol=1e-15)
            return float(thrust(b_eq)), float(b_eq)
    raise FlexError(
        f"no static hover equilibrium for K = {p.K:g} N m/rad: the hinges cannot carry "
        f"the thrust (the arms fold); raise K")


def fastest_rates(p: FlexibleParams, beta: float = 0.0):
    """Fastest modal rates [1/s] of the linearised hinges: the oscillation
    rate sqrt(max eig(M^-1 S) K) and the decay rate max eig(M^-1 S) c, with
    S = diag(0, 0, 0, 1, 1) selecting the hinge coordinates."""
    M = np.array(eom.mass_matrix(0, 0, 0, beta, beta, *p.as_tuple()))
    S = np.zeros((5, 5))
    S[3, 3] = S[4, 4] = 1.0
    lam = np.linalg.eigvals(np.linalg.solve(M, S)).real.max()
    return math.sqrt(p.K * lam), p.c * lam


class FlexibleAirframe(Airframe):
    """State (x, z, phi, beta1, beta2, and their rates)."""

    def __init__(self, p: FlexibleParams = FlexibleParams(), x0=1.0, z0=1.0, phi0=0.0,
                 beta1_0: float | None = None, beta2_0: float | None = None,
                 vx0=0.0, vz0=0.0, omega0=0.0, h: float | None = None):
        """``beta*_0 = None`` starts at the hover deflection; ``h`` is the
        communication step used to size the substeps (set again by
        :meth:`set_step`)."""
        self.p = p
        if beta1_0 is None or beta2_0 is None:
            _, b = hover_equilibrium(p)
            beta1_0 = b if beta1_0 is None else beta1_0
            beta2_0 = b if beta2_0 is None else beta2_0
        self.state = [x0, z0, phi0, beta1_0, beta2_0, vx0, vz0, omega0, 0.0, 0.0]
        self._rates = fastest_rates(p, 0.5 * (beta1_0 + beta2_0))
        self._pt = p.as_tuple()
        self._h = None
        if h is not None:
            self.set_step(h)

    def set_step(self, h: float) -> None:
        if h != self._h:
            self._h = h
            self.substeps = substeps_for(*self._rates, h)

    def step(self, f1, f2, h, t=float("nan")):
        self.set_step(h)
        super().step(f1, f2, h, t)

    def derivatives(self, y, f1, f2):
        qd = y[5:]
        return [*qd, *accelerations(y[:5], qd, (f1, f2), self._pt, self.ext_or_none()).tolist()]

    def outputs(self, f1: float = 0.0, f2: float = 0.0) -> dict:
        x, z, phi, b1, b2, vx, vz, om, bd1, bd2 = self.state
        m1, m2 = hinge_moments((b1, b2), (bd1, bd2), self.p)
        acc = accelerations(self.state[:5], self.state[5:], (f1, f2), self._pt,
                            self.ext_or_none())                                   # Eq. 3.45
        return dict(x=x, z=z, phi=phi, vx=vx, vz=vz, omega=om, beta1=b1, beta2=b2,
                    beta1_dot=bd1, beta2_dot=bd2, moment1=m1, moment2=m2,
                    ax=float(acc[0]), az=float(acc[1]), omega_dot=float(acc[2]))

    def energy(self) -> float:
        return energy(self.state[:5], self.state[5:], self.p)


@lru_cache(maxsize=64)
def _hover_mass_matrix(p: FlexibleParams) -> np.ndarray:
    """The mass matrix of Eq. 3.45 at the hover (:func:`hover_equilibrium`), body level."""
    _, b = hover_equilibrium(p)
    M = np.array(eom.mass_matrix(0.0, 0.0, 0.0, b, b, *p.as_tuple()), dtype=float)
    M.flags.writeable = False                    # cached: shared by every caller
    return M


@lru_cache(maxsize=64)
def hinge_mode_inertias(p: FlexibleParams = FlexibleParams()):
    """Effective inertias [kg m2] and shapes of the free craft's two hinge modes.

    Linearised about the hover (:func:`hover_equilibrium`), the mass matrix of Eq. 3.45
    (the sympy-derived :func:`flexfmu.flight._flexible_eom.mass_matrix`) splits into body
    rows b = (x, z, phi) and hinge rows h = (beta1, beta2). Eliminating the body's
    accelerations from the body rows (the craft flies free) leaves, for the hinges,

        I_eff beta'' + c beta' + K beta = M_qs,   I_eff = M_hh - M_hb M_bb^-1 M_bh,

    with M_qs the quasi-static hinge moment (what the hinge carries when beta'' = beta' = 0:
    l_a f minus the motor mass's inertial load; :func:`flexfmu.flight.rigid.arm_moments`).
    Uniform gravity drops out (it accelerates every part alike). By the left-right symmetry
    the modes are the symmetric and the antisymmetric flap; returns (inertias (2,), shapes
    (2, 2) as columns)."""
    M = _hover_mass_matrix(p)
    I_eff = M[3:, 3:] - M[3:, :3] @ np.linalg.solve(M[:3, :3], M[:3, 3:])
    w, V = np.linalg.eigh(0.5 * (I_eff + I_eff.T))
    return w, V


@lru_cache(maxsize=64)
def _hinge_filters(p: FlexibleParams, dt: float):
    """(mode inertias, mode shapes, body accelerations per beta'', per mode the discrete
    filters load -> eta and load -> eta') of :func:`hinge_response`, cached per (p, dt)."""
    from scipy.signal import cont2discrete, ss2tf

    w, V = hinge_mode_inertias(p)
    Mm = _hover_mass_matrix(p)
    R = -np.linalg.solve(Mm[:3, :3], Mm[:3, 3:])             # body accelerations per beta''
    filters = []
    for I in w:
        A = np.array([[0.0, 1.0], [-p.K / I, -p.c / I]])
        Bc = np.array([[0.0], [1.0 / I]])
        Ad, Bd, *_ = cont2discrete((A, Bc, np.eye(2), np.zeros((2, 1))), dt, method="zoh")
        pair = []
        for i in range(2):
            num, den = ss2tf(Ad, Bd, np.eye(2)[i:i + 1], np.zeros((1, 1)))
            pair.append((num[0], den))
        filters.append(pair)
    return w, V, R, filters


def hinge_response(m_qs1, m_qs2, dt: float, p: FlexibleParams = FlexibleParams()) -> dict:
    """The free craft's hinge modes driven by the quasi-static hinge moments ``m_qs1``,
    ``m_qs2`` [N m] sampled every ``dt`` [s] (1-D arrays over time).

    Each mode of :func:`hinge_mode_inertias`, I eta'' + c eta' + K eta = u, is discretised
    exactly for an input held over each step (zero-order hold, as the master holds the
    thrusts: the state at sample k follows from the loads up to sample k - 1), starting at
    rest under the first sample. Returns ``moment1``, ``moment2`` [N m] (K beta + c beta',
    the gauges' load; static gain 1, so a stiffness shows only in the dynamics) and the
    body centre's motion relative to the rigid craft's that the hinge motion causes,
    -M_bb^-1 M_bh (beta'', beta'): ``dax``, ``daz`` [m/s2] (body axes at hover) and
    ``domega`` [rad/s] (what an IMU on the body centre reads on top of the rigid body)."""
    from scipy.signal import lfilter, lfilter_zi

    w, V, R, filters = _hinge_filters(p, float(dt))
    u = V.T @ np.stack([np.asarray(m_qs1, float), np.asarray(m_qs2, float)])   # (2, n)
    eta, eta_d, eta_dd = np.empty_like(u), np.empty_like(u), np.empty_like(u)
    for j, I in enumerate(w):
        for dst, (num, den) in zip((eta, eta_d), filters[j]):   # eta, eta' (lfilter: the loop in C)
            dst[j] = lfilter(num, den, u[j], zi=lfilter_zi(num, den) * u[j, 0])[0]   # at rest under u[0]
        held = np.append(u[j, :1], u[j, :-1])                 # the load over the step that ended
        eta_dd[j] = (held - p.K * eta[j] - p.c * eta_d[j]) / I
    beta, beta_d, beta_dd = V @ eta, V @ eta_d, V @ eta_dd
    m = p.K * beta + p.c * beta_d
    acc = R @ beta_dd
    return {"moment1": m[0], "moment2": m[1], "dax": acc[0], "daz": acc[1],
            "domega": (R @ beta_d)[2]}
