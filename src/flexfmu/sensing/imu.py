"""A planar MEMS IMU on the airframe body: accelerometer (x, z) and gyro.

Kinematics (2D, x right, z up, phi counter-clockwise as thesis Eq. 3.33, R(phi) the
body-to-world rotation). The IMU sits at r = (r_x, r_z) in body axes from the body
centre, whose acceleration is a = (ax, az) and angular rate and acceleration omega,
omega_dot. Its acceleration is a + R (omega_dot J r - omega^2 r), J the +90 degree
rotation, and an accelerometer reads the specific force, acceleration minus gravity
(0, -g), in body axes:

    acc_x =  cos(phi) ax + sin(phi) (az + g) - omega_dot r_z - omega^2 r_x
    acc_z = -sin(phi) ax + cos(phi) (az + g) + omega_dot r_x - omega^2 r_z
    gyro  =  omega

(:func:`specific_force`): at hover acc = (0, +g), in free fall 0. To each axis the
sensor adds a constant bias and white noise, sampled at ``sample_rate`` and held
in between (:class:`ImuStepper`, :func:`record`).

Noise: a white noise of one-sided density N [unit/sqrt(Hz)] sampled at f_s has the
Nyquist band f_s / 2, so each sample has

    std = N sqrt(f_s / 2)

(70 ug/sqrt(Hz) at 1 kHz: 1.57 mg = 0.0153 m/s2 rms; 2.8 mdps/sqrt(Hz): 0.063 dps =
1.09e-3 rad/s rms).

Datasheet defaults: TDK InvenSense ICM-42688-P, datasheet DS-000347 (rev. 1.7),
typical values in low-noise mode:

* accelerometer noise density 70 ug/sqrt(Hz) (= 70e-6 * 9.80665 m/s2/sqrt(Hz));
* gyroscope noise density 2.8 mdps/sqrt(Hz) (= 2.8e-3 * pi/180 rad/s/sqrt(Hz));
* accelerometer zero-g offset +-20 mg (board level), gyroscope zero-rate offset
  +-0.5 dps (board level): the default biases are these magnitudes (a part at its
  typical offset; a calibration would remove most of it);
* output data rate 12.5 Hz .. 32 kHz selectable; 1 kHz here (the flight's step).

``ideal=True`` (or zero densities and biases) gives the exact kinematics.
Reproducibility: ``numpy.random.default_rng(seed)``, three standard normals per
sample in the order (acc_x, acc_z, gyro); the stepper and :func:`record` draw the
same numbers, so on the same grid they agree bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from flexfmu import _checks

G0 = 9.80665                    # standard gravity: the datasheet's g for ug and mg [m/s2]
DEG = math.pi / 180.0           # [rad/deg]
_SAMPLE_TOL = 1e-9              # [sample periods] tolerance on reaching a sampling instant

# ICM-42688-P (DS-000347), typical
ICM42688P_ACC_DENSITY = 70e-6 * G0      # 70 ug/sqrt(Hz) -> [m/s2/sqrt(Hz)]
ICM42688P_GYRO_DENSITY = 2.8e-3 * DEG   # 2.8 mdps/sqrt(Hz) -> [rad/s/sqrt(Hz)]
ICM42688P_ACC_OFFSET = 20e-3 * G0       # zero-g offset +-20 mg -> [m/s2]
ICM42688P_GYRO_OFFSET = 0.5 * DEG       # zero-rate offset +-0.5 dps -> [rad/s]


@dataclass(frozen=True)
class ImuParams:
    """A MEMS IMU; defaults: TDK InvenSense ICM-42688-P (datasheet DS-000347) at 1 kHz."""

    r_x: float = _checks.param(0.0, "m", "mounting point from the body centre along body x")
    r_z: float = _checks.param(0.0, "m", "mounting point from the body centre along body z")
    acc_noise_density: float = _checks.param(
        ICM42688P_ACC_DENSITY, "m/s2/Hz0.5", "accelerometer noise density (ICM-42688-P: 70 ug/sqrt(Hz))", nonneg=True)
    gyro_noise_density: float = _checks.param(
        ICM42688P_GYRO_DENSITY, "rad/s/Hz0.5", "gyro noise density (ICM-42688-P: 2.8 mdps/sqrt(Hz))", nonneg=True)
    acc_bias_x: float = _checks.param(
        ICM42688P_ACC_OFFSET, "m/s2", "accelerometer bias, body x (ICM-42688-P zero-g offset 20 mg)")
    acc_bias_z: float = _checks.param(ICM42688P_ACC_OFFSET, "m/s2", "accelerometer bias, body z (20 mg)")
    gyro_bias: float = _checks.param(
        ICM42688P_GYRO_OFFSET, "rad/s", "gyro bias (ICM-42688-P zero-rate offset 0.5 dps)")
    sample_rate: float = _checks.param(
        1000.0, "Hz", "output data rate (12.5 Hz .. 32 kHz)", positive=True)
    g: float = _checks.param(9.81, "m/s2", "gravitational acceleration", nonneg=True)
    seed: int = _checks.param(0, "1", "noise seed (non-negative integer)", integer=True, lo=0)
    ideal: bool = _checks.param(False, "1", "no noise and no bias (the exact kinematics)")

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field

    @property
    def noise_std(self) -> np.ndarray:
        """Per-sample noise std (acc_x, acc_z [m/s2], gyro [rad/s]): density * sqrt(rate / 2)."""
        if self.ideal:
            return np.zeros(3)
        k = math.sqrt(self.sample_rate / 2.0)
        a = self.acc_noise_density * k
        return np.array([a, a, self.gyro_noise_density * k])

    @property
    def bias(self) -> np.ndarray:
        return np.zeros(3) if self.ideal else np.array([self.acc_bias_x, self.acc_bias_z, self.gyro_bias])

    def replace(self, **changes) -> "ImuParams":
        return replace(self, **changes)


def specific_force(phi, omega, ax, az, omega_dot, r_x: float = 0.0, r_z: float = 0.0, g: float = 9.81):
    """(acc_x, acc_z) [m/s2]: the specific force in body axes at (r_x, r_z) (module docstring)."""
    phi, omega, ax, az, omega_dot = (np.asarray(v, dtype=float) for v in (phi, omega, ax, az, omega_dot))
    c, s = np.cos(phi), np.sin(phi)
    fz = az + g
    w2 = omega * omega
    acc_x = c * ax + s * fz - omega_dot * r_z - w2 * r_x
    acc_z = -s * ax + c * fz + omega_dot * r_x - w2 * r_z
    return acc_x, acc_z


def _true(p: ImuParams, phi, omega, ax, az, omega_dot):
    acc_x, acc_z = specific_force(phi, omega, ax, az, omega_dot, p.r_x, p.r_z, p.g)
    return np.stack(np.broadcast_arrays(acc_x, acc_z, np.asarray(omega, dtype=float)), axis=-1)


class HeldSamples:
    """The sample-and-hold clock and the noise stream of an IMU in time (the planar
    :class:`ImuStepper` and :class:`flexfmu.sensing.imu3d.Imu3DStepper` share it).

    :meth:`due` is True at the first call at or after each instant t0 + n / ``sample_rate``
    (t0 the first time seen, :data:`_SAMPLE_TOL` of a period early counts); :meth:`take` then
    adds ``bias`` and one standard normal per axis times ``std`` (drawn from
    ``numpy.random.default_rng(seed)`` in axis order) to the true readings and holds them in
    :attr:`held` until the next sample. :meth:`reset` restarts the clock and the noise stream."""

    def __init__(self, seed: int, sample_rate: float, std, bias):
        self.seed = int(seed)
        self.sample_rate = sample_rate
        self.std = std
        self.bias = bias
        self.reset()

    #: samples' noise drawn from the generator at a time (the same stream as one sample a call)
    NOISE_BLOCK = 512

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._noise: list = []              # rows drawn ahead, used from the end (reversed block)
        self._t0 = None
        self._n_last = -1.0
        self.held = (0.0,) * len(self.std)
        self._std = [float(v) for v in np.asarray(self.std, float)]
        self._bias = [float(v) for v in np.asarray(self.bias, float)]

    def draw(self) -> list:
        """The next sample's standard normals, one per axis (``standard_normal(n_axes)``)."""
        if not self._noise:
            self._noise = self._rng.standard_normal((self.NOISE_BLOCK, len(self.std))).tolist()[::-1]
        return self._noise.pop()

    def due(self, t: float) -> bool:
        if self._t0 is None:
            self._t0 = t
        n = float(math.floor((t - self._t0) * self.sample_rate + _SAMPLE_TOL))
        if n > self._n_last:
            self._n_last = n
            return True
        return False

    def take(self, true) -> tuple:
        """Hold ``true + bias + noise * std`` (per axis, in that order of operations)."""
        z = self.draw()
        self.held = tuple([float(v) + b + zi * s for v, b, zi, s in zip(true, self._bias, z, self._std)])
        return self.held


