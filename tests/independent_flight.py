"""An independent simulator of the flexible craft, written apart from the project's sympy
Lagrangian (projected Newton-Euler, Kane's method), with its own PD position and attitude
controller and its own first-order rotor lag: the generator of the flight-diagnosis and
thrust-observer tests on crafts that are not the project's model (other K, c and masses, a
payload on the body, a rotor lag, the manoeuvre early or late in the record)."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

G = 9.81
CF = 12.5e-4                  # thrust per command unit [N] (the rigid preset's c_f)


@dataclass(frozen=True)
class Craft:
    """The physical craft flown here (its truth, not what an observer is told). ``payload`` [kg]
    is a point mass on the body centre (adds to m_b, no inertia of its own)."""

    m_b: float = 0.2
    J_b: float = 0.0021
    m_a: float = 0.13
    J_a: float = 2.4e-5
    l_h: float = 0.077
    l_a: float = 0.231
    K: float = 83.9
    c: float = 0.606
    g: float = G
    payload: float = 0.0

    @classmethod
    def project(cls, **kw) -> "Craft":
        """The project's FlexibleParams (Table 6.1) as a Craft, with ``kw`` replaced."""
        from flexfmu.flight.params import FlexibleParams
        p = FlexibleParams()
        base = cls(m_b=p.m_b, J_b=p.J_b, m_a=p.m_a, J_a=p.J_a, l_h=p.l_h, l_a=p.l_a, K=p.K, c=p.c, g=p.g)
        return replace(base, **kw)

    @property
    def mass(self) -> float:
        return self.m_b + self.payload + 2 * self.m_a


def flex_accelerations(y, f, K, p, drag=0.0):
    """q'' of the craft with two elastic hinges, by projected Newton-Euler (Kane's method), written
    here apart from the project's sympy Lagrangian: q = (x, z, phi, beta1, beta2); a point body
    (m_b, J_b) at (x, z); per arm i (side s = -1 for arm 1, +1 for arm 2) a rigid link from the
    hinge at body (s l_h, 0) to the motor at r = (s (l_h + l_a cos beta), l_a sin beta) in body
    axes, carrying m_a (and J_a about the motor) at its tip, its absolute rate phi' + s beta';
    the thrust f_i at the motor along the arm's normal R(phi) (-s sin beta, cos beta); the hinge
    a torsional spring K and damper c (generalised force -K beta - c beta' on beta). Per point
    mass, its velocity Jacobian J_p and velocity-product acceleration a_b = J_p' q' give
    (sum m J_p^T J_p + ...) q'' = sum J_p^T (F - m a_b) + hinge terms. ``p.payload`` (if any)
    adds to the body's point mass; ``drag`` [N s/m]: a force -drag v on the body centre (air
    drag of the frame, which the project's airframes do not have)."""
    return np.array(_accelerations(np.asarray(y, dtype=float).tolist(), [float(v) for v in f], K, p, drag))


