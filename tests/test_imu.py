"""Imu (flexfmu.sensing.imu) and the airframes' acceleration outputs it reads: kinematics
(hover +g, free fall 0, offset terms against finite differences), the datasheet noise
density, bias, sample-and-hold, and the FMU against the library."""
import math

import numpy as np
import pytest

from flexfmu.flight.flexible import FlexibleAirframe, accelerations, hover_equilibrium
from flexfmu.flight.params import EQUIVALENT_RIGID, FlexibleParams, hover_thrust
from flexfmu.flight.rigid import RigidAirframe
from flexfmu.sensing.imu import (
    ICM42688P_ACC_DENSITY,
    ICM42688P_GYRO_DENSITY,
    ImuParams,
    ImuStepper,
    record,
    specific_force,
)

G = 9.81
H = 1e-3
IDEAL = {"ideal": True}
AIRFRAME_TO_IMU = ("phi", "omega", "ax", "az", "omega_dot")


def test_datasheet_figures():
    # TDK ICM-42688-P (DS-000347): 70 ug/sqrt(Hz), 2.8 mdps/sqrt(Hz), 20 mg, 0.5 dps, 1 kHz
    p = ImuParams()
    assert p.acc_noise_density == pytest.approx(70e-6 * 9.80665)
    assert p.gyro_noise_density == pytest.approx(2.8e-3 * math.pi / 180)
    assert p.acc_bias_x == pytest.approx(0.020 * 9.80665) and p.gyro_bias == pytest.approx(0.5 * math.pi / 180)
    assert p.noise_std.tolist() == pytest.approx([0.0153498, 0.0153498, 1.09275e-3], rel=1e-5)
    assert ImuParams(ideal=True).noise_std.tolist() == [0, 0, 0]


@pytest.mark.parametrize("airframe", ["rigid", "flexible"])
def test_airframe_accelerations_are_the_equations_of_motion(airframe):
    """ax, az, omega_dot at a step end equal the central difference of vx, vz, omega (O(h^2))."""
    if airframe == "rigid":
        a = RigidAirframe(EQUIVALENT_RIGID)
    else:
        a = FlexibleAirframe(FlexibleParams(), h=H)
    f1, f2 = 2.6, 2.1
    prev = None
    for i in range(200):
        out = a.outputs(f1, f2)
        a.step(f1, f2, H)
        nxt = a.outputs(f1, f2)
        if prev is not None and i % 50 == 0:
            for acc, vel in (("ax", "vx"), ("az", "vz"), ("omega_dot", "omega")):
                fd = (nxt[vel] - prev[vel]) / (2 * H)
                assert out[acc] == pytest.approx(fd, rel=1e-3, abs=1e-6), (i, acc)
        prev = out
    if airframe == "flexible":
        q = a.state
        acc = accelerations(q[:5], q[5:], (f1, f2), a.p)
        assert [nxt["ax"], nxt["az"], nxt["omega_dot"]] == list(acc[:3])


def _fly(runner, airframe, f, n, imu_params, tag, **af):
    a = runner(airframe, af, instance=f"af_{tag}")
    m = runner("Imu", imu_params, instance=f"imu_{tag}")
    out, states = [], []
    for _ in range(n):
        a.set(f1=f[0], f2=f[1])
        a.step(H)
        s = dict(zip(("x", "z") + AIRFRAME_TO_IMU, a.get("x", "z", *AIRFRAME_TO_IMU)))
        m.set(**{k: s[k] for k in AIRFRAME_TO_IMU})
        m.step(H)
        out.append(m.get("acc_x", "acc_z", "gyro"))
        states.append(s)
    return np.array(out), states


def test_hover_reads_plus_g(runner):
    out, _ = _fly(runner, "RigidAirframe", (hover_thrust(),) * 2, 50, IDEAL, "rh")
    np.testing.assert_allclose(out[:, 1], G, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[:, [0, 2]], 0.0, atol=1e-12)
    f, _ = hover_equilibrium(FlexibleParams())
    out, _ = _fly(runner, "FlexibleAirframe", (f, f), 50, IDEAL, "fh")
    np.testing.assert_allclose(out[:, 1], G, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out[:, [0, 2]], 0.0, atol=1e-9)


def test_free_fall_reads_zero(runner):
    """No thrust: the IMU reads 0. The flexible airframe starts with unloaded hinges (beta = 0):
    from the hover deflection the springing arms would push the body (a real specific force)."""
    for name, af in (("RigidAirframe", {}), ("FlexibleAirframe", {"start_at_hover": False})):
        out, st = _fly(runner, name, (0.0, 0.0), 100, {**IDEAL, "r_x": 0.1, "r_z": 0.03}, name, **af)
        assert st[-1]["z"] < 1.0 - 0.5 * G * 0.1**2 * 0.9      # it is falling
        np.testing.assert_allclose(out[:, :2], 0.0, atol=1e-8)


def test_offset_terms_closed_form(runner):
    """Free fall (az = -g) while rotating: the offset reads the centripetal -omega^2 r and the
    tangential omega_dot J r terms exactly."""
    r_x, r_z, w, wd = 0.12, -0.04, 3.0, 5.0
    m = runner("Imu", {**IDEAL, "r_x": r_x, "r_z": r_z}, instance="rot")
    m.set(phi=0.7, omega=w, ax=-G * math.sin(0.0), az=-G, omega_dot=0.0)
    m.step(H)
    assert m.get("acc_x", "acc_z", "gyro") == pytest.approx([-w**2 * r_x, -w**2 * r_z, w], abs=1e-12)
    m.set(omega=0.0, omega_dot=wd)
    m.step(H)
    assert m.get("acc_x", "acc_z") == pytest.approx([-wd * r_z, wd * r_x], abs=1e-12)


