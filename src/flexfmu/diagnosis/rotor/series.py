"""Rotor step-response records: the thrust after throttle steps, as a time series.

A rotor record (``setup = "rotor"``) is a time series, not a set of static operating
points, when its time stamps are uniform (within 1e-6 of the median step), at most 0.1 s
apart and at least 100 of them (:func:`is_time_series`). Its input is then the commanded
speed the bench sets, and its output the thrust the stand reads.

* baseline: the thrust follows the command at once, f = c_f |w| w (Eq. 3.26);
* ``rotor_lag``: the motor speed lags the command with a first-order time constant tau_m,
  :func:`flexfmu.flight.rotor_effects.simulate` (the RotorsLag FMU's model); tau_m by a
  40-point log scan from the sample step to 2 s and a bounded search, c_f linear given tau_m.

The parameters written (and replayed) are fitted on the whole record. They are scored by
blocked cross-validation over the whole record, not on its tail, so that a step anywhere in
the record can confirm the lag: the record is cut into :data:`N_FOLDS` contiguous blocks in
time, each block is predicted by both models fitted on the other blocks (c_f by least squares;
tau_m at the scan's minimum on those blocks refined by a parabola through the scan's three
points around it, in log tau), and the pooled out-of-fold errors of all samples go to the
shared rule (:func:`flexfmu.diagnosis.selection.select`, N_h = every sample), the noise being
the robust second-difference estimate of the thrust
(:func:`flexfmu.diagnosis.statistics.noise_rms`). ``folds`` in ``diagnosis.json`` gives each
block's span, out-of-fold mean squares and gain, and the parameters fitted without it.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from flexfmu.diagnosis.replay import Grid
from flexfmu.diagnosis.result import Diagnosis, metrics
from flexfmu.diagnosis.rotor.replay import RotorConfig
from flexfmu.diagnosis.selection import ranking, select
from flexfmu.diagnosis.statistics import noise_rms
from flexfmu.flight.rotor_effects import RotorEffectsParams, simulate
from flexfmu.flight.rotors import speed_to_command

TAU_MAX = 2.0      # largest motor time constant searched [s]
N_FOLDS = 4        # blocked cross-validation: contiguous blocks in time (as the flights)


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


def _c_f_of(g, y, rows) -> float:
    """Least-squares c_f through the origin: y ~ c_f g on ``rows`` (g the thrust at c_f = 1)."""
    g = g[rows]
    den = float(g @ g)
    return float(g @ y[rows]) / den if den > 0 else 0.0


def _sse(g, y, rows) -> float:
    r = y[rows] - _c_f_of(g, y, rows) * g[rows]
    return float(r @ r)


def _parabola_tau(taus, sse) -> float:
    """tau at the minimum of the scan's SSE, refined by a parabola through the three scan
    points around it (uniform in log tau); the scan point itself at an edge or on a flat SSE."""
    k = int(np.argmin(sse))
    if k == 0 or k == len(taus) - 1:
        return float(taus[k])
    a, b, c = sse[k - 1], sse[k], sse[k + 1]
    den = a - 2.0 * b + c
    if not den > 0:
        return float(taus[k])
    h = math.log(taus[k + 1] / taus[k])
    x = math.log(taus[k]) + float(np.clip(0.5 * h * (a - c) / den, -h, h))
    return float(math.exp(x))


def diagnose_rotor_series(m, progress=None) -> Diagnosis:
    t, y = m.t, m.y
    n = t.size
    every = np.ones(n, bool)
    g0 = _thrust(m, 1.0, 0.0)                               # the baseline's thrust at c_f = 1
    dt = float(np.median(np.diff(t)))
    taus = np.geomspace(dt, TAU_MAX, 40)                   # a coarse scan, then a bounded search
    # blocked cross-validation: contiguous blocks in time, each predicted by the fits on the others
    k_folds = min(N_FOLDS, n)
    fold_of = np.minimum((np.arange(n) * k_folds) // n, k_folds - 1)
    yy = np.bincount(fold_of, y * y, k_folds)
    # per scan point and block: sums g.y and g.g (g the thrust at c_f = 1), so that the SSE of the
    # least-squares c_f on any set of blocks is yy - gy^2 / gg there, without keeping the scan
    gy, gg = np.empty((taus.size, k_folds)), np.empty((taus.size, k_folds))
    for i, x in enumerate(taus):
        g = _thrust(m, 1.0, x)
        gy[i], gg[i] = np.bincount(fold_of, g * y, k_folds), np.bincount(fold_of, g * g, k_folds)

    def scan_sse(train):
        a, b = gy[:, train].sum(axis=1), gg[:, train].sum(axis=1)
        return yy[train].sum() - np.divide(a * a, b, out=np.zeros_like(a), where=b > 0)

    # whole-record fit: the parameters written and replayed
    c0 = _c_f_of(g0, y, every)
    base = c0 * g0
    k = int(np.argmin(scan_sse(np.ones(k_folds, bool))))
    lo, hi = taus[max(k - 1, 0)], taus[min(k + 1, taus.size - 1)]
    tau = float(minimize_scalar(lambda x: _sse(_thrust(m, 1.0, x), y, every), bounds=(lo, hi),
                                method="bounded", options={"xatol": 1e-4 * lo}).x)
    g1 = _thrust(m, 1.0, tau)
    c1 = _c_f_of(g1, y, every)
    ext = c1 * g1
    p0_cv, p1_cv = np.empty(n), np.empty(n)
    fold_fits = []
    for b in range(k_folds):
        held, train = fold_of == b, fold_of != b
        c0_b = _c_f_of(g0, y, train)
        tau_b = _parabola_tau(taus, scan_sse(np.arange(k_folds) != b))
        g_b = _thrust(m, 1.0, tau_b)
        c1_b = _c_f_of(g_b, y, train)
        p0_cv[held] = c0_b * g0[held]
        p1_cv[held] = c1_b * g_b[held]
        fold_fits.append({"c_f_baseline": c0_b, "tau_m": tau_b, "c_f": c1_b})
    sigma = max(noise_rms(y), 1e-5 * float(np.ptp(y)), 1e-12)
    mse0 = float(np.mean((y - p0_cv) ** 2))
    mses = {"rotor_lag": float(np.mean((y - p1_cv) ** 2))}
    cause, conf, sig, thr = select(mse0, mses, {"rotor_lag": 2}, sigma ** 2, n)
    if cause == "none" and mse0 > sigma ** 2 + thr:
        cause, conf = "unexplained", 0.5
    if progress:
        progress("rotor_lag", 1.0)
    chosen_cv = p1_cv if cause == "rotor_lag" else p0_cv
    folds = []
    for b in range(k_folds):
        held = fold_of == b
        m0b = float(np.mean((y[held] - p0_cv[held]) ** 2))
        m1b = float(np.mean((y[held] - p1_cv[held]) ** 2))
        tb = t[held]
        folds.append({"block": b, "t": [float(tb[0]), float(tb[-1])], "samples": int(held.sum()),
                      "heldout_mse_baseline": m0b, "heldout_mse_extended": m1b,
                      "gain": float(1.0 - math.sqrt(m1b / m0b)) if m0b > 0 else 0.0,
                      "parameters": fold_fits[b]})
    span = float(np.ptp(y))
    b_m, e_m = metrics(y, p0_cv, span), metrics(y, chosen_cv, span)
    grid = Grid(t - t[0], dt, True, t, hold=True)
    base_cfg = RotorConfig("Rotors", {"c_f": c0})
    lag_cfg = RotorConfig("RotorsLag", {"c_f": c1, "tau_m": tau})
    extras = {"record_kind": "time series (step response)",
              "baseline_parameters": {"c_f": c0},
              "significance_threshold_mse": thr,
              # out-of-fold scores (the written parameters are the whole-record fits)
              "baseline": b_m, "extended": e_m,
              "gain": float(1.0 - e_m["rmse"] / b_m["rmse"]) if b_m["rmse"] > 0 else 0.0,
              "folds": folds,
              "scoring": (f"blocked cross-validation: {k_folds} contiguous blocks in time, each of the "
                          f"{n} samples predicted by the fits on the other blocks"),
              "units": {"speed": "rad/s (command)", "thrust": "N", "tau_m": "s", "c_f": "N s2/rad2"}}
    return Diagnosis(m, cause, conf, {"tau_m": tau, "c_f": c1} if cause == "rotor_lag" else {},
                     base, ext if cause == "rotor_lag" else base, every,
                     ranking(mse0, mses, {"rotor_lag": 2}, sig, cause), sigma,
                     {"rotor_lag": lag_cfg}, lag_cfg if cause == "rotor_lag" else base_cfg,
                     base_cfg, grid, extras)


def time_constant_closed_form(t, y, t_step: float, f0: float, f1: float) -> float:
    """The 63 % rise time [s] of a thrust step from f0 to f1 at t_step (for reports and tests):
    the thrust of a speed lag is not a first-order step itself, so this is a diagnostic."""
    target = f0 + (1 - math.exp(-1)) * (f1 - f0)
    after = (t >= t_step) & ((y - target) * np.sign(f1 - f0) >= 0)
    return float(t[after][0] - t_step) if after.any() else math.nan
