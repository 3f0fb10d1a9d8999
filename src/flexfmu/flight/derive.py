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

import ast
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


#: the coordinates and rates the equations of motion depend on (not x, z, x', z': the craft's
#: equations are invariant under translation and carry no drag; :func:`check_structure`)
STAGE_ARGS = ("phi", "beta1", "beta2", "phi_d", "beta1_d", "beta2_d")
#: the generated stage functions' inputs after :data:`STAGE_ARGS`: the thrusts and the external
#: load (fx, fz in world axes on the body centre, a moment on the body; Q_ext = (fx, fz, m, 0, 0))
STAGE_INPUTS = ("f1", "f2", "fx_ext", "fz_ext", "m_ext")


def check_structure(d) -> None:
    """The structure of M, h and B that the closed-form (Schur complement) solve of
    :func:`_flexible_eom.stage_functions` relies on, checked on the derivation:
    M[0,1] = M[3,4] = 0, M[0,0] = M[1,1] = m (constant), M[3,3] = M[4,4] = I (constant:
    the arm about its hinge), B[3,1] = B[4,0] = 0 (each thrust loads its own hinge only), and
    M, h, B free of x, z, x', z' (the stage functions take only :data:`STAGE_ARGS`)."""
    M, B, h, q, qd = d["M"], d["B"], d["h"], d["q"], d["qd"]
    zero = lambda e: sp.simplify(e) == 0  # noqa: E731
    ok = (zero(M[0, 1]) and zero(M[3, 4]) and zero(M[0, 0] - M[1, 1]) and zero(M[3, 3] - M[4, 4])
          and not (M[0, 0].free_symbols | M[3, 3].free_symbols) & set(q)
          and zero(B[3, 1]) and zero(B[4, 0])
          and not (M.free_symbols | h.free_symbols | B.free_symbols) & {q[0], q[1], qd[0], qd[1]})
    if not ok:
        raise ValueError("derive: the mass matrix or thrust map lost the two-arm structure the "
                         "closed-form solve in _flexible_eom.stage_functions assumes (see check_structure)")


def _hoist(exprs, params, consts):
    """``exprs`` with every parameter-only subexpression (of more than one symbol or number)
    replaced by a symbol ``_kN``; ``consts`` (expression -> symbol, shared between calls)
    collects them, so that the generated factory computes them once per parameter set.
    ``params``: the parameters' names."""
    P = {s for e in exprs for s in e.free_symbols if s.name in params}

    def const(e):
        if e not in consts:
            consts[e] = sp.Symbol(f"_k{len(consts)}")
        return consts[e]

    def walk(e):
        if not e.args:
            return e
        if e.free_symbols <= P:
            return const(e)
        if e.is_Add or e.is_Mul:
            pa = [a for a in e.args if a.free_symbols <= P]
            rest = [walk(a) for a in e.args if not a.free_symbols <= P]
            if len(pa) > 1 or (pa and pa[0].args):
                pa = [const(e.func(*pa))]
            return e.func(*pa, *rest)
        return e.func(*[walk(a) for a in e.args])

    return [walk(e) for e in exprs]


def _rates_form(e, qd):
    """``e`` written in the arms' absolute angular rates W1 = phi' - beta1', W2 = phi' + beta2'
    (Eq. 3.41a) where that is shorter: the centrifugal terms of the body rows are then
    W_i^2 times a direction instead of three products each."""
    W1, W2 = sp.symbols("W1 W2")
    _, _, phi_d, b1d, b2d = qd
    alt = sp.expand(e.subs({b1d: phi_d - W1, b2d: W2 - phi_d}))
    alt = sp.factor_terms(sp.collect(alt, [W1**2, W2**2, phi_d**2]))
    return alt if sp.count_ops(alt) < sp.count_ops(e) else e


#: the symbols of the closed-form solve: the entries of M it reads (the body-hinge and body-pitch
#: couplings of the translation) and of the reduced matrix T (:func:`reduced_matrix`)
_M_ENTRIES = ("M02", "M03", "M04", "M12", "M13", "M14")
_T_ENTRIES = ("T00", "T01", "T02", "T12")