class ImuStepper:
    """The IMU in time: ``step(t, phi, omega, ax, az, omega_dot)`` -> (acc_x, acc_z, gyro).

    A sample is taken at the first call at or after each instant t0 + n / sample_rate (t0 the
    first time seen) and held until the next (:class:`HeldSamples`)."""

    def __init__(self, p: ImuParams = ImuParams()):
        self.p = p
        self._samples = HeldSamples(p.seed, p.sample_rate, p.noise_std, p.bias)

    def reset(self) -> None:
        self._samples.reset()

    def step(self, t: float, phi, omega, ax, az, omega_dot) -> tuple[float, float, float]:
        """The held sample at ``t``: a new one if due, :func:`specific_force` in floats (numpy's
        cos and sin of phi, the same operations in the same order: equal to :func:`record`)."""
        if self._samples.due(t):
            p = self.p
            c, s = float(np.cos(phi)), float(np.sin(phi))
            fz = az + p.g
            w2 = omega * omega
            acc_x = c * ax + s * fz - omega_dot * p.r_z - w2 * p.r_x
            acc_z = -s * ax + c * fz + omega_dot * p.r_x - w2 * p.r_z
            return self._samples.take((acc_x, acc_z, omega))
        return self._samples.held


def record(t, phi, omega, ax, az, omega_dot, p: ImuParams = ImuParams()):
    """Vectorised :class:`ImuStepper` on the grid ``t`` [s]: (acc_x, acc_z, gyro) arrays."""
    t = np.asarray(t, dtype=float)
    n = np.floor((t - t[0]) * p.sample_rate + _SAMPLE_TOL)
    take = np.concatenate([[True], n[1:] > np.maximum.accumulate(n)[:-1]])
    idx = np.flatnonzero(take)
    rng = np.random.default_rng(int(p.seed))
    noise = rng.standard_normal((len(idx), 3)) * p.noise_std
    true = _true(p, *(np.broadcast_to(np.asarray(v, dtype=float), t.shape)
                      for v in (phi, omega, ax, az, omega_dot)))
    y = true[idx] + p.bias + noise
    held = y[np.cumsum(take) - 1]
    return held[:, 0], held[:, 1], held[:, 2]


def rest_calibration(p: ImuParams = ImuParams(), duration: float = 2.0, seed: int | None = None) -> dict:
    """The offsets a level calibration at rest (motors off, before take-off) measures: the mean of
    a ``duration`` [s] rest record minus the kinematics at rest, (0, g) and 0. ``seed``: the
    record's noise (default: the IMU's seed + 100, a record apart from the flight's). Each offset
    is off by its noise over sqrt(samples) (ICM-42688-P, 2 s at 1 kHz: 0.34 mm/s2, 2.4e-5 rad/s).
    Returns ``{"acc_bias_x", "acc_bias_z", "gyro_bias"}`` for the ThrustObserver's parameters."""
    duration = _checks.scalar("duration", duration, positive=True)
    q = p.replace(seed=int(p.seed) + 100 if seed is None else seed)
    t = np.arange(0.0, duration, 1.0 / q.sample_rate)
    zero = np.zeros_like(t)
    ax, az, gyro = record(t, zero, zero, zero, zero, zero, q)
    return {"acc_bias_x": float(ax.mean()), "acc_bias_z": float(az.mean() - q.g), "gyro_bias": float(gyro.mean())}
