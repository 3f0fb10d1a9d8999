"""The flexible 3D multirotor (flexfmu.flight.flexible3d): the planar model exactly for a two-arm
craft in the plane, the rigid 3D craft as K grows, energy without damping and thrust, the
hover and the hinge modes against an independent Kane model (tests/independent_hexarotor.py),
and the Lawson integrator against plain RK4."""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.flight import flexible3d as f3
from flexfmu.flight import multirotor as mr
from flexfmu.flight.flexible import FlexibleAirframe
from flexfmu.flight.params import C_CONSISTENT, FlexibleParams
from flexfmu.flight.rigid3d import RigidMultirotor
from tests.independent_hexarotor import KaneHexarotor

P2 = FlexibleParams()


def _planar_pair(K_l=200.0):
    """The 3D craft equal to the planar FlexibleAirframe: arm 1 at +x (planar arm 2), arm 2 at
    -x (planar arm 1), no tilt, no drag torque."""
    return f3.Flexible3DParams(N=2, m_b=P2.m_b, J_b=(0.001, P2.J_b, 0.002), m_a=P2.m_a, J_a=P2.J_a,
                               l_h=P2.l_h, l_a=P2.l_a, K_f=P2.K, K_l=K_l, c_f=P2.c, c_l=0.1,
                               alpha=0.0, kappa=0.0)


def _planar_to_3d(p3, q, qd):
    x, z, phi, b1, b2 = q
    # planar phi is counter-clockwise with x right and z up: a rotation by -phi about +y
    return f3.make_state(p3, pos=(x, 0.0, z), q=(math.cos(phi / 2), 0.0, -math.sin(phi / 2), 0.0),
                         beta=[b2, b1], v_world=(qd[0], 0.0, qd[1]), w_body=(0.0, -qd[2], 0.0),
                         beta_dot=[qd[4], qd[3]])


def test_two_arm_craft_in_the_plane_is_the_planar_flexible_airframe():
    p3 = _planar_pair()
    rng = np.random.default_rng(3)
    from flexfmu.flight.flexible import accelerations as planar_acc
    for _ in range(5):                                 # the equations, at random states
        q, qd = rng.normal(size=5) * 0.3, rng.normal(size=5)
        f = rng.uniform(1.0, 4.0, 2)
        a2 = planar_acc(q, qd, f, P2)
        s = _planar_to_3d(p3, q, qd)
        d = f3.derivatives(s, [f[1], f[0]], p3)
        R = f3.rotation(s[3:7])
        V = s[11:17]
        aw = R @ (d[11:14] + np.cross(V[3:], V[:3]))
        got = [aw[0], aw[2], -d[15], d[18], d[17]]
        np.testing.assert_allclose(got, a2, rtol=1e-11, atol=1e-9 * np.abs(a2).max())
        assert np.abs([aw[1], d[14], d[16], d[19], d[20]]).max() < 1e-9 * np.abs(a2).max()
    # the trajectories: same RK4 substeps, 0.3 s of varying thrusts from a deflected, moving state
    planar = FlexibleAirframe(P2, x0=0.2, z0=1.0, phi0=0.1, beta1_0=0.02, beta2_0=-0.01, vx0=0.5,
                              omega0=0.3, h=0.001, integrator="rk4")
    flex = f3.Flexible3DAirframe(p3, method="rk4", start_at_hover=False)
    flex.state = _planar_to_3d(p3, planar.state[:5], planar.state[5:])
    flex.set_step(0.001)
    flex.substeps = planar.substeps
    for k in range(300):
        t = k * 1e-3
        f1, f2 = 2.3 + 0.4 * math.sin(9 * t), 2.3 + 0.3 * math.cos(13 * t)
        planar.step(f1, f2, 1e-3, t)
        flex.step([f2, f1], 1e-3, t)
    x, z, phi, b1, b2 = planar.state[:5]
    s = flex.state
    roll, pitch, yaw = f3.euler_zyx(s[3:7])
    # to the integrators' tolerance: the planar model integrates phi and world velocities, the 3D
    # one a quaternion and body velocities, so their RK4 truncation errors differ (~1e-10 here)
    np.testing.assert_allclose([s[0], s[2], -pitch, s[8], s[7]], [x, z, phi, b1, b2], rtol=0, atol=1e-8)
    assert max(abs(s[1]), abs(roll), abs(yaw), abs(s[9]), abs(s[10])) < 1e-12


