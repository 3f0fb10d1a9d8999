"""Fixed-step integration used inside the airframe FMUs.

Classic fourth-order Runge-Kutta on a first-order state y' = f(y) with the
inputs held constant over the communication step (zero-order hold), split
into ``n`` equal substeps. :func:`substeps_for` picks ``n`` so that the
fastest mode of the linearised system stays well inside RK4's stability and
accuracy region (omega h <= ``omega_h``).
"""
from __future__ import annotations

import math


def rk4(f, y: list, h: float, n: int = 1) -> list:
    """Advance y by ``n`` RK4 substeps of size h / n; f(y) -> dy (lists)."""
    hs = h / n
    for _ in range(n):
        k1 = f(y)
        k2 = f([a + 0.5 * hs * b for a, b in zip(y, k1)])
        k3 = f([a + 0.5 * hs * b for a, b in zip(y, k2)])
        k4 = f([a + hs * b for a, b in zip(y, k3)])
        y = [a + hs / 6.0 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(y, k1, k2, k3, k4)]
    return y


def substeps_for(omega: float, sigma: float, h: float,
                 omega_h: float = 0.15, sigma_h: float = 1.0) -> int:
    """Number of RK4 substeps for a step h [s] given the fastest oscillation
    rate ``omega`` [rad/s] and the fastest decay rate ``sigma`` [1/s].

    RK4 is stable up to omega h = 2.8 (imaginary axis) and sigma h = 2.78
    (real axis). ``omega_h = 0.15`` keeps the energy error of an undamped
    hinge mode below about 1e-7 of its energy per substep, ``sigma_h = 1``
    keeps a decaying mode well resolved.
    """
    if h <= 0:
        return 1
    return max(1, math.ceil(omega * h / omega_h), math.ceil(sigma * h / sigma_h))


def substeps_per_step(h: float, reference: bool, rates: tuple, max_step: float,
                      omega_h: float | None = None) -> int:
    """Substeps of one communication step h [s] of a flexible airframe (2D and 3D share it).

    ``reference``: the reference RK4's, :func:`substeps_for` at the fastest hinge ``rates``
    (oscillation [rad/s], decay [1/s]). Otherwise the exponential (ETDRK4) or Lawson scheme's,
    whose linear hinge part is exact: substeps of at most ``max_step`` [s], and with
    ``omega_h`` given of at most ``omega_h`` / (fastest oscillation rate) as well."""
    if reference:
        return substeps_for(*rates, h)
    n = max(1, math.ceil(h / max_step - 1e-9))
    if omega_h is not None:
        n = max(n, math.ceil(rates[0] * h / omega_h - 1e-9))
    return n