def _accelerations(y, f, K, p, drag):
    """:func:`flex_accelerations` on floats: ``y`` (at least 10) and ``f`` (2) as lists, q'' as a list."""
    x, z, ph, b1, b2, vx, vz, om, bd1, bd2 = y[:10]
    cp, sp = math.cos(ph), math.sin(ph)
    mb = p.m_b + getattr(p, "payload", 0.0)
    ma, la, g = p.m_a, p.l_a, p.g
    # written out in scalars (the same terms as the matrix form in the docstring, 3x faster):
    # Jp's columns are e_x, e_z, c2 = R (-r_z, r_x) for phi and c3 = R r_beta for beta_i
    Mm = [[0.0] * 5 for _ in range(5)]
    Mm[0][0] = Mm[1][1] = mb
    Mm[2][2] = p.J_b
    Q = [-drag * vx, -mb * g - drag * vz, 0.0, -K * b1 - p.c * bd1, -K * b2 - p.c * bd2]
    for i, (s, b, bd) in enumerate(((-1.0, b1, bd1), (1.0, b2, bd2))):
        j = 3 + i
        cb, sb = math.cos(b), math.sin(b)
        rx, rz = s * (p.l_h + la * cb), la * sb                 # motor in body axes
        rbx, rbz = -s * la * sb, la * cb                        # d r / d beta
        rbbx, rbbz = -s * la * cb, -la * sb
        c2 = (cp * -rz - sp * rx, sp * -rz + cp * rx)          # d/dphi of R r
        c3 = (cp * rbx - sp * rbz, sp * rbx + cp * rbz)
        bx = -rx * om * om + 2.0 * om * bd * -rbz + rbbx * bd * bd    # a_b in body axes
        bz = -rz * om * om + 2.0 * om * bd * rbx + rbbz * bd * bd
        ab = (cp * bx - sp * bz, sp * bx + cp * bz)
        nx, nz = cp * -s * sb - sp * cb, sp * -s * sb + cp * cb   # thrust direction
        fi = f[i]
        Fx, Fz = fi * nx - ma * ab[0], fi * nz - ma * g - ma * ab[1]
        # m_a Jp^T Jp + J_a jw jw^T (jw = e_phi + s e_beta_i) and Jp^T (F - m_a a_b)
        d22, d23, d33 = c2[0] * c2[0] + c2[1] * c2[1], c2[0] * c3[0] + c2[1] * c3[1], c3[0] * c3[0] + c3[1] * c3[1]
        Mm[0][0] += ma
        Mm[1][1] += ma
        Mm[0][2] += ma * c2[0]
        Mm[1][2] += ma * c2[1]
        Mm[0][j] += ma * c3[0]
        Mm[1][j] += ma * c3[1]
        Mm[2][2] += ma * d22 + p.J_a
        Mm[2][j] += ma * d23 + p.J_a * s
        Mm[j][j] += ma * d33 + p.J_a
        Q[0] += Fx
        Q[1] += Fz
        Q[2] += c2[0] * Fx + c2[1] * Fz
        Q[j] += c3[0] * Fx + c3[1] * Fz
    return _solve(Mm, Q)


def _solve(Mm, Q):
    """M^-1 Q for the symmetric mass matrix of :func:`flex_accelerations` (its upper triangle):
    a linear solve, no physics. Its (x, z) block is diagonal (the translations do not couple),
    so the block is eliminated (Schur complement) and the remaining 3x3 system solved by its
    adjugate: ``numpy.linalg.solve``'s numbers to round-off (7e-16 relative on 2,000 random
    matrices of this pattern), without its per-call overhead (a 4 s flight makes 36,000 solves)."""
    m0, m1 = Mm[0][0], Mm[1][1]
    a2, a3, a4 = Mm[0][2], Mm[0][3], Mm[0][4]
    b2, b3, b4 = Mm[1][2], Mm[1][3], Mm[1][4]
    i0, i1 = 1.0 / m0, 1.0 / m1
    s22 = Mm[2][2] - a2 * a2 * i0 - b2 * b2 * i1
    s23 = Mm[2][3] - a2 * a3 * i0 - b2 * b3 * i1
    s24 = Mm[2][4] - a2 * a4 * i0 - b2 * b4 * i1
    s33 = Mm[3][3] - a3 * a3 * i0 - b3 * b3 * i1
    s34 = Mm[3][4] - a3 * a4 * i0 - b3 * b4 * i1
    s44 = Mm[4][4] - a4 * a4 * i0 - b4 * b4 * i1
    q0, q1 = Q[0] * i0, Q[1] * i1
    r2, r3, r4 = Q[2] - a2 * q0 - b2 * q1, Q[3] - a3 * q0 - b3 * q1, Q[4] - a4 * q0 - b4 * q1
    c22, c23, c24 = s33 * s44 - s34 * s34, s24 * s34 - s23 * s44, s23 * s34 - s24 * s33
    c33, c34, c44 = s22 * s44 - s24 * s24, s23 * s24 - s22 * s34, s22 * s33 - s23 * s23
    idet = 1.0 / (s22 * c22 + s23 * c23 + s24 * c24)
    x2 = (c22 * r2 + c23 * r3 + c24 * r4) * idet
    x3 = (c23 * r2 + c33 * r3 + c34 * r4) * idet
    x4 = (c24 * r2 + c34 * r3 + c44 * r4) * idet
    return [q0 - (a2 * x2 + a3 * x3 + a4 * x4) * i0, q1 - (b2 * x2 + b3 * x3 + b4 * x4) * i1, x2, x3, x4]


