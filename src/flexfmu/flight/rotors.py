"""Rotor thrust models.

* :func:`thrust_quadratic`: f = c_f |w| w, thesis Eq. 3.26 (input u = |w| w).
* :func:`thrust_polynomial`: the bench-measured curve of Eq. 5.7,
  F(w) = 0.0016 w^2 - 0.0205 w + 0.24 (w the motor speed in Hz, 16 Hz idle,
  F(16 Hz) = 0.33 N as thesis 5.3 states), with idle-speed clipping.
"""
from __future__ import annotations

import numpy as np

C_F = 12.5e-4            # lift coefficient [N s2/rad2], Table 6.1
POLY_57 = (0.0016, -0.0205, 0.24)   # Eq. 5.7 coefficients, w in Hz -> N
IDLE_HZ = 16.0           # idle speed of the bench motor (5.3) [Hz]


def speed_to_command(w):
    """u = |w| w [rad2/s2] from a signed rotor speed w [rad/s]."""
    w = np.asarray(w, dtype=float)
    return np.abs(w) * w


def command_to_speed(u):
    """Signed rotor speed w [rad/s] with |w| w = u."""
    u = np.asarray(u, dtype=float)
    return np.sign(u) * np.sqrt(np.abs(u))


def thrust_quadratic(u, c_f: float = C_F):
    """Eq. 3.26: f = c_f |w| w = c_f u [N] for a command u = |w| w [rad2/s2]. A float u gives
    a float (the same IEEE product, without numpy's per-call cost: the FMU calls it per step)."""
    if type(u) is float:
        return c_f * u
    return c_f * np.asarray(u, dtype=float)


def command_for_thrust(f, c_f: float = C_F):
    """Inverse of Eq. 3.26: u = f / c_f."""
    return np.asarray(f, dtype=float) / c_f


def thrust_polynomial(speed_hz, coeffs=POLY_57, idle_hz: float = IDLE_HZ):
    """Eq. 5.7 with the speed clipped at the idle speed (5.3) [N]."""
    w = np.maximum(np.asarray(speed_hz, dtype=float), idle_hz)
    a, b, c = coeffs
    return a * w**2 + b * w + c
