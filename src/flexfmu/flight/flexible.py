"""Flexible 2D multirotor with elastic hinges, thesis Eqs. 3.37-3.45.

q = (x, z, phi, beta1, beta2); the equations of motion

    M(q) q'' = h(q, q') + B(q) f            (Eq. 3.45 rearranged)

come from the Lagrangian of Eq. 3.40 derived with sympy in
:mod:`flexfmu.flight.derive` and committed as :mod:`flexfmu.flight._flexible_eom`:
``h = -C - G + D`` holds Coriolis/centrifugal, gravity, hinge springs and the
hinge damping of Eq. 3.44, and ``B`` maps the two thrusts (perpendicular to
their arms at the motors) to generalised forces by virtual work.

M has the structure of a body with two arms (checked on the derivation by
:func:`flexfmu.flight.derive.check_structure`): its hinge block is I 1 (I = J_a + m_a l_a^2,
no hinge-hinge coupling), so q'' is solved in closed form through the 3x3 Schur complement
of that block (:func:`_solve`), in plain floats.

Two integrators (``FlexibleAirframe(integrator=...)``, docs/flight-integrator.md):

* ``"etdrk4"`` (default): the exponential Runge-Kutta method of Cox and Matthews (ETDRK4). The
  linear hinge dynamics about the hover, q'' = -A (K beta + c beta') with A the hinge columns of
  M^-1 at the level hover pose, are integrated exactly (matrix exponential and phi-functions,
  once per K, c and step, :func:`hinge_propagators`); the rest of the equations enters at four
  stages per macro step (one substep per ms). Four evaluations of the equations per 1 ms step.
* ``"rk4"`` (the reference): classic RK4 with substeps sized for the fastest linearised hinge
  mode (:func:`fastest_rates`, :func:`flexfmu.flight.integrate.substeps_for`).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from flexfmu.errors import FlexError
from flexfmu.flight import _flexible_eom as eom
from flexfmu.flight.airframe import Airframe
from flexfmu.flight.integrate import substeps_per_step
from flexfmu.flight.params import FlexibleParams

_terms = eom.stage_terms

#: integrators of :class:`FlexibleAirframe` (docs/flight-integrator.md)
INTEGRATORS = ("etdrk4", "rk4")
#: longest substep [s] of the exponential integrator (its accuracy is shown at 1 ms)
EXP_MAX_STEP = 1e-3


@lru_cache(maxsize=256)
def _constants(pt: tuple):
    """(m, 1/I): the constant diagonal entries of M (total mass, arm inertia about its hinge)."""
    m, inertia = eom.mass_constants(*pt)
    return float(m), 1.0 / inertia


def _solve(T, m, iI, f1, f2, ext):
    """q'' = M^-1 (h + B f + Q_ext) from the stage terms ``T`` (:data:`derive.STAGE_TERMS`)
    by the Schur complement of the hinge block I 1: with the body-hinge coupling columns
    c = M[0:3, 3], d = M[0:3, 4],

        S = M_bb - (c c^T + d d^T) / I,   S a_b = r_b - (c r_3 + d r_4) / I,
        a_3 = (r_3 - c . a_b) / I,        a_4 = (r_4 - d . a_b) / I,

    S (3x3, symmetric positive definite) solved by its cofactors. Returns a list of 5 floats."""
    (M02, c0, d0, M12, c1, d1, M22, c2, d2, h0, h1, h2, h3, h4,
     B00, B01, B10, B11, B20, B21, B30, B41) = T
    r0 = h0 + B00 * f1 + B01 * f2
    r1 = h1 + B10 * f1 + B11 * f2
    r2 = h2 + B20 * f1 + B21 * f2
    r3 = h3 + B30 * f1
    r4 = h4 + B41 * f2
    if ext is not None:
        r0 += ext[0]
        r1 += ext[1]
        r2 += ext[2]
    ci0, ci1, ci2, di0, di1, di2 = c0 * iI, c1 * iI, c2 * iI, d0 * iI, d1 * iI, d2 * iI
    s00 = m - c0 * ci0 - d0 * di0
    s01 = -c0 * ci1 - d0 * di1
    s02 = M02 - c0 * ci2 - d0 * di2
    s11 = m - c1 * ci1 - d1 * di1
    s12 = M12 - c1 * ci2 - d1 * di2
    s22 = M22 - c2 * ci2 - d2 * di2
    g0 = r0 - ci0 * r3 - di0 * r4
    g1 = r1 - ci1 * r3 - di1 * r4
    g2 = r2 - ci2 * r3 - di2 * r4
    a00 = s11 * s22 - s12 * s12
    a01 = s02 * s12 - s01 * s22
    a02 = s01 * s12 - s02 * s11
    det = s00 * a00 + s01 * a01 + s02 * a02
    if not det > 0.0:
        raise FlexError(f"flexible airframe: mass matrix not positive definite (Schur determinant {det})")
    a11 = s00 * s22 - s02 * s02
    a12 = s01 * s02 - s00 * s12
    a22 = s00 * s11 - s01 * s01
    idet = 1.0 / det
    ax = (a00 * g0 + a01 * g1 + a02 * g2) * idet
    az = (a01 * g0 + a11 * g1 + a12 * g2) * idet
    al = (a02 * g0 + a12 * g1 + a22 * g2) * idet
    return [ax, az, al, (r3 - c0 * ax - c1 * az - c2 * al) * iI, (r4 - d0 * ax - d1 * az - d2 * al) * iI]


def accelerations(q, qd, f, p: FlexibleParams | tuple, ext=None):
    """q'' of Eq. 3.45, M^-1 (h + B f + Q_ext), for one state (sequences of floats), as a list
    of 5 floats; ``p`` may be the parameters or their tuple ``p.as_tuple()``. ``ext`` = (fx, fz,
    m) [N, N, N m], a disturbance force in world axes at the body centre and a moment on the
    body (a gust), enters by virtual work as the generalised force (fx, fz, m, 0, 0)."""
    pt = p if isinstance(p, tuple) else p.as_tuple()
    m, iI = _constants(pt)
    return _solve(_terms(*q, *qd, *pt), m, iI, float(f[0]), float(f[1]), ext)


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


def _phi_functions(A: np.ndarray, k: int):
    """exp(A) and phi_1(A) .. phi_k(A) (phi_j(A) = sum_i A^i / (i + j)!) from one matrix
    exponential of the augmented block matrix [[A, 1, 0..], [0, 0, 1, ..], ..]."""
    from scipy.linalg import expm

    n = A.shape[0]
    W = np.zeros(((k + 1) * n, (k + 1) * n))
    W[:n, :n] = A
    for j in range(k):
        W[j * n:(j + 1) * n, (j + 1) * n:(j + 2) * n] = np.eye(n)
    X = expm(W)
    return [X[:n, j * n:(j + 1) * n] for j in range(k + 1)]


@lru_cache(maxsize=256)
def hinge_propagators(p: FlexibleParams, beta: float, h: float):
    """The linear hinge dynamics the exponential integrator integrates exactly, and the
    matrix functions of ETDRK4 for a step h [s].

    About the level pose with both hinges at ``beta`` [rad], Eq. 3.45 restricted to the hinge
    springs and dampers is linear in w = y - y* (y = (q, q'), y* the state with both hinges at
    ``beta``):

        w' = L w:   q' = q',   q'' = -A (K (beta_i - beta) + c beta_i'),   A = M(0, 0, 0, beta, beta)^-1 [:, 3:5]

    (A's hinge rows do not depend on x, z, phi: M rotates with phi, M = T^T M(0) T). Returns
    (L's acceleration rows on the hinge state (5x4), E/2 = exp(L h/2) and E = exp(L h) as
    (Phi 4x4 on z = (beta1, beta2, beta1', beta2'), G 6x4 from z into the body coordinates
    (x, z, phi, vx, vz, omega)), and the acceleration columns (10x5) of the four matrices that
    multiply N in Cox and Matthews' ETDRK4: P = h/2 phi_1(L h/2), and side by side (one pass)
    F1 = h (phi_1 - 3 phi_2 + 4 phi_3)(L h), F2 = 2 h (phi_2 - 2 phi_3)(L h), F3 = h (4 phi_3 -
    phi_2)(L h), as nested tuples of floats."""
    M = np.array(eom.mass_matrix(0.0, 0.0, 0.0, beta, beta, *p.as_tuple()), dtype=float)
    A = np.linalg.inv(M)[:, 3:]
    L = np.zeros((10, 10))
    L[:5, 5:] = np.eye(5)
    L[5:, [3, 4]] = -p.K * A
    L[5:, [8, 9]] = -p.c * A
    zi, bi = [3, 4, 8, 9], [0, 1, 2, 5, 6, 7]
    tup = lambda X: tuple(tuple(float(v) for v in row) for row in X)  # noqa: E731
    Eh, p1h = _phi_functions(L * (0.5 * h), 1)
    E, p1, p2, p3 = _phi_functions(L * h, 3)
    blocks = lambda X: (tup(X[np.ix_(zi, zi)]), tup(X[np.ix_(bi, zi)]))  # noqa: E731

    def cols(X):
        """(a_p, a_v, body rows (6x2), hinge rows (4x2)) of X's acceleration columns: a body
        acceleration reaches only its own position (a_p) and rate (a_v), as L's body columns
        hold only q' = q' (checked)."""
        C = X[:, 5:]
        ap, av = C[0, 0], C[5, 0]
        body = np.zeros((10, 3))
        body[[0, 1, 2], [0, 1, 2]] = ap
        body[[5, 6, 7], [0, 1, 2]] = av
        if not np.allclose(C[:, :3], body, rtol=1e-9, atol=1e-12 * max(abs(ap), abs(av), 1e-30)):
            raise FlexError("hinge_propagators: body columns of a phi-function are not diagonal")
        return float(ap), float(av), tup(C[np.ix_(bi, [3, 4])]), tup(C[np.ix_(zi, [3, 4])])

    F = [cols(h * (p1 - 3 * p2 + 4 * p3)), cols(2 * h * (p2 - 2 * p3)), cols(h * (4 * p3 - p2))]
    # the three of the final combination side by side: one pass over (N(y), N(a) + N(b), N(c))
    F123 = (tuple(f[0] for f in F), tuple(f[1] for f in F),
            tuple(sum((f[2][i] for f in F), ()) for i in range(6)),
            tuple(sum((f[3][i] for f in F), ()) for i in range(4)))
    return tup(L[5:][:, zi]), blocks(Eh), blocks(E), cols(0.5 * h * p1h), F123


def _flow(B, t, w, cp, sp):
    """exp(L t) w (:func:`hinge_propagators`; w in the state's order, hinge angles relative to
    the linearisation angle), L taken at pitch phi (cp, sp = cos, sin): G's world x, z rows
    rotated by R(phi)."""
    Phi, G = B
    z0, z1, z2, z3 = w[3], w[4], w[8], w[9]
    g0, g1, g2, g3, g4, g5 = [r[0] * z0 + r[1] * z1 + r[2] * z2 + r[3] * z3 for r in G]
    k0, k1, k2, k3 = [r[0] * z0 + r[1] * z1 + r[2] * z2 + r[3] * z3 for r in Phi]
    return [w[0] + t * w[5] + cp * g0 - sp * g1, w[1] + t * w[6] + sp * g0 + cp * g1,
            w[2] + t * w[7] + g2, k0, k1,
            w[5] + cp * g3 - sp * g4, w[6] + sp * g3 + cp * g4, w[7] + g5, k2, k3]


def _add_app(base, C, n, cp, sp):
    """base + C n for the acceleration columns C of a phi-function (:func:`hinge_propagators`)
    and accelerations n (5), L taken at pitch phi."""
    ap, av, Cb, Ch = C
    n0, n1, n2, n3, n4 = n
    g0, g1, g2, g3, g4, g5 = [r[0] * n3 + r[1] * n4 for r in Cb]
    k0, k1, k2, k3 = [r[0] * n3 + r[1] * n4 for r in Ch]
    return [base[0] + ap * n0 + cp * g0 - sp * g1, base[1] + ap * n1 + sp * g0 + cp * g1,
            base[2] + ap * n2 + g2, base[3] + k0, base[4] + k1,
            base[5] + av * n0 + cp * g3 - sp * g4, base[6] + av * n1 + sp * g3 + cp * g4,
            base[7] + av * n2 + g5, base[8] + k2, base[9] + k3]


def _add_app3(base, C, n1, n2, n3, cp, sp):
    """base + C1 n1 + C2 n2 + C3 n3 for the side-by-side acceleration columns C of three
    phi-functions (the last element of :func:`hinge_propagators`), L taken at pitch phi."""
    (a1, a2, a3), (v1, v2, v3), Cb, Ch = C
    x3, x4, y3, y4, u3, u4 = n1[3], n1[4], n2[3], n2[4], n3[3], n3[4]
    g0, g1, g2, g3, g4, g5 = [r[0] * x3 + r[1] * x4 + r[2] * y3 + r[3] * y4 + r[4] * u3 + r[5] * u4
                              for r in Cb]
    k0, k1, k2, k3 = [r[0] * x3 + r[1] * x4 + r[2] * y3 + r[3] * y4 + r[4] * u3 + r[5] * u4
                      for r in Ch]
    b0 = a1 * n1[0] + a2 * n2[0] + a3 * n3[0]
    b1 = a1 * n1[1] + a2 * n2[1] + a3 * n3[1]
    b2 = a1 * n1[2] + a2 * n2[2] + a3 * n3[2]
    c0 = v1 * n1[0] + v2 * n2[0] + v3 * n3[0]
    c1 = v1 * n1[1] + v2 * n2[1] + v3 * n3[1]
    c2 = v1 * n1[2] + v2 * n2[2] + v3 * n3[2]
    return [base[0] + b0 + cp * g0 - sp * g1, base[1] + b1 + sp * g0 + cp * g1,
            base[2] + b2 + g2, base[3] + k0, base[4] + k1,
            base[5] + c0 + cp * g3 - sp * g4, base[6] + c1 + sp * g3 + cp * g4,
            base[7] + c2 + g5, base[8] + k2, base[9] + k3]


def _remainder(a, w, La, cp, sp):
    """N = q'' - L w (5 accelerations) from q'' = ``a`` at the state w (relative form)."""
    z0, z1, z2, z3 = w[3], w[4], w[8], w[9]
    l0, l1, l2, l3, l4 = [r[0] * z0 + r[1] * z1 + r[2] * z2 + r[3] * z3 for r in La]
    return (a[0] - cp * l0 + sp * l1, a[1] - sp * l0 - cp * l1, a[2] - l2, a[3] - l3, a[4] - l4)


class FlexibleAirframe(Airframe):
    """State (x, z, phi, beta1, beta2, and their rates)."""

    def __init__(self, p: FlexibleParams = FlexibleParams(), x0=1.0, z0=1.0, phi0=0.0,
                 beta1_0: float | None = None, beta2_0: float | None = None,
                 vx0=0.0, vz0=0.0, omega0=0.0, h: float | None = None,
                 integrator: str = "etdrk4"):
        """``beta*_0 = None`` starts at the hover deflection; ``h`` is the
        communication step used to size the substeps (set again by
        :meth:`set_step`); ``integrator`` one of :data:`INTEGRATORS` (module docstring)."""
        if integrator not in INTEGRATORS:
            raise FlexError(f"flexible airframe: unknown integrator {integrator!r}; "
                            f"known: {', '.join(INTEGRATORS)}")
        self.p = p
        self.integrator = integrator
        if beta1_0 is None or beta2_0 is None:
            _, b = hover_equilibrium(p)
            beta1_0 = b if beta1_0 is None else beta1_0
            beta2_0 = b if beta2_0 is None else beta2_0
        self.state = [x0, z0, phi0, beta1_0, beta2_0, vx0, vz0, omega0, 0.0, 0.0]
        self._beta_lin = 0.5 * (beta1_0 + beta2_0)
        self._rates = fastest_rates(p, self._beta_lin)
        self._pt = p.as_tuple()
        self._m, self._iI = _constants(self._pt)
        self._cache = (None, None)          # (state tuple, stage terms there)
        self._h = None
        if h is not None:
            self.set_step(h)

    def set_step(self, h: float) -> None:
        if h != self._h:
            self._h = h
            self.substeps = substeps_per_step(h, self.integrator == "rk4", self._rates, EXP_MAX_STEP)
            if self.integrator != "rk4":
                self._lin = hinge_propagators(self.p, self._beta_lin, h / self.substeps)

    def _terms_at(self, y):
        """Stage terms at state ``y``, reused when asked again for the same state (the step-end
        evaluation serves the outputs and the next step's first stage)."""
        key = tuple(y)
        if self._cache[0] != key:
            self._cache = (key, _terms(*y, *self._pt))
        return self._cache[1]

    def step(self, f1, f2, h, t=float("nan")):
        self.set_step(h)
        if self.integrator == "rk4":
            return super().step(f1, f2, h, t)
        if not (math.isfinite(f1) and math.isfinite(f2)):
            from flexfmu.errors import SimulationError
            raise SimulationError(f"non-finite thrust input f1={f1}, f2={f2} at t={t:g} s")
        y = self.state
        hs = h / self.substeps
        for _ in range(self.substeps):
            y = self._etdrk4(y, float(f1), float(f2), hs)
        if not math.isfinite(sum(y)) and not all(math.isfinite(v) for v in y):
            from flexfmu.errors import SimulationError
            raise SimulationError(
                f"airframe state diverged (non-finite) during the step from t={t:g} s "
                f"with {self.substeps} substeps")
        self.state = y

    def _etdrk4(self, y, f1, f2, h):
        """One step of Cox and Matthews' ETDRK4 on w' = L w + N(y) (w = y - y*, L the linear
        hinge dynamics of :func:`hinge_propagators`, N = q'' - L w the rest, zero in the
        position rows):

            a = E/2 w + P N(y),   b = E/2 w + P N(a),   c = E/2 a + P (2 N(b) - N(y)),
            w+ = E w + F1 N(y) + F2 (N(a) + N(b)) + F3 N(c).

        Exact for the linear hinge dynamics under a constant N (the held thrusts at a fixed
        pose); fourth order otherwise. L is taken at this step's pitch: its world x, z rows are
        those of the level pose rotated by R(phi) (Eq. 3.33), as M(q) rotates."""
        La, Eh, E, P, F123 = self._lin
        m, iI, pt, ext = self._m, self._iI, self._pt, self.ext_or_none()
        bl = self._beta_lin
        cp, sp = math.cos(y[2]), math.sin(y[2])

        def N(w):
            """N at the state of relative form w."""
            T = _terms(w[0], w[1], w[2], w[3] + bl, w[4] + bl, w[5], w[6], w[7], w[8], w[9], *pt)
            return _remainder(_solve(T, m, iI, f1, f2, ext), w, La, cp, sp)

        w = [y[0], y[1], y[2], y[3] - bl, y[4] - bl, y[5], y[6], y[7], y[8], y[9]]
        h2 = 0.5 * h
        nu = _remainder(_solve(self._terms_at(y), m, iI, f1, f2, ext), w, La, cp, sp)
        ew = _flow(Eh, h2, w, cp, sp)
        a = _add_app(ew, P, nu, cp, sp)
        na = N(a)
        nb = N(_add_app(ew, P, na, cp, sp))
        nc = N(_add_app(_flow(Eh, h2, a, cp, sp), P, [2.0 * x - v for x, v in zip(nb, nu)], cp, sp))
        wn = _add_app3(_flow(E, h, w, cp, sp), F123, nu, [x + v for x, v in zip(na, nb)], nc, cp, sp)
        wn[3] += bl
        wn[4] += bl
        return wn

    def derivatives(self, y, f1, f2):
        """y' (the reference RK4's right-hand side)."""
        return [*y[5:], *_solve(self._terms_at(y) if y is self.state else _terms(*y, *self._pt),
                                self._m, self._iI, f1, f2, self.ext_or_none())]

    def accelerations(self, f1: float, f2: float):
        """q'' at the current state with thrusts f1, f2 (and ``ext``)."""
        return _solve(self._terms_at(self.state), self._m, self._iI, float(f1), float(f2),
                      self.ext_or_none())

    def outputs(self, f1: float = 0.0, f2: float = 0.0) -> dict:
        x, z, phi, b1, b2, vx, vz, om, bd1, bd2 = self.state
        m1, m2 = hinge_moments((b1, b2), (bd1, bd2), self.p)
        acc = self.accelerations(f1, f2)                                          # Eq. 3.45
        return dict(x=x, z=z, phi=phi, vx=vx, vz=vz, omega=om, beta1=b1, beta2=b2,
                    beta1_dot=bd1, beta2_dot=bd2, moment1=m1, moment2=m2,
                    ax=acc[0], az=acc[1], omega_dot=acc[2])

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
