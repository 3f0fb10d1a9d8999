"""Bench rigs of thesis chapter 5: the clamped arm, the force profiles and the propeller bench.

ClampedArm (Sec. 5.2, 5.3)
--------------------------
The arm clamped at the body side, a force F at the motor position, the
sensor modelled as a rotational spring-damper hinge (Eq. 3.21 with input):

    I beta'' + c beta' + K beta = F * lever

K = 83.9 N m/rad (measured, Sec. 5.2.2), lever = Ls + Lc - x_joint =
154.2 mm (Eq. 3.19, Table 6.1). Inertia and damping are set from the
impulse response of Sec. 5.3: the measured 21.3 Hz is the damped frequency
``f_d``, the logarithmic decrement 0.1094 gives ``zeta`` (Eq. 3.25), and

    omega_n = 2 pi f_d / sqrt(1 - zeta^2),   I = K / omega_n^2,   c = 2 zeta sqrt(K I)

(I = 4.68e-3 kg m^2, c = 0.0218 N m s/rad; the thesis' c = 0.606 uses the
arm mass instead of an inertia, see :func:`flexfmu.sensing.beam.damping_coefficient`).
Outputs: ``beta`` [rad]; ``moment = K beta + c beta'`` [N m], the moment the
hinge carries (what the strain sensor reads); ``tip_deflection = lever *
sin(beta)`` [m], the motor point of a rigid arm turning about the hinge.

Integration is exact for a force that varies linearly over each step
from its previous to its new value (first-order hold, matrix exponential
of the system augmented with the force and its rate): unlike a zero-order
hold of the new value, this has no half-step timing bias, so a sampled
continuous force and its replay at another step agree (the diagnosis
replays measured forces at its own step). Time semantics as in
:mod:`flexfmu.sensing.strain_sensor`: ``step(t, dt, force)`` holds ``force`` over
(t, t + dt] and returns the outputs at t + dt; the first call starts at
static equilibrium under its force (unless beta0/beta_dot0 are given).

Force profiles (Sec. 5.2.2): functions of a time array returning force [N]:
:func:`sine` (0.2 Hz, 0-12 N), :func:`sweep` (periods 10, 8, 6, 4, 2, 1,
0.67, 0.5, 0.4 s, four each), :func:`stair` (2-12-2 N in 2 N steps every
5 s), :func:`impulse` (a short rectangular pulse). Sines are ``F_min +
(F_max - F_min)(1 - cos)/2`` so they start at F_min with zero slope.

Propeller bench (Sec. 5.3)
--------------------------
Eq. 5.7, ``F(w) = 0.0016 w^2 - 0.0205 w + 0.24`` [N]. The unit of w is the
motor speed in **Hz (revolutions per second)**: the thesis gives the motor
speed in Hz (10-90 Hz stair, 16 Hz idle) and says the idle clips the sine
"at a force of 0.33 N (see equation 5.7)"; F(16) = 0.322 N with w in Hz
(in rad/s, 16 Hz = 100.5 rad/s would give 14.3 N, and F(90 Hz) = 11.4 N is
the near-maximum thrust of Sec. 4.1.1). The speed that makes a clean 0-11 N
sine is the inverse of Eq. 5.7 (:func:`speed_for_thrust`), clipped at the
16 Hz idle so the bottom of the sine is cut at 0.32 N.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import expm

from flexfmu import _checks, thesis
from flexfmu.errors import FlexError
from flexfmu.flight.rotors import POLY_57, thrust_polynomial
from flexfmu.sensing import beam

#: Period sequence of the thesis' sweep (Sec. 5.2.2) [s].
SWEEP_PERIODS = (10.0, 8.0, 6.0, 4.0, 2.0, 1.0, 0.67, 0.5, 0.4)
IDLE_SPEED = 16.0   # motor idle speed [Hz] (Sec. 5.3)
MAX_SPEED = 90.0    # highest characterised speed [Hz] (Sec. 5.3)


@dataclass(frozen=True)
class ClampedArmParams:
    """Parameters of the clamped-arm rig (defaults: thesis design 2 measurements)."""

    K: float = _checks.param(thesis.K_MEASURED, "N.m/rad", thesis.description("K_MEASURED"), positive=True)
    f_d: float = _checks.param(thesis.FN_MEASURED, "Hz", "measured (damped) natural frequency", positive=True)
    log_decrement: float = _checks.param(thesis.LOGDEC_MEASURED, "1", "logarithmic decrement of the impulse response", nonneg=True)
    lever: float = _checks.param(
        beam.lever_arm(beam.PRESETS["design2"]), "m", "hinge to force distance", positive=True)
    inertia: float | None = None          # override I [kg m^2]; None = K / omega_n^2
    c: float | None = None                # override c [N m s/rad]; None = 2 zeta sqrt(K I)

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field
        if self.inertia is not None:
            _checks.scalar("inertia", self.inertia, positive=True)
        if self.c is not None:
            _checks.scalar("c", self.c, nonneg=True)

    @property
    def zeta(self) -> float:
        """Damping ratio from the decrement (Eq. 3.25)."""
        return float(beam.damping_ratio(self.log_decrement))

    @property
    def omega_n(self) -> float:
        """Undamped natural angular frequency [rad/s] from the damped one."""
        return float(beam.natural_angular_frequency(self.f_d)) / math.sqrt(1.0 - self.zeta**2)

    @property
    def I(self) -> float:  # noqa: E743
        return self.inertia if self.inertia is not None else beam.inertia_from_stiffness(self.K, self.omega_n)

    @property
    def damping(self) -> float:
        """c [N m s/rad]: 2 zeta omega_n I (Eqs. 3.22, 3.23), = 2 zeta sqrt(K I) for the default I."""
        if self.c is not None:
            return self.c
        return beam.damping_coefficient(self.zeta, math.sqrt(self.K / self.I), self.I)

    def replace(self, **changes) -> "ClampedArmParams":
        return replace(self, **changes)


class ClampedArm:
    """Clamped-arm rig: stateful ``step(t, dt, force)`` and vectorised ``simulate(t, force)``."""

    def __init__(self, params: ClampedArmParams | None = None, beta0: float | None = None,
                 beta_dot0: float | None = None, **overrides):
        params = params or ClampedArmParams()
        self.params = params.replace(**overrides) if overrides else params
        self.beta0 = None if beta0 is None else _checks.scalar("beta0", beta0)
        self.beta_dot0 = 0.0 if beta_dot0 is None else _checks.scalar("beta_dot0", beta_dot0)
        p = self.params
        self._K, self._c, self._I, self._lever = p.K, p.damping, p.I, p.lever
        self._cache: dict[float, tuple] = {}
        self.reset()

    def reset(self) -> None:
        self.state: tuple[float, float] | None = None
        self._f_prev: float | None = None
        if self.beta0 is not None:
            self.state = (self.beta0, self.beta_dot0)

    def _discrete(self, h: float):
        """First-order-hold transition for a step h [s], cached: (p00, p01, p10, p11, a0, a1, b0, b1).

        ``x_k = Phi x_{k-1} + a f_{k-1} + b f_k`` for a force varying linearly
        from f_{k-1} to f_k over the step (exact: matrix exponential of the
        system augmented with the force and its rate).
        """
        m = self._cache.get(h)
        if m is None:
            A = np.zeros((4, 4))
            A[0, 1] = 1.0
            A[1, 0], A[1, 1], A[1, 2] = -self._K / self._I, -self._c / self._I, self._lever / self._I
            A[2, 3] = 1.0
            E = expm(A * h)
            # [x_k] = E00 x + E02 f_{k-1} + E03 (f_k - f_{k-1}) / h
            a0, a1 = E[0, 2] - E[0, 3] / h, E[1, 2] - E[1, 3] / h
            b0, b1 = E[0, 3] / h, E[1, 3] / h
            m = tuple(float(v) for v in (E[0, 0], E[0, 1], E[1, 0], E[1, 1], a0, a1, b0, b1))
            if len(self._cache) < 64:
                self._cache[h] = m
        return m

    def _equilibrium(self, force: float) -> tuple[float, float]:
        return (force * self._lever / self._K, 0.0)

    def _advance(self, state, f_prev: float, force: float, h: float):
        if h == 0.0:
            return state
        p00, p01, p10, p11, a0, a1, b0, b1 = self._discrete(h)
        b, v = state
        return (p00 * b + p01 * v + a0 * f_prev + b0 * force, p10 * b + p11 * v + a1 * f_prev + b1 * force)

    def outputs(self, beta, beta_dot):
        """(beta [rad], moment = K beta + c beta' [N m], tip_deflection = lever sin(beta) [m])."""
        return beta, self._K * beta + self._c * beta_dot, self._lever * np.sin(beta)

    def step(self, t: float, dt: float, force: float) -> tuple[float, float, float]:
        """Advance t -> t + dt with ``force`` [N] held; return (beta, moment, tip_deflection) at t + dt."""
        _checks.scalar("t", t)
        dt = _checks.scalar("dt", dt, nonneg=True)
        force = _checks.scalar("force", force)
        if self.state is None:
            self.state = self._equilibrium(force)
        f_prev = force if self._f_prev is None else self._f_prev
        self.state = self._advance(self.state, f_prev, force, dt)
        self._f_prev = force
        b, m, tip = self.outputs(self.state[0], self.state[1])
        return float(b), float(m), float(tip)

    def simulate(self, t, force):
        """Vectorised run over a grid (fresh initial state, stepper untouched).

        Returns a dict of arrays: ``beta``, ``beta_dot``, ``moment``, ``tip_deflection``.
        """
        t = _checks.time_grid("t", t)
        f = _checks.array("force", force, ndim1=True)
        _checks.same_length(t, force=f)
        if self.beta0 is None and t.size > 2:
            dt = np.diff(t)
            h = float(np.median(dt))
            if h > 0 and np.all(np.abs(dt - h) <= 1e-9 * h):
                return self._simulate_uniform(h, f)
        beta = np.empty(t.size)
        vel = np.empty(t.size)
        state = (self.beta0, self.beta_dot0) if self.beta0 is not None else self._equilibrium(float(f[0]))
        fl = f.tolist()
        tl = t.tolist()
        for k in range(t.size):
            h = 0.0 if k == 0 else tl[k] - tl[k - 1]
            state = self._advance(state, fl[k - 1] if k else fl[0], fl[k], h)
            beta[k], vel[k] = state
        b, m, tip = self.outputs(beta, vel)
        return {"beta": b, "beta_dot": vel, "moment": m, "tip_deflection": tip}

    def _simulate_uniform(self, h: float, f: np.ndarray) -> dict:
        """The same ZOH recursion on a uniform grid (step h), as a linear filter.

        Deviations from the starting equilibrium obey ``x_k = Phi x_{k-1} +
        a df_{k-1} + b df_k`` from rest; each state is a second-order IIR filter
        of the force (scipy.signal.lfilter), which equals the per-step loop to
        rounding (~1e-13 relative) and is ~100 times faster (used when fitting).
        """
        p00, p01, p10, p11, a0, a1, b0, b1 = self._discrete(h)
        # x_k = Phi x_{k-1} + a f_{k-1} + b f_k  ->  (I - Phi z^-1) X = (b + a z^-1) F
        den = np.array([1.0, -(p00 + p11), p00 * p11 - p01 * p10])
        # adj(I - Phi z^-1) = I + z^-1 Q,  Q = [[-p11, p01], [p10, -p00]]
        qb = (-p11 * b0 + p01 * b1, p10 * b0 - p00 * b1)
        qa = (-p11 * a0 + p01 * a1, p10 * a0 - p00 * a1)
        b_beta = np.array([b0, qb[0] + a0, qa[0]])
        b_vel = np.array([b1, qb[1] + a1, qa[1]])
        from scipy.signal import lfilter     # here: scipy.signal's import (~0.5 s) only for fits

        f0 = float(f[0])
        df = f - f0
        df[0] = 0.0
        beta_eq, vel_eq = self._equilibrium(f0)
        beta = beta_eq + lfilter(b_beta, den, df)
        vel = vel_eq + lfilter(b_vel, den, df)
        b, m, tip = self.outputs(beta, vel)
        return {"beta": b, "beta_dot": vel, "moment": m, "tip_deflection": tip}


# ---------------------------------------------------------------- force profiles

def _raised_cosine(phase_cycles, f_min, f_max):
    return f_min + (f_max - f_min) * 0.5 * (1.0 - np.cos(2.0 * math.pi * phase_cycles))


def sine(t, frequency: float = 0.2, f_min: float = 0.0, f_max: float = 12.0, t0: float = 0.0):
    """Sinusoidal force [N] between f_min and f_max at ``frequency`` [Hz], starting at f_min at t0."""
    t = _checks.array("t", t)
    frequency = _checks.scalar("frequency", frequency, positive=True)
    f = _raised_cosine(frequency * (t - t0), f_min, f_max)
    return np.where(t < t0, f_min, f)


def sweep(t, periods=SWEEP_PERIODS, cycles: int = 4, f_min: float = 0.0, f_max: float = 12.0,
          t0: float = 0.0):
    """The thesis' period sweep [N]: ``cycles`` periods of each of ``periods`` [s], then f_min."""
    t = _checks.array("t", t)
    periods = _checks.array("periods", periods, ndim1=True)
    if np.any(periods <= 0):
        raise FlexError("periods must be > 0 [s]")
    if int(cycles) != cycles or cycles < 1:
        raise FlexError(f"cycles must be a positive integer, got {cycles}")
    starts = t0 + np.concatenate(([0.0], np.cumsum(periods * cycles)))
    out = np.full(t.shape, float(f_min))
    for i, T in enumerate(periods):
        sel = (t >= starts[i]) & (t < starts[i + 1])
        out[sel] = _raised_cosine((t[sel] - starts[i]) / T, f_min, f_max)
    return out


def sweep_duration(periods=SWEEP_PERIODS, cycles: int = 4) -> float:
    """Length of :func:`sweep` [s] (4 x 32.57 s = 130.3 s for the thesis' sequence)."""
    return float(np.sum(periods) * cycles)


def stair(t, low: float = 2.0, high: float = 12.0, step: float = 2.0, dwell: float = 5.0, t0: float = 0.0):
    """Stair [N]: low, low + step, ..., high, ..., low, each held ``dwell`` [s]; low before t0, last level after."""
    t = _checks.array("t", t)
    step = _checks.scalar("step", step, positive=True)
    dwell = _checks.scalar("dwell", dwell, positive=True)
    if high < low:
        raise FlexError("high must be >= low")
    up = np.arange(low, high + step * 1e-9, step)
    levels = np.concatenate((up, up[-2::-1]))
    idx = np.clip(np.floor((t - t0) / dwell + 1e-12).astype(int), 0, levels.size - 1)
    return levels[idx]


def impulse(t, amplitude: float = 5.0, width: float = 2e-3, t0: float = 0.05, baseline: float = 0.0):
    """Rectangular force pulse [N] of ``amplitude`` over [t0, t0 + width) on top of ``baseline``."""
    t = _checks.array("t", t)
    width = _checks.scalar("width", width, positive=True)
    return np.where((t >= t0) & (t < t0 + width), baseline + amplitude, baseline)


PROFILES = {"sine": sine, "sweep": sweep, "stair": stair, "impulse": impulse}


@dataclass(frozen=True)
class ForceProfileParams:
    """The ForceProfile FMU's parameters: which profile of :func:`force_profile` (``profile_id``,
    over FMI the index in :data:`PROFILES`) and the arguments of each (thesis 5.2.2)."""

    profile_id: str = _checks.param("sine", "1", "0 = sine, 1 = sweep, 2 = stair, 3 = impulse",
                                    choices=tuple(PROFILES))
    t0: float = _checks.param(0.0, "s", "start of the sine, sweep and stair")
    frequency: float = _checks.param(0.2, "Hz", "sine frequency")
    f_min: float = _checks.param(0.0, "N", "lowest force of the sine and sweep")
    f_max: float = _checks.param(12.0, "N", "highest force of the sine and sweep")
    cycles: float = _checks.param(4.0, "1", "sweep: periods per period length (integer)")
    low: float = _checks.param(2.0, "N", "stair: first and last level")
    high: float = _checks.param(12.0, "N", "stair: top level")
    stair_step: float = _checks.param(2.0, "N", "stair: level increment")
    dwell: float = _checks.param(5.0, "s", "stair: time per level")
    amplitude: float = _checks.param(5.0, "N", "impulse: pulse height above the baseline")
    width: float = _checks.param(2e-3, "s", "impulse: pulse length")
    impulse_time: float = _checks.param(0.05, "s", "impulse: pulse start")
    baseline: float = _checks.param(0.0, "N", "impulse: force outside the pulse")

    def profile(self) -> tuple[str, dict]:
        """(name, keyword arguments) of :func:`force_profile` for these parameters."""
        kw = {"sine": dict(frequency=self.frequency, f_min=self.f_min, f_max=self.f_max, t0=self.t0),
              "sweep": dict(cycles=int(round(self.cycles)), f_min=self.f_min, f_max=self.f_max, t0=self.t0),
              "stair": dict(low=self.low, high=self.high, step=self.stair_step, dwell=self.dwell, t0=self.t0),
              "impulse": dict(amplitude=self.amplitude, width=self.width, t0=self.impulse_time,
                              baseline=self.baseline)}[self.profile_id]
        return self.profile_id, kw


def force_profile(name: str, t, **kwargs):
    """Force [N] of a named profile (``sine``, ``sweep``, ``stair``, ``impulse``) on a time array."""
    if name not in PROFILES:
        raise FlexError(f"profile {name!r} unknown; choose from {', '.join(PROFILES)}")
    return PROFILES[name](t, **kwargs)


# ---------------------------------------------------------------- propeller bench

@dataclass(frozen=True)
class PropellerParams:
    """The propeller bench's thrust curve (Eq. 5.7, speed in Hz) and idle speed (thesis 5.3);
    the PropellerRotors FMU's parameters. The diagnosis of a thrust-stand record sets the
    coefficients to the fitted curve."""

    idle_speed: float = _checks.param(IDLE_SPEED, "Hz", "motor idle speed; Eq. 5.7 is clipped below it",
                                      nonneg=True)
    p2: float = _checks.param(POLY_57[0], "N.s2", "quadratic coefficient of the thrust curve, N per "
                              "(rev/s)^2 (Eq. 5.7: 0.0016)")
    p1: float = _checks.param(POLY_57[1], "N.s", "linear coefficient, N per rev/s (Eq. 5.7: -0.0205)")
    p0: float = _checks.param(POLY_57[2], "N", "constant term (Eq. 5.7: 0.24)")

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field


def thrust_eq57(speed_hz):
    """Propeller thrust [N] from the motor speed [Hz = rev/s] (Eq. 5.7); F(16 Hz) = 0.322 N."""
    w = _checks.array("speed_hz", speed_hz, nonneg=True)
    return thrust_polynomial(w, idle_hz=0.0)


def speed_for_thrust(force, idle: float = IDLE_SPEED, max_speed: float = MAX_SPEED):
    """Motor speed [Hz] giving ``force`` [N] by Eq. 5.7, clipped to [idle, max_speed].

    The increasing root of Eq. 5.7 (the parabola's vertex is at 6.4 Hz, below idle).
    """
    f = _checks.array("force", force)
    idle = _checks.scalar("idle", idle, positive=True)
    max_speed = _checks.scalar("max_speed", max_speed, positive=True)
    a, b, c = POLY_57
    disc = np.maximum(b * b - 4.0 * a * (c - f), 0.0)
    w = (-b + np.sqrt(disc)) / (2.0 * a)
    return np.clip(w, idle, max_speed)


def propeller_sine_speed(t, frequency: float = 0.2, f_min: float = 0.0, f_max: float = 11.0,
                         idle: float = IDLE_SPEED, max_speed: float = MAX_SPEED):
    """Motor speed [Hz] for a clean f_min..f_max thrust sine (Sec. 5.3); thrust_eq57 of it is clipped at F(idle)."""
    return speed_for_thrust(sine(t, frequency, f_min, f_max), idle, max_speed)
