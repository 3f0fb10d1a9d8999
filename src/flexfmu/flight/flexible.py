"""Flexible 2D multirotor with elastic hinges, thesis Eqs. 3.37-3.45.

q = (x, z, phi, beta1, beta2); the equations of motion

    M(q) q'' = h(q, q') + B(q) f            (Eq. 3.45 rearranged)

come from the Lagrangian of Eq. 3.40 derived with sympy in
:mod:`flexfmu.flight.derive` and committed as :mod:`flexfmu.flight._flexible_eom`:
``h = -C - G + D`` holds Coriolis/centrifugal, gravity, hinge springs and the
hinge damping of Eq. 3.44, and ``B`` maps the two thrusts (perpendicular to
their arms at the motors) to generalised forces by virtual work.

M has the structure of a body with two arms (checked on the derivation by
:func:`flexfmu.flight.derive.check_structure`): its translation block is m 1, so q'' is solved
in closed form by eliminating the translation first and solving the reduced 3x3 of (phi,
beta1, beta2) (:func:`flexfmu.flight.derive.reduced_matrix`: its hinge diagonal is a constant)
by its cofactors, with the weights as -g on z'' (:func:`flexfmu.flight.derive.gravity_is_uniform`),
in plain floats, by closures generated with the equations
(:func:`flexfmu.flight._flexible_eom.stage_functions`, one set per parameter set:
:func:`stage_functions`).

Two integrators (``FlexibleAirframe(integrator=...)``, docs/flight-integrator.md):

* ``"etdrk4"`` (default): the exponential Runge-Kutta method of Cox and Matthews (ETDRK4). The
  linear hinge dynamics about the hover, q'' = -A (K beta + c beta') with A the hinge columns of
  M^-1 at the level hover pose, are integrated exactly (matrix exponential and phi-functions,
  once per K, c and step, :func:`hinge_propagators`); the rest of the equations enters at four
  stages per macro step (one substep per ms). Four evaluations of the equations per 1 ms step,
  the first shared with the previous step's outputs (:meth:`FlexibleAirframe.accelerations`).
* ``"rk4"`` (the reference): classic RK4 with substeps sized for the fastest linearised hinge
  mode (:func:`fastest_rates`, :func:`flexfmu.flight.integrate.substeps_for`).
"""
from __future__ import annotations

import math
from functools import lru_cache
from math import isfinite

import numpy as np
from scipy.optimize import brentq

from flexfmu.errors import FlexError
from flexfmu.flight import _flexible_eom as eom
from flexfmu.flight.airframe import Airframe
from flexfmu.flight.integrate import substeps_per_step
from flexfmu.flight.params import INTEGRATORS, FlexibleParams  # integrators: docs/flight-integrator.md

#: longest substep [s] of the exponential integrator (its accuracy is shown at 1 ms)
EXP_MAX_STEP = 1e-3


@lru_cache(maxsize=256)
def stage_functions(pt: tuple):
    """(accelerations, accelerations_end, accelerations_resolve) of
    :func:`flexfmu.flight._flexible_eom.stage_functions`
    for the parameter tuple ``pt`` (``FlexibleParams.as_tuple()``), built once per tuple."""
    return eom.stage_functions(*pt)


def accelerations(q, qd, f, p: FlexibleParams | tuple, ext=None):
    """q'' of Eq. 3.45, M^-1 (h + B f + Q_ext), for one state (sequences of floats), as a list
    of 5 floats; ``p`` may be the parameters or their tuple ``p.as_tuple()``. ``ext`` = (fx, fz,
    m) [N, N, N m], a disturbance force in world axes at the body centre and a moment on the
    body (a gust), enters by virtual work as the generalised force (fx, fz, m, 0, 0). M is
    solved in closed form, the translation eliminated first (the generated
    :func:`flexfmu.flight._flexible_eom.stage_functions`, docs/flight-integrator.md)."""
    pt = p if isinstance(p, tuple) else p.as_tuple()
    fx, fz, mx = (0.0, 0.0, 0.0) if ext is None else ext
    return list(stage_functions(pt)[0](q[2], q[3], q[4], qd[2], qd[3], qd[4], float(f[0]), float(f[1]),
                                       fx, fz, mx))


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


