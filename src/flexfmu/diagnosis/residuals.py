"""Residual diagnostics: which signature does ``r = y - y0`` carry?

Pure functions on arrays, independent of the diagnosis pipeline. ``t`` [s] is
the record's time grid (increasing, possibly non-uniform), ``u`` the input
(bench: force [N]; rotor: speed), ``y`` the measured output, ``y0`` the
baseline simulated output on the same grid. :func:`diagnostics` returns a
nested, JSON-serialisable dict of statistics (floats, ints, strings, lists,
``None`` where a statistic cannot be computed on this record), one section
per signature of the field notes' "Telling causes apart" table:

========== =================================================================
noise      sensor noise from the residual, independent of slow structure;
           how many noise levels the residual is
drift      residual against time and the offset at low input, start vs end
gain       residual against the baseline output: relative gain error and
           curvature, and the variance each explains
loop       residual against input split by the direction of change of the
           input (loading/unloading): branch difference and loop area, per
           cycle (rate dependence)
creep      exponential tails at constant input after steps; correlation with
           the input's recent change
delay      cross-correlation lag of y against y0 and of r against du/dt;
           phase of y/y0 against frequency
resonance  residual spectral peak and its prominence; ringing after input
           transients (frequency, logarithmic decrement)
whiteness  Ljung-Box on the residual (and on y - y_ext if given)
========== =================================================================

The time-series sections (loop, creep, delay, resonance) work on a uniform
grid with the median sample period; a non-uniform record is linearly
interpolated onto it for those sections only. Noise, drift, gain and
whiteness use the samples as recorded (interpolation would average noise).

Each section is computed on its own; a section that fails numerically on an
odd record returns ``{"error": message}`` instead of stopping the others.
The helpers :func:`uniform`, :func:`input_direction`, :func:`xcorr`,
:func:`transfer`, :func:`residual_psd`, :func:`branch_curves` are public so
the report plots show exactly what the statistics measure.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal as _sig
from scipy.ndimage import median_filter, uniform_filter1d
from scipy.optimize import minimize, minimize_scalar
from scipy.stats import chi2

from flexfmu import _checks
from flexfmu.errors import FlexError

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

_SECTIONS = ("noise", "drift", "gain", "loop", "creep", "delay", "resonance", "whiteness")


# ---------------------------------------------------------------- small helpers

def _f(x):
    """float or None (for NaN/inf) - JSON-safe."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _f(obj)
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return obj


def _dot(a, b) -> float:
    """1-D dot product without BLAS (multithreaded BLAS stalls on a loaded machine for long vectors)."""
    return float(np.einsum("i,i->", a, b))


def _lstsq(X, y):
    """Least squares for a tall, thin X by its (column-scaled) normal equations, without threaded BLAS."""
    nrm = np.sqrt(np.einsum("ij,ij->j", X, X))
    nrm[nrm == 0] = 1.0
    Xs = X / nrm
    G = np.einsum("ij,ik->jk", Xs, Xs)
    h = np.einsum("ij,i->j", Xs, y)
    sol = np.linalg.lstsq(G, h, rcond=None)[0]
    return sol / nrm


def _mv(X, s):
    return np.einsum("ij,j->i", X, s)


def _corr(a, b):
    a = a - a.mean()
    b = b - b.mean()
    den = math.sqrt(_dot(a, a) * _dot(b, b))
    return _dot(a, b) / den if den > 0 else None


def _span(x):
    """Robust span: 99.5th minus 0.5th percentile (the full span for short records)."""
    if x.size < 50:
        return float(np.ptp(x))
    lo, hi = np.percentile(x, [0.5, 99.5])
    return float(hi - lo)


def noise_d2(x) -> tuple[float | None, float | None]:
    """White-noise rms of ``x`` from its second differences: (rms estimator, MAD estimator).

    ``d2 = x[i+1] - 2 x[i] + x[i-1]`` has variance ``6 sigma^2`` for white
    noise and nearly none from slow structure (a sine of frequency f loses a
    factor (2 pi f dt)^2). ``sqrt(mean(d2^2)/6)`` and the robust
    ``1.4826 MAD(d2)/sqrt(6)`` (insensitive to the spikes steps leave).
    """
    x = np.asarray(x, dtype=float)
    if x.size < 5:
        return None, None
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    rms = math.sqrt(float(np.mean(d2**2)) / 6.0)
    mad = 1.4826 * float(np.median(np.abs(d2 - np.median(d2)))) / math.sqrt(6.0)
    return rms, mad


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
    thr = max(5.0 * sig_du, 0.02 * _span(u), 1e-300)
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
    den = np.sqrt(_dot(aw, aw) * var_b)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    lags = L - p
    return lags[::-1], c[::-1]


def _parabolic(c, k):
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


def _runs(mask):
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


