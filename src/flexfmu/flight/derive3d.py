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


def _condensed():
    """Symbolic one-arm contribution to the Schur complement, in body axes.

    In placeholders ``m_ij`` (the arm's local 8x8 mass share, symmetric) and ``h_i`` (its
    local right-hand side) and the arm's azimuth (``cpsi``, ``spsi``): with the local blocks
    A (6x6), B (6x2), C (2x2) and T6 = diag(P, P), P = Rz(psi),

        S_i = T6 (A - B C^-1 B^T) T6^T,  r_i = T6 (h_6 - B C^-1 h_2),
        and for the back substitution  C^-1 h_2  and  W_i = T6 B C^-1,

    so theta_i'' = C^-1 h_2 - W_i^T u'. Returns (S upper triangle 21, r 6, Ch 2, W 12)."""
    cp, sp_ = sp.symbols("cpsi spsi", real=True)
    m = sp.Matrix(8, 8, lambda i, j: sp.Symbol(f"m{min(i, j)}{max(i, j)}", real=True))
    hv = sp.Matrix([sp.Symbol(f"h{i}", real=True) for i in range(8)])
    A, B, C = m[:6, :6], m[:6, 6:], m[6:, 6:]
    det = C[0, 0] * C[1, 1] - C[0, 1] ** 2
    Ci = sp.Matrix([[C[1, 1], -C[0, 1]], [-C[0, 1], C[0, 0]]]) / det
    P = sp.Matrix([[cp, -sp_, 0], [sp_, cp, 0], [0, 0, 1]])
    T6 = sp.diag(P, P)
    BCi = B * Ci
    S = T6 * (A - BCi * B.T) * T6.T
    r = T6 * (hv[:6, 0] - BCi * hv[6:, 0])
    Ch = Ci * hv[6:, 0]
    W = T6 * BCi
    upper = [S[i, j] for i in range(6) for j in range(i, 6)]
    return upper + list(r) + list(Ch) + list(W)


def _emit_condensed(d) -> str:
    """``arm_condensed``: body-axes inputs rotated into the arm's frame, the arm's mass share
    and right-hand side (CSE), then the condensation of :func:`_condensed` (CSE)."""
    args = ["vx", "vy", "vz", "wx", "wy", "wz", "b", "g", "bd", "gd", "Gx", "Gy", "Gz", "f",
            "cpsi", "spsi"] + list(ARM_PARAMS)
    lines = []
    for q in ("v", "w", "G"):                       # local = P^T body
        lines.append(f"    {q}lx = cpsi * {q}x + spsi * {q}y")
        lines.append(f"    {q}ly = -spsi * {q}x + cpsi * {q}y")
        lines.append(f"    {q}lz = {q}z")
    loc = {sp.Symbol(n, real=True): sp.Symbol(n[0] + "l" + n[1:], real=True)
           for n in ("vx", "vy", "vz", "wx", "wy", "wz", "Gx", "Gy", "Gz")}
    M, h = d["M"], d["h"]
    names, exprs = [], []
    for i in range(8):
        for j in range(i, 8):
            names.append(f"m{i}{j}")
            exprs.append(M[i, j].xreplace(loc))
    for i in range(8):
        names.append(f"h{i}")
        exprs.append(h[i].xreplace(loc))
    reps, red = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
    lines += [f"    {s} = {sp.pycode(e, fully_qualified_modules=False)}" for s, e in reps]
    lines += [f"    {n} = {sp.pycode(e, fully_qualified_modules=False)}" for n, e in zip(names, red)]
    out = _condensed()
    reps, red = sp.cse(out, symbols=sp.numbered_symbols("_k"))
    lines += [f"    {s} = {sp.pycode(e, fully_qualified_modules=False)}" for s, e in reps]
    lines.append("    return (" + ", ".join(sp.pycode(e, fully_qualified_modules=False) for e in red) + ")")
    return f"def arm_condensed({', '.join(args)}):\n" + "\n".join(lines) + "\n"


def generate(path: Path = GENERATED) -> str:
    """Derive one arm's terms and write the numeric module; return its source."""
    d = derive_arm()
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
        'axes (S upper 21, r 6) and its back substitution (C^-1 h 2, W 12).\n"""\n'
        "from math import sin, cos\n\n"
        f"ARM_ARGS = {tuple(args)!r}\n"
        f"ARM_PARAMS = {tuple(par)!r}\n\n",
        _emit("arm_mass", hinge + ["m_a", "J_a", "l_h", "l_a"], upper),
        _emit("arm_rhs", args + par, list(h)),
        _emit_condensed(d),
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