#: the state in the hinges' modal coordinates (docs/flight-integrator.md): body x, z, phi, the
#: symmetric flap s = (beta1 + beta2) / 2 - beta_lin and the antisymmetric d = (beta1 - beta2) / 2,
#: then the rates; the mirror symmetry of the craft (arm 1 <-> arm 2, x -> -x, phi -> -phi)
#: couples s only with z and d only with x and phi in the linear hinge dynamics
_MODAL = ("x", "z", "phi", "s", "d", "vx", "vz", "omega", "sv", "dv")
_SYMMETRIC = ("z", "s", "vz", "sv")
#: the constants of one ETDRK4 step (:func:`hinge_propagators`), in the order _etdrk4_step unpacks them
_STEP_CONSTANTS = (
    # L's acceleration rows (level pose) on the hinge state: x, phi, d on (d, d'); z, s on (s, s')
    "lx_d", "lx_v", "lz_s", "lz_v", "lp_d", "lp_v", "ls_s", "ls_v", "ld_d", "ld_v",
    # E/2 = exp(L h/2) on the stage coordinates: phi, omega from (d, d'); the hinge blocks
    "hp_d", "hp_v", "ho_d", "ho_v", "hs_s", "hs_v", "hv_s", "hv_v", "hd_d", "hd_v", "hw_d", "hw_v",
    # P = h/2 phi1(L h/2) on accelerations: body positions / rates per body acceleration (ap, av),
    # phi, omega per d'' acceleration, the hinge rows per s'' and d''
    "pap", "pav", "pp_d", "po_d", "ps_s", "pv_s", "pd_d", "pw_d",
    # E = exp(L h): body x, z, phi, vx, vz, omega from the hinge state, the hinge blocks
    "ex_d", "ex_v", "ez_s", "ez_v", "ep_d", "ep_v", "eu_d", "eu_v", "ew_s", "ew_v", "eo_d", "eo_v",
    "es_s", "es_v", "ev_s", "ev_v", "ed_d", "ed_v", "ee_d", "ee_v",
    # F1, F2, F3 of the final combination, each: body positions / rates per body acceleration,
    # x, z, phi, vx, vz, omega and the hinge rows per s'' or d''
    *(f"f{k}{n}" for k in "123" for n in ("ap", "av", "x_d", "z_s", "p_d", "u_d", "w_s", "o_d",
                                           "s_s", "v_s", "d_d", "e_d")),
)


