"""Rest-to-rest reference trajectory, thesis Eq. 3.46.

p_ref = p_start + (p_end - p_start) s(tau),  tau = (t - t_start) / T,
s(tau) = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9,

which is Eq. 3.46 written in the normalised time tau (the thesis writes it
with t^5 (126 T^4 - 420 T^3 t + ...)/T^9). s has zero first to fourth
derivatives at both ends, so the reference starts and ends at rest.
Before ``t_start`` the reference holds the start, after ``t_start + T`` the end.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexfmu import _checks

_C = np.array([126.0, -420.0, 540.0, -315.0, 70.0])  # coefficients of tau^5..tau^9


def shape(tau):
    """s, ds/dtau, d2s/dtau2 of Eq. 3.46 for tau in [0, 1] (clipped outside)."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = sum(c * tau ** (5 + k) for k, c in enumerate(_C))
    ds = sum(c * (5 + k) * tau ** (4 + k) for k, c in enumerate(_C))
    dds = sum(c * (5 + k) * (4 + k) * tau ** (3 + k) for k, c in enumerate(_C))
    return s, ds, dds


@dataclass(frozen=True)
class Trajectory:
    """Planar rest-to-rest move (Eq. 3.46)."""

    x_start: float = _checks.param(1.0, "m", "start position x")
    z_start: float = _checks.param(1.0, "m", "start position z")
    x_end: float = _checks.param(1.0, "m", "end position x")
    z_end: float = _checks.param(1.0, "m", "end position z")
    t_start: float = _checks.param(1.0, "s", "time the move starts")
    duration: float = _checks.param(5.0, "s", "duration T of the move", positive=True)

    def __post_init__(self):
        _checks.check_params(self)          # finite, and the range on each field (duration > 0)
        dx, dz = self.x_end - self.x_start, self.z_end - self.z_start
        T = self.duration
        # per trajectory, not per call (not fields): the constants of _evaluate_float, and its
        # values before and after the move (the formula's own values at tau = 0 and 1)
        object.__setattr__(self, "_consts", (self.t_start, T, T ** 2, self.x_start, self.z_start, dx, dz))
        object.__setattr__(self, "_ends", (self._formula(0.0, 0.0, 0.0), self._formula(1.0, 0.0, 0.0)))

    def evaluate(self, t):
        """Return (x, z, vx, vz, ax, az) of the reference at time(s) t."""
        if isinstance(t, float):
            return self._evaluate_float(t)
        T = self.duration
        tau = (np.asarray(t, dtype=float) - self.t_start) / T
        inside = (tau > 0) & (tau < 1)
        s, ds, dds = shape(tau)
        ds = np.where(inside, ds, 0.0)
        dds = np.where(inside, dds, 0.0)
        dx, dz = self.x_end - self.x_start, self.z_end - self.z_start
        return (self.x_start + dx * s, self.z_start + dz * s,
                dx * ds / T, dz * ds / T, dx * dds / T**2, dz * dds / T**2)

    def _formula(self, s, ds, dds):
        """(x, z, vx, vz, ax, az) from s, ds/dtau, d2s/dtau2, as :meth:`evaluate` forms them."""
        _, T, T2, x0, z0, dx, dz = self._consts
        return (x0 + dx * s, z0 + dz * s, dx * ds / T, dz * ds / T, dx * dds / T2, dz * dds / T2)

    def _evaluate_float(self, t: float):
        """:meth:`evaluate` at one time, in floats: the same operations in the same order as
        the array path (the coefficients' products formed as there, the powers by pow, the
        sums left to right; equal to round-off, as numpy's power and C's pow can differ in
        the last bit), without numpy's per-call cost (an FMU evaluates one time per step);
        before and after the move the values the formula gives there, formed once."""
        t0, T, T2, x0, z0, dx, dz = self._consts
        tau = (t - t0) / T
        if not 0.0 < tau < 1.0:
            if tau <= 0.0:
                return self._ends[0]
            if tau >= 1.0:
                return self._ends[1]
        tc = tau
        a0, a1, a2, a3, a4 = _CS
        b0, b1, b2, b3, b4 = _CD
        d0, d1, d2, d3, d4 = _CDD
        s = a0 * tc ** 5 + a1 * tc ** 6 + a2 * tc ** 7 + a3 * tc ** 8 + a4 * tc ** 9
        ds = b0 * tc ** 4 + b1 * tc ** 5 + b2 * tc ** 6 + b3 * tc ** 7 + b4 * tc ** 8
        dds = d0 * tc ** 3 + d1 * tc ** 4 + d2 * tc ** 5 + d3 * tc ** 6 + d4 * tc ** 7
        return (x0 + dx * s, z0 + dz * s, dx * ds / T, dz * ds / T, dx * dds / T2, dz * dds / T2)


#: the coefficients of s, ds/dtau, d2s/dtau2 as shape() forms them (c, c (5 + k), c (5 + k) (4 + k))
_CS = tuple(float(c) for c in _C)
_CD = tuple(float(c * (5 + k)) for k, c in enumerate(_C))
_CDD = tuple(float(c * (5 + k) * (4 + k)) for k, c in enumerate(_C))

#: the three trajectories of thesis 6.1, from the hover at (1, 1)
SCENARIOS = {
    "traj1": dict(x_end=1.0, z_end=2.0),   # T1: +1 m in z
    "traj2": dict(x_end=2.0, z_end=1.0),   # T2: +1 m in x
    "traj3": dict(x_end=2.0, z_end=2.0),   # T3: diagonal to (2, 2)
}
