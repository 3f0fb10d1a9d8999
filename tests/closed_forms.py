"""Closed forms the tests compare the models with, written from the equations in the
module docstrings (not from the code under test).

Loop areas of a sampled sine: with N samples per period, ``u_k = U0 - A cos(theta k)``,
``theta = 2 pi / N``, and a linear filter H(z) from u to y, the trapezoid area of the closed
polygon (u_k, y_k) (:func:`flexfmu.sensing.characterise.loop_area`) is exactly

    A^2 (N sin(theta) / 2) |Im H(e^{j theta})|

(the mean of [cos(a+psi) + cos(a+theta+psi)]/2 [cos(a+theta) - cos(a)] over a period is
sin(psi) sin(theta)/2); it tends to pi A^2 |Im H(j w)| for large N.
"""
from __future__ import annotations

import cmath
import math

import numpy as np


def sine_loop_area(A: float, N: int, H: complex) -> float:
    """Trapezoid loop area of N samples per period of a sine of amplitude A through H."""
    return A * A * N * math.sin(2 * math.pi / N) / 2 * abs(H.imag)


def prony_zoh(f: float, tau: float, N: int) -> complex:
    """x/u of one Prony term at the sine's frequency f [Hz], N samples per period, discretised
    as in flexfmu.sensing.creep's docstring: x_k = a x_{k-1} + (1 - a) u_k, a = exp(-h/tau)."""
    a = math.exp(-1.0 / (N * f * tau))
    return (1 - a) / (1 - a * cmath.exp(-2j * math.pi / N))


def prony_continuous(f: float, tau: float) -> complex:
    """x/u of one Prony term in continuous time, 1 / (1 + j w tau)."""
    return 1 / (1 + 2j * math.pi * f * tau)


def clamped_arm_foh(f: float, N: int, K: float, I: float, c: float) -> complex:
    """moment / (F lever) of the clamped arm I b'' + c b' + K b = F lever, moment = K b + c b',
    discretised with a first-order hold of the force (flexfmu.sensing.rig's docstring), at the
    sine's frequency f [Hz] with N samples per period (scipy's FOH, not the project's)."""
    from scipy.signal import cont2discrete, freqz

    num, den, _ = cont2discrete(([c, K], [I, c, K]), 1.0 / (N * f), method="foh")
    return complex(freqz(num.ravel(), den, worN=[2 * math.pi / N])[1][0])


def pi_uniform(fraction: float, r_max: float, n: int):
    """Thresholds and weights of flexfmu.sensing.hysteresis.uniform_model (shape 0): r_i = r_max
    i / n, p_0 = 1 - fraction, p_i = fraction / (n - 1)."""
    r = r_max * np.arange(n) / n
    p = np.full(n, fraction / (n - 1))
    p[0] = 1 - fraction
    return r, p


def pi_cycle_area(r, p, U: float) -> float:
    """Loop area of a PI model on a settled 0..U cycle: each play (2 r < U) draws a
    parallelogram with sides 2 r (along u) and U - 2 r (along w), area 2 r (U - 2 r)."""
    r, p = np.asarray(r), np.asarray(p)
    return float(np.sum(p * 2 * r * np.clip(U - 2 * r, 0, None)))


def pi_first_cycle_gap(r, p, U: float) -> float:
    """Opening of the first 0 -> U -> 0 cycle of a PI model from rest (plays at 0) at u = U/2:
    rising w_i = max(u - r_i, 0), falling w_i = min(u + r_i, U - r_i), so play i opens by
    min(2 r_i, U/2) (for r_i < U/2)."""
    r, p = np.asarray(r), np.asarray(p)
    return float(np.sum(p * np.minimum(2 * r, U / 2)))


def half_bridge_slope(eps: float, GF: float, excitation: float, r_top: float, r_bottom: float) -> float:
    """dV/d(strain) [V] of the exact half bridge (flexfmu.sensing.bridge's docstring) with
    R_t = r_top (1 + GF eps), R_b = r_bottom (1 - GF eps) (Eq. 5.1), V = V_ex R_b/(R_t + R_b) - k V_ex:
    -2 GF V_ex r_top r_bottom / (R_t + R_b)^2."""
    s = r_top * (1 + GF * eps) + r_bottom * (1 - GF * eps)
    return -2 * GF * excitation * r_top * r_bottom / s**2
