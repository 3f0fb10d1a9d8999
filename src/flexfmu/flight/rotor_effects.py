"""Rotor effects on top of the quadratic thrust of Eq. 3.26: motor lag, ground
effect, per-rotor thrust-coefficient factors and speed saturation.

For rotor i with command u_i = |w_c| w_c [rad2/s2] (the controller's, Eq. 3.26)

    w_c   = sign(u) min(sqrt|u|, w_max)                  speed saturation
    tau_m w' = w_c - w                                   motor lag (first order, on the speed)
    f_i   = c_f |w| w * k_i * G(z)                       Eq. 3.26, factor k_i, ground effect

* **Motor lag** is integrated exactly over a communication step with the
  command held (zero-order hold): ``w(t+h) = w_c + (w(t) - w_c) exp(-h/tau_m)``
  (:func:`lag_speed`), so the result does not depend on the step size.
  ``tau_m = 0`` is no lag: the thrust follows the command in the same step,
  as in Rotors.

  Default ``tau_m`` (:data:`TAU_M_THESIS` = 0.08 s), from thesis 5.3: the
  bench motor (M3638, 13 inch propeller) followed a sinusoidal thrust from 0
  to 12 N at periods down to 2 s (0.5 Hz) and "has trouble reaching the 12 N"
  at 1 Hz. With this model and a 0..12 N thrust sine inverted to a speed
  command (as the thesis did), the steady peak thrust is
  (:func:`sine_peak_thrust`):

  ======  ========  ========
  tau_m   0.5 Hz    1 Hz
  ======  ========  ========
  0.06 s  11.89 N   11.59 N
  0.08 s  11.81 N   11.30 N
  0.10 s  11.71 N   10.96 N
  ======  ========  ========

  A shortfall one sees on a 12 N plot (about 0.5 N or more) at 1 Hz needs
  tau_m >= 0.07 s; one not seen at 0.5 Hz (below about 0.3 N) needs
  tau_m <= 0.1 s. 0.08 s lies in that bracket and in the 0.03-0.15 s measured
  for propellers of this size (``../shared/notes/field-notes.md``).

* **Ground effect**, Cheeseman & Bennett (1955), for a rotor at height z above
  the ground, T_IGE / T_OGE = 1 / (1 - (R / (4 z))^2) (:func:`ground_effect_ratio`).
  It is singular at z = R/4; the height is clamped at ``z_min_ratio * R``
  (default 0.5 R, a gain of 4/3), below which the formula is outside its
  validity anyway. ``R = 0`` switches the effect off (ratio exactly 1).
  +6.7 % at z = R, +1.6 % at z = 2 R.
* **Thrust factors** ``k1, k2`` (default 1): a worn or wrong propeller is, for
  example, k = 0.85.
* **Speed saturation** ``w_max`` [rad/s] (default inf: none); applied to the
  commanded speed, so the lagged speed never exceeds it either.

At the neutral values (tau_m = 0, R = 0, k = 1, w_max = inf) every function
here returns the Rotors thrust c_f u bit for bit: the command is passed
through (clipping at +-inf is the identity), and multiplying by 1.0 is exact.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from flexfmu import _checks
from flexfmu.errors import FlexError
from flexfmu.flight.rotors import (
    C_F,
    command_to_speed,
    speed_to_command,
    thrust_quadratic,
)

TAU_M_THESIS = 0.08             # motor time constant from thesis 5.3 [s] (see the module docstring)
R_THESIS = 13 * 0.0254 / 2      # radius of the thesis' 13 inch propeller (5.3) [m]


@dataclass(frozen=True)
class RotorEffectsParams:
    """Parameters of :class:`RotorEffects`; the defaults are neutral (Rotors exactly)."""

    c_f: float = _checks.param(C_F, "N.s2/rad2", "lift coefficient (Eq. 3.26)", positive=True)
    tau_m: float = _checks.param(
        0.0, "s", "motor time constant on the rotor speed (first order, exact per step); 0: no lag", nonneg=True)
    R: float = _checks.param(
        0.0, "m", "rotor radius for the Cheeseman-Bennett ground effect 1/(1-(R/4z)^2); 0: off", nonneg=True)
    z_min_ratio: float = _checks.param(
        0.5, "1", "ground effect evaluated at max(height, z_min_ratio R) (> 0.25)")
    k1: float = _checks.param(
        1.0, "1", "thrust-coefficient factor of rotor 1 (left); a worn propeller: 0.85", nonneg=True)
    k2: float = _checks.param(1.0, "1", "thrust-coefficient factor of rotor 2 (right)", nonneg=True)
    w_max: float = _checks.param(
        math.inf, "rad/s", "rotor speed saturation; 0: none", none=0.0, off=math.inf)

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field (w_max: inf is "none")
        if not self.z_min_ratio > 0.25:
            raise FlexError(f"z_min_ratio must be > 0.25 (the ground effect is singular at z = R/4), "
                            f"got {self.z_min_ratio:g}")
        if not (self.w_max > 0):          # inf allowed
            raise FlexError(f"w_max must be > 0 (inf for no saturation), got {self.w_max}")

    def replace(self, **changes) -> "RotorEffectsParams":
        return replace(self, **changes)


def saturate_command(u, w_max: float = math.inf):
    """The command u = |w| w [rad2/s2] with the speed clipped at +-w_max [rad/s]
    (clipping at +-inf returns u unchanged)."""
    lim = w_max * w_max
    return np.clip(np.asarray(u, dtype=float), -lim, lim)


def lag_step(w, w_c, a):
    """One exact step of tau_m w' = w_c - w with w_c held [rad/s], given the decay
    a = exp(-h / tau_m) of the step: ``w_c + (w - w_c) a``. The one home of the lag's step
    formula (:func:`lag_speed`, :meth:`RotorEffects.step`, :func:`simulate`)."""
    return w_c + (w - w_c) * a


def lag_speed(w, w_c, h: float, tau_m: float):
    """Exact solution of tau_m w' = w_c - w over h [s] with w_c held [rad/s];
    ``tau_m = 0`` returns w_c."""
    w_c = np.asarray(w_c, dtype=float)
    if tau_m == 0.0:
        return w_c
    return lag_step(np.asarray(w, dtype=float), w_c, math.exp(-h / tau_m))


def ground_effect_ratio(z, R: float, z_min_ratio: float = 0.5):
    """Cheeseman-Bennett T_IGE / T_OGE = 1 / (1 - (R / (4 z))^2) at height z [m],
    z clamped at ``z_min_ratio * R``; exactly 1 for R = 0."""
    z = np.asarray(z, dtype=float)
    if R == 0.0:
        return np.ones_like(z)
    zz = np.maximum(z, z_min_ratio * R)
    return 1.0 / (1.0 - (R / (4.0 * zz)) ** 2)


def thrust(u_eff, z, k, p: RotorEffectsParams):
    """f = c_f u_eff k G(z) [N] for the effective command u_eff = |w| w (after lag and
    saturation), factor k and height z; (c_f u) first, so neutral k, G give Eq. 3.26 exactly."""
    return thrust_quadratic(u_eff, p.c_f) * k * ground_effect_ratio(z, p.R, p.z_min_ratio)


class RotorEffects:
    """Stepper of the two rotors: state the rotor speeds ``w`` [rad/s] (used when tau_m > 0).

    ``thrust(u1, u2, z)`` gives (f1, f2) at the current state; ``step(u1, u2, h)`` advances
    the speeds over h with the commands held. The speeds start at the initial commands
    (the motors in equilibrium)."""

    def __init__(self, p: RotorEffectsParams = RotorEffectsParams(), u0=(0.0, 0.0)):
        self.p = p
        self.k = np.array([p.k1, p.k2])
        self.w = command_to_speed(saturate_command(np.asarray(u0, dtype=float), p.w_max))

    def effective_command(self, u):
        """|w| w [rad2/s2] the rotors run at: the saturated command (no lag) or the lagged speed."""
        if self.p.tau_m == 0.0:
            return saturate_command(u, self.p.w_max)
        return speed_to_command(self.w)

    def thrust(self, u1: float, u2: float, z: float) -> tuple[float, float]:
        f = thrust(self.effective_command(np.array([u1, u2], dtype=float)), z, self.k, self.p)
        return float(f[0]), float(f[1])

    def step(self, u1: float, u2: float, h: float) -> None:
        if self.p.tau_m == 0.0:
            return
        w_c = command_to_speed(saturate_command(np.array([u1, u2], dtype=float), self.p.w_max))
        self.w = lag_speed(self.w, w_c, h, self.p.tau_m)


def simulate(t, u1, u2, z, p: RotorEffectsParams = RotorEffectsParams()):
    """Thrusts (f1, f2) [N] on the grid ``t`` [s], the commands held over each interval
    (zero-order hold, as a co-simulation master feeds them). With lag, the speed at t[i]
    comes from the step t[i-1] -> t[i] with the command of t[i-1] (the speed starts at the
    first command); without, f[i] follows the command of t[i]. The height is that of t[i].
    Vectorised over the grid for tau_m = 0; a loop over the steps otherwise."""
    t = np.asarray(t, dtype=float)
    u = np.stack([np.broadcast_to(np.asarray(u1, float), t.shape),
                  np.broadcast_to(np.asarray(u2, float), t.shape)], axis=1)
    z = np.broadcast_to(np.asarray(z, float), t.shape)
    k = np.array([p.k1, p.k2])
    if p.tau_m == 0.0:
        f = thrust(saturate_command(u, p.w_max), z[:, None], k, p)
    else:
        w_c = command_to_speed(saturate_command(u, p.w_max))
        w = np.empty_like(w_c)
        w[0] = w_c[0]
        a = np.exp(-np.diff(t) / p.tau_m)
        for i in range(1, len(t)):
            w[i] = lag_step(w[i - 1], w_c[i - 1], a[i - 1])
        f = thrust(speed_to_command(w), z[:, None], k, p)
    return f[:, 0], f[:, 1]


def sine_peak_thrust(freq: float, tau_m: float, f_max: float = 12.0, c_f: float = C_F,
                     h: float = 1e-4, periods: int = 6) -> tuple[float, float]:
    """Steady (max, min) thrust [N] of a lagged rotor commanded with the thrust sine
    f_max (1 - cos(2 pi freq t)) / 2 inverted to a speed (the thesis 5.3 experiment)."""
    t = np.arange(0.0, periods / freq, h)
    u = speed_to_command(np.sqrt(0.5 * f_max * (1 - np.cos(2 * np.pi * freq * t)) / c_f))
    f, _ = simulate(t, u, u, 1.0, RotorEffectsParams(c_f=c_f, tau_m=tau_m))
    late = t > 2.0 / freq
    return float(f[late].max()), float(f[late].min())