def ljung_box(x, lags: int = 20) -> dict:
    """Ljung-Box portmanteau test of whiteness.

    ``Q = n (n + 2) sum_{k=1..h} rho_k^2 / (n - k)`` with ``rho_k`` the
    sample autocorrelation; under whiteness Q ~ chi2(h). Returns ``q``,
    ``lags`` (h), ``p`` (chi2 survival), ``log10_p`` (for p below double
    precision), ``rho1``.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    h = int(min(lags, n // 5))
    if h < 1:
        return {"q": None, "lags": 0, "p": None, "log10_p": None, "rho1": None}
    x = x - x.mean()
    den = _dot(x, x)
    if den <= 0:
        return {"q": 0.0, "lags": h, "p": 1.0, "log10_p": 0.0, "rho1": 0.0}
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    X = np.fft.rfft(x, nfft)
    ac = np.fft.irfft(X * np.conj(X), nfft)[: h + 1] / den
    rho = ac[1:]
    q = n * (n + 2) * float(np.sum(rho**2 / (n - np.arange(1, h + 1))))
    lp = float(chi2.logsf(q, h))
    if not math.isfinite(lp):  # beyond double precision: leading term of the upper incomplete gamma
        lp = (h / 2 - 1) * math.log(q / 2) - q / 2 - math.lgamma(h / 2)
    return {"q": q, "lags": h, "p": float(chi2.sf(q, h)), "log10_p": lp / math.log(10), "rho1": float(rho[0])}


# ---------------------------------------------------------------- sections

def _noise(c):
    rms_d2, rms_mad = noise_d2(c["r"])
    est = rms_mad if rms_mad else rms_d2
    given = c["noise_given"]
    used = given if given is not None else est
    r = c["r"]
    rms_r = math.sqrt(float(np.mean(r**2)))
    std_r = float(np.std(r))
    return {"rms_d2": rms_d2, "rms_mad": rms_mad, "estimate": est, "given": given, "used": used,
            "residual_rms": rms_r, "residual_std": std_r, "residual_mean": float(np.mean(r)),
            "ratio": rms_r / used if used else None, "ratio_std": std_r / used if used else None,
            "residual_rms_frac": rms_r / c["span_y"] if c["span_y"] else None}


def _drift(c):
    t, r, u, y0 = c["t"], c["r"], c["u"], c["y0"]
    n = t.size
    dur = float(t[-1] - t[0])
    out = {"slope": None, "intercept": None, "corr_t": None, "total": None, "total_frac": None,
           "slope_partial": None, "total_partial_frac": None,
           "offset_low": None, "offset_start": None, "offset_end": None, "offset_change": None,
           "offset_change_noise": None, "offset_change_frac": None, "offset_settled": False,
           "n_low_start": 0, "n_low_end": 0}
    if n < 3 or dur <= 0:
        return out
    tc = t - t.mean()
    slope = _dot(tc, r - r.mean()) / _dot(tc, tc)
    out.update(slope=slope, intercept=float(r.mean() - slope * t.mean()), corr_t=_corr(t, r),
               total=slope * dur, total_frac=slope * dur / c["span_y"] if c["span_y"] else None)
    cols = [np.ones(n), tc]
    if np.ptp(y0) > 0:
        cols.append(y0 - y0.mean())
    sol = _lstsq(np.column_stack(cols), r)
    out["slope_partial"] = float(sol[1])
    out["total_partial_frac"] = float(sol[1]) * dur / c["span_y"] if c["span_y"] else None
    span_u = float(np.ptp(u))
    low = u <= u.min() + 0.1 * span_u if span_u > 0 else np.ones(n, bool)
    start = t <= t[0] + 0.2 * dur
    end = t >= t[-1] - 0.2 * dur
    if low.any():
        out["offset_low"] = float(np.mean(r[low]))
    # settled samples: the last 30 % of each constant-input plateau (creep tails have died down there)
    settled = np.zeros(n, bool)
    min_len = c["s"]["plateau_min"] / c["dt"]
    for a, b in c["still_runs"]:
        if b - a >= min_len:
            settled |= (t >= c["tg"][a + int(0.7 * (b - a))]) & (t <= c["tg"][b - 1])
    use_settled = bool(np.any(low & start & settled) and np.any(low & end & settled))
    if use_settled:
        low = low & settled
    out["offset_settled"] = use_settled
    ns, ne = int(np.sum(low & start)), int(np.sum(low & end))
    out["n_low_start"], out["n_low_end"] = ns, ne
    if ns:
        out["offset_start"] = float(np.mean(r[low & start]))
    if ne:
        out["offset_end"] = float(np.mean(r[low & end]))
    if ns and ne:
        out["offset_change"] = out["offset_end"] - out["offset_start"]
        if c["noise"]:
            out["offset_change_noise"] = out["offset_change"] / c["noise"]
        if c["span_y"]:
            out["offset_change_frac"] = out["offset_change"] / c["span_y"]
    return out


def _gain(c):
    r, y0 = c["r"], c["y0"]
    out = {"a": None, "b": None, "c": None, "a_linear": None, "c_linear": None,
           "r2_linear": None, "r2_quadratic": None, "r2_curvature": None, "curvature_rel": None,
           "corr_y0": None}
    n = r.size
    s = float(np.max(np.abs(y0)))
    if n < 4 or np.ptp(y0) <= 1e-12 * max(s, 1e-300):
        return out
    z = y0 / s
    rc = r - r.mean()
    sst = _dot(rc, rc)
    X1 = np.column_stack([np.ones(n), z])
    s1 = _lstsq(X1, r)
    X2 = np.column_stack([np.ones(n), z, z * z])
    s2 = _lstsq(X2, r)
    e1, e2 = r - _mv(X1, s1), r - _mv(X2, s2)
    r2l = 1.0 - _dot(e1, e1) / sst if sst > 0 else 0.0
    r2q = 1.0 - _dot(e2, e2) / sst if sst > 0 else 0.0
    b = float(s2[2]) / s**2
    out.update(a=float(s2[1]) / s, b=b, c=float(s2[0]), a_linear=float(s1[1]) / s, c_linear=float(s1[0]),
               r2_linear=r2l, r2_quadratic=r2q, r2_curvature=r2q - r2l,
               curvature_rel=b * float(np.ptp(y0)) / 4.0, corr_y0=_corr(y0, r))
    return out


def _loop(c):
    tg, rg, us, direction = c["tg"], c["rg"], c["us"], c["direction"]
    span_y, span_u = c["span_y"], c["span_u"]
    out = {"moving_frac": float(np.mean(direction != 0)) if direction.size else 0.0,
           "branch_diff": None, "branch_diff_frac": None, "branch_diff_noise": None,
           "branch_diff_rms_frac": None, "loop_area_frac": None, "n_bins": 0,
           "n_cycles": 0, "cycle_area_median": None, "cycle_area_corr_logperiod": None,
           "cycle_area_short_over_long": None, "cycles": []}
    nl, nu = int(np.sum(direction == 1)), int(np.sum(direction == -1))
    if min(nl, nu) < max(10, 0.05 * direction.size) or span_u <= 0 or not span_y:
        return out
    centres, ml, mu, cl, cu = branch_curves(us, rg, direction, c["s"]["n_bins"])
    ok = (cl >= 3) & (cu >= 3)
    if ok.sum() >= 2:
        d = (ml - mu)[ok]
        bd = float(np.mean(d))
        width = float(centres[1] - centres[0]) if centres.size > 1 else 0.0
        out.update(branch_diff=bd, branch_diff_frac=bd / span_y,
                   branch_diff_noise=bd / c["noise"] if c["noise"] else None,
                   branch_diff_rms_frac=math.sqrt(float(np.mean(d**2))) / span_y,
                   loop_area_frac=float(-np.sum(d) * width) / (span_u * span_y), n_bins=int(ok.sum()))
    # cycles: from one minimum of the input (unloading -> loading) to the next
    nz = np.flatnonzero(direction != 0)
    dn = direction[nz]
    sw = np.flatnonzero((dn[:-1] == -1) & (dn[1:] == 1))
    mins = [int(nz[k] + np.argmin(us[nz[k]:nz[k + 1] + 1])) for k in sw]
    if len(mins) >= 2:
        i0, i1 = np.array(mins[:-1]), np.array(mins[1:])
        seg = 0.5 * (rg[1:] + rg[:-1]) * np.diff(us)
        A = np.concatenate(([0.0], np.cumsum(seg)))
        area = -(A[i1] - A[i0])  # positive when the output lags (low on loading, high on unloading)
        umax = np.array([us[a:b + 1].max() for a, b in zip(i0, i1)])
        umin = np.array([us[a:b + 1].min() for a, b in zip(i0, i1)])
        amp = umax - umin
        major = amp > 0.3 * span_u
        cyc = []
        for a, b, ar, am in zip(i0[major], i1[major], area[major], amp[major]):
            cyc.append({"t0": float(tg[a]), "period": float(tg[b] - tg[a]), "amplitude_u": float(am),
                        "area_frac": float(ar) / (float(am) * span_y)})
        out["n_cycles"] = len(cyc)
        out["cycles"] = cyc[:200]
        if cyc:
            areas = np.array([q["area_frac"] for q in cyc])
            per = np.array([q["period"] for q in cyc])
            out["cycle_area_median"] = float(np.median(areas))
            if len(cyc) >= 3 and per.max() > 1.5 * per.min():
                out["cycle_area_corr_logperiod"] = _corr(np.log(per), areas)
                g = math.exp(float(np.mean(np.log(per))))
                short, long_ = areas[per < g], areas[per >= g]
                if short.size and long_.size and np.median(long_) != 0:
                    out["cycle_area_short_over_long"] = float(np.median(short) / np.median(long_))
    return out


def _fit_exp_tail(tt, rr, tau_lo, tau_hi):
    """Least squares ``rr = a + b exp(-tt/tau)``: (a, b, tau, sse, sse_const)."""
    if tt.size > 400:
        m = tt.size // 400
        k = (tt.size // m) * m
        tt = tt[:k].reshape(-1, m).mean(1)
        rr = rr[:k].reshape(-1, m).mean(1)
    rc = rr - rr.mean()
    sst = _dot(rc, rc)

    def fit(tau):
        e = np.exp(-tt / tau)
        ec = e - e.mean()
        see = _dot(ec, ec)
        if see <= 0:
            return sst, 0.0, float(rr.mean())
        b = _dot(ec, rc) / see
        return sst - b * _dot(ec, rc), b, float(rr.mean()) - b * float(e.mean())

    taus = np.geomspace(tau_lo, tau_hi, 48)
    E = np.exp(-tt[None, :] / taus[:, None])
    Ec = E - E.mean(1, keepdims=True)
    see = np.einsum("ij,ij->i", Ec, Ec)
    ser = _mv(Ec, rc)
    with np.errstate(divide="ignore", invalid="ignore"):
        sse = np.where(see > 0, sst - ser**2 / see, sst)
    k = int(np.argmin(sse))
    lo, hi = math.log(taus[max(k - 1, 0)]), math.log(taus[min(k + 1, taus.size - 1)])
    if hi > lo:
        res = minimize_scalar(lambda q: fit(math.exp(q))[0], bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-4})
        tau = math.exp(float(res.x))
    else:
        tau = float(taus[k])
    s_, b, a = fit(tau)
    return a, b, tau, s_, sst


def _plateaus(c):
    """Still runs of the input: list of (i0, i1) on the uniform grid, with the smoothed input nearly constant."""
    direction, us = c["direction"], c["us"]
    tol = c["tol_u"]
    st, sp = _runs(direction == 0)
    out = []
    for a, b in zip(st, sp):
        if b - a < 2:
            continue
        if float(np.ptp(us[a:b])) <= 2.0 * tol:
            out.append((int(a), int(b)))
    return out


def _creep(c):
    s = c["s"]
    tg, ug, rg, y0g, us, dt = c["tg"], c["ug"], c["rg"], c["y0g"], c["us"], c["dt"]
    noise = c["noise"] or 0.0
    out = {"n_plateaus": 0, "n_fitted": 0, "tau_median": None, "amplitude_rel_median": None,
           "amplitude_rel_sign_agreement": None, "tail_frac_median": None, "plateaus": [],
           "recent_change": None}
    runs = c["still_runs"]
    min_len = int(math.ceil(s["plateau_min"] / dt))
    plats = []
    prev_end = None
    prev_level_u = prev_level_y = None
    for a, b in runs:
        long_enough = (b - a) >= min_len
        if a > 0 and long_enough:
            gap0 = prev_end if prev_end is not None and prev_end <= a else max(0, a - int(round(1.0 / dt)))
            lvl_u = float(np.median(ug[a:b]))
            q = a + int(0.8 * (b - a))
            lvl_y = float(np.median(y0g[q:b]))
            before_u = prev_level_u if prev_end is not None and a - prev_end < int(round(1.0 / dt)) + 1 \
                else float(us[gap0])
            before_y = prev_level_y if prev_end is not None and a - prev_end < int(round(1.0 / dt)) + 1 \
                else float(y0g[gap0])
            du_step = lvl_u - before_u
            if abs(du_step) > 2.0 * c["tol_u"]:
                mid = 0.5 * (lvl_u + before_u)
                seg = us[gap0:a + 1]
                cross = np.flatnonzero((seg - mid) * np.sign(du_step) >= 0)
                i_step = gap0 + (int(cross[0]) if cross.size else (a - gap0) // 2)
                t_step = float(tg[i_step])
                dy_step = lvl_y - before_y
                j0 = max(a, int(np.searchsorted(tg, t_step + s["creep_skip"])))
                if b - j0 >= 8:
                    tt = tg[j0:b] - t_step
                    rr = rg[j0:b]
                    T = float(tt[-1])
                    tau_lo = max(2.0 * dt, 0.1 * float(tt[0]), 0.01)
                    tau_hi = max(3.0 * T, 2.0 * tau_lo)
                    A, B, tau, sse, sst = _fit_exp_tail(tt, rr, tau_lo, tau_hi)
                    change = abs(B) * (math.exp(-tt[0] / tau) - math.exp(-tt[-1] / tau))
                    bounded = tau > 0.8 * tau_hi or tau < 1.2 * tau_lo
                    significant = bool(change > 3.0 * noise and sst > 0 and sse < 0.5 * sst)
                    plats.append({"t_step": t_step, "t_end": float(tg[b - 1]), "step_u": du_step,
                                  "step_y": dy_step, "tau": tau, "amplitude": B, "offset": A,
                                  "amplitude_rel": B / dy_step if dy_step else None,
                                  "tail_change": change,
                                  "r2": 1.0 - sse / sst if sst > 0 else None,
                                  "bounded": bool(bounded), "significant": significant})
        if long_enough:
            prev_end = b
            prev_level_u = float(np.median(ug[a:b]))
            q = a + int(0.8 * (b - a))
            prev_level_y = float(np.median(y0g[q:b]))
    out["n_plateaus"] = len(plats)
    out["plateaus"] = plats[:100]
    good = [p for p in plats if p["significant"] and not p["bounded"]]
    out["n_fitted"] = len(good)
    if good:
        out["tau_median"] = float(np.median([p["tau"] for p in good]))
        rel = [p["amplitude_rel"] for p in good if p["amplitude_rel"] is not None]
        if rel:
            med = float(np.median(rel))
            out["amplitude_rel_median"] = med
            out["amplitude_rel_sign_agreement"] = float(np.mean(np.sign(rel) == np.sign(med)))
        if c["span_y"]:
            out["tail_frac_median"] = float(np.median([abs(p["amplitude"]) for p in good])) / c["span_y"]
    # correlation of r with the recent change of the (baseline) output: lowpass(y0) - y0
    dur = float(tg[-1] - tg[0])
    rows = []
    if y0g.size >= 16 and np.ptp(y0g) > 0:
        for tau in s["recent_taus"]:
            if tau > dur / 2 or tau < 2 * dt:
                continue
            x = first_order_lag(y0g, tau, dt) - y0g
            if np.ptp(x) <= 0:
                continue
            Z = np.column_stack([np.ones_like(x), y0g - y0g.mean()])
            X = np.column_stack([Z, x])
            sol = _lstsq(X, rg)
            # partial correlation: both with the constant and y0 regressed out
            rx = x - _mv(Z, _lstsq(Z, x))
            rr_ = rg - _mv(Z, _lstsq(Z, rg))
            rows.append({"tau": float(tau), "corr": _corr(x, rg), "corr_partial": _corr(rx, rr_),
                         "coef": float(sol[2])})
    if rows:
        best = max(rows, key=lambda q: abs(q["corr_partial"] or 0.0))
        out["recent_change"] = {"tau": best["tau"], "corr": best["corr"], "corr_partial": best["corr_partial"],
                                "coef": best["coef"], "by_tau": rows}
    return out


def _delay(c):
    s = c["s"]
    tg, yg, y0g, rg, du, dt = c["tg"], c["yg"], c["y0g"], c["rg"], c["du"], c["dt"]
    n = tg.size
    out = {"lag": None, "lag_corr": None, "max_lag": None, "r_du_lag": None, "r_du_corr": None,
           "phase_delay": None, "phase_slope_delay": None, "phase_intercept": None, "phase_rms_dev": None,
           "band": None, "n_band": 0, "mag_mean": None, "mag_rel_spread": None}
    if n < 16 or np.ptp(y0g) <= 0:
        return out
    L = int(min(round(s["max_lag"] / dt), n // 4))
    out["max_lag"] = L * dt
    if L >= 1:
        yd = _sig.detrend(yg)
        y0d = _sig.detrend(y0g)
        lags, cc = xcorr(yd, y0d, L)
        k = int(np.argmax(cc))
        out["lag"] = (lags[k] + _parabolic(cc, k)) * dt
        out["lag_corr"] = float(cc[k])
        if np.ptp(du) > 0:
            lags2, c2 = xcorr(rg, du, L)
            k2 = int(np.argmax(np.abs(c2)))
            out["r_du_lag"] = (lags2[k2] + _parabolic(np.abs(c2), k2)) * dt
            out["r_du_corr"] = float(c2[k2])
    f, H, coh, band, pxx = transfer(tg, y0g, yg, s)
    if band.sum() >= 1:
        fb, Hb = f[band], H[band]
        cb = np.minimum(coh[band], 0.999)
        w = pxx[band] / pxx[band].max() * cb / (1.0 - cb)  # power x inverse phase variance
        ph = np.unwrap(np.angle(Hb))
        om = 2 * math.pi * fb
        d0 = -float(np.sum(w * om * ph) / np.sum(w * om**2))
        out["phase_delay"] = d0
        out["band"] = [float(fb.min()), float(fb.max())]
        out["n_band"] = int(band.sum())
        if fb.size >= 3 and fb.max() > 2 * fb.min():
            X = np.column_stack([np.ones_like(om), om]) * np.sqrt(w)[:, None]
            sol, *_ = np.linalg.lstsq(X, ph * np.sqrt(w), rcond=None)
            out["phase_slope_delay"] = -float(sol[1])
            out["phase_intercept"] = float(sol[0])
        out["phase_rms_dev"] = math.sqrt(float(np.sum(w * (ph + om * d0) ** 2) / np.sum(w)))
        mag = np.abs(Hb)
        out["mag_mean"] = float(np.mean(mag))
        out["mag_rel_spread"] = float(np.std(mag) / np.mean(mag)) if np.mean(mag) > 0 else None
    return out


def _damped_sine_fit(tt, x, f_guess, f_lo, f_hi):
    """``x = exp(-sigma tt) (A cos 2 pi f tt + B sin 2 pi f tt) + c0``: (f, sigma, amplitude, r2).

    Variable projection: Nelder-Mead on (f, log sigma), the linear part by
    its 3 x 3 normal equations.
    """
    n = tt.size
    xc = x - x.mean()
    sst = _dot(xc, xc)
    sx = float(x.sum())
    xx = _dot(x, x)

    def solve(f, sig):
        e = np.exp(-sig * tt)
        w = 2 * math.pi * f * tt
        ec, es = e * np.cos(w), e * np.sin(w)
        G = np.array([[_dot(ec, ec), _dot(ec, es), ec.sum()],
                      [0.0, _dot(es, es), es.sum()],
                      [0.0, 0.0, float(n)]])
        G[1, 0], G[2, 0], G[2, 1] = G[0, 1], G[0, 2], G[1, 2]
        rhs = np.array([_dot(ec, x), _dot(es, x), sx])
        try:
            sol = np.linalg.solve(G, rhs)
        except np.linalg.LinAlgError:
            return sst, np.zeros(3)
        return max(xx - float(np.sum(sol * rhs)), 0.0), sol

    def sse(p):
        f, ls = p
        if not (f_lo <= f <= f_hi) or not (-20 < ls < 20):
            return sst * 10 + 1.0
        return solve(f, math.exp(ls))[0]

    T = float(tt[-1] - tt[0]) if n > 1 else 1.0
    h = n // 2
    r1 = math.sqrt(float(np.mean(xc[:h] ** 2)) + 1e-300)
    r2_ = math.sqrt(float(np.mean(xc[h:] ** 2)) + 1e-300)
    sig0 = min(max(2.0 * math.log(max(r1 / r2_, 1.0001)) / T, 0.2 / T), 50.0 / T)
    best = None
    for s0 in (sig0, 5.0 / T):
        res = minimize(sse, [f_guess, math.log(s0)], method="Nelder-Mead",
                       options={"xatol": 1e-5, "fatol": 1e-10 * max(sst, 1e-300), "maxiter": 200})
        if best is None or res.fun < best.fun:
            best = res
        if sst > 0 and best.fun < 0.5 * sst:  # a good fit from the envelope guess: done
            break
    f, ls = best.x
    sig = math.exp(ls)
    e_, sol = solve(f, sig)
    return float(f), sig, float(math.hypot(sol[0], sol[1])), 1.0 - e_ / sst if sst > 0 else 0.0


def _resonance(c):
    s = c["s"]
    tg, rg, dt, y0g = c["tg"], c["rg"], c["dt"], c["y0g"]
    noise = c["noise"] or 0.0
    fs = 1.0 / dt
    out = {"peak_freq": None, "prominence": None, "prominence_global": None, "peak_rms": None,
           "peak_rms_noise": None, "search_band": None,
           "ringing": {"n_events": 0, "n_ringing": 0, "frequency": None, "log_decrement": None,
                       "zeta": None, "amplitude_rel": None, "events": []}}
    n = tg.size
    if n >= 32:
        f, P = residual_psd(tg, rg, s)
        df = float(f[1] - f[0]) if f.size > 1 else fs
        f_lo = max(s["resonance_fmin"], 4 * df)
        f_hi = 0.8 * fs / 2
        band = (f >= f_lo) & (f <= f_hi)
        if band.sum() >= 8 and np.all(P[band] >= 0):
            fb, Pb = f[band], P[band]
            # local median over +-half an octave, on a log-frequency grid
            lf = np.log2(fb)
            ng = int(max(16, min(512, band.sum())))
            grid = np.linspace(lf[0], lf[-1], ng)
            lp = np.interp(grid, lf, np.log(Pb + 1e-300))
            size = max(3, int(round(1.0 / max(grid[1] - grid[0], 1e-9))) | 1)
            med = np.exp(np.interp(lf, grid, median_filter(lp, size=min(size, 2 * ng - 1), mode="nearest")))
            ratio = Pb / np.maximum(med, 1e-300)
            k = int(np.argmax(ratio))
            off = _parabolic(np.log(Pb + 1e-300), k)
            out["peak_freq"] = float(fb[k] + off * df)
            out["prominence"] = float(ratio[k])
            out["prominence_global"] = float(Pb[k] / np.median(Pb)) if np.median(Pb) > 0 else None
            # excess power of the peak over the local median within +-10 % of the peak frequency
            near = np.abs(fb - fb[k]) <= max(0.1 * fb[k], 2 * df)
            exc = float(np.sum(np.maximum(Pb[near] - med[near], 0.0)) * df)
            out["peak_rms"] = math.sqrt(exc)
            out["peak_rms_noise"] = math.sqrt(exc) / noise if noise else None
            out["search_band"] = [float(fb[0]), float(fb[-1])]
    # ringing after input transients: still stretches right after a moving stretch
    ring = out["ringing"]
    events = []
    nmin = int(math.ceil(s["ring_min"] / dt))
    nwin = int(round(s["ring_window"] / dt))
    for a, b in c["still_runs"]:
        if a == 0 or b - a < nmin:
            continue
        gap0 = max(0, a - int(round(0.5 / dt)))
        # start of the moving stretch before this still run
        mv = np.flatnonzero(c["direction"][gap0:a] == 0)
        g0 = gap0 + (int(mv[-1]) + 1 if mv.size else 0)
        ref = float(np.ptp(y0g[g0:a + 1])) if a + 1 > g0 else 0.0
        events.append((a, min(b, a + nwin), ref))
    ring["n_events"] = len(events)
    f_hi = 0.8 * fs / 2
    fits = []
    for a, b, ref in sorted(events, key=lambda e: -e[2])[:10]:
        tt = tg[a:b] - tg[a]
        if tt.size < 16:
            continue
        x = rg[a:b]
        T = float(tt[-1])
        # remove slow structure (creep tail, drift) by a quadratic
        x = x - np.polyval(np.polyfit(tt, x, 2), tt)
        f_lo = max(s["ring_fmin"], 3.0 / T)
        if f_lo >= f_hi:
            continue
        if noise and float(np.std(x)) < 1.2 * noise:  # nothing above the noise to fit
            fits.append({"t": float(tg[a]), "frequency": None, "log_decrement": None, "amplitude": None,
                         "amplitude_rel": None, "r2": None, "significant": False})
            continue
        nfft = 1 << int(math.ceil(math.log2(8 * tt.size)))
        X = np.abs(np.fft.rfft(x * np.hanning(tt.size), nfft))
        fr = np.fft.rfftfreq(nfft, dt)
        sel = (fr >= f_lo) & (fr <= f_hi)
        if not sel.any():
            continue
        f0 = float(fr[sel][int(np.argmax(X[sel]))])
        # block-average to about 12 samples per period (keeps f and the decay, scales the amplitude
        # by sinc(f m dt), corrected below)
        m = max(1, int(1.0 / (12.0 * f0 * dt)))
        if m > 1:
            k = (tt.size // m) * m
            ttd, xd = tt[:k].reshape(-1, m).mean(1), x[:k].reshape(-1, m).mean(1)
        else:
            ttd, xd = tt, x
        if ttd.size < 12:
            continue
        fq, sig, amp, r2 = _damped_sine_fit(ttd, xd, f0, f_lo, min(f_hi, 0.4 / (m * dt)))
        if m > 1:
            amp /= max(abs(np.sinc(fq * m * dt)), 0.1)
            amp *= math.exp(sig * (ttd[0] - tt[0]))
        dec = sig / fq if fq > 0 else None
        ok = bool(amp > 4.0 * noise and r2 > 0.3)
        fits.append({"t": float(tg[a]), "frequency": fq, "log_decrement": dec, "amplitude": amp,
                     "amplitude_rel": amp / ref if ref > 0 else None, "r2": r2, "significant": ok})
    ring["events"] = fits
    good = [e for e in fits if e["significant"]]
    ring["n_ringing"] = len(good)
    if good:
        ring["frequency"] = float(np.median([e["frequency"] for e in good]))
        dec = float(np.median([e["log_decrement"] for e in good]))
        ring["log_decrement"] = dec
        ring["zeta"] = dec / math.sqrt(4 * math.pi**2 + dec**2)
        rel = [e["amplitude_rel"] for e in good if e["amplitude_rel"] is not None]
        ring["amplitude_rel"] = float(np.median(rel)) if rel else None
    return out


def _whiteness(c):
    lags = c["s"]["lags"]
    out = {"baseline": ljung_box(c["r"], lags), "extended": None, "input_xcorr_max": None}
    if c["y_ext"] is not None:
        out["extended"] = ljung_box(c["y"] - c["y_ext"], lags)
    if c["tg"].size >= 16 and np.ptp(c["ug"]) > 0:
        L = int(min(round(c["s"]["max_lag"] / c["dt"]), c["tg"].size // 4))
        _, cc = xcorr(c["rg"], c["ug"], L)
        out["input_xcorr_max"] = float(np.max(np.abs(cc)))
    return out


_FUNCS = {"noise": _noise, "drift": _drift, "gain": _gain, "loop": _loop, "creep": _creep,
          "delay": _delay, "resonance": _resonance, "whiteness": _whiteness}


def diagnostics(t, u, y, y0, noise_rms: float | None = None, y_ext=None, settings: dict | None = None) -> dict:
    """Statistics of the residual ``r = y - y0`` that tell the causes apart.

    Parameters: ``t`` [s] increasing time grid (non-uniform allowed; the
    median step is the sample period), ``u`` input, ``y`` measured output,
    ``y0`` baseline output, ``noise_rms`` the known output noise rms (else
    estimated), ``y_ext`` optionally the extended model's output (for the
    whiteness of the remaining residual), ``settings`` overrides of
    :data:`DEFAULTS`. "span" below is the robust span of y0 (99.5 - 0.5
    percentile), "noise" the given noise rms or the MAD estimate.

    Returns ``{section: {key: value}}`` (JSON-serialisable, None = not
    computable on this record):

    ``noise`` - sensor noise. ``rms_d2`` sqrt(mean(d2^2)/6) and ``rms_mad``
    1.4826 MAD(d2)/sqrt 6 of the second difference d2 of r (blind to slow
    structure), ``estimate`` (the MAD one), ``given``, ``used`` (given or
    estimate), ``residual_rms``/``residual_std``/``residual_mean``,
    ``ratio`` = rms(r)/noise (about 1: the baseline explains the data to
    within its noise; every cause makes it larger), ``ratio_std``,
    ``residual_rms_frac`` = rms(r)/span.

    ``drift`` - offset drift (correlates with time, present at zero load).
    ``slope`` [y/s] and ``intercept`` of r against t, ``corr_t``, ``total``
    = slope x duration and ``total_frac`` (/span); ``slope_partial`` and
    ``total_partial_frac``: the time slope with y0 also in the regression
    (so a gain error on a trending input is not taken for drift);
    ``offset_low`` mean r where u is in the lowest 10 % of its range,
    ``offset_start``/``offset_end`` the same in the first/last 20 % of the
    record, ``offset_change`` (end - start), ``offset_change_noise`` and
    ``offset_change_frac`` (/span), ``n_low_start``/``n_low_end`` sample
    counts; ``offset_settled`` True when the record has constant-input
    plateaus at low input at both ends and only their last 30 % is used
    (so a creep tail after the last unloading is not taken for drift).

    ``gain`` - static gain or curvature (a single-valued function of the
    output, no lag). Fit ``r = c + a y0 + b y0^2``: ``a`` slope at y0 = 0
    (relative gain error for a pure gain), ``b`` [1/y] curvature, ``c``;
    ``a_linear``/``c_linear`` of ``r = c + a y0`` alone; ``r2_linear`` the
    fraction of var(r) the gain term explains, ``r2_quadratic`` with the
    curvature, ``r2_curvature`` their difference (what the curvature adds),
    ``curvature_rel`` = b ptp(y0)/4 (largest departure of the parabola from
    its chord, relative to the span), ``corr_y0``.

    ``loop`` - hysteresis/lag loop: r against the smoothed input split by
    direction of change (:func:`input_direction`). ``moving_frac`` fraction
    of samples with the input moving; ``branch_diff`` mean over input bins
    of (r loading - r unloading) [y] (negative: output lags), ``_frac``
    (/span), ``_noise`` (/noise), ``branch_diff_rms_frac``;
    ``loop_area_frac`` = area between the branches / (input span x span),
    positive for a lagging loop; ``n_bins`` bins with both branches.
    Cycles from one input minimum to the next with an input swing > 30 %
    of its span: ``n_cycles``, ``cycles`` [{t0, period, amplitude_u,
    area_frac}] (area -oint r du / (swing x span), positive when lagging),
    ``cycle_area_median``, ``cycle_area_corr_logperiod`` and
    ``cycle_area_short_over_long`` (median area of the faster over the
    slower half of the periods; about 1 for rate-independent hysteresis,
    far from 1 for creep or delay) when the periods differ by > 1.5x.
    None everywhere when the input moves in < 5 % of the samples per
    direction.

    ``creep`` - tails at constant input after steps. Plateaus: still
    stretches of the input (``plateau_min`` s or longer, smoothed input
    within 2 x tol, tol = max(2 % input span, 5 x input noise)) that follow
    a step larger than 2 tol. Within each, from ``creep_skip`` s after the
    step, ``r = offset + amplitude exp(-(t - t_step)/tau)``; ``plateaus``
    [{t_step, t_end, step_u, step_y, tau, amplitude, offset, amplitude_rel
    = amplitude / step_y, tail_change, r2, bounded (tau at a grid end:
    no decay seen), significant (tail change > 3 noise and r2 > 0.5)}];
    ``n_plateaus``, ``n_fitted`` (significant, not bounded), ``tau_median``
    [s], ``amplitude_rel_median`` (about -c for a creeping fraction c: the
    output starts short of its final value by c x step),
    ``amplitude_rel_sign_agreement`` (fraction of plateaus with the median's
    sign: near 1 for creep on up and down steps, about 0.5 for a drift),
    ``tail_frac_median``. ``recent_change``: {tau, corr, corr_partial,
    coef, by_tau} the correlation of r with x = lowpass_tau(y0) - y0 (the
    baseline output's recent change; the input's, scaled, on the bench)
    for the ``recent_taus``, the one with the largest |corr_partial|
    (constant and y0 regressed out of both, so a gain error does not
    count); ``coef`` the coefficient of x in ``r ~ 1 + y0 + x`` (the creep
    fraction c for y = y0 + c (lag(y0) - y0)). A delay d also correlates,
    at the smallest tau with coef about d/tau.

    ``delay`` - pure delay (cross-correlation peak at a positive lag, phase
    -w d with flat magnitude). ``lag`` [s] of the peak of the cross-correlation
    coefficient of detrended y against shifted y0 (:func:`xcorr`, parabolic
    sub-sample refinement, positive = y lags; trust it when ``lag_corr`` is
    near 1), ``lag_corr``, ``max_lag`` searched; creep and hysteresis also
    give a positive lag, but one that changes with the input's rate;
    ``r_du_lag``/``r_du_corr`` the peak (largest |c|) of the correlation of
    r with du/dt (a delay d gives a negative peak near d/2). From
    ``H = P_{y0 y}/P_{y0 y0}`` over ``band`` [f0, f1] (``n_band`` bins where
    y0 has power and the coherence > 0.5): ``phase_delay`` = -slope of the
    phase against angular frequency through the origin (coherence weighted),
    ``phase_slope_delay``/``phase_intercept`` with a free intercept (when
    the band spans > 2x), ``phase_rms_dev`` [rad] departure from the
    pure-delay line, ``mag_mean`` and ``mag_rel_spread`` of |H| (flat for a
    delay; 1 + a for a gain error). Under a single tone the phase estimate
    leans on leakage bins and is good to some 5 %; ``lag`` is the sharper.

    ``resonance`` - spectral peak of the residual (Welch, ``psd_segment``
    s) between ``resonance_fmin`` Hz and 0.8 Nyquist: ``peak_freq`` [Hz]
    where the PSD over its local median (+-half an octave) is largest,
    ``prominence`` that ratio (white noise: about 1.5-2.5; a resonance: >>
    3), ``prominence_global`` over the median of the band, ``peak_rms``
    the rms of the peak's excess power, ``peak_rms_noise`` (/noise),
    ``search_band``. ``ringing``: after every input transient followed by
    ``ring_min`` s of constant input, a damped sine fitted to r (quadratic
    trend removed) over ``ring_window`` s: {n_events, n_ringing
    (amplitude > 4 noise and r2 > 0.3), frequency [Hz], log_decrement
    (sigma/f, Eq. 3.25), zeta, amplitude_rel (/ y0 change over the
    transient), events [{t, frequency, log_decrement, amplitude,
    amplitude_rel, r2, significant}]}.

    ``whiteness`` - ``baseline``: Ljung-Box on r with ``lags`` lags
    (:func:`ljung_box`: q, lags, p, log10_p, rho1; p < 0.01: not white);
    ``extended`` the same on y - y_ext when given; ``input_xcorr_max`` the
    largest |normalised cross-correlation| of r with u within max_lag
    (residual-input independence, like MATLAB ``resid``).

    ``record`` - n, duration [s], dt (median step), uniform (grid was
    uniform), span_y, span_u, du_threshold (dead band of the direction).
    """
    t = _checks.time_grid("t", t)
    u = _checks.array("u", u, ndim1=True)
    y = _checks.array("y", y, ndim1=True)
    y0 = _checks.array("y0", y0, ndim1=True)
    _checks.same_length(t, u=u, y=y, y0=y0)
    if y_ext is not None:
        y_ext = _checks.array("y_ext", y_ext, ndim1=True)
        _checks.same_length(t, y_ext=y_ext)
    if t.size < 3:
        raise FlexError(f"a residual diagnosis needs at least 3 samples, got {t.size}")
    if noise_rms is not None:
        noise_rms = _checks.scalar("noise_rms", noise_rms, positive=True)
    s = {**DEFAULTS, **(settings or {})}
    r = y - y0
    tg, dt, (ug, yg, y0g) = uniform(t, u, y, y0)
    rg = yg - y0g
    us, du, direction, thr = input_direction(tg, ug, s)
    _, sig_u = noise_d2(ug)
    span_u = _span(ug)
    ctx = {"t": t, "u": u, "y": y, "y0": y0, "r": r, "y_ext": y_ext, "s": s,
           "tg": tg, "dt": dt, "ug": ug, "yg": yg, "y0g": y0g, "rg": rg,
           "us": us, "du": du, "direction": direction, "du_threshold": thr,
           "span_y": _span(y0) or None, "span_u": span_u,
           "tol_u": max(0.02 * span_u, 5.0 * (sig_u or 0.0), 1e-300), "noise_given": noise_rms}
    rms_d2, rms_mad = noise_d2(r)
    ctx["noise"] = noise_rms if noise_rms is not None else (rms_mad or rms_d2)
    ctx["still_runs"] = _plateaus(ctx)
    out = {}
    for name in _SECTIONS:
        try:
            out[name] = _FUNCS[name](ctx)
        except (ValueError, FloatingPointError, np.linalg.LinAlgError, ZeroDivisionError) as e:
            out[name] = {"error": f"{type(e).__name__}: {e}"}
    out["record"] = {"n": int(t.size), "duration": float(t[-1] - t[0]), "dt": dt,
                     "uniform": bool(tg is t), "span_y": ctx["span_y"], "span_u": span_u,
                     "du_threshold": thr}
    return _clean(out)
