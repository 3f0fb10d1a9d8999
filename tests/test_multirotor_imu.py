"""The 3D IMU (flexfmu.sensing.imu3d, the Imu3D FMU): against the planar IMU's kinematics in
the plane, the accelerometer invariant (an accelerometer at the centre reads the thrust per
unit mass in body axes), hand values, noise statistics and the FMU through fmpy."""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import FmuRunner

from flexfmu.flight import multirotor as mr
from flexfmu.flight.rigid3d import RigidMultirotor
from flexfmu.sensing import imu as imu2d
from flexfmu.sensing.imu3d import Imu3DParams, Imu3DStepper, specific_force


def test_in_the_plane_it_is_the_planar_imu():
    """Pitch theta about +y_B is the planar phi = -theta (x toward z, about -y)."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        th, wy, wyd, ax, az, rx, rz = rng.standard_normal(7)
        acc = specific_force(mr.euler_to_quat(0, th, 0), (0, wy, 0), (ax, 0, az), (0, wyd, 0),
                             (rx, 0, rz), g=9.81)
        px, pz = imu2d.specific_force(-th, -wy, ax, az, -wyd, rx, rz, 9.81)
        np.testing.assert_allclose(acc, [px, 0.0, pz], atol=1e-12)


def test_accelerometer_reads_the_thrust_per_unit_mass():
    """At the centre of mass, acc = (F_B + R^T F_ext) / m whatever the attitude and motion."""
    p = mr.FIBERTHEX
    air = RigidMultirotor(p, q=mr.euler_to_quat(0.3, -0.2, 1.0), omega=(0.5, -1.0, 0.7))
    f = mr.hover_thrusts(p) * np.linspace(0.7, 1.3, 6)
    air.ext = (0.5, -0.3, 0.2, 0.0, 0.0, 0.0)
    for _ in range(20):
        air.step(f, 0.005)
    o = air.outputs(f)
    q = [o[k] for k in ("qw", "qx", "qy", "qz")]
    acc = specific_force(q, [o[k] for k in ("wx", "wy", "wz")], [o[k] for k in ("ax", "ay", "az")],
                         [o[k] for k in ("wx_dot", "wy_dot", "wz_dot")], g=p.g)
    F_B = (mr.allocation_matrix(p) @ f)[:3]
    expect = (F_B + mr.quat_to_rot(q).T @ np.array(air.ext[:3])) / p.m
    np.testing.assert_allclose(acc, expect, atol=1e-12)


def test_hand_values():
    g = 9.81
    np.testing.assert_allclose(specific_force((1, 0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), g=g),
                               [0, 0, g])                             # hover: +g up
    np.testing.assert_allclose(specific_force((1, 0, 0, 0), (0, 0, 0), (0, 0, -g), (0, 0, 0), g=g),
                               [0, 0, 0], atol=1e-15)                 # free fall
    q = mr.euler_to_quat(math.radians(10), 0, 0)                     # rolled 10 deg, at rest
    np.testing.assert_allclose(specific_force(q, (0, 0, 0), (0, 0, 0), (0, 0, 0), g=g),
                               [0, g * math.sin(math.radians(10)), g * math.cos(math.radians(10))],
                               atol=1e-14)
    # spinning about z at 3 rad/s, mounted 0.1 m along x: centripetal -9 * 0.1 along x
    np.testing.assert_allclose(specific_force((1, 0, 0, 0), (0, 0, 3), (0, 0, 0), (0, 0, 0),
                                              (0.1, 0, 0), g=g), [-0.9, 0, g], atol=1e-14)


def test_noise_and_bias_statistics():
    p = Imu3DParams(seed=4)
    s = Imu3DStepper(p)
    y = np.array([s.step(k / p.sample_rate, (1, 0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0))
                  for k in range(8000)])
    true = np.array([0, 0, p.g, 0, 0, 0])
    np.testing.assert_allclose(y.std(axis=0), p.noise_std, rtol=0.04)
    np.testing.assert_allclose(y.mean(axis=0) - true, p.bias, atol=4 * p.noise_std.max() / math.sqrt(8000))
    held = Imu3DStepper(p.replace(sample_rate=100.0))
    a = held.step(0.0, (1, 0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0))
    b = held.step(0.005, (1, 0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0))
    assert a == b                                                    # held between samples


def test_fmu_is_the_library(fmu_dir):
    params = {"r_x": 0.05, "r_y": -0.02, "seed": 7}
    r = FmuRunner(fmu_dir / "Imu3D.fmu", params)
    lib = Imu3DStepper(Imu3DParams(r_x=0.05, r_y=-0.02, seed=7))
    init = lib.step(0.0, (1, 0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0))   # the FMU's t = 0 sample
    outs = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")
    assert r.get(*outs) == pytest.approx(init, abs=0, rel=1e-15)
    rng = np.random.default_rng(2)
    for k in range(50):
        q = mr.euler_to_quat(*(0.3 * rng.standard_normal(3)))
        w, a, wd = (rng.standard_normal(3) for _ in range(3))
        r.set(**dict(zip(("qw", "qx", "qy", "qz"), q)), **dict(zip(("wx", "wy", "wz"), w)),
              **dict(zip(("ax", "ay", "az"), a)), **dict(zip(("wx_dot", "wy_dot", "wz_dot"), wd)))
        r.step(0.005)
        assert r.get(*outs) == pytest.approx(lib.step(r.t, q, w, a, wd), abs=0, rel=1e-15)
