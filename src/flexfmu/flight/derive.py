"""Symbolic derivation of the flexible airframe (thesis 3.4.2) with sympy.

Run ``python -m flexfmu.flight.derive`` to regenerate ``_flexible_eom.py``; the
generated file is committed so that no FMU derives at start-up. A test
re-derives and checks the committed file is up to date.

Model (thesis Eqs. 3.37-3.45, read with Table 6.1):

* generalised coordinates q = (x, z, phi, beta1, beta2) (Eq. 3.38);
* body: mass ``m_b``, inertia ``J_b`` about its centre ``p = (x, z)``;
* hinges at ``-l_h`` (arm 1, left) and ``+l_h`` (arm 2, right) along the
  body x axis;
* arm i: mass ``m_a`` lumped at its motor, ``l_a`` beyond the hinge, with
  inertia ``J_a`` about that point; arm 2 points along body angle
  ``phi + beta2``, arm 1 along ``pi + phi - beta1`` so that a positive
  ``beta`` lifts either tip (interface contract);
* Lagrangian Eq. 3.40: kinetic energy of the three bodies, gravity on each,
  hinge springs ``K beta_i^2 / 2``;
* damping Eq. 3.44: ``-c beta_i'`` on the hinge coordinates only;
* thrust: ``f_i`` perpendicular to arm i at its motor; its generalised force
  follows from virtual work, ``Q = J_i(q)^T n_i f_i`` (the Jacobian of the
  motor position transposed), which replaces the hand-built wrench of
  Eq. 3.43.

Rotation convention: Eq. 3.33, ``R(phi) = [[cos, -sin], [sin, cos]]``
acting on (x, z), i.e. ``phi`` positive counter-clockwise when seen with x to
the right and z up.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import sympy as sp

GENERATED = Path(__file__).with_name("_flexible_eom.py")
PARAMS = ("m_b", "J_b", "m_a", "J_a", "l_h", "l_a", "K", "c", "g")


def _rot(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a)], [sp.sin(a), sp.cos(a)]])


def derive():
    """Return the symbolic pieces of M(q) qdd = h(q, qd) + B(q) f.

    Returns a dict with the coordinate symbols and the matrices ``M`` (5x5),
    ``h`` (5x1: ``-C - G + D``), ``B`` (5x2), the energy ``E`` and the motor
    positions and thrust directions.
    """
    t = sp.symbols("t")
    m_b, J_b, m_a, J_a, l_h, l_a, K, c, g = sp.symbols(" ".join(PARAMS), positive=True)
    names = ("x", "z", "phi", "beta1", "beta2")
    qf = [sp.Function(n)(t) for n in names]
    x, z, phi, b1, b2 = qf
    p = sp.Matrix([x, z])
    R = _rot(phi)
    # arm directions in the body frame; arm 1 points to -x, tip up for beta1 > 0
    a1 = sp.Matrix([-sp.cos(b1), sp.sin(b1)])
    a2 = sp.Matrix([sp.cos(b2), sp.sin(b2)])
    h1 = sp.Matrix([-l_h, 0])
    h2 = sp.Matrix([l_h, 0])
    pm1 = p + R * (h1 + l_a * a1)          # Eq. 3.41b, mass lumped at the motor
    pm2 = p + R * (h2 + l_a * a2)
    w_b = sp.diff(phi, t)
    w1 = sp.diff(phi - b1, t)              # Eq. 3.41a with the sign of arm 1
    w2 = sp.diff(phi + b2, t)
    v = lambda r: sp.diff(r, t)  # noqa: E731
    T = (m_b * (v(p).dot(v(p))) + J_b * w_b**2
         + m_a * v(pm1).dot(v(pm1)) + J_a * w1**2
         + m_a * v(pm2).dot(v(pm2)) + J_a * w2**2) / 2
    U = g * (m_b * z + m_a * pm1[1] + m_a * pm2[1]) + K * (b1**2 + b2**2) / 2
    L = T - U                                                  # Eq. 3.40

    qs = sp.symbols(" ".join(names))
    qds = sp.symbols(" ".join(n + "_d" for n in names))
    qdds = sp.symbols(" ".join(n + "_dd" for n in names))
    subs = {}
    for f, s, sd, sdd in zip(qf, qs, qds, qdds):
        subs[sp.diff(f, t, 2)] = sdd
        subs[sp.diff(f, t)] = sd
        subs[f] = s

    def S(e):
        return e.subs(subs)

    eqs = []
    for f in qf:                                               # Eq. 3.37 LHS
        e = sp.diff(sp.diff(L, sp.diff(f, t)), t) - sp.diff(L, f)
        eqs.append(sp.expand(S(e)))
    M = sp.Matrix(5, 5, lambda i, j: sp.simplify(eqs[i].coeff(qdds[j])))
    rest = sp.Matrix([sp.simplify(eqs[i] - sum(M[i, j] * qdds[j] for j in range(5)))
                      for i in range(5)])                     # C + G
    D = sp.Matrix([0, 0, 0, -c * qds[3], -c * qds[4]])         # Eq. 3.44
    h = -rest + D
    # thrust directions: perpendicular to each arm, toward body +z at beta = 0
    n1 = S(R * sp.Matrix([-sp.sin(-b1), sp.cos(-b1)]))
    n2 = S(R * sp.Matrix([-sp.sin(b2), sp.cos(b2)]))
    P1, P2 = S(pm1), S(pm2)
    J1 = P1.jacobian(sp.Matrix(qs))
    J2 = P2.jacobian(sp.Matrix(qs))
    B = sp.Matrix.hstack(sp.simplify(J1.T * n1), sp.simplify(J2.T * n2))  # virtual work
    E = sp.simplify(S(T + U))
    return dict(q=qs, qd=qds, M=M, h=h, B=B, E=E, P1=P1, P2=P2, n1=n1, n2=n2)


def _emit(name, args, exprs, shape):
    """Python source of a function returning ``exprs`` (flat list) after CSE."""
    reps, red = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
    body = [f"    {s} = {sp.pycode(e, fully_qualified_modules=False)}" for s, e in reps]
    vals = [sp.pycode(e, fully_qualified_modules=False) for e in red]
    if shape is None:
        body.append(f"    return {vals[0]}")
    else:
        rows, cols = shape
        if cols == 1:
            body.append("    return (" + ", ".join(vals) + ("," if rows == 1 else "") + ")")
        else:
            lines = []
            for i in range(rows):
                lines.append("(" + ", ".join(vals[i * cols:(i + 1) * cols]) + ")")
            body.append("    return (" + ",\n            ".join(lines) + ")")
    return f"def {name}({', '.join(args)}):\n" + "\n".join(body) + "\n"


#: layout of :func:`_flexible_eom.stage_terms` (the fast path of flexible.accelerations)
STAGE_TERMS = ("M02", "M03", "M04", "M12", "M13", "M14", "M22", "M23", "M24",
               "h0", "h1", "h2", "h3", "h4", "B00", "B01", "B10", "B11", "B20", "B21", "B30", "B41")


def check_structure(d) -> None:
    """The structure of M and B that the closed-form (Schur complement) solve of
    :func:`flexfmu.flight.flexible.accelerations` relies on, checked on the derivation:
    M[0,1] = M[3,4] = 0, M[0,0] = M[1,1] = m (constant), M[3,3] = M[4,4] = I (constant:
    the arm about its hinge) and B[3,1] = B[4,0] = 0 (each thrust loads its own hinge only)."""
    M, B, q = d["M"], d["B"], d["q"]
    zero = lambda e: sp.simplify(e) == 0  # noqa: E731
    ok = (zero(M[0, 1]) and zero(M[3, 4]) and zero(M[0, 0] - M[1, 1]) and zero(M[3, 3] - M[4, 4])
          and not (M[0, 0].free_symbols | M[3, 3].free_symbols) & set(q)
          and zero(B[3, 1]) and zero(B[4, 0]))
    if not ok:
        raise ValueError("derive: the mass matrix or thrust map lost the two-arm structure the "
                         "closed-form solve in flexible.accelerations assumes (see check_structure)")


def _stage_exprs(d):
    """The entries of :data:`STAGE_TERMS`: the q-dependent upper triangle of M that the
    Schur complement needs, h and the non-zero entries of B, with common subexpressions
    shared across all three (one CSE)."""
    M, h, B = d["M"], d["h"], d["B"]
    return ([M[0, 2], M[0, 3], M[0, 4], M[1, 2], M[1, 3], M[1, 4], M[2, 2], M[2, 3], M[2, 4]]
            + list(h) + [B[0, 0], B[0, 1], B[1, 0], B[1, 1], B[2, 0], B[2, 1], B[3, 0], B[4, 1]])


def generate(path: Path = GENERATED) -> str:
    """Derive the model and write the numeric module; return its source."""
    d = derive()
    check_structure(d)
    q = [str(s) for s in d["q"]]
    qd = [str(s) for s in d["qd"]]
    par = list(PARAMS)
    parts = [
        '"""GENERATED by ``python -m flexfmu.flight.derive`` from the Lagrangian of thesis\n'
        'Eq. 3.40 (see flexfmu/flight/derive.py). Do not edit by hand.\n\n'
        'M(q) qdd = h(q, qd) + B(q) (f1, f2): Eq. 3.42 with D of Eq. 3.44 in h and\n'
        'the thrust wrench of Eq. 3.43 obtained by virtual work in B.\n"""\n'
        "from math import sin, cos\n\n"
        f"PARAMS = {tuple(par)!r}\n\n",
        _emit("mass_matrix", q + par, list(d["M"]), (5, 5)),
        _emit("bias", q + qd + par, list(d["h"]), (5, 1)),
        _emit("thrust_map", q + par, list(d["B"]), (5, 2)),
        _emit("mass_constants", par, [d["M"][0, 0], d["M"][3, 3]], (2, 1)),
        _emit("stage_terms", q + qd + par, _stage_exprs(d), (len(STAGE_TERMS), 1)),
        _emit("energy", q + qd + par, [d["E"]], None),
        _emit("motor_positions", q + par, list(d["P1"]) + list(d["P2"]), (4, 1)),
        _emit("thrust_directions", q + par, list(d["n1"]) + list(d["n2"]), (4, 1)),
    ]
    src = "\n\n".join(parts)
    src = src.replace("math.", "")
    path.write_text(src)
    return src


if __name__ == "__main__":  # pragma: no cover
    print(textwrap.shorten(str(generate()), 200))
    print(f"wrote {GENERATED}")
