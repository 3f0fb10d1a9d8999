"""The full-pose controller and trajectories (flexfmu.flight.controller3d, trajectory3d) on the
rigid plant: the three scenarios of docs/multirotor-3d.md, the lateral force cylinder, the
under-actuated limit against the thesis' planar controller, and the references' derivatives
by finite differences."""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.flight import controller3d as c3
from flexfmu.flight import multirotor as mr
from flexfmu.flight import trajectory3d as t3
from flexfmu.flight.controller import allocate as planar_allocate
from flexfmu.flight.params import ControllerGains, ControllerParams
from flexfmu.flight.rigid3d import RigidMultirotor

H = 0.005          # the systems' communication step [s]


def fly(name, craft=mr.FIBERTHEX, model=None, stop=8.0, q0=None, p0=None, **traj):
    """Fly a scenario with the controller's model ``model`` (default: the plant's)."""
    tr = t3.PoseTrajectory(**{**t3.SCENARIOS[name], **traj})
    plant = RigidMultirotor(craft, position=p0 or (tr.x_start, tr.y_start, tr.z_start),
                            q=tr.q_start if q0 is None else q0)
    ctl = c3.PoseController(c3.PoseControllerParams(craft=model or craft))
    n = int(round(stop / H))
    rec = {"t": [], "p": [], "q": [], "p_ref": [], "q_ref": [], "f": []}
    for i in range(n + 1):
        t = i * H
        ref = tr.as_ref(t)
        s = plant.state
        rec["t"].append(t)
        rec["p"].append(s[0:3])
        rec["q"].append(s[6:10])
        rec["p_ref"].append(ref[0])
        rec["q_ref"].append(ref[3])
        if i == n:
            break
        _, f = ctl.control(ref, (s[0:3], s[3:6], s[6:10], s[10:13]))
        rec["f"].append(f)
        plant.step(f, H, t)
    out = {k: np.array(v) for k, v in rec.items()}
    out["e_p"] = np.linalg.norm(out["p"] - out["p_ref"], axis=1)
    out["e_q"] = np.array([mr.rotation_angle(mr.quat_to_rot(a), mr.quat_to_rot(b))
                           for a, b in zip(out["q"], out["q_ref"])])
    out["tilt"] = np.array([math.acos(min(1.0, mr.quat_to_rot(q)[2, 2])) for q in out["q"]])
    return out


def test_tilted_hover_holds_position_at_10_deg():
    r = fly("hover_tilted", stop=6.0)
    end = r["t"] >= 3.0                                   # the tilt is reached at 3 s
    assert np.degrees(r["tilt"][end]).min() == pytest.approx(10.0, abs=0.01)
    assert r["e_p"].max() < 1e-3                          # holds its place throughout [m]
    # the hover needs uneven thrusts: two arms nearly unloaded, four at 6.36 N
    f = r["f"][-1]
    assert f.min() < 0.2 and f.max() > 6.0


def test_translation_at_constant_attitude_and_what_a_quadrotor_does_instead():
    hexa = fly("translation")
    assert hexa["e_q"].max() < math.radians(0.01)        # stays level
    assert hexa["e_p"][-1] < 0.02 and hexa["e_p"].max() < 0.02
    quad = fly("translation", craft=mr.QUADROTOR)
    assert math.degrees(quad["tilt"].max()) > 1.0       # has to tilt to translate
    assert quad["e_p"][-1] < 0.02


def test_manoeuvre_ends_within_2_cm_and_1_deg():
    r = fly("manoeuvre", stop=8.0, p0=(0.05, -0.05, 0.95), q0=mr.euler_to_quat(0.05, 0.0, -0.1))
    assert r["e_p"][0] > 0.05 and r["e_q"][0] > 0.1      # starts off the reference
    assert r["e_p"][-1] <= 0.02
    assert r["e_q"][-1] <= math.radians(1.0)


def test_manoeuvre_with_a_wrong_controller_model():
    """The controller's model 20 % off in inertia and 50 % in drag torque: still <= 2 cm, 1 deg."""
    plant = mr.FIBERTHEX
    model = plant.with_(Jxx=1.2 * plant.Jxx, Jyy=1.2 * plant.Jyy, Jzz=1.2 * plant.Jzz,
                        kappa=1.5 * plant.kappa)
    r = fly("manoeuvre", craft=plant, model=model, stop=8.0)
    assert r["e_p"][-1] <= 0.02 and r["e_q"][-1] <= math.radians(1.0)
    assert r["e_q"].max() > 1e-4                          # the mismatch shows in flight


def test_lateral_cylinder_is_the_largest_feasible_radius():
    p = mr.FIBERTHEX
    r = c3.lateral_radius(p)
    P = np.linalg.pinv(mr.allocation_matrix(p))
    ang = np.linspace(0, 2 * math.pi, 3600, endpoint=False)

    def thrusts(rad):
        return np.array([P @ [rad * math.cos(a), rad * math.sin(a), p.m * p.g, 0, 0, 0] for a in ang])

    f = thrusts(r)
    assert f.min() >= p.f_min - 1e-9 and f.max() <= p.f_max + 1e-9
    assert thrusts(1.01 * r).min() < p.f_min             # a little more is infeasible
    assert r > p.m * p.g * math.sin(math.radians(10))   # a 10 deg tilted hover fits
    assert c3.lateral_radius(mr.QUADROTOR) == 0.0