def test_offset_matches_finite_differences_of_the_flight(runner):
    """A rotating, accelerating rigid craft: the Imu at (r_x, r_z) equals R^T (d2/dt2 of the
    mounting point's world position + (0, g)) by central differences of the flown path."""
    r_x, r_z = 0.15, 0.05
    a = RigidAirframe(EQUIVALENT_RIGID)
    p = ImuParams(ideal=True, r_x=r_x, r_z=r_z)
    pos, meas = [], []
    m = runner("Imu", {**IDEAL, "r_x": r_x, "r_z": r_z}, instance="fd")
    for i in range(400):
        f1, f2 = 2.0 + 0.3 * math.sin(8 * i * H), 2.7
        a.step(f1, f2, H)
        o = a.outputs(f1, f2)
        c, s = math.cos(o["phi"]), math.sin(o["phi"])
        pos.append((o["x"] + c * r_x - s * r_z, o["z"] + s * r_x + c * r_z, o["phi"]))
        m.set(**{k: o[k] for k in AIRFRAME_TO_IMU})
        m.step(H)
        meas.append(m.get("acc_x", "acc_z"))
        lib = specific_force(*(o[k] for k in AIRFRAME_TO_IMU), r_x, r_z, G)
        assert meas[-1] == pytest.approx([float(lib[0]), float(lib[1])], abs=1e-13)
    pos, meas = np.array(pos), np.array(meas)
    acc = (pos[2:, :2] - 2 * pos[1:-1, :2] + pos[:-2, :2]) / H**2
    phi = pos[1:-1, 2]
    sx = np.cos(phi) * acc[:, 0] + np.sin(phi) * (acc[:, 1] + G)
    sz = -np.sin(phi) * acc[:, 0] + np.cos(phi) * (acc[:, 1] + G)
    # thrust changes within a step make the FD ~1e-4 off at worst; the offset terms are ~1e-1
    np.testing.assert_allclose(meas[1:-1, 0], sx, atol=2e-3)
    np.testing.assert_allclose(meas[1:-1, 1], sz, atol=2e-3)
    assert abs(a.outputs()["omega"]) > 1.0 and p.r_x > 0     # it did spin up


@pytest.mark.parametrize("rate", [1000.0, 250.0])
def test_noise_has_the_datasheet_density(runner, rate):
    """std per sample = density sqrt(rate / 2), white, within sampling error (N samples:
    relative std error 1/sqrt(2N)); held between samples at rate < 1/h."""
    n = 20000
    m = runner("Imu", {"acc_bias_x": 0.0, "acc_bias_z": 0.0, "gyro_bias": 0.0, "sample_rate": rate,
                       "seed": 7}, instance=f"noise{int(rate)}")
    m.set(phi=0.0, omega=0.0, ax=0.0, az=0.0, omega_dot=0.0)
    y = []
    for _ in range(n):
        m.step(H)
        y.append(m.get("acc_x", "acc_z", "gyro"))
    y = np.array(y)
    hold = int(round(1 / (rate * H)))
    samples = y[hold - 1::hold] - [0.0, G, 0.0]     # y[i] is at t = (i + 1) h; samples at n / rate
    k = math.sqrt(rate / 2)
    expect = np.array([ICM42688P_ACC_DENSITY * k, ICM42688P_ACC_DENSITY * k, ICM42688P_GYRO_DENSITY * k])
    tol = 4 / math.sqrt(2 * len(samples))
    np.testing.assert_allclose(samples.std(axis=0), expect, rtol=tol)
    assert np.all(np.abs(samples.mean(axis=0)) < 4 * expect / math.sqrt(len(samples)))
    lag1 = [np.corrcoef(samples[1:, j], samples[:-1, j])[0, 1] for j in range(3)]
    assert np.all(np.abs(lag1) < 4 / math.sqrt(len(samples)))
    if hold > 1:      # sample-and-hold: constant within each sample period
        assert np.count_nonzero(np.diff(y[:, 0])) == len(samples)


def test_bias_is_a_constant(runner):
    b = {"acc_bias_x": 0.3, "acc_bias_z": -0.2, "gyro_bias": 0.01}
    m = runner("Imu", {"acc_noise_density": 0.0, "gyro_noise_density": 0.0, **b}, instance="bias")
    for i in range(20):
        w = 0.1 * i
        m.set(phi=0.0, omega=w, ax=0.0, az=0.0, omega_dot=0.0)
        m.step(H)
        assert m.get("acc_x", "acc_z", "gyro") == pytest.approx([0.3, G - 0.2, w + 0.01], abs=1e-12)


def test_fmu_equals_library(runner):
    """Default (datasheet) IMU with noise and bias, offset mount, random inputs: bit for bit."""
    p = ImuParams(r_x=0.05, r_z=-0.02, seed=3, sample_rate=400.0)
    rng = np.random.default_rng(0)
    n = 300
    v = {k: rng.normal(size=n) for k in AIRFRAME_TO_IMU}
    m = runner("Imu", {"r_x": p.r_x, "r_z": p.r_z, "seed": 3, "sample_rate": 400.0,
                       **{k: v[k][0] for k in AIRFRAME_TO_IMU}}, instance="lib")
    got = [m.get("acc_x", "acc_z", "gyro")]
    for i in range(1, n):
        m.set(**{k: v[k][i] for k in AIRFRAME_TO_IMU})
        m.step(H)
        got.append(m.get("acc_x", "acc_z", "gyro"))
    t = np.arange(n) * H
    want = np.column_stack(record(t, *(v[k] for k in AIRFRAME_TO_IMU), p))
    np.testing.assert_array_equal(np.array(got), want)
    s = ImuStepper(p)
    assert s.step(0.0, *(v[k][0] for k in AIRFRAME_TO_IMU)) == tuple(want[0])