def test_energy_is_conserved_without_damping_and_thrust():
    p = f3.Flexible3DParams(c_f=0.0, c_l=0.0)
    rng = np.random.default_rng(5)
    a = f3.Flexible3DAirframe(p, method="rk4", start_at_hover=False)
    a.state = f3.make_state(p, q=f3.quat_from_euler(0.3, -0.2, 1.0), beta=rng.normal(size=6) * 0.02,
                            gamma=rng.normal(size=6) * 0.02, v_world=(0.5, -0.3, 1.0),
                            w_body=(1.0, -2.0, 3.0), beta_dot=rng.normal(size=6),
                            gamma_dot=rng.normal(size=6))
    s0 = a.state.copy()
    E0 = a.energy()
    drifts = []
    a.set_step(1e-3)
    for n in (a.substeps, 2 * a.substeps):     # the drift is RK4's: it falls ~2^4 when the step halves
        a.state = s0.copy()
        a.set_step(1e-3)
        a.substeps = n
        for k in range(100):
            a.step(np.zeros(6), 1e-3, k * 1e-3)
        drifts.append(abs(a.energy() - E0) / abs(E0))
    assert drifts[0] < 1e-7 and drifts[1] < drifts[0] / 10, drifts
    assert np.abs(a.state[7:19] - s0[7:19]).max() > 1e-3       # the arms did swing
    # the energy changes as it should: damping takes energy out
    b = f3.Flexible3DAirframe(p.with_(c_f=0.05, c_l=0.05), method="rk4", start_at_hover=False)
    b.state = a.state.copy()
    E1 = b.energy()
    for k in range(50):
        b.step(np.zeros(6), 1e-3, k * 1e-3)
    assert b.energy() < E1 - 1e-4


def _kane(p: f3.Flexible3DParams) -> KaneHexarotor:
    return KaneHexarotor(p.N, p.m_b, p.J_b, p.m_a, p.J_a, p.l_h, p.l_a, p.K_f, p.K_l, p.c_f, p.c_l,
                         p.alpha, p.kappa, p.psi0, p.g)


def test_hover_equilibrium_matches_the_independent_kane_model():
    p = f3.Flexible3DParams()
    f, beta, gamma = f3.hover_equilibrium(p)
    fk, bk, gk, res = _kane(p).hover()
    assert res < 1e-10
    np.testing.assert_allclose(f, fk, rtol=1e-9)
    np.testing.assert_allclose(beta, bk, rtol=1e-8)
    np.testing.assert_allclose(gamma, gk, rtol=1e-8)
    # what the numbers are: thrust m g / (6 cos alpha) plus what the arms' deflection adds
    assert abs(f[0] - p.total_mass * p.g / (6 * math.cos(p.alpha))) < 1e-3 * f[0]
    # by hand, small angles: the flap hinge carries the thrust's moment minus the motor's weight
    # and the drag torque's component about the flap axis (the rotor axis is tilted toward it):
    # K_f beta = l_a (f cos a - m_a g) - s_i kappa f sin a_i  (s_i sin a_i = sin a for every arm)
    flap = (p.l_a * (f * math.cos(p.alpha) - p.m_a * p.g) - p.spin * p.kappa * f * np.sin(p.alphas)) / p.K_f
    np.testing.assert_allclose(beta, flap, rtol=1e-2)
    # lead-lag: the tangential push and the drag torque's vertical part, alternating with the arms
    lag = -(p.l_a * f * np.sin(p.alphas) + p.spin * p.kappa * f * math.cos(p.alpha)) / p.K_l
    np.testing.assert_allclose(gamma, lag, rtol=1e-2)
    # a tilted hover (10 deg roll) of the fully actuated craft exists and agrees too
    q = f3.quat_from_euler(math.radians(10), 0.0, 0.0)
    ft, bt, gt = f3.hover_equilibrium(p, q=q)
    fkt, bkt, gkt, res = _kane(p).hover(R=f3.rotation(q))
    np.testing.assert_allclose(ft, fkt, rtol=1e-9)
    np.testing.assert_allclose(gt, gkt, rtol=1e-7, atol=1e-12)
    # a quadrotor cannot rest tilted
    with pytest.raises(FlexError, match="cannot be held"):
        f3.hover_equilibrium(f3.from_multirotor(mr.QUADROTOR), q=q)