def test_outside_the_cylinder_the_attitude_gives_way():
    """Asked for a 30 deg tilted hover, the hexarotor tilts its thrust only to the cylinder's
    edge (10.49 deg) and settles in place: at the edge a rotor is at 0 N, so the PD loops
    settle with a small steady offset (seen: 10.31 deg, 2.1 cm)."""
    r = fly("hover_tilted", stop=10.0, roll_end=math.radians(30.0))
    F = mr.FIBERTHEX.m * mr.FIBERTHEX.g
    lim = math.degrees(math.asin(c3.lateral_radius(mr.FIBERTHEX) / F))
    last = r["t"] >= 5.0
    tilt = np.degrees(r["tilt"][last])
    assert lim - 0.25 < tilt.min() and tilt.max() < lim
    assert r["e_p"][last].max() < 0.03 and np.ptp(r["e_p"][last]) < 1e-3   # settled, not drifting
    assert r["f"].min() >= 0.0


def test_under_actuated_limit_gives_the_planar_collective_thrust():
    """Quadrotor (cylinder radius 0) pitched in the xz plane: the thrust axis follows the
    desired force and the collective thrust is the thesis' 2D controller's f1 + f2."""
    quad = mr.QUADROTOR
    ctl = c3.PoseController(c3.PoseControllerParams(craft=quad))
    assert ctl.r_xy == 0.0
    pp = ControllerParams(m=quad.m, J=quad.Jyy, L=quad.L, c_f=quad.c_f, gains=ControllerGains())
    for x, z, theta, vx, vz in ((0.1, 0.9, 0.05, 0.2, -0.1), (-0.3, 1.2, -0.1, 0.0, 0.3)):
        ref = ((0.5, 0, 1.5), (0.1, 0, 0.0), (0.2, 0, -0.3), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0))
        st = ((x, 0, z), (vx, 0, vz), mr.euler_to_quat(0.0, theta, 0.0), (0, 0, 0))
        F_B, M, R_d = ctl.wrench(ref, st)
        assert F_B[0] == F_B[1] == 0.0
        F_d = quad.m * (np.array(ref[2]) + 4 * (np.array(ref[0]) - st[0])
                        + 4 * (np.array(ref[1]) - st[1]) + [0, 0, quad.g])
        np.testing.assert_allclose(R_d[:, 2], F_d / np.linalg.norm(F_d), atol=1e-12)
        # planar phi is the rotation of x toward z (about -y): phi = -pitch
        f1, f2 = planar_allocate((0.5, 1.5, 0.1, 0.0, 0.2, -0.3), (x, z, -theta, vx, vz, 0.0), pp)
        assert float(np.sum(ctl.allocate(ref, st))) == pytest.approx(f1 + f2, rel=1e-12)


def test_hover_commands_and_rotor_limits():
    ctl = c3.PoseController()
    ref = ((0, 0, 1), (0, 0, 0), (0, 0, 0), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0))
    u, f = ctl.control(ref, ((0, 0, 1), (0, 0, 0), (1, 0, 0, 0), (0, 0, 0)))
    np.testing.assert_allclose(f, mr.hover_thrusts(mr.FIBERTHEX), rtol=1e-12)
    np.testing.assert_allclose(u * mr.FIBERTHEX.c_f, f, rtol=1e-15)
    u, f = ctl.control(ref, ((0, 0, -50.0), (0, 0, -20), (1, 0, 0, 0), (0, 0, 0)))
    np.testing.assert_allclose(f, mr.FIBERTHEX.f_max)   # saturated at the rotor limit


def _quat_mul(a, b):
    return np.array([a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                     a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                     a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                     a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])


def test_pose_reference_derivatives_by_finite_differences():
    tr = t3.PoseTrajectory(**t3.SCENARIOS["manoeuvre"])
    d = 1e-5
    for t in (1.7, 3.5, 5.2):
        v0, vm, vp = (np.array(tr.evaluate(s)) for s in (t, t - d, t + d))
        np.testing.assert_allclose((vp[0:3] - vm[0:3]) / (2 * d), v0[3:6], atol=1e-8)
        np.testing.assert_allclose((vp[3:6] - vm[3:6]) / (2 * d), v0[6:9], atol=1e-7)
        assert np.linalg.norm(v0[9:13]) == pytest.approx(1.0, abs=1e-14)
        qdot = (vp[9:13] - vm[9:13]) / (2 * d)
        conj = v0[9:13] * [1, -1, -1, -1]
        w = 2 * _quat_mul(conj, qdot)                    # body rate: 2 q^-1 q'
        np.testing.assert_allclose(w[1:], v0[13:16], atol=1e-8)
        np.testing.assert_allclose((vp[13:16] - vm[13:16]) / (2 * d), v0[16:19], atol=1e-7)
    start, end = np.array(tr.evaluate(0.0)), np.array(tr.evaluate(9.0))
    np.testing.assert_allclose(start[9:13], mr.euler_to_quat(0, 0, 0), atol=1e-15)
    np.testing.assert_allclose(mr.quat_to_euler(end[9:13]), (math.radians(5), math.radians(-5),
                                                             math.radians(45)), atol=1e-12)
    np.testing.assert_allclose(end[0:3], (1, 1, 2))
    assert not np.any(end[3:9]) and not np.any(end[13:19])   # at rest at the end


def test_quaternion_stays_unit_over_a_long_tumble():
    a = RigidMultirotor(mr.FIBERTHEX, omega=(3.0, -2.0, 5.0))
    f = mr.hover_thrusts(mr.FIBERTHEX) * np.linspace(0.9, 1.1, 6)
    for _ in range(2000):
        a.step(f, H)
        assert abs(math.sqrt(sum(v * v for v in a.state[6:10])) - 1.0) < 1e-14
