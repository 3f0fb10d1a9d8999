"""A 3D MEMS IMU on a multirotor body: three-axis accelerometer and gyro.

The 3D form of :mod:`flexfmu.sensing.imu` with the conventions of ``docs/multirotor-3d.md``
(world z up, body FLU, q rotating body vectors into the world). The IMU sits at r (body
axes) from the body centre, whose acceleration is a (world, the kinematic one), angular
velocity w and angular acceleration w' (body). An accelerometer reads the specific force,
acceleration minus gravity (0, 0, -g), in body axes:

    acc = R(q)^T (a + g e_z) + w' x r + w x (w x r)
    gyro = w

(:func:`specific_force`): at hover acc = (0, 0, +g), in free fall 0. To each axis the sensor
adds a constant bias and white noise of std density sqrt(rate / 2), sampled at
``sample_rate`` and held in between (:class:`Imu3DStepper`), with the datasheet values of
:mod:`flexfmu.sensing.imu` (TDK ICM-42688-P, DS-000347). Six standard normals per sample
in the order (acc_x, acc_y, acc_z, gyro_x, gyro_y, gyro_z), from
``numpy.random.default_rng(seed)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from flexfmu import _checks
from flexfmu.sensing.imu import (
    ICM42688P_ACC_DENSITY,
    ICM42688P_ACC_OFFSET,
    ICM42688P_GYRO_DENSITY,
    ICM42688P_GYRO_OFFSET,
    HeldSamples,
)

_BIASES = ("acc_bias_x", "acc_bias_y", "acc_bias_z", "gyro_bias_x", "gyro_bias_y", "gyro_bias_z")


@dataclass(frozen=True)
class Imu3DParams:
    """A 3D MEMS IMU; defaults: ICM-42688-P (DS-000347) typical values, 200 Hz."""

    r_x: float = _checks.param(0.0, "m", "mounting point from the body centre along body x")
    r_y: float = _checks.param(0.0, "m", "mounting point from the body centre along body y")
    r_z: float = _checks.param(0.0, "m", "mounting point from the body centre along body z")
    acc_noise_density: float = _checks.param(ICM42688P_ACC_DENSITY, "m/s2/Hz0.5",
                                             "accelerometer noise density (ICM-42688-P: 70 ug/sqrt(Hz))",
                                             nonneg=True)
    gyro_noise_density: float = _checks.param(ICM42688P_GYRO_DENSITY, "rad/s/Hz0.5",
                                              "gyro noise density (ICM-42688-P: 2.8 mdps/sqrt(Hz))", nonneg=True)
    acc_bias_x: float = _checks.param(ICM42688P_ACC_OFFSET, "m/s2",
                                      "accelerometer bias, body x (ICM-42688-P zero-g offset 20 mg)")
    acc_bias_y: float = _checks.param(ICM42688P_ACC_OFFSET, "m/s2",
                                      "accelerometer bias, body y (ICM-42688-P zero-g offset 20 mg)")
    acc_bias_z: float = _checks.param(ICM42688P_ACC_OFFSET, "m/s2",
                                      "accelerometer bias, body z (ICM-42688-P zero-g offset 20 mg)")
    gyro_bias_x: float = _checks.param(ICM42688P_GYRO_OFFSET, "rad/s",
                                       "gyro bias, body x (ICM-42688-P zero-rate offset 0.5 dps)")
    gyro_bias_y: float = _checks.param(ICM42688P_GYRO_OFFSET, "rad/s",
                                       "gyro bias, body y (ICM-42688-P zero-rate offset 0.5 dps)")
    gyro_bias_z: float = _checks.param(ICM42688P_GYRO_OFFSET, "rad/s",
                                       "gyro bias, body z (ICM-42688-P zero-rate offset 0.5 dps)")
    sample_rate: float = _checks.param(200.0, "Hz", "output data rate (12.5 Hz .. 32 kHz)", positive=True)
    g: float = _checks.param(9.81, "m/s2", "gravitational acceleration", nonneg=True)
    seed: int = _checks.param(0, "1", "noise seed (non-negative integer)", integer=True, lo=0)
    ideal: bool = _checks.param(False, "1", "no noise and no bias (the exact kinematics)")

    def __post_init__(self):
        _checks.check_params(self)

    @property
    def noise_std(self) -> np.ndarray:
        """Per-sample noise std of the six axes: density * sqrt(rate / 2)."""
        if self.ideal:
            return np.zeros(6)
        k = math.sqrt(self.sample_rate / 2.0)
        return np.array([self.acc_noise_density * k] * 3 + [self.gyro_noise_density * k] * 3)

    @property
    def bias(self) -> np.ndarray:
        return np.zeros(6) if self.ideal else np.array([getattr(self, n) for n in _BIASES])

    def replace(self, **changes) -> "Imu3DParams":
        return replace(self, **changes)


def _rot(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def specific_force(q, w, a, w_dot, r=(0.0, 0.0, 0.0), g: float = 9.81) -> np.ndarray:
    """(acc_x, acc_y, acc_z) [m/s2]: the specific force in body axes at r (module docstring)."""
    q = np.asarray(q, dtype=float)
    R = _rot(q / np.linalg.norm(q))
    w, a, w_dot, r = (np.asarray(v, dtype=float) for v in (w, a, w_dot, r))
    return R.T @ (a + np.array([0.0, 0.0, g])) + np.cross(w_dot, r) + np.cross(w, np.cross(w, r))


class Imu3DStepper:
    """The IMU in time: ``step(t, q, w, a, w_dot)`` -> the six held readings. A sample is taken
    at the first call at or after each instant t0 + n / sample_rate (t0 the first time seen;
    the clock and noise of :class:`flexfmu.sensing.imu.HeldSamples`)."""

    def __init__(self, p: Imu3DParams = Imu3DParams()):
        self.p = p
        self._samples = HeldSamples(p.seed, p.sample_rate, p.noise_std, p.bias)

    def reset(self) -> None:
        self._samples.reset()

    def step(self, t: float, q, w, a, w_dot) -> tuple:
        if self._samples.due(t):
            p = self.p
            return self._samples.take(np.concatenate([specific_force(q, w, a, w_dot, (p.r_x, p.r_y, p.r_z), p.g),
                                                      np.asarray(w, dtype=float)]))
        return self._samples.held