def _my_linearisation(p, q, beta, gamma, f, eps=1e-6):
    """Central differences of flexible3d in the same minimal coordinates as the Kane model's."""
    N = p.N
    dim = 9 + 4 * N

    def fm(x):
        phi = x[:3]
        th = np.linalg.norm(phi)
        dq = (math.cos(th / 2), *(np.sin(th / 2) * phi / th if th > 0 else np.zeros(3)))
        qw, qx, qy, qz = q
        aw, ax, ay, az = dq
        qq = (qw * aw - qx * ax - qy * ay - qz * az, qw * ax + qx * aw + qy * az - qz * ay,
              qw * ay - qx * az + qy * aw + qz * ax, qw * az + qx * ay - qy * ax + qz * aw)
        s = f3.make_state(p, q=qq, beta=beta + x[3:3 + N], gamma=gamma + x[3 + N:3 + 2 * N],
                          w_body=x[6 + 2 * N:9 + 2 * N], beta_dot=x[9 + 2 * N:9 + 3 * N],
                          gamma_dot=x[9 + 3 * N:])
        s[7 + 2 * N:10 + 2 * N] = x[3 + 2 * N:6 + 2 * N]      # body velocity (= world at R = I)
        ud, bdd, gdd = f3.accelerations(s, f, p)
        return np.concatenate([x[6 + 2 * N:9 + 2 * N], x[9 + 2 * N:], ud, bdd, gdd])

    J = np.empty((dim, dim))
    for k in range(dim):
        dx = np.zeros(dim)
        dx[k] = eps
        J[:, k] = (fm(dx) - fm(-dx)) / (2 * eps)
    return J


def _oscillatory(J):
    ev = np.linalg.eigvals(J)
    ev = ev[ev.imag > 1.0]
    return ev[np.argsort(ev.imag)]


def test_hinge_modes_match_the_independent_linearisation():
    p = f3.Flexible3DParams(c_f=C_CONSISTENT, c_l=C_CONSISTENT)
    f, beta, gamma = f3.hover_equilibrium(p)
    J_kane = _kane(p).linearisation(np.eye(3), beta, gamma, f)
    ev_kane = _oscillatory(J_kane)
    ev_mine = _oscillatory(_my_linearisation(p, (1.0, 0, 0, 0), beta, gamma, f))
    assert len(ev_kane) == len(ev_mine) == 12                 # 2N hinge modes, underdamped
    np.testing.assert_allclose(ev_mine, ev_kane, rtol=1e-6)
    # the undamped spring-only modes of hinge_modes (mass matrix, body eliminated) are within
    # 1 % of the full linearisation's (the rest: thrust and gravity on the deflected arms)
    w = f3.hinge_modes(p, beta, gamma)
    np.testing.assert_allclose(w, np.sort(np.abs(ev_kane)), rtol=1e-2)
    # by hand, undeformed: the collective flap (all arms up, the body heaving down) has
    # I = m_a l_a^2 + J_a - N (m_a l_a)^2 / m  per arm
    I = p.m_a * p.l_a**2 + p.J_a - p.N * (p.m_a * p.l_a) ** 2 / p.total_mass
    w0 = f3.hinge_modes(p)
    assert np.min(np.abs(w0 - math.sqrt(p.K_f / I))) < 1e-9 * w0.max()


def test_flexible_craft_follows_the_independent_kane_model_in_a_manoeuvre():
    p = f3.Flexible3DParams(c_f=C_CONSISTENT, c_l=C_CONSISTENT)
    kane = _kane(p)
    v0, w0 = np.array([1.0, -0.5, 0.3]), np.array([0.4, -0.3, 1.0])
    a = f3.Flexible3DAirframe(p, method="rk4", pos=(0.0, 0.0, 1.0), v_world=v0, w_body=w0)
    y = kane.state(np.array([0.0, 0.0, 1.0]), np.eye(3), a.state[7:13], a.state[13:19], v=v0, w=w0)
    f0 = f3.hover_equilibrium(p)[0]
    h, n = 2e-3, 2
    a.set_step(h)
    a.substeps = n
    for k in range(100):                                  # 0.2 s: each rotor its own thrust history
        t = k * h
        f = f0 * (1 + 0.3 * np.sin(2 * np.pi * (2 + np.arange(6)) * t + np.arange(6)))
        a.step(f, h, t)
        y = kane.step(y, f, h, n)
    s = a.state
    R_mine = f3.rotation(s[3:7])
    assert np.abs(s[:3] - y[:3]).max() < 1e-9
    assert np.abs(R_mine - y[3:12].reshape(3, 3)).max() < 1e-9
    assert np.abs(s[7:19] - y[12:24]).max() < 1e-9             # beta, gamma
    assert np.abs(R_mine @ s[19:22] - y[24:27]).max() < 1e-8      # velocity
    assert np.abs(s[:3] - [0, 0, 1]).max() > 0.1                 # it did move
    assert mr.rotation_angle(R_mine, np.eye(3)) > 0.1                   # and turned
    assert np.ptp(s[7:13]) > 1e-3                                # the arms did bend apart