def reduced_matrix(M):
    """The Schur complement of M's translation block m 1 (rows x, z), on (phi, beta1, beta2):

        T = M_rr - M_rt M_rt^T / m,

    simplified (trigsimp: the arm's unit direction, sin^2 + cos^2 = 1, and the angle sums), as a
    dict (i, j) -> expression for i <= j. T is the inertia the hinges and the pitch see once the
    body's translation is eliminated: it does not depend on phi (the craft's inertia rotates with
    it), its hinge diagonal T11 = T22 is a constant (each arm's mass at a fixed distance from its
    hinge) and T12 holds cos(beta1 + beta2) (the two arms' mass pulling on the shared body).
    Checked here: T free of x, z, phi, and T11 = T22 constant (what :func:`_solve_lines` takes)."""
    m = M[0, 0]
    R = (2, 3, 4)
    T = {}
    for a in range(3):
        for b in range(a, 3):
            i, j = R[a], R[b]
            e = sp.trigsimp(sp.expand(M[i, j] - (M[i, 0] * M[j, 0] + M[i, 1] * M[j, 1]) / m))
            e = sp.expand(e)
            T[a, b] = sp.collect(e, sorted(e.atoms(sp.sin, sp.cos), key=str), evaluate=True)
    q = {s for e in M for s in e.free_symbols} - set(sp.symbols(" ".join(PARAMS), positive=True))
    if (not sp.simplify(T[1, 1] - T[2, 2]) == 0 or T[1, 1].free_symbols & q
            or any(sp.Symbol(n) in e.free_symbols for e in T.values() for n in ("x", "z", "phi"))):
        raise ValueError("derive: the reduced matrix of the hinges and pitch lost the structure "
                         "_solve_lines assumes (T11 = T22 constant, T free of x, z, phi)")
    return T


def gravity_is_uniform(d):
    """h without its gravity terms, h.subs(g, 0), after checking that they are -g M[:, 1]: each
    body's weight -m_k g on its height z_k does the virtual work -g m_k dz_k/dq_i, and M[i, 1] =
    sum_k m_k dz_k/dq_i (every height moves one for one with z), so M^-1 of the weights is exactly
    (0, -g, 0, 0, 0): the closures solve without them and subtract g from z''."""
    M, h = d["M"], d["h"]
    g = sp.Symbol("g", positive=True)
    h0 = h.subs(g, 0)
    if any(sp.simplify(h[i] - h0[i] + g * M[i, 1]) != 0 for i in range(5)):
        raise ValueError("derive: the gravity terms of h are not -g M[:, 1] (uniform gravity)")
    return h0


def _solve_lines(rhs_sets, im, t, tt, gravity=0):
    """The closed-form solve of M a = r as assignments (name, expression), eliminating the
    translation block m 1 first (the body coordinates x, z: M[0:2, 0:2] = m 1):

        g = r_r - M_rt (r_t / m),   T a_r = g,   a_t = (r_t - M_rt^T a_r) / m,

    with r = (phi, beta1, beta2), t = (x, z) and T = :func:`reduced_matrix` (symbols T00, T01,
    T02, T12; T11 = T22 = ``t``, a constant, ``tt`` = t^2), solved by its cofactors; one
    factorisation for every right-hand side of ``rhs_sets`` (lists of 5 expressions, names
    prefixed a, u, v, ...). ``gravity`` is subtracted from the z acceleration of the first set:
    its right-hand side leaves out the weights, which M^-1 turns into exactly (0, -g, 0, 0, 0)
    (:func:`gravity_is_uniform`). The line ``("det", ...)`` is followed in the emitted code by the
    positive-definiteness check."""
    M02, c0, d0, M12, c1, d1 = sp.symbols(" ".join(_M_ENTRIES))
    T00, T01, T02, T12 = sp.symbols(" ".join(_T_ENTRIES))
    S = sp.Symbol
    Ts = {(0, 0): T00, (0, 1): T01, (0, 2): T02, (1, 1): t, (1, 2): T12, (2, 2): t}
    s = {(i, j): Ts[min(i, j), max(i, j)] for i in range(3) for j in range(3)}
    cof = {(0, 0): tt - T12 ** 2, (0, 1): s[0, 2] * s[1, 2] - s[0, 1] * t,
           (0, 2): s[0, 1] * s[1, 2] - s[0, 2] * t, (1, 1): s[0, 0] * t - s[0, 2] ** 2,
           (1, 2): s[0, 1] * s[0, 2] - s[0, 0] * s[1, 2], (2, 2): s[0, 0] * t - s[0, 1] ** 2}
    lines = [(f"q{i}{j}", v) for (i, j), v in cof.items() if (i, j) in ((0, 0), (0, 1), (0, 2))]
    q = {(i, j): S(f"q{min(i, j)}{max(i, j)}") for i in range(3) for j in range(3)}
    lines.append(("det", s[0, 0] * q[0, 0] + s[0, 1] * q[0, 1] + s[0, 2] * q[0, 2]))
    lines.append(("CHECK", None))
    lines += [(f"q{i}{j}", v) for (i, j), v in cof.items() if (i, j) in ((1, 1), (1, 2), (2, 2))]
    lines.append(("idet", 1 / S("det")))
    cols = ((M02, M12), (c0, c1), (d0, d1))            # M_rt: the rows phi, beta1, beta2 on (x, z)
    for k, r in enumerate(rhs_sets):
        a = "auvw"[k]
        tx, tz = S(f"{a}x"), S(f"{a}z")
        lines += [(f"{a}x", r[0] * im), (f"{a}z", r[1] * im)]
        gs = [S(f"{a}g{i}") for i in range(3)]
        for i, (mx_, mz_) in enumerate(cols):
            lines.append((f"{a}g{i}", r[2 + i] - (mx_ * tx + mz_ * tz)))
        ar = [S(f"{a}{i}") for i in (2, 3, 4)]
        for i in range(3):
            lines.append((f"{a}{i + 2}", (q[i, 0] * gs[0] + q[i, 1] * gs[1] + q[i, 2] * gs[2]) * S("idet")))
        for row, (ra, (m2, m3, m4)) in enumerate(((r[0], (M02, c0, d0)), (r[1], (M12, c1, d1)))):
            lines.append((f"{a}{row}", (ra - (m2 * ar[0] + m3 * ar[1] + m4 * ar[2])) * im
                          - (gravity if k == 0 and row == 1 else 0)))
    return lines