@lru_cache(maxsize=256)
def hinge_propagators(p: FlexibleParams, beta: float, h: float) -> dict:
    """The linear hinge dynamics the exponential integrator integrates exactly, and the
    matrix functions of ETDRK4 for a step h [s], as the named floats of :data:`_STEP_CONSTANTS`.

    About the level pose with both hinges at ``beta`` [rad], Eq. 3.45 restricted to the hinge
    springs and dampers is linear in w = y - y* (y = (q, q'), y* the state with both hinges at
    ``beta``):

        w' = L w:   q' = q',   q'' = -A (K (beta_i - beta) + c beta_i'),   A = M(0, 0, 0, beta, beta)^-1 [:, 3:5]

    (A's hinge rows do not depend on x, z, phi: M rotates with phi, M = T^T M(0) T). From one
    matrix exponential each (:func:`_phi_functions`): E/2 = exp(L h/2), E = exp(L h), and the
    four matrices that multiply N in Cox and Matthews' ETDRK4, P = h/2 phi_1(L h/2),
    F1 = h (phi_1 - 3 phi_2 + 4 phi_3)(L h), F2 = 2 h (phi_2 - 2 phi_3)(L h),
    F3 = h (4 phi_3 - phi_2)(L h). All in the modal coordinates :data:`_MODAL`, where the
    craft's mirror symmetry leaves two 2x2 hinge blocks and a body coupling of one mode per
    body coordinate: L's entries that symmetry makes zero are checked to be round-off (below
    1e-12 of its largest entry) and set to zero, so the exponentials keep them zero. Checked
    too is what the step takes for granted: a body acceleration reaches only its own position
    and rate (L's body columns hold only q' = q'), and the body kinematics of E are exact
    (x+ = x + t v)."""
    M = np.array(eom.mass_matrix(0.0, 0.0, 0.0, beta, beta, *p.as_tuple()), dtype=float)
    A = np.linalg.inv(M)[:, 3:]
    L = np.zeros((10, 10))
    L[:5, 5:] = np.eye(5)
    L[5:, [3, 4]] = -p.K * A
    L[5:, [8, 9]] = -p.c * A
    # modal coordinates: w = T u, u = Ti w (hinge pairs (3, 4) and (8, 9) to (s, d))
    T = np.eye(10)
    for i, j in ((3, 4), (8, 9)):
        T[np.ix_([i, j], [i, j])] = [[1.0, 1.0], [1.0, -1.0]]
    sym = np.array([n in _SYMMETRIC for n in _MODAL])
    cross = sym[:, None] != sym[None, :]
    Lm = np.linalg.solve(T, L @ T)
    scale = np.max(np.abs(Lm))
    if np.max(np.abs(Lm[cross])) > 1e-12 * scale:
        raise FlexError(f"hinge_propagators: the linear hinge dynamics are not mirror-symmetric "
                        f"(cross term {np.max(np.abs(Lm[cross])):.3g} of {scale:.3g})")
    Lm[cross] = 0.0                 # round-off: the exponentials keep these entries exactly zero
    Eh, p1h = _phi_functions(Lm * (0.5 * h), 1)
    E, p1, p2, p3 = _phi_functions(Lm * h, 3)
    body = [0, 1, 2, 5, 6, 7]

    def kinematic(X, t, name):
        """X's body-to-body block is the exact kinematics x+ = x + t v, v+ = v."""
        ref = np.eye(10)[np.ix_(body, body)]
        ref[[0, 1, 2], [3, 4, 5]] = t
        if not np.allclose(X[np.ix_(body, body)], ref, rtol=0, atol=1e-12 * max(1.0, t)):
            raise FlexError(f"hinge_propagators: the body kinematics of {name} are not exact")

    def acc_cols(X, name):
        """Acceleration columns of X (on the modal accelerations x'', z'', phi'', s'', d''), and
        (ap, av): what a body acceleration adds to its own position and rate (and nothing
        else, checked)."""
        C = X[:, 5:]
        ap, av = C[0, 0], C[5, 0]
        ref = np.zeros((10, 3))
        ref[[0, 1, 2], [0, 1, 2]] = ap
        ref[[5, 6, 7], [0, 1, 2]] = av
        if not np.allclose(C[:, :3], ref, rtol=1e-9, atol=1e-12 * max(abs(ap), abs(av), 1e-30)):
            raise FlexError(f"hinge_propagators: body columns of {name} are not diagonal")
        return C, ap, av

    La = Lm[5:]
    kinematic(Eh, 0.5 * h, "exp(L h/2)")
    kinematic(E, h, "exp(L h)")

    P, pap, pav = acc_cols(0.5 * h * p1h, "P")
    k = {}
    ix = {n: i for i, n in enumerate(_MODAL)}
    s_, d_, sv, dv = ix["s"], ix["d"], ix["sv"], ix["dv"]
    # L: accelerations (x, z, phi, s'', d'') = rows 0..4 of La
    k.update(lx_d=La[0, d_], lx_v=La[0, dv], lz_s=La[1, s_], lz_v=La[1, sv], lp_d=La[2, d_],
             lp_v=La[2, dv], ls_s=La[3, s_], ls_v=La[3, sv], ld_d=La[4, d_], ld_v=La[4, dv])
    X = Eh
    k.update(hp_d=X[2, d_], hp_v=X[2, dv], ho_d=X[7, d_], ho_v=X[7, dv], hs_s=X[s_, s_], hs_v=X[s_, sv],
             hv_s=X[sv, s_], hv_v=X[sv, sv], hd_d=X[d_, d_], hd_v=X[d_, dv], hw_d=X[dv, d_], hw_v=X[dv, dv])
    # P's columns: 0..2 body accelerations, 3 = s'', 4 = d''
    k.update(pap=pap, pav=pav, pp_d=P[2, 4], po_d=P[7, 4], ps_s=P[s_, 3], pv_s=P[sv, 3],
             pd_d=P[d_, 4], pw_d=P[dv, 4])
    X = E
    k.update(ex_d=X[0, d_], ex_v=X[0, dv], ez_s=X[1, s_], ez_v=X[1, sv], ep_d=X[2, d_], ep_v=X[2, dv],
             eu_d=X[5, d_], eu_v=X[5, dv], ew_s=X[6, s_], ew_v=X[6, sv], eo_d=X[7, d_], eo_v=X[7, dv],
             es_s=X[s_, s_], es_v=X[s_, sv], ev_s=X[sv, s_], ev_v=X[sv, sv], ed_d=X[d_, d_],
             ed_v=X[d_, dv], ee_d=X[dv, d_], ee_v=X[dv, dv])
    for n, F in zip("123", (h * (p1 - 3 * p2 + 4 * p3), 2 * h * (p2 - 2 * p3), h * (4 * p3 - p2))):
        C, ap, av = acc_cols(F, f"F{n}")
        k.update({f"f{n}ap": ap, f"f{n}av": av, f"f{n}x_d": C[0, 4], f"f{n}z_s": C[1, 3],
                  f"f{n}p_d": C[2, 4], f"f{n}u_d": C[5, 4], f"f{n}w_s": C[6, 3], f"f{n}o_d": C[7, 4],
                  f"f{n}s_s": C[s_, 3], f"f{n}v_s": C[sv, 3], f"f{n}d_d": C[d_, 4], f"f{n}e_d": C[dv, 4]})
    assert set(k) == set(_STEP_CONSTANTS)
    return {n: float(k[n]) for n in _STEP_CONSTANTS}