def _rigid_error(K, T=0.2):
    mp = mr.FIBERTHEX
    p = f3.from_multirotor(mp, K_f=K, c_f=2 * 0.05 * math.sqrt(K * 0.003))
    h = 1e-3
    flex = f3.Flexible3DAirframe(p, pos=(0, 0, 1), h=h)
    flex.substeps = math.ceil(f3.fastest_rates(p)[0] * h / 1.5)   # resolved: the limit, not the integrator
    rig = RigidMultirotor(mp, position=(0, 0, 1))
    f0 = mr.hover_thrusts(mp)
    err = mom = 0.0
    for k in range(int(round(T / h))):
        t = k * h
        f = f0 * (1 + 0.2 * (1 - np.cos(2 * np.pi * 3 * t)) * np.cos(np.arange(6)))   # smooth start
        flex.step(f, h, t)
        rig.step(f, h, t)
        of, orr = flex.outputs(f), rig.outputs(f)
        err = max(err, max(abs(of[k_] - orr[k_]) for k_ in ("x", "y", "z", "roll", "pitch", "yaw")))
        mom = max(mom, max(abs(of[f"moment{i}"] - orr[f"moment{i}"]) for i in range(1, 7)))
    return err, mom


def test_stiff_arms_become_the_rigid_3d_craft():
    e3, m3 = _rigid_error(1e3)
    e4, m4 = _rigid_error(1e4)
    assert e4 < 0.15 * e3 and e4 < 1e-6, (e3, e4)       # pose error ~ 1/K
    # the hinge moment K beta + c beta' becomes the rigid craft's Newton-Euler moment to 0.05 %
    # of the hover's 0.40 N m; what stays at any K is the ringing each held-thrust step of the
    # staircase excites (a step of df rings with amplitude ~ l_a df, independent of K)
    assert m4 < 2e-4 and m3 < 2e-4, (m3, m4)


def test_lawson_integrator_agrees_with_fine_rk4():
    p = f3.Flexible3DParams()
    f0 = f3.hover_equilibrium(p)[0]
    ref = f3.Flexible3DAirframe(p, method="rk4")
    law = f3.Flexible3DAirframe(p)
    for k in range(50):                             # 0.5 s in 10 ms communication steps
        f = f0 * (1 + 0.1 * np.sin(2 * np.pi * 2 * k * 0.01 + np.arange(6)))
        for j in range(10):
            ref.step(f, 1e-3)
        law.step(f, 1e-2)
    assert law.substeps == 2
    assert np.abs(law.state[:3] - ref.state[:3]).max() < 2e-4
    assert np.abs(law.state[7:19] - ref.state[7:19]).max() < 5e-6     # 0.1 % of the hover deflection


def test_lag_stiffness_follows_the_section():
    from flexfmu.sensing import beam
    assert f3.lag_stiffness(83.9) == pytest.approx(83.9)                  # design 2 is square
    tall = beam.design("design2", b=0.013, d=0.026)                       # twice as high as wide
    assert f3.lag_stiffness(100.0, tall) == pytest.approx(25.0)
    with pytest.raises(FlexError, match="h_r"):
        f3.from_multirotor(mr.FIBERTHEX.with_(h_r=0.02))


def test_clear_errors():
    from flexfmu.errors import SimulationError
    with pytest.raises(FlexError, match="K_f"):
        f3.Flexible3DParams(K_f=0.0)
    with pytest.raises(FlexError, match="spins has 2 entries"):
        f3.Flexible3DParams(spins=(1.0, -1.0))
    with pytest.raises(FlexError, match="method"):
        f3.Flexible3DAirframe(method="euler")
    a = f3.Flexible3DAirframe()
    with pytest.raises(SimulationError, match=r"thrust input .* at t=0.5 s: need 6 finite values"):
        a.step([4.0] * 5 + [float("nan")], 0.005, 0.5)
    with pytest.raises(SimulationError, match="need 6"):
        a.step([4.0] * 5, 0.005, 0.5)
