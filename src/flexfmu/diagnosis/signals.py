"""Signal helpers of the residual diagnostics: a uniform grid, the input's
direction of change, cross-correlation, transfer estimate, residual spectrum,
loop branches by direction and a first-order lag.

The report plots use these same functions, so they show exactly what the
statistics of :mod:`flexfmu.diagnosis.residuals` measure.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal as _sig
from scipy.ndimage import uniform_filter1d

from flexfmu.diagnosis._numeric import corr, dot, robust_span  # noqa: F401
from flexfmu.diagnosis.statistics import noise_d2

#: Default settings (seconds unless noted). Passed as ``settings=`` overrides.
DEFAULTS = {
    "smooth": 0.025,        # width of the moving average before du/dt [s]
    "max_lag": 0.5,         # largest |lag| searched by the cross-correlations [s]
    "plateau_min": 1.0,     # shortest constant-input stretch that counts as a plateau [s]
    "creep_skip": 0.1,      # start of the tail fit after the step [s]
    "ring_min": 0.25,       # shortest constant-input stretch after a transient for ringing [s]
    "ring_window": 1.0,     # length of the ringing fit window [s]
    "ring_fmin": 2.0,       # lowest ringing frequency searched [Hz]
    "resonance_fmin": 1.0,  # lowest frequency of the residual spectral-peak search [Hz]
    "psd_segment": 4.0,     # Welch segment length of the residual spectrum [s]
    "lags": 20,             # Ljung-Box lags [samples]
    "n_bins": 20,           # input bins of the loop branch difference
    "recent_taus": (0.1, 0.3, 1.0, 3.0, 10.0),  # low-pass time constants of the recent-change test [s]
}


def uniform(t, *xs, rtol: float = 1e-3):
    """``(tg, dt, [xg...])``: the arrays on a uniform grid of the median sample period.

    Returns the inputs unchanged when the grid is already uniform to
    ``rtol`` of the median step; otherwise linear interpolation.
    """
    t = np.asarray(t, dtype=float)
    dts = np.diff(t)
    dt = float(np.median(dts)) if dts.size else 1.0
    if dt <= 0:
        pos = dts[dts > 0]
        dt = float(np.median(pos)) if pos.size else 1.0
    if dts.size == 0 or np.all(np.abs(dts - dt) <= rtol * dt):
        return t, dt, [np.asarray(x, dtype=float) for x in xs]
    n = int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    tg = t[0] + dt * np.arange(n)
    # np.interp needs strictly increasing abscissae: drop repeated times
    keep = np.concatenate(([True], np.diff(t) > 0))
    return tg, dt, [np.interp(tg, t[keep], np.asarray(x, dtype=float)[keep]) for x in xs]


def _smooth_width(dt, settings):
    m = int(round(settings["smooth"] / dt))
    return max(1, m | 1)  # odd


def input_direction(t, u, settings: dict | None = None):
    """``(us, du, direction, threshold)`` on a uniform grid ``t``.

    ``us`` is ``u`` smoothed by a moving average of ``settings["smooth"]``
    seconds, ``du`` its derivative [u/s]; ``direction`` is +1 (loading),
    -1 (unloading) or 0 (still) with a dead band ``threshold`` = max(5 x the
    noise of du, 2 % of the input span per second) so noise does not flip
    the direction.
    """
    s = {**DEFAULTS, **(settings or {})}
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    m = _smooth_width(dt, s)
    us = uniform_filter1d(u, size=m, mode="nearest") if m > 1 else u.copy()
    du = np.gradient(us, dt) if u.size > 1 else np.zeros_like(u)
    _, sig_u = noise_d2(u)
    if not sig_u:
        sig_u = noise_d2(u)[0] or 0.0
    sig_du = sig_u / (m * dt) * math.sqrt(2.0)
    thr = max(5.0 * sig_du, 0.02 * robust_span(u), 1e-300)
    direction = np.where(du > thr, 1, np.where(du < -thr, -1, 0)).astype(int)
    return us, du, direction, thr


def xcorr(a, b, maxlag: int):
    """Cross-correlation coefficient of ``a`` with ``b`` shifted, for lags |k| <= maxlag.

    ``c[k]`` is the Pearson correlation of ``a[i]`` with ``b[i - k]`` over the
    fixed central window ``maxlag <= i < n - maxlag`` (so every lag uses the
    same number of samples and there is no overlap bias pulling the peak to
    zero). Positive k: ``a`` lags ``b``. Returns (lags [samples], c).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    n = a.size
    L = int(max(0, min(maxlag, (n - 2) // 2)))
    m = n - 2 * L
    aw = a[L:n - L] - np.mean(a[L:n - L])
    bc = b - np.mean(b)
    num = _sig.fftconvolve(bc, aw[::-1], mode="valid")  # num[p] = sum_j aw[j] bc[p + j], p = 0..2L
    cs1 = np.concatenate(([0.0], np.cumsum(bc)))
    cs2 = np.concatenate(([0.0], np.cumsum(bc * bc)))
    p = np.arange(2 * L + 1)
    s1 = cs1[p + m] - cs1[p]
    s2 = cs2[p + m] - cs2[p]
    var_b = np.maximum(s2 - s1 * s1 / m, 0.0)
    den = np.sqrt(dot(aw, aw) * var_b)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    lags = L - p
    return lags[::-1], c[::-1]


def parabolic_offset(c, k):
    """Sub-sample offset of an extremum at index k of c by a parabola through 3 points."""
    if 0 < k < c.size - 1:
        a, b, d = c[k - 1], c[k], c[k + 1]
        den = a - 2.0 * b + d
        if den != 0:
            return float(np.clip(0.5 * (a - d) / den, -0.5, 0.5))
    return 0.0


def _nperseg(n, target):
    p = int(min(n, max(16, target)))
    return max(2, p)


def transfer(t, y0, y, settings: dict | None = None):
    """Cross-spectral estimate ``H = P_{y0 y} / P_{y0 y0}`` on a uniform grid.

    Returns ``(f, H, coherence, band, p_y0)`` where ``band`` marks the
    frequencies where the baseline output has power (> 1e-3 of its largest
    non-DC value) and the coherence is > 0.5. Welch segments of a quarter
    of the record (so a 0.2 Hz input is resolved in a 60 s record).
    """
    t = np.asarray(t, dtype=float)
    dt = float(t[1] - t[0])
    n = t.size
    nper = _nperseg(n, 1 << int(round(math.log2(max(16, n / 4)))))
    f, pxy = _sig.csd(y0, y, fs=1.0 / dt, nperseg=nper)
    _, pxx = _sig.welch(y0, fs=1.0 / dt, nperseg=nper)
    _, pyy = _sig.welch(y, fs=1.0 / dt, nperseg=nper)
    with np.errstate(divide="ignore", invalid="ignore"):
        H = np.where(pxx > 0, pxy / pxx, 0.0)
        coh = np.where((pxx > 0) & (pyy > 0), np.abs(pxy) ** 2 / (pxx * pyy), 0.0)
    band = np.zeros(f.size, dtype=bool)
    if f.size > 2:
        ref = float(np.max(pxx[1:]))
        band[1:] = (pxx[1:] > 1e-3 * ref) & (coh[1:] > 0.5) if ref > 0 else False
    return f, H, coh, band, pxx


def residual_psd(t, r, settings: dict | None = None):
    """Welch power spectral density of ``r`` on a uniform grid: (f [Hz], P [units^2/Hz])."""
    s = {**DEFAULTS, **(settings or {})}
    t = np.asarray(t, dtype=float)
    dt = float(t[1] - t[0])
    nper = _nperseg(t.size, 1 << int(round(math.log2(max(16, s["psd_segment"] / dt)))))
    return _sig.welch(r, fs=1.0 / dt, nperseg=nper)


def branch_curves(u, r, direction, n_bins: int = 20):
    """Binned mean of ``r`` against ``u`` on loading and unloading: (centres, mean_load, mean_unload, n_load, n_unload).

    Bins span the 2nd..98th percentile of the input where it moves; empty
    bins are NaN.
    """
    moving = direction != 0
    if moving.sum() < 4:
        e = np.full(n_bins, np.nan)
        return e, e, e, np.zeros(n_bins, int), np.zeros(n_bins, int)
    lo, hi = np.percentile(u[moving], [2, 98])
    if hi <= lo:
        hi = lo + 1e-12
    edges = np.linspace(lo, hi, n_bins + 1)
    k = np.clip(np.searchsorted(edges, u, side="right") - 1, 0, n_bins - 1)
    inside = (u >= lo) & (u <= hi)
    out = []
    for d in (1, -1):
        sel = inside & (direction == d)
        cnt = np.bincount(k[sel], minlength=n_bins)
        sm = np.bincount(k[sel], weights=r[sel], minlength=n_bins)
        with np.errstate(invalid="ignore", divide="ignore"):
            out.append((np.where(cnt > 0, sm / np.maximum(cnt, 1), np.nan), cnt))
    centres = 0.5 * (edges[1:] + edges[:-1])
    return centres, out[0][0], out[1][0], out[0][1], out[1][1]


def true_runs(mask):
    """(start, stop) index pairs of the True runs of a boolean array (stop exclusive)."""
    m = np.concatenate(([False], np.asarray(mask, bool), [False]))
    d = np.diff(m.astype(np.int8))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def first_order_lag(x, tau: float, dt: float):
    """First-order low-pass ``tau x_f' = x - x_f`` (exact for a held input), starting at rest at x[0]."""
    a = math.exp(-dt / tau)
    zi = np.array([a * x[0]])
    out, _ = _sig.lfilter([1.0 - a], [1.0, -a], x, zi=zi)
    return out
