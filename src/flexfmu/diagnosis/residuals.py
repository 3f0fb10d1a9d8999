"""Residual diagnostics: which signature does ``r = y - y0`` carry?

One section per signature of the field notes' "Telling causes apart" table
(noise, drift, gain, loop, creep, delay, resonance, whiteness), each computed
on its own; a section that fails on an odd record returns ``{"error": ...}``.
The specification of every statistic is in ``docs/diagnosis.md``; the signal
helpers are in :mod:`flexfmu.diagnosis.signals`, the noise and whiteness
statistics in :mod:`flexfmu.diagnosis.statistics`, the tail and ringing fits
in :mod:`flexfmu.diagnosis.fits`.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal as _sig
from scipy.ndimage import median_filter

from flexfmu import _checks
from flexfmu.diagnosis._numeric import corr, dot, json_safe, lstsq, matvec, robust_span
from flexfmu.diagnosis.fits import damped_sine_fit, fit_exp_tail
from flexfmu.diagnosis.signals import (
    DEFAULTS,
    branch_curves,
    first_order_lag,
    input_direction,
    parabolic_offset,
    residual_psd,
    transfer,
    true_runs,
    uniform,
    xcorr,
)
from flexfmu.diagnosis.statistics import ljung_box, noise_d2
from flexfmu.errors import FlexError

_SECTIONS = ("noise", "drift", "gain", "loop", "creep", "delay", "resonance", "whiteness")


# ---------------------------------------------------------------- small helpers









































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
    slope = dot(tc, r - r.mean()) / dot(tc, tc)
    out.update(slope=slope, intercept=float(r.mean() - slope * t.mean()), corr_t=corr(t, r),
               total=slope * dur, total_frac=slope * dur / c["span_y"] if c["span_y"] else None)
    cols = [np.ones(n), tc]
    if np.ptp(y0) > 0:
        cols.append(y0 - y0.mean())
    sol = lstsq(np.column_stack(cols), r)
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
    sst = dot(rc, rc)
    X1 = np.column_stack([np.ones(n), z])
    s1 = lstsq(X1, r)
    X2 = np.column_stack([np.ones(n), z, z * z])
    s2 = lstsq(X2, r)
    e1, e2 = r - matvec(X1, s1), r - matvec(X2, s2)
    r2l = 1.0 - dot(e1, e1) / sst if sst > 0 else 0.0
    r2q = 1.0 - dot(e2, e2) / sst if sst > 0 else 0.0
    b = float(s2[2]) / s**2
    out.update(a=float(s2[1]) / s, b=b, c=float(s2[0]), a_linear=float(s1[1]) / s, c_linear=float(s1[0]),
               r2_linear=r2l, r2_quadratic=r2q, r2_curvature=r2q - r2l,
               curvature_rel=b * float(np.ptp(y0)) / 4.0, corr_y0=corr(y0, r))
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
                out["cycle_area_corr_logperiod"] = corr(np.log(per), areas)
                g = math.exp(float(np.mean(np.log(per))))
                short, long_ = areas[per < g], areas[per >= g]
                if short.size and long_.size and np.median(long_) != 0:
                    out["cycle_area_short_over_long"] = float(np.median(short) / np.median(long_))
    return out




def _plateaus(c):
    """Still runs of the input: list of (i0, i1) on the uniform grid, with the smoothed input nearly constant."""
    direction, us = c["direction"], c["us"]
    tol = c["tol_u"]
    st, sp = true_runs(direction == 0)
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
                    A, B, tau, sse, sst = fit_exp_tail(tt, rr, tau_lo, tau_hi)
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
            sol = lstsq(X, rg)
            # partial correlation: both with the constant and y0 regressed out
            rx = x - matvec(Z, lstsq(Z, x))
            rr_ = rg - matvec(Z, lstsq(Z, rg))
            rows.append({"tau": float(tau), "corr": corr(x, rg), "corr_partial": corr(rx, rr_),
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
        out["lag"] = (lags[k] + parabolic_offset(cc, k)) * dt
        out["lag_corr"] = float(cc[k])
        if np.ptp(du) > 0:
            lags2, c2 = xcorr(rg, du, L)
            k2 = int(np.argmax(np.abs(c2)))
            out["r_du_lag"] = (lags2[k2] + parabolic_offset(np.abs(c2), k2)) * dt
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
            off = parabolic_offset(np.log(Pb + 1e-300), k)
            out["peak_freq"] = float(fb[k] + off * df)
            out["prominence"] = float(ratio[k])
            out["prominence_global"] = float(Pb[k] / np.median(Pb)) if np.median(Pb) > 0 else None
            # excess power of the peak over the local median within +-10 % of the peak frequency
            near = np.abs(fb - fb[k]) <= max(0.1 * fb[k], 2 * df)
            exc = float(np.sum(np.maximum(Pb[near] - med[near], 0.0)) * df)
            out["peak_rms"] = math.sqrt(exc)
            out["peak_rms_noise"] = math.sqrt(exc) / noise if noise else None
            out["search_band"] = [float(fb[0]), float(fb[-1])]
    out["ringing"] = _ringing(c, c["rg"])
    return out


def _ringing(c, xg) -> dict:
    """Ringing of the signal ``xg`` (on the uniform grid of ``c``) after input transients: the
    still stretches right after a moving stretch, a damped sine fitted to each (a quadratic in
    time removed first), the 10 with the largest baseline change before them. ``xg`` the
    residual (the ``resonance`` section) or the record itself (:func:`record_ringing`)."""
    s = c["s"]
    tg, dt, y0g = c["tg"], c["dt"], c["y0g"]
    noise = c["noise"] or 0.0
    fs = 1.0 / dt
    ring = {"n_events": 0, "n_ringing": 0, "frequency": None, "log_decrement": None,
            "zeta": None, "amplitude_rel": None, "events": []}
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
        x = xg[a:b]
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
        fq, sig, amp, r2 = damped_sine_fit(ttd, xd, f0, f_lo, min(f_hi, 0.4 / (m * dt)))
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
    return ring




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


def _context(t, u, y, y0, noise_rms, y_ext, settings) -> dict:
    """What every section reads: the record on a uniform grid, the input's direction and still
    runs, the noise (given, else :func:`noise_d2`'s robust value of the residual)."""
    s = {**DEFAULTS, **(settings or {})}
    r = y - y0
    tg, dt, (ug, yg, y0g) = uniform(t, u, y, y0)
    rg = yg - y0g
    us, du, direction, thr = input_direction(tg, ug, s)
    _, sig_u = noise_d2(ug)
    span_u = robust_span(ug)
    ctx = {"t": t, "u": u, "y": y, "y0": y0, "r": r, "y_ext": y_ext, "s": s,
           "tg": tg, "dt": dt, "ug": ug, "yg": yg, "y0g": y0g, "rg": rg,
           "us": us, "du": du, "direction": direction, "du_threshold": thr,
           "span_y": robust_span(y0) or None, "span_u": span_u,
           "tol_u": max(0.02 * span_u, 5.0 * (sig_u or 0.0), 1e-300), "noise_given": noise_rms}
    rms_d2, rms_mad = noise_d2(r)
    ctx["noise"] = noise_rms if noise_rms is not None else (rms_mad or rms_d2)
    ctx["still_runs"] = _plateaus(ctx)
    return ctx


def record_ringing(t, u, y, noise_rms: float, settings: dict | None = None) -> dict:
    """The record's own free ringing after its input's transients (a stair's steps): the
    ``ringing`` statistics of the ``resonance`` section (:func:`_ringing`) on the record ``y``
    itself instead of a residual. Once the input holds still, the output rings at its mode's
    damped frequency and decays by its decrement however the mode was excited, so this measures
    the mode the record shows (``frequency`` [Hz], ``log_decrement``; None if nothing rang above
    4 noise rms; ``n_events`` the still stretches after a moving one). ``noise_rms`` [V] > 0."""
    t = _checks.time_grid("t", t)
    u = _checks.array("u", u, ndim1=True)
    y = _checks.array("y", y, ndim1=True)
    _checks.same_length(t, u=u, y=y)
    noise_rms = _checks.scalar("noise_rms", noise_rms, positive=True)
    if t.size < 3:
        raise FlexError(f"a ringing measurement needs at least 3 samples, got {t.size}")
    c = _context(t, u, y, np.zeros_like(y), noise_rms, None, settings)
    c["y0g"] = c["yg"]                  # the step size of each event: the record's own change
    return json_safe(_ringing(c, c["yg"]))


def diagnostics(t, u, y, y0, noise_rms: float | None = None, y_ext=None, settings: dict | None = None) -> dict:
    """Statistics of the residual ``r = y - y0`` that tell the causes apart.

    ``t`` [s] increasing (non-uniform allowed), ``u`` input, ``y`` measured,
    ``y0`` baseline output, ``noise_rms`` the known noise rms (else estimated
    by :func:`flexfmu.diagnosis.statistics.noise_d2`), ``y_ext`` the extended
    model's output (whiteness of what remains), ``settings`` overrides of
    :data:`flexfmu.diagnosis.signals.DEFAULTS`. Returns ``{section: {key:
    value}}``, JSON-serialisable, ``None`` where not computable. Every key is
    specified in ``docs/diagnosis.md`` ("Residual diagnostics: the keys").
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
    ctx = _context(t, u, y, y0, noise_rms, y_ext, settings)
    thr, span_u, dt, tg = ctx["du_threshold"], ctx["span_u"], ctx["dt"], ctx["tg"]
    out = {}
    for name in _SECTIONS:
        try:
            out[name] = _FUNCS[name](ctx)
        except (ValueError, FloatingPointError, np.linalg.LinAlgError, ZeroDivisionError) as e:
            out[name] = {"error": f"{type(e).__name__}: {e}"}
    out["record"] = {"n": int(t.size), "duration": float(t[-1] - t[0]), "dt": dt,
                     "uniform": bool(tg is t), "span_y": ctx["span_y"], "span_u": span_u,
                     "du_threshold": thr}
    return json_safe(out)