class _FewerOperations(ast.NodeTransformer):
    """Rewrites of a generated float expression that drop its unary minus operations and
    leave every value the same to the bit (IEEE 754, round to nearest, whose rounding is
    symmetric): (-a) b = -(a b), (-a) + b = b - a, a + (-b) = a - b, a - (-b) = a + b,
    (-a) - b = -(a + b), -(-a) = a. Only the sign of an exact zero can change (-0.0 for
    0.0), which no later sum or product keeps. A negated constant is folded by the compiler
    and kept. Each float operation of CPython allocates its result, so an operation fewer
    is about 100 instructions fewer (docs/flight-integrator.md, "What a step costs")."""

    @staticmethod
    def _neg(n):
        return isinstance(n, ast.UnaryOp) and isinstance(n.op, ast.USub) and not isinstance(n.operand, ast.Constant)

    def visit_UnaryOp(self, node):
        node = self.generic_visit(node)
        if self._neg(node) and self._neg(node.operand):
            return node.operand.operand
        return node

    def visit_BinOp(self, node):
        node = self.generic_visit(node)
        a, b, op, neg = node.left, node.right, node.op, self._neg
        usub = lambda e: ast.UnaryOp(ast.USub(), e)          # noqa: E731
        if isinstance(op, ast.Mult) and (neg(a) or neg(b)):
            if neg(a) and neg(b):
                return ast.BinOp(a.operand, ast.Mult(), b.operand)
            return usub(ast.BinOp(a.operand if neg(a) else a, ast.Mult(), b.operand if neg(b) else b))
        if isinstance(op, ast.Add):
            if neg(b):
                return self.visit_BinOp(ast.BinOp(a, ast.Sub(), b.operand))
            if neg(a):
                return ast.BinOp(b, ast.Sub(), a.operand)
        if isinstance(op, ast.Sub):
            if neg(b):
                return self.visit_BinOp(ast.BinOp(a, ast.Add(), b.operand))
            if neg(a):
                return usub(ast.BinOp(a.operand, ast.Add(), b))
        return node


class _Squares(ast.NodeTransformer):
    """x**2 written x*x (of a name: no expression evaluated twice). Not to the bit: x*x is
    the correctly rounded square, pow(x, 2) of the C library is within about half an ulp of
    it and differs in the last bit for about 1 in 1,200 arguments (measured on glibc); a
    product costs a third of a call to pow."""

    def visit_BinOp(self, node):
        node = self.generic_visit(node)
        if (isinstance(node.op, ast.Pow) and isinstance(node.left, ast.Name)
                and isinstance(node.right, ast.Constant) and node.right.value == 2):
            return ast.BinOp(node.left, ast.Mult(), ast.Name(node.left.id, ast.Load()))
        return node


