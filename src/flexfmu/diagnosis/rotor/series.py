"""Rotor step-response records: the thrust after throttle steps, as a time series.

A rotor record (``setup = "rotor"``) is a time series, not a set of static operating
points, when its time stamps are uniform (within 1e-6 of the median step), at most 0.1 s
apart and at least 100 of them (:func:`is_time_series`). Its input is then the commanded
speed the bench sets, and its output the thrust the stand reads.

* baseline: the thrust follows the command at once, f = c_f |w| w (Eq. 3.26), c_f fitted
  on the first 70 % of the record;
* ``rotor_lag``: the motor speed lags the command with a first-order time constant tau_m,
  :func:`flexfmu.flight.rotor_effects.simulate` (the RotorsLag FMU's model); tau_m and c_f
  fitted on the first 70 % (tau_m by a bounded scalar search, c_f linear given tau_m).

Both are scored on the last 30 % with the bench's significance rule
(:func:`flexfmu.diagnosis.selection.select`), the noise being the robust second-difference
estimate of the thrust (:func:`flexfmu.diagnosis.statistics.noise_rms`).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from flexfmu.diagnosis.replay import Grid
from flexfmu.diagnosis.result import Diagnosis
from flexfmu.diagnosis.rotor.replay import RotorConfig
from flexfmu.diagnosis.selection import FIT_FRACTION, ranking, select
from flexfmu.diagnosis.statistics import noise_rms
from flexfmu.flight.rotor_effects import RotorEffectsParams, simulate
from flexfmu.flight.rotors import speed_to_command

TAU_MAX = 2.0      # largest motor time constant searched [s]


def is_time_series(m) -> bool:
    dt = np.diff(m.t)
    if m.t.size < 100 or dt.size == 0:
        return False
    med = float(np.median(dt))
    return med <= 0.1 and float(np.ptp(dt)) <= 1e-6 * med + 1e-12


def _thrust(m, c_f: float, tau: float) -> np.ndarray:
    f, _ = simulate(m.t, speed_to_command(m.u), speed_to_command(m.u), 1.0,
                    RotorEffectsParams(c_f=c_f, tau_m=tau))
    return f


def _c_f(m, tau: float, rows) -> float:
    """Least-squares c_f through the origin of the thrust of a rotor lagging by tau."""
    g = _thrust(m, 1.0, tau)[rows]
    den = float(g @ g)
    return float(g @ m.y[rows]) / den if den > 0 else 0.0


def diagnose_rotor_series(m, progress=None) -> Diagnosis:
    t = m.t
    split = t[0] + FIT_FRACTION * (t[-1] - t[0])
    fit, held = t <= split, t > split
    c0 = _c_f(m, 0.0, fit)
    base = _thrust(m, c0, 0.0)

    def sse(tau):
        c = _c_f(m, tau, fit)
        r = m.y[fit] - _thrust(m, c, tau)[fit]
        return float(r @ r)

    dt = float(np.median(np.diff(t)))
    taus = np.geomspace(dt, TAU_MAX, 40)                   # a coarse scan, then a bounded search
    k = int(np.argmin([sse(x) for x in taus]))
    lo, hi = taus[max(k - 1, 0)], taus[min(k + 1, taus.size - 1)]
    tau = float(minimize_scalar(sse, bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-4 * lo}).x)
    c1 = _c_f(m, tau, fit)
    ext = _thrust(m, c1, tau)
    sigma = max(noise_rms(m.y), 1e-5 * float(np.ptp(m.y)), 1e-12)
    mse0 = float(np.mean((m.y[held] - base[held]) ** 2))
    mses = {"rotor_lag": float(np.mean((m.y[held] - ext[held]) ** 2))}
    cause, conf, sig, thr = select(mse0, mses, {"rotor_lag": 2}, sigma ** 2, int(held.sum()))
    if cause == "none" and mse0 > sigma ** 2 + thr:
        cause, conf = "unexplained", 0.5
    if progress:
        progress("rotor_lag", 1.0)
    grid = Grid(t - t[0], dt, True, t, hold=True)
    base_cfg = RotorConfig("Rotors", {"c_f": c0})
    lag_cfg = RotorConfig("RotorsLag", {"c_f": c1, "tau_m": tau})
    extras = {"record_kind": "time series (step response)",
              "baseline_parameters": {"c_f": c0},
              "significance_threshold_mse": thr,
              "scoring": f"fitted on t <= {split:g} s, scored on the {int(held.sum())} samples after",
              "units": {"speed": "rad/s (command)", "thrust": "N", "tau_m": "s", "c_f": "N s2/rad2"}}
    return Diagnosis(m, cause, conf, {"tau_m": tau, "c_f": c1} if cause == "rotor_lag" else {},
                     base, ext if cause == "rotor_lag" else base, held,
                     ranking(mse0, mses, {"rotor_lag": 2}, sig, cause), sigma,
                     {"rotor_lag": lag_cfg}, lag_cfg if cause == "rotor_lag" else base_cfg,
                     base_cfg, grid, extras)


def time_constant_closed_form(t, y, t_step: float, f0: float, f1: float) -> float:
    """The 63 % rise time [s] of a thrust step from f0 to f1 at t_step (for reports and tests):
    the thrust of a speed lag is not a first-order step itself, so this is a diagnostic."""
    target = f0 + (1 - math.exp(-1)) * (f1 - f0)
    after = (t >= t_step) & ((y - target) * np.sign(f1 - f0) >= 0)
    return float(t[after][0] - t_step) if after.any() else math.nan
