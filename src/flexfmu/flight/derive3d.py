"""Symbolic derivation of the flexible 3D multirotor (thesis 3.4.2 taken to 3D, 7.3.3) with sympy.

Run ``python -m flexfmu.flight.derive3d`` to regenerate ``_flexible3d_eom.py``; the
generated file is committed and a test re-derives it and checks it is up to date.

Model (the planar model of :mod:`flexfmu.flight.derive`, thesis Eqs. 3.37-3.45, in 3D):

* a central body (mass ``m_b`` at the body origin, diagonal inertia ``J_b``) flying free
  (6 DOF), described by its velocity ``v`` and angular velocity ``w`` in body axes (FLU);
* N arms; arm i has its elastic section (the equivalent hinge of Eq. 3.17) at ``l_h``
  along its radial unit vector e_r,i and its mass ``m_a`` lumped at the motor, ``l_a``
  beyond the hinge, with an isotropic inertia ``J_a`` about that point (the planar
  ``J_a``; isotropic, so the arm's rotational energy is J_a |w_arm|^2 / 2 in any pose);
* each hinge has two angles: flap ``beta`` (the tip toward +z_B, the plane of thrust) and
  lead-lag ``gamma`` (the tip toward +e_t,i). In the arm's local frame (e_r, e_t, z_B)
  the arm points along R_h e_x with R_h = Rz(gamma) Ry(-beta): tip direction
  (cos g cos b, sin g cos b, sin b); the section's principal axes are z_B and e_t (the arm
  is not twisted, the motor mount carries the tilt);
* springs ``K_f beta^2/2 + K_l gamma^2/2`` (flap and lead-lag stiffness from the section's
  two second moments of area, :func:`flexfmu.flight.flexible3d.lag_stiffness`), dampers
  ``-c_f beta'``, ``-c_l gamma'`` (Eq. 3.44 for both directions);
* the rotor axis is fixed to the arm: n = R_h (0, -sin alpha_i, cos alpha_i) in the local
  frame (the tilt R(e_r, alpha_i) z_B at zero deflection), the thrust ``f n`` acts at the
  motor and the drag reaction torque ``-s_i kappa f n`` acts on the arm;
* gravity on the body and on each motor mass.

Derivation. The Lagrangian's kinetic energy, written in the body-axis velocities
u = (v, w) and the hinge coordinates theta = (beta, gamma), is T = T_body + sum_i T_i;
T does not depend on the pose. Lagrange's equations in these quasi-velocities
(Boltzmann-Hamel, the Kirchhoff form for a free body) are

    d/dt dT/dv + w x dT/dv                = F
    d/dt dT/dw + w x dT/dw + v x dT/dv    = M
    d/dt dT/dtheta' - dT/dtheta           = Q_theta - dU_spring/dtheta

with F, M, Q the generalised forces of gravity, thrust and drag torque by virtual work.
Everything is a sum over the bodies, so sympy derives the terms of ONE arm in its local
frame (the arm's azimuth is a constant rotation P_i = Rz(psi_i) of the body axes:
vectors rotate, cross products commute with it): the arm's 8x8 share of the mass matrix
(dp/du with p the arm's momenta) and its 8 right-hand sides (generalised forces minus
dp/dtheta theta' and the Kirchhoff terms). :mod:`flexfmu.flight.flexible3d` rotates
each arm's share into body axes and assembles the (6 + 2N) system, solved by its
block-arrow structure (a 2x2 per arm and one 6x6 Schur complement).
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import sympy as sp

GENERATED = Path(__file__).with_name("_flexible3d_eom.py")
#: per-arm parameters of the generated functions, in this order
ARM_PARAMS = ("m_a", "J_a", "l_h", "l_a", "K_f", "K_l", "c_f", "c_l", "alpha", "spin", "kappa")
#: per-arm state and inputs: body velocities in the arm's local frame, hinge state, local
#: gravity vector (gravity per unit mass, local axes), thrust
ARM_ARGS = ("vx", "vy", "vz", "wx", "wy", "wz", "b", "g", "bd", "gd", "Gx", "Gy", "Gz", "f")


def _rx(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def _ry(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def _rz(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def derive_arm():
    """The symbolic terms of one arm in its local frame (e_r, e_t, z_B).

    Returns a dict: ``M`` (8x8, the arm's share of the mass matrix over
    (v, w, beta'', gamma'')), ``h`` (8x1, its right-hand side: generalised forces of
    thrust, drag torque, gravity on the motor mass, spring and damper, minus the velocity
    terms), ``T`` its kinetic energy, ``r`` the motor position and ``n`` the rotor axis
    (local frame).
    """
    vx, vy, vz, wx, wy, wz, b, g, bd, gd, Gx, Gy, Gz, f = sp.symbols(" ".join(ARM_ARGS), real=True)
    m_a, J_a, l_h, l_a, K_f, K_l, c_f, c_l, alpha, spin, kappa = sp.symbols(
        " ".join(ARM_PARAMS), real=True)
    v = sp.Matrix([vx, vy, vz])
    w = sp.Matrix([wx, wy, wz])
    th = sp.Matrix([b, g])
    thd = sp.Matrix([bd, gd])
    Rh = _rz(g) * _ry(-b)
    r = sp.Matrix([l_h, 0, 0]) + l_a * Rh * sp.Matrix([1, 0, 0])      # Eq. 3.41b in 3D
    Jr = r.jacobian(th)
    w_rel = sp.Matrix([0, 0, gd]) + _rz(g) * sp.Matrix([0, -bd, 0])   # flap about -e_t', lag about z
    Jw = w_rel.jacobian(thd)
    v_m = v + w.cross(r) + Jr * thd
    w_a = w + w_rel
    T = sp.expand(m_a * v_m.dot(v_m) / 2 + J_a * w_a.dot(w_a) / 2)    # Eq. 3.40, one arm
    u = list(v) + list(w) + list(thd)
    p = sp.Matrix([sp.diff(T, s) for s in u])                         # momenta
    M = p.jacobian(sp.Matrix(u))
    dp_th = p.jacobian(th) * thd                                      # d/dt p, the part in theta'
    kirch = sp.Matrix.vstack(w.cross(p[0:3, 0]), w.cross(p[3:6, 0]) + v.cross(p[0:3, 0]),
                             -sp.Matrix([sp.diff(T, b), sp.diff(T, g)]))
    # generalised forces by virtual work: force F at the motor point, torque tau on the arm
    n = Rh * sp.Matrix([0, -sp.sin(alpha), sp.cos(alpha)])
    F = f * n + m_a * sp.Matrix([Gx, Gy, Gz])
    tau = -spin * kappa * f * n
    Q = sp.Matrix.vstack(F, r.cross(F) + tau, Jr.T * F + Jw.T * tau)
    Q[6] += -K_f * b - c_f * bd
    Q[7] += -K_l * g - c_l * gd
    h = Q - dp_th - kirch
    simp = lambda e: sp.trigsimp(sp.expand(e))  # noqa: E731
    M = M.applyfunc(simp)
    h = h.applyfunc(lambda e: e)
    return dict(M=M, h=h, T=T, r=r, n=n, args=ARM_ARGS, params=ARM_PARAMS)


def _emit(name, args, exprs):
    """Python source of a function returning the flat tuple ``exprs`` after CSE."""
    reps, red = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
    body = [f"    {s} = {sp.pycode(e, fully_qualified_modules=False)}" for s, e in reps]
    vals = [sp.pycode(e, fully_qualified_modules=False) for e in red]
    body.append("    return (" + ", ".join(vals) + ("," if len(vals) == 1 else "") + ")")
    return f"def {name}({', '.join(args)}):\n" + "\n".join(body) + "\n"


def compact_arm():
    """The same arm terms as :func:`derive_arm` in a compact vector form, in BODY axes.

    With the arm's radial and tangential units e_r = (cpsi, spsi, 0), e_t = (-spsi, cpsi, 0)
    and z, the motor at r = (l_h + l_a cg cb) e_r + l_a sg cb e_t + l_a sb z, its partials
    r_b, r_g, the flap and lag axes e_b = Rz(g) (-e_y), e_g = z (the partial angular
    velocities), the Lagrangian's mass share is

        A = [[m I, -m [r]x], [m [r]x, m (|r|^2 I - r r^T) + J_a I]],
        b_k = (m r_k, m r x r_k + J_a e_k),  C = diag(m l_a^2 + J_a, m l_a^2 cb^2 + J_a)

    (r_b . r_g = e_b . e_g = 0: C is diagonal) and its right-hand side, with the motor's
    velocity terms a0 = w x v + w x (w x r) + 2 w x r' + (second partials of r) theta'^2 and
    the arm's alpha0 = (d e_b / d g) b' g' + w x w_rel,

        h = (F, r x F + tau, r_k . F + e_k . tau - K theta_k - c theta_k'),
        F = f n + m_a G - m_a a0,  tau = -s kappa f n - J_a alpha0.

    :func:`generate` checks these against :func:`derive_arm` (rotated into body axes) at
    random points before it writes them. Returns dict(A 6x6, b (2 6-vectors), c (2), h 8)."""
    vx, vy, vz, wx, wy, wz, b, g, bd, gd, Gx, Gy, Gz, f = sp.symbols(" ".join(ARM_ARGS), real=True)
    m_a, J_a, l_h, l_a, K_f, K_l, c_f, c_l, alpha, spin, kappa = sp.symbols(
        " ".join(ARM_PARAMS), real=True)
    cp, spp = sp.symbols("cpsi spsi", real=True)
    er = sp.Matrix([cp, spp, 0])
    et = sp.Matrix([-spp, cp, 0])
    ez = sp.Matrix([0, 0, 1])
    cb, sb, cg, sg = sp.cos(b), sp.sin(b), sp.cos(g), sp.sin(g)

    def body(x, y, z):            # local components (e_r, e_t, z) -> body axes
        return x * er + y * et + z * ez

    r = body(l_h + l_a * cg * cb, l_a * sg * cb, l_a * sb)
    r_b = body(-l_a * cg * sb, -l_a * sg * sb, l_a * cb)
    r_g = body(-l_a * sg * cb, l_a * cg * cb, 0)
    r_bb = body(-l_a * cg * cb, -l_a * sg * cb, -l_a * sb)
    r_bg = body(l_a * sg * sb, -l_a * cg * sb, 0)
    r_gg = body(-l_a * cg * cb, -l_a * sg * cb, 0)
    e_b = body(sg, -cg, 0)
    e_bg = body(cg, sg, 0)        # d e_b / d g
    e_g = ez
    v = sp.Matrix([vx, vy, vz])
    w = sp.Matrix([wx, wy, wz])
    rd = r_b * bd + r_g * gd
    a0 = w.cross(v) + w.cross(w.cross(r)) + 2 * w.cross(rd) + r_bb * bd**2 + 2 * r_bg * bd * gd + r_gg * gd**2
    w_rel = e_b * bd + e_g * gd
    al0 = e_bg * bd * gd + w.cross(w_rel)
    n = body(*(_rz(g) * _ry(-b) * sp.Matrix([0, -sp.sin(alpha), sp.cos(alpha)])))
    F = f * n + m_a * sp.Matrix([Gx, Gy, Gz]) - m_a * a0
    tau = -spin * kappa * f * n - J_a * al0
    h = list(F) + list(r.cross(F) + tau) + [r_b.dot(F) + e_b.dot(tau) - K_f * b - c_f * bd,
                                             r_g.dot(F) + e_g.dot(tau) - K_l * g - c_l * gd]
    X = sp.Matrix([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    A = sp.zeros(6, 6)
    A[:3, :3] = m_a * sp.eye(3)
    A[:3, 3:] = -m_a * X
    A[3:, :3] = m_a * X
    A[3:, 3:] = m_a * (X.T * X) + J_a * sp.eye(3)
    bs = [sp.Matrix.vstack(m_a * rk, m_a * r.cross(rk) + J_a * ek) for rk, ek in ((r_b, e_b), (r_g, e_g))]
    cs = [m_a * l_a**2 + J_a, m_a * l_a**2 * cb**2 + J_a]
    return dict(A=A, b=bs, c=cs, h=sp.Matrix(h))


def check_compact(n: int = 12, seed: int = 1, tol: float = 1e-12) -> float:
    """Largest relative difference between :func:`compact_arm` and the Lagrangian's
    :func:`derive_arm` (rotated into body axes) at ``n`` random points; raises if > ``tol``."""
    import random

    rnd = random.Random(seed)
    lag, cmp_ = derive_arm(), compact_arm()
    syms = {s.name: s for e in (lag["M"], lag["h"], cmp_["A"], cmp_["h"]) for s in e.free_symbols}
    worst = 0.0
    for _ in range(n):
        psi = rnd.uniform(0, 6.3)
        vals = {k: rnd.uniform(-1.0, 1.0) for k in syms}
        for k in ("m_a", "J_a", "l_h", "l_a"):
            if k in vals:
                vals[k] = abs(vals[k]) + 0.1
        vals["cpsi"], vals["spsi"] = sp.cos(psi), sp.sin(psi)
        P = sp.Matrix([[vals["cpsi"], -vals["spsi"], 0], [vals["spsi"], vals["cpsi"], 0], [0, 0, 1]])
        T6 = sp.diag(P, P)
        # body-axes inputs; the Lagrangian's terms take them rotated into the local frame
        vb = {k: vals[k] for k in ("vx", "vy", "vz", "wx", "wy", "wz", "Gx", "Gy", "Gz")}
        loc = dict(vals)
        for q in ("v", "w", "G"):
            x_, y_, z_ = P.T * sp.Matrix([vb[q + "x"], vb[q + "y"], vb[q + "z"]])
            loc[q + "x"], loc[q + "y"], loc[q + "z"] = x_, y_, z_
        sub_l = {syms[k]: loc[k] for k in syms if k in loc}
        sub_b = {syms[k]: vals[k] for k in syms}
        M = lag["M"].xreplace(sub_l).evalf(30)
        hl = lag["h"].xreplace(sub_l).evalf(30)
        Mb = sp.zeros(8, 8)
        Mb[:6, :6] = T6 * M[:6, :6] * T6.T
        Mb[:6, 6:] = T6 * M[:6, 6:]
        Mb[6:, 6:] = M[6:, 6:]
        hb = sp.Matrix.vstack(T6 * hl[:6, 0], hl[6:, 0])
        A = cmp_["A"].xreplace(sub_b).evalf(30)
        Bc = sp.Matrix.hstack(*[bk.xreplace(sub_b) for bk in cmp_["b"]]).evalf(30)
        Cc = sp.diag(*[ck.xreplace(sub_b) for ck in cmp_["c"]]).evalf(30)
        hc = cmp_["h"].xreplace(sub_b).evalf(30)
        for got, want in ((A, Mb[:6, :6]), (Bc, Mb[:6, 6:]), (Cc, Mb[6:, 6:]), (hc, hb)):
            scale = max(1.0, max(abs(float(x)) for x in want))
            worst = max(worst, max(abs(float(x - y)) for x, y in zip(got, want)) / scale)
    if worst > tol:
        raise AssertionError(f"compact arm terms differ from the Lagrangian's by {worst:.2e}")
    return worst


def _condensed_exprs():
    """One arm's contribution in body axes, condensed (C is diagonal): S = A - sum_k b_k b_k^T
    / c_k (upper triangle, 21), r = h_6 - sum_k b_k h_k / c_k (6), and for the back
    substitution h_k / c_k (2) and b_k / c_k (2 x 6), so theta_k'' = h_k / c_k - (b_k / c_k) . u'."""
    d = compact_arm()
    A, bs, cs, h = d["A"], d["b"], d["c"], d["h"]
    inv = [sp.Symbol("_ic0", real=True), sp.Symbol("_ic1", real=True)]
    S = A - sum(((bk * bk.T) * ik for bk, ik in zip(bs, inv)), sp.zeros(6, 6))
    r = h[:6, 0] - sum((bk * (h[6 + k] * inv[k]) for k, bk in enumerate(bs)), sp.zeros(6, 1))
    upper = [S[i, j] for i in range(6) for j in range(i, 6)]
    back = [h[6] * inv[0], h[7] * inv[1]] + list(bs[0] * inv[0]) + list(bs[1] * inv[1])
    return upper + list(r) + back, inv, cs


def _emit_condensed() -> str:
    """``arm_condensed``: one arm's share of the Schur complement in body axes (module docstring)."""
    args = ["vx", "vy", "vz", "wx", "wy", "wz", "b", "g", "bd", "gd", "Gx", "Gy", "Gz", "f",
            "cpsi", "spsi"] + list(ARM_PARAMS)
    exprs, inv, cs = _condensed_exprs()
    lines = [f"    {inv[k]} = 1.0 / ({sp.pycode(cs[k], fully_qualified_modules=False)})" for k in range(2)]
    reps, red = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
    lines += [f"    {s} = {sp.pycode(e, fully_qualified_modules=False)}" for s, e in reps]
    lines.append("    return (" + ", ".join(sp.pycode(e, fully_qualified_modules=False) for e in red) + ")")
    return f"def arm_condensed({', '.join(args)}):\n" + "\n".join(lines) + "\n"


def generate(path: Path = GENERATED) -> str:
    """Derive one arm's terms and write the numeric module; return its source."""
    d = derive_arm()
    check_compact()                       # the compact form IS the Lagrangian's, or no file
    M, h = d["M"], d["h"]
    args = list(ARM_ARGS)
    par = list(ARM_PARAMS)
    hinge = ["b", "g"]
    rates = ["b", "g", "bd", "gd"]
    upper = [M[i, j] for i in range(8) for j in range(i, 8)]        # symmetric: upper triangle
    parts = [
        '"""GENERATED by ``python -m flexfmu.flight.derive3d`` (see flexfmu/flight/derive3d.py):\n'
        'one arm of the flexible 3D multirotor. Do not edit.\n\n'
        'arm_mass: the upper triangle (row-major) of the arm\'s 8x8 share of the mass matrix over\n'
        '(v, w, beta\'\', gamma\'\') in its local frame (e_r, e_t, z_B); arm_rhs: its 8 right-hand\n'
        'sides there (generalised forces minus velocity terms, Boltzmann-Hamel form of\n'
        'Lagrange\'s equations); arm_condensed: the arm\'s share of the Schur complement in body\n'
        'axes in the compact form checked against the Lagrangian (S upper 21, r 6) and its back\n'
        'substitution (h_k / c_k 2, b_k / c_k 12).\n"""\n'
        "from math import cos, sin\n\n"
        f"ARM_ARGS = {tuple(args)!r}\n"
        f"ARM_PARAMS = {tuple(par)!r}\n\n",
        _emit("arm_mass", hinge + ["m_a", "J_a", "l_h", "l_a"], upper),
        _emit("arm_rhs", args + par, list(h)),
        _emit_condensed(),
        _emit("arm_kinetic", ["vx", "vy", "vz", "wx", "wy", "wz"] + rates + ["m_a", "J_a", "l_h", "l_a"],
              [d["T"]]),
        _emit("arm_motor", hinge + ["l_h", "l_a"], list(d["r"])),
        _emit("arm_axis", hinge + ["alpha"], list(d["n"])),
    ]
    src = "\n\n".join(parts).replace("math.", "")
    path.write_text(src)
    return src


if __name__ == "__main__":  # pragma: no cover
    print(textwrap.shorten(str(generate()), 200))
    print(f"wrote {GENERATED}")