def _fewer_operations(src: str) -> str:
    """``src`` (a Python float expression) with :class:`_FewerOperations` and :class:`_Squares`
    applied."""
    return ast.unparse(_Squares().visit(_FewerOperations().visit(ast.parse(src, mode="eval"))))


def _stage_source(d) -> str:
    """Source of ``stage_functions(params)``: a factory (parameter-only subexpressions once per
    parameter set) of three closures, the first two on :data:`STAGE_ARGS` and :data:`STAGE_INPUTS`:

    * ``accelerations(...)``: q'' = M^-1 (h + B f + Q_ext) (5 floats);
    * ``accelerations_end(...)``: the same 5 floats to the bit, then S (a tuple: h + B f + Q_ext,
      the state-dependent entries of B, the entries of M and the factorisation of T the solve
      reads);
    * ``accelerations_resolve(S, g1, g2)``: q'' at the same state with the thrusts f1 + g1,
      f2 + g2 (q'' is linear in f: the right-hand side plus B (g1, g2), solved again on the kept
      factorisation; round-off from a fresh evaluation), what the next step's first stage needs
      when the thrusts changed since the step-end outputs.

    The entries of M, T, h + B f + Q_ext and B share one common-subexpression elimination per
    closure; the solve is :func:`_solve_lines` on :func:`reduced_matrix`."""
    M, h, B, qd = d["M"], d["h"], d["B"], d["qd"]
    f1, f2, fx, fz, mx = sp.symbols(" ".join(STAGE_INPUTS))
    W1, W2 = sp.symbols("W1 W2")
    phi_d, b1d, b2d = qd[2], qd[3], qd[4]
    ext = [fx, fz, mx, 0, 0]
    h = gravity_is_uniform(d)                  # h without the weights: q'' - (0, -g, 0, 0, 0)
    r = [_rates_form(h[i], qd) + B[i, 0] * f1 + B[i, 1] * f2 + ext[i] for i in range(5)]
    Ments = [M[0, 2], M[0, 3], M[0, 4], M[1, 2], M[1, 3], M[1, 4]]
    T = reduced_matrix(M)
    Tents = [T[0, 0], T[0, 1], T[0, 2], T[1, 2]]
    Bcols = [[B[i, j] for i in range(5)] for j in range(2)]
    im_s, t_s, tt_s = sp.symbols("_im _t _tt")
    consts: dict = {}
    rhs_syms = [sp.Symbol(f"r{i}") for i in range(5)]
    bsyms = [[sp.Symbol(f"B{i}{j}") if Bcols[j][i] != 0 else 0 for i in range(5)] for j in range(2)]
    bodies = []
    for name, with_thrust in (("accelerations", False), ("accelerations_end", True)):
        named = (list(zip(_M_ENTRIES, Ments)) + list(zip(_T_ENTRIES, Tents))
                 + [(f"r{i}", r[i]) for i in range(5)])
        exprs = _hoist([e for _, e in named], PARAMS, consts)
        reps, red = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
        if with_thrust:
            # B in the same subexpressions, after the same lines: q'' is then the same to the bit
            bn = [(str(bsyms[j][i]), Bcols[j][i]) for j in range(2) for i in range(5) if Bcols[j][i] != 0]
            be = _hoist([e for _, e in bn], PARAMS, consts)
            for sym, e in reps:
                be = [b.xreplace({e: sym}) for b in be]
            named += bn
            red = list(red) + be
        uses_w = {W1, W2} & set().union(*(e.free_symbols for e in red), *(e.free_symbols for _, e in reps))
        lines = []

        def code(e):
            return _fewer_operations(sp.pycode(e, fully_qualified_modules=False))
        if W1 in uses_w:
            lines.append(f"        W1 = {code(phi_d - b1d)}")
        if W2 in uses_w:
            lines.append(f"        W2 = {code(phi_d + b2d)}")
        lines += [f"        {s} = {code(e)}" for s, e in reps]
        lines += [f"        {n} = {code(e)}" for (n, _), e in zip(named, red)]
        solve = _solve_lines([rhs_syms], im_s, t_s, tt_s, gravity=sp.Symbol("g", positive=True))
        for n, e in solve:
            if n == "CHECK":
                lines.append("        if not det > 0.0:\n            raise FlexError(f\"flexible airframe: mass "
                             "matrix not positive definite (Schur determinant {det})\")")
            else:
                lines.append(f"        {n} = {code(e)}")
        outs = ", ".join(f"a{i}" for i in range(5))
        args = ", ".join(STAGE_ARGS + STAGE_INPUTS)
        if with_thrust:
            # what accelerations_resolve needs: r, the state-dependent entries of B, the entries of
            # M and the factorisation of T that the solve reads
            bvar = [n for n, e in bn if e.free_symbols - set(sp.symbols(" ".join(PARAMS), positive=True))]
            keep = ["r0", "r1", "r2", "r3", "r4"] + bvar + list(_M_ENTRIES) + [
                n for n, _ in solve if n.startswith("q") or n == "idet"]
            outs += f", ({', '.join(keep)})"
            # accelerations_resolve(S, g1, g2): q'' at thrusts f1 + g1, f2 + g2 (q'' is linear in f:
            # r + B (g1, g2), then the solve on the kept factorisation)
            rl = [f"        {', '.join(keep)} = S"]
            for i in range(5):
                terms = [f"{code(bsyms[j][i] if bsyms[j][i] == 0 or str(bsyms[j][i]) in bvar else Bcols[j][i])} * g{j + 1}"
                         for j in range(2) if bsyms[j][i] != 0]
                rl.append(f"        r{i} = r{i} + " + (f"({' + '.join(terms)})" if len(terms) > 1 else terms[0]))
            rl += [f"        {n} = {code(e)}" for n, e in solve if n.startswith("a")]
            resolve = ("    def accelerations_resolve(S, g1, g2):\n" + "\n".join(rl)
                       + f"\n        return ({', '.join(f'a{i}' for i in range(5))})\n")
        bodies.append(f"    def {name}({args}):\n" + "\n".join(lines)
                      + f"\n        return ({outs})\n")
    bodies.append(resolve)
    creps, cred = sp.cse(list(consts), symbols=sp.numbered_symbols("_p"))
    head = [f"    {s} = {sp.pycode(e, fully_qualified_modules=False)}" for s, e in creps]
    head += [f"    {s} = {sp.pycode(e, fully_qualified_modules=False)}" for s, e in zip(consts.values(), cred)]
    head.append(f"    _im = 1/({sp.pycode(M[0, 0], fully_qualified_modules=False)})")
    head.append(f"    _t = {sp.pycode(sp.factor(T[1, 1]), fully_qualified_modules=False)}")
    head.append("    _tt = _t*_t")
    doc = ('    """The accelerations of Eq. 3.45 for one parameter set, as closures on\n'
           f'    ({", ".join(STAGE_ARGS + STAGE_INPUTS)}):\n'
           '    accelerations -> q\'\' = M^-1 (h + B f + Q_ext) (5 floats); accelerations_end -> the same\n'
           '    and S, what accelerations_resolve(S, g1, g2) needs for q\'\' at the thrusts f1 + g1, f2 + g2\n'
           '    (the same state; q\'\' is linear in f). M solved in closed form: the translation\n'
           '    eliminated, the reduced T of (phi, beta1, beta2) by its cofactors\n'
           '    (flexfmu.flight.derive.reduced_matrix, _solve_lines)."""\n')
    return (f"def stage_functions({', '.join(PARAMS)}):\n" + doc + "\n".join(head) + "\n\n"
            + "\n".join(bodies) + "\n    return accelerations, accelerations_end, accelerations_resolve\n")