def gauge_sensitivity(m_cal=0.15):
    """Arm voltage per hinge moment [V/(N m)]: the gauges' calibration, the project's bridge chain
    (design 2, 5 V, gain 1) evaluated once at a hover-like moment (linear to 1e-5 over 0.1-0.2 N m)."""
    from flexfmu.sensing import beam
    from flexfmu.sensing.bridge import ReadoutParams, bridge_output
    from flexfmu.sensing.gauge import gauge_resistance_change
    d = beam.design("design2")
    top, bottom = gauge_resistance_change(beam.moment_to_strain(np.array([m_cal]), d), d.GF)
    return float(bridge_output(top, bottom, ReadoutParams(excitation=5.0, gain=1.0))[0]) / m_cal


def flex_flight(K=None, T=3.0, dt=1e-3, sub=5, seed=0, dither=50.0, craft: Craft | None = None,
                move=0.2, climb=0.0, t_move=0.3, d_move=2.0, tau=0.0, sens_scale=1.0, smooth=False,
                k=(1.0, 1.0), drag=0.0):
    """A hover-and-move flight of the flexible craft of :func:`flex_accelerations`: PD position
    and attitude control (the rigid equivalent's m, J, L of the true craft: a trimmed controller)
    at 1 kHz towards a 1 - cos move of ``move`` [m] sideways and ``climb`` [m] up from ``t_move``
    over ``d_move`` [s] (``move``, ``climb``: the final offsets; ``smooth``: a minimum-jerk
    quintic instead, whose acceleration starts and ends at 0), plus a collective 5-30 Hz multisine of ``dither`` rms on both commands
    (faded in over 0.2 s), commands held over each step (RK4, ``sub`` substeps). ``tau`` [s]: a
    first-order lag of each rotor's thrust behind k_i c_f u_i (a state integrated with the rest;
    ``k``: the rotors' thrust factors); ``drag``: see :func:`flex_accelerations`. The
    hinges and thrusts start at rest in the hover. ``craft``: the truth (default the project's
    Table 6.1 craft with hinge stiffness ``K``). Outputs at t_i (the state there; accelerations
    with the thrust that acted just before t_i): pose, gyro (phi'), the body centre's specific force in body axes,
    the hinge moments K beta + c beta' and the clean voltages (``sens_scale`` x the bench
    sensitivity x moment). Returns a dict of arrays (``f1``, ``f2``: without lag the thrust held
    over [t_i, t_i+1], with lag the thrust state at t_i)."""
    p = craft or Craft.project(**({} if K is None else {"K": K}))
    K = p.K
    m = p.mass
    Jt = p.J_b + 2 * (p.J_a + p.m_a * (p.l_h + p.l_a) ** 2)
    L = p.l_h + p.l_a
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T + dt / 2, dt)
    freqs = np.geomspace(5.0, 30.0, 24)
    ms = np.sum(np.sin(2 * np.pi * freqs[:, None] * t[None, :] + rng.uniform(0, 2 * np.pi, (24, 1))), axis=0)
    ms = dither * ms / np.sqrt(np.mean(ms * ms)) * np.clip(t / 0.2, 0.0, 1.0)
    s_ = np.clip((t - t_move) / d_move, 0, 1)
    shape = 2 * s_ ** 3 * (10 - 15 * s_ + 6 * s_ * s_) if smooth else 1 - np.cos(np.pi * s_)
    x_ref, z_ref = 1.0 + 0.5 * move * shape, 1.0 + 0.5 * climb * shape
    b0 = 0.0
    for _ in range(50):                      # static hover: K b = l_a f - m_a g l_a cos b, 2 f cos b = m g
        b0 = (p.l_a * m * p.g / (2 * math.cos(b0)) - p.m_a * p.g * p.l_a * math.cos(b0)) / K
    f_h = m * p.g / (2 * math.cos(b0))
    # the state as a list of floats: the RK4 below does numpy's elementwise operations, in the
    # same order, on scalars (a 12-element array costs more in numpy's overhead than it computes)
    y = [1.0, 1.0, 0.0, b0, b0, 0.0, 0.0, 0.0, 0.0, 0.0, f_h, f_h]

    def deriv(y, fc):
        fr = y[10:12] if tau > 0 else fc
        lag = [(fc[0] - y[10]) / tau, (fc[1] - y[11]) / tau] if tau > 0 else [0.0, 0.0]
        return y[5:10] + _accelerations(y, fr, K, p, drag) + lag

    n = len(t)
    st, acc, u, f = np.empty((n, 12)), np.empty((n, 5)), np.empty((n, 2)), np.empty((n, 2))
    for i, tt in enumerate(t):
        x, z, phi, vx, vz, om = y[0], y[1], y[2], y[5], y[6], y[7]
        ax_d = 4.0 * (x_ref[i] - x) - 4.0 * vx
        az_d = 4.0 * (z_ref[i] - z) - 4.0 * vz + G
        Td = m * math.hypot(ax_d, az_d)
        torque = Jt * (144.0 * (math.atan2(-ax_d, az_d) - phi) - 24.0 * om)
        u[i] = (Td / 2 - torque / (2 * L)) / CF + ms[i], (Td / 2 + torque / (2 * L)) / CF + ms[i]
        fc = (CF * np.asarray(k) * u[i]).tolist()
        if tau <= 0:                   # no lag: the thrust c_f u_i is held over [t_i, t_i+1]; the
            y[10:12] = fc              # outputs at t_i saw the one that ended at t_i
            f[i] = fc
            acc[i] = _accelerations(y, (f[i - 1] if i else f[0]).tolist(), K, p, drag)
        else:                          # lag: the thrust state at t_i
            f[i] = y[10:12]
            acc[i] = _accelerations(y, y[10:12], K, p, drag)
        st[i] = y
        h = dt / sub
        hh, h6 = 0.5 * h, h / 6
        for _ in range(sub):
            k_1 = deriv(y, fc)
            k_2 = deriv([a + hh * b for a, b in zip(y, k_1)], fc)
            k_3 = deriv([a + hh * b for a, b in zip(y, k_2)], fc)
            k_4 = deriv([a + h * b for a, b in zip(y, k_3)], fc)
            y = [a + h6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k_1, k_2, k_3, k_4)]
    phi = st[:, 2]
    cp, sp = np.cos(phi), np.sin(phi)
    mom = K * st[:, 3:5] + p.c * st[:, 8:10]
    sens = sens_scale * gauge_sensitivity()
    return {"t": t, "u1": u[:, 0], "u2": u[:, 1], "f1": f[:, 0], "f2": f[:, 1], "beta0": b0, "state": st[:, :10],
            "x": st[:, 0], "z": st[:, 1], "phi": phi, "gyro": st[:, 7],
            "acc_x": cp * acc[:, 0] + sp * (acc[:, 1] + G), "acc_z": -sp * acc[:, 0] + cp * (acc[:, 1] + G),
            "moment1": mom[:, 0], "moment2": mom[:, 1], "v1": sens * mom[:, 0], "v2": sens * mom[:, 1]}