def _etdrk4_step(acc, k: dict, beta_lin: float, h: float):
    """One step h [s] of Cox and Matthews' ETDRK4 on w' = L w + N(y) (w = y - y*, L the linear
    hinge dynamics of :func:`hinge_propagators`, N = q'' - L w the rest, zero in the position
    rows), as a function ``step(y, f1, f2, fx, fz, m, a) -> y+`` (``a``: q'' at y, 5 floats;
    ``acc`` the generated accelerations):

        a = E/2 w + P N(y),   b = E/2 w + P N(a),   c = E/2 a + P (2 N(b) - N(y)),
        w+ = E w + F1 N(y) + F2 (N(a) + N(b)) + F3 N(c).

    Exact for the linear hinge dynamics under a constant N (the held thrusts at a fixed pose);
    fourth order otherwise. L is taken at this step's pitch: its world x, z rows are those of
    the level pose rotated by R(phi) (Eq. 3.33), as M(q) rotates. Worked in the modal
    coordinates :data:`_MODAL`; a stage needs only phi, the hinges and the rates (the equations
    do not depend on x, z, x', z'), so the stages carry only those."""
    (lx_d, lx_v, lz_s, lz_v, lp_d, lp_v, ls_s, ls_v, ld_d, ld_v,
     hp_d, hp_v, ho_d, ho_v, hs_s, hs_v, hv_s, hv_v, hd_d, hd_v, hw_d, hw_v,
     pap, pav, pp_d, po_d, ps_s, pv_s, pd_d, pw_d,
     ex_d, ex_v, ez_s, ez_v, ep_d, ep_v, eu_d, eu_v, ew_s, ew_v, eo_d, eo_v,
     es_s, es_v, ev_s, ev_v, ed_d, ed_v, ee_d, ee_v,
     f1ap, f1av, f1x_d, f1z_s, f1p_d, f1u_d, f1w_s, f1o_d, f1s_s, f1v_s, f1d_d, f1e_d,
     f2ap, f2av, f2x_d, f2z_s, f2p_d, f2u_d, f2w_s, f2o_d, f2s_s, f2v_s, f2d_d, f2e_d,
     f3ap, f3av, f3x_d, f3z_s, f3p_d, f3u_d, f3w_s, f3o_d, f3s_s, f3v_s, f3d_d, f3e_d) = (
        k[n] for n in _STEP_CONSTANTS)
    bl, h2 = beta_lin, 0.5 * h
    cos, sin = math.cos, math.sin

    # N = q'' - L w at the modal hinge state (s, s', d, d') from q'' = (a0 .. a4): level-frame L
    # rows, the body x, z rows rotated by the step's pitch (cp, sp = cos, sin):
    #   lx = lx_d d + lx_v w,  lz = lz_s s + lz_v v,
    #   N = (a0 - cp lx + sp lz, a1 - sp lx - cp lz, a2 - lp_d d - lp_v w,
    #        (a3 + a4)/2 - ls_s s - ls_v v, (a3 - a4)/2 - ld_d d - ld_v w).
    # The pitch, hinge rows of N are written out at each of the four stages. The body x, z rows
    # enter only the step's end: there F1 N(y) + F2 (N(a) + N(b)) + F3 N(c) + E w of the x row
    # is  sum_k F_k a0_k + cp (gx - LX) - sp (gz - LZ),  with gx the E, F terms on the hinge
    # rows and LX = sum_k F_k lx_k, and each stage's hinge state is linear in (d, d', nd, ad,
    # bd, cd) or (s, s', ns, as, bs, cs): so gx - LX etc. are four linear forms of six terms,
    # their coefficients formed here once (_linear_forms), and no stage forms lx, lz, n0, n1.

    def end_forms(hd, hv, pd, wd, wv, pw, l_d, l_v, e_d, e_v, f1, f2, f3, u_d, u_v, g1, g2, g3):
        """The step's end of one symmetry class as the stages form it: for the antisymmetric
        hinge state (d, w, nd, ad, bd, cd) the (x, x') rows' (gx - LX, gu - UX), for the symmetric
        one (s, v, ns, as, bs, cs) the (z, z') rows' (gz - LZ, gw - UZ)."""
        def form(d, w, nd, ad, bd, cd):
            da, wa = hd * d + hv * w + pd * nd, wd * d + wv * w + pw * nd
            db, wb = hd * d + hv * w + pd * ad, wd * d + wv * w + pw * ad
            m = 2.0 * bd - nd
            dc, wc = hd * da + hv * wa + pd * m, wd * da + wv * wa + pw * m
            ly, la, lb, lc = (l_d * d + l_v * w, l_d * da + l_v * wa, l_d * db + l_v * wb,
                              l_d * dc + l_v * wc)
            md = ad + bd
            return (e_d * d + e_v * w + f1 * nd + f2 * md + f3 * cd
                    - (f1ap * ly + f2ap * (la + lb) + f3ap * lc),
                    u_d * d + u_v * w + g1 * nd + g2 * md + g3 * cd
                    - (f1av * ly + f2av * (la + lb) + f3av * lc))
        return form

    antisymmetric = end_forms(hd_d, hd_v, pd_d, hw_d, hw_v, pw_d, lx_d, lx_v, ex_d, ex_v,
                              f1x_d, f2x_d, f3x_d, eu_d, eu_v, f1u_d, f2u_d, f3u_d)
    symmetric = end_forms(hs_s, hs_v, ps_s, hv_s, hv_v, pv_s, lz_s, lz_v, ez_s, ez_v,
                          f1z_s, f2z_s, f3z_s, ew_s, ew_v, f1w_s, f2w_s, f3w_s)

    unit = [tuple(float(i == j) for j in range(6)) for i in range(6)]
    (xd, xw, xn, xa, xb, xc), (ud, uw, un, ua, ub, uc) = zip(*(antisymmetric(*e) for e in unit))
    (zs, zv, zn, za, zb, zc), (ws, wv, wn_, wa_, wb_, wc_) = zip(*(symmetric(*e) for e in unit))

    def step(y, f1, f2, fx, fz, mx, a):
        x, z, ph, b1, b2, vx, vz, om, bd1, bd2 = y
        cp, sp = cos(ph), sin(ph)
        s, d, v, w = 0.5 * (b1 + b2) - bl, 0.5 * (b1 - b2), 0.5 * (bd1 + bd2), 0.5 * (bd1 - bd2)
        y0, y1, A2, A3, A4 = a
        n2 = A2 - lp_d * d - lp_v * w
        ns, nd = 0.5 * (A3 + A4) - ls_s * s - ls_v * v, 0.5 * (A3 - A4) - ld_d * d - ld_v * w
        # E/2 w on the stage coordinates (phi, omega, s, s', d, d')
        pe = ph + h2 * om + hp_d * d + hp_v * w
        oe = om + ho_d * d + ho_v * w
        se, ve, de, we = hs_s * s + hs_v * v, hv_s * s + hv_v * v, hd_d * d + hd_v * w, hw_d * d + hw_v * w
        # stage a = E/2 w + P N(y)
        pa, oa = pe + pap * n2 + pp_d * nd, oe + pav * n2 + po_d * nd
        sa, va, da, wa = se + ps_s * ns, ve + pv_s * ns, de + pd_d * nd, we + pw_d * nd
        qa = bl + sa                       # (bl + s) + d as written before: the same floats
        a0, a1, A2, A3, A4 = acc(pa, qa + da, qa - da, oa, va + wa, va - wa, f1, f2, fx, fz, mx)
        a2 = A2 - lp_d * da - lp_v * wa
        as_, ad = 0.5 * (A3 + A4) - ls_s * sa - ls_v * va, 0.5 * (A3 - A4) - ld_d * da - ld_v * wa
        # stage b = E/2 w + P N(a)
        pb, ob = pe + pap * a2 + pp_d * ad, oe + pav * a2 + po_d * ad
        sb, vb, db, wb = se + ps_s * as_, ve + pv_s * as_, de + pd_d * ad, we + pw_d * ad
        qb = bl + sb                       # (bl + s) + d as written before: the same floats
        b0, b1_, A2, A3, A4 = acc(pb, qb + db, qb - db, ob, vb + wb, vb - wb, f1, f2, fx, fz, mx)
        b2_ = A2 - lp_d * db - lp_v * wb
        bs, bd = 0.5 * (A3 + A4) - ls_s * sb - ls_v * vb, 0.5 * (A3 - A4) - ld_d * db - ld_v * wb
        # stage c = E/2 a + P (2 N(b) - N(y))
        m2, ms, md = 2.0 * b2_ - n2, 2.0 * bs - ns, 2.0 * bd - nd
        pc = pa + h2 * oa + hp_d * da + hp_v * wa + pap * m2 + pp_d * md
        oc = oa + ho_d * da + ho_v * wa + pav * m2 + po_d * md
        sc, vc = hs_s * sa + hs_v * va + ps_s * ms, hv_s * sa + hv_v * va + pv_s * ms
        dc, wc = hd_d * da + hd_v * wa + pd_d * md, hw_d * da + hw_v * wa + pw_d * md
        qc = bl + sc                       # (bl + s) + d as written before: the same floats
        c0, c1, A2, A3, A4 = acc(pc, qc + dc, qc - dc, oc, vc + wc, vc - wc, f1, f2, fx, fz, mx)
        c2 = A2 - lp_d * dc - lp_v * wc
        cs, cd = 0.5 * (A3 + A4) - ls_s * sc - ls_v * vc, 0.5 * (A3 - A4) - ld_d * dc - ld_v * wc
        # w+ = E w + F1 N(y) + F2 (N(a) + N(b)) + F3 N(c)
        m0, m1, m2, ms, md = a0 + b0, a1 + b1_, a2 + b2_, as_ + bs, ad + bd
        gx = xd * d + xw * w + xn * nd + xa * ad + xb * bd + xc * cd        # level frame, less L's part
        gu = ud * d + uw * w + un * nd + ua * ad + ub * bd + uc * cd
        gz = zs * s + zv * v + zn * ns + za * as_ + zb * bs + zc * cs
        gw = ws * s + wv * v + wn_ * ns + wa_ * as_ + wb_ * bs + wc_ * cs
        sn = es_s * s + es_v * v + f1s_s * ns + f2s_s * ms + f3s_s * cs
        vn = ev_s * s + ev_v * v + f1v_s * ns + f2v_s * ms + f3v_s * cs
        dn = ed_d * d + ed_v * w + f1d_d * nd + f2d_d * md + f3d_d * cd
        wn = ee_d * d + ee_v * w + f1e_d * nd + f2e_d * md + f3e_d * cd
        qn = bl + sn
        return [x + h * vx + f1ap * y0 + f2ap * m0 + f3ap * c0 + cp * gx - sp * gz,
                z + h * vz + f1ap * y1 + f2ap * m1 + f3ap * c1 + sp * gx + cp * gz,
                ph + h * om + f1ap * n2 + f2ap * m2 + f3ap * c2 + ep_d * d + ep_v * w
                + f1p_d * nd + f2p_d * md + f3p_d * cd,
                qn + dn, qn - dn,
                vx + f1av * y0 + f2av * m0 + f3av * c0 + cp * gu - sp * gw,
                vz + f1av * y1 + f2av * m1 + f3av * c1 + sp * gu + cp * gw,
                om + f1av * n2 + f2av * m2 + f3av * c2 + eo_d * d + eo_v * w
                + f1o_d * nd + f2o_d * md + f3o_d * cd,
                vn + wn, vn - wn]

    return step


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
        self._Kc = (p.K, p.c)
        self._acc, self._acc_end, self._acc_resolve = stage_functions(self._pt)
        #: (state tuple, ext, f1, f2, accelerations_end there: q'' and its factorisation S): the
        #: step-end evaluation that serves the outputs and the next step's first stage
        self._end = None
        self._h = None
        if h is not None:
            self.set_step(h)

    def set_step(self, h: float) -> None:
        if h != self._h:
            self._h = h
            self.substeps = substeps_per_step(h, self.integrator == "rk4", self._rates, EXP_MAX_STEP)
            if self.integrator != "rk4":
                hs = h / self.substeps
                self._etdrk4 = _etdrk4_step(self._acc, hinge_propagators(self.p, self._beta_lin, hs),
                                            self._beta_lin, hs)

    def _acc_here(self, f1, f2):
        """q'' at the current state with thrusts f1, f2 and ``ext``: from the step-end
        evaluation when it was at this state and load (the same thrusts: its q''; others: q'' is
        linear in f, accelerations_resolve on its factorisation), else evaluated."""
        e, y = self._end, self.state
        if e is not None and e[1] == self.ext and e[0] == tuple(y):
            a, g1, g2 = e[4], f1 - e[2], f2 - e[3]
            if g1 == 0.0 and g2 == 0.0:
                return a[:5]
            return self._acc_resolve(a[5], g1, g2)
        return self._acc(y[2], y[3], y[4], y[7], y[8], y[9], f1, f2, *self.ext)

    def step(self, f1, f2, h, t=float("nan")):
        if h != self._h:
            self.set_step(h)
        if self.integrator == "rk4":
            return super().step(f1, f2, h, t)
        if not (isfinite(f1) and isfinite(f2)):
            from flexfmu.errors import SimulationError
            raise SimulationError(f"non-finite thrust input f1={f1}, f2={f2} at t={t:g} s")
        f1, f2 = float(f1), float(f2)
        ext = self.ext
        fx, fz, mx = ext
        stepper, y, e = self._etdrk4, self.state, self._end
        # q'' here: _acc_here written out (the same floats)
        if e is not None and e[1] == ext and e[0] == tuple(y):
            a, g1, g2 = e[4], f1 - e[2], f2 - e[3]
            a = a[:5] if g1 == 0.0 and g2 == 0.0 else self._acc_resolve(a[5], g1, g2)
        else:
            a = self._acc(y[2], y[3], y[4], y[7], y[8], y[9], f1, f2, fx, fz, mx)
        y = stepper(y, f1, f2, fx, fz, mx, a)
        if self.substeps != 1:
            for _ in range(self.substeps - 1):
                y = stepper(y, f1, f2, fx, fz, mx,
                            self._acc(y[2], y[3], y[4], y[7], y[8], y[9], f1, f2, fx, fz, mx))
        if not isfinite(sum(y)) and not all(isfinite(v) for v in y):
            from flexfmu.errors import SimulationError
            raise SimulationError(
                f"airframe state diverged (non-finite) during the step from t={t:g} s "
                f"with {self.substeps} substeps")
        self.state = y

    def derivatives(self, y, f1, f2):
        """y' (the reference RK4's right-hand side)."""
        if y is self.state:
            return [*y[5:], *self._acc_here(f1, f2)]
        return [*y[5:], *self._acc(y[2], y[3], y[4], y[7], y[8], y[9], f1, f2, *self.ext)]

    def accelerations(self, f1: float, f2: float):
        """q'' at the current state with thrusts f1, f2 (and ``ext``), as a list of 5 floats;
        kept (with its factorisation) for the next step's first stage."""
        y, f1, f2 = self.state, float(f1), float(f2)
        r = self._acc_end(y[2], y[3], y[4], y[7], y[8], y[9], f1, f2, *self.ext)
        self._end = (tuple(y), self.ext, f1, f2, r)
        return list(r[:5])

    def outputs(self, f1: float = 0.0, f2: float = 0.0) -> dict:
        y, f1, f2, ext = self.state, float(f1), float(f2), self.ext
        x, z, phi, b1, b2, vx, vz, om, bd1, bd2 = y
        K, c = self._Kc
        fx, fz, mx = ext
        r = self._acc_end(phi, b1, b2, om, bd1, bd2, f1, f2, fx, fz, mx)     # Eq. 3.45, as accelerations()
        self._end = (tuple(y), ext, f1, f2, r)
        ax, az, al = r[0], r[1], r[2]
        return {"x": x, "z": z, "phi": phi, "vx": vx, "vz": vz, "omega": om, "beta1": b1, "beta2": b2,
                "beta1_dot": bd1, "beta2_dot": bd2, "moment1": K * b1 + c * bd1, "moment2": K * b2 + c * bd2,
                "ax": ax, "az": az, "omega_dot": al}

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