def generate(path: Path = GENERATED, d: dict | None = None) -> str:
    """Derive the model (or take the derivation ``d``) and write the numeric module; return
    its source."""
    d = derive() if d is None else d
    check_structure(d)
    q = [str(s) for s in d["q"]]
    qd = [str(s) for s in d["qd"]]
    par = list(PARAMS)
    parts = [
        '"""GENERATED by ``python -m flexfmu.flight.derive`` from the Lagrangian of thesis\n'
        'Eq. 3.40 (see flexfmu/flight/derive.py). Do not edit by hand.\n\n'
        'M(q) qdd = h(q, qd) + B(q) (f1, f2): Eq. 3.42 with D of Eq. 3.44 in h and\n'
        'the thrust wrench of Eq. 3.43 obtained by virtual work in B.\n"""\n'
        "from math import sin, cos\n\nfrom flexfmu.errors import FlexError\n\n"
        f"PARAMS = {tuple(par)!r}\n\n",
        _emit("mass_matrix", q + par, list(d["M"]), (5, 5)),
        _emit("bias", q + qd + par, list(d["h"]), (5, 1)),
        _emit("thrust_map", q + par, list(d["B"]), (5, 2)),
        _emit("mass_constants", par, [d["M"][0, 0], d["M"][3, 3]], (2, 1)),
        _stage_source(d),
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
