"""The human report of a diagnosis: residual plots (PNG) and ``report.md``.

* :func:`plot_residuals` - the plots that show the discrepancy and the
  evidence for each cause, from the record, the baseline and extended
  outputs and the statistics of :func:`flexfmu.diagnosis.residuals.diagnostics`.
* :func:`write_report` - ``report.md``: verdict, ranking, the table of
  diagnostic statistics with a one-line reading each, the plots.
* :func:`plot_flight` and :func:`write_flight_report` - the same for a recorded flight
  (outputs and residuals in noise levels; per-output gains).

The one report writer of every record kind (bench, rotor, flight); plots through
:mod:`flexfmu.plotting`.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from flexfmu.diagnosis import signals as R
from flexfmu.plotting import pyplot, save

_MAX_POINTS = 20000   # scatter plots are thinned to this many points


def _thin(n: int) -> np.ndarray:
    return np.arange(n) if n <= _MAX_POINTS else np.linspace(0, n - 1, _MAX_POINTS).astype(int)


def _get(d, *keys):
    for k in keys:
        if not isinstance(d, dict) or d.get(k) is None:
            return None
        d = d[k]
    return d


def plot_residuals(t, u, y, y0, y_ext, out_dir, input_name: str, output_name: str, diag: dict) -> list[Path]:
    """Write the residual plots into ``out_dir``; returns their paths (in report order).

    ``input_name``/``output_name`` label the axes (e.g. ``"force [N]"``,
    ``"voltage [V]"``); ``y_ext`` may be None (no extended model). Plots:
    ``residual_time.png`` (measured, baseline, extended; residuals against
    time), ``residual_loop.png`` (residual against input, loading and
    unloading coloured, with the binned branches - the hysteresis
    evidence), ``residual_gain.png`` (residual against baseline output with
    the gain/curvature fit), ``residual_delay.png`` (cross-correlation of
    the residual with du/dt; phase of y/y0 against frequency),
    ``residual_spectrum.png`` (residual spectrum, baseline and extended),
    and ``residual_creep.png`` when the record has plateaus after steps.
    """
    plt = pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = np.asarray(t, float)
    u = np.asarray(u, float)
    y = np.asarray(y, float)
    y0 = np.asarray(y0, float)
    ye = None if y_ext is None else np.asarray(y_ext, float)
    r = y - y0
    re = None if ye is None else y - ye
    tg, dt, (ug, yg, y0g) = R.uniform(t, u, y, y0)
    rg = yg - y0g
    reg = None if ye is None else yg - R.uniform(t, ye)[2][0]
    us, du, direction, _ = R.input_direction(tg, ug)
    paths = []
    idx = _thin(t.size)

    # (a) time
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    ax[0].plot(t[idx], y[idx], color="k", lw=0.8, label="measured")
    ax[0].plot(t[idx], y0[idx], color="tab:blue", lw=0.9, label="baseline")
    if ye is not None:
        ax[0].plot(t[idx], ye[idx], color="tab:orange", lw=0.9, ls="--", label="extended")
    ax[0].set_ylabel(output_name)
    ax[0].legend(loc="best", fontsize=8)
    ax[0].set_title("Measured against simulated output")
    ax[1].plot(t[idx], r[idx], color="tab:blue", lw=0.7, label="measured - baseline")
    if re is not None:
        ax[1].plot(t[idx], re[idx], color="tab:orange", lw=0.7, label="measured - extended")
    ax[1].axhline(0, color="k", lw=0.5)
    ax[1].set_ylabel(f"residual ({output_name})")
    ax[1].set_xlabel("time [s]")
    ax[1].legend(loc="best", fontsize=8)
    for a in ax:
        a.grid(True, alpha=0.3)
    paths.append(save(fig, out_dir / "residual_time.png"))

    # (b) loop: residual against input by direction
    fig, ax = plt.subplots(figsize=(6, 4.5))
    gi = _thin(tg.size)
    for d, col, lab in ((0, "0.75", "input still"), (1, "tab:red", "loading"), (-1, "tab:blue", "unloading")):
        sel = gi[direction[gi] == d]
        if sel.size:
            ax.scatter(ug[sel], rg[sel], s=2, color=col, label=lab, rasterized=True)
    centres, ml, mu, _, _ = R.branch_curves(us, rg, direction)
    if np.isfinite(ml).any():
        ax.plot(centres, ml, color="darkred", lw=1.8, label="loading, binned mean")
        ax.plot(centres, mu, color="navy", lw=1.8, label="unloading, binned mean")
    frac = _get(diag, "loop", "branch_diff_frac")
    ax.set_title("Residual against input by direction" +
                 (f" (branch difference {100 * frac:.2f} % of span)" if frac is not None else ""), fontsize=10)
    ax.set_xlabel(input_name)
    ax.set_ylabel(f"residual ({output_name})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, markerscale=4)
    paths.append(save(fig, out_dir / "residual_loop.png"))

    # (c) gain / curvature
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.scatter(y0[idx], r[idx], s=2, color="tab:blue", alpha=0.5, label="residual", rasterized=True)
    g = diag.get("gain", {}) if isinstance(diag, dict) else {}
    if g.get("a") is not None:
        xs = np.linspace(float(np.min(y0)), float(np.max(y0)), 200)
        ax.plot(xs, g["c"] + g["a"] * xs + g["b"] * xs**2, color="tab:red", lw=1.5,
                label=f"c + a y0 + b y0²: a = {g['a']:.3g}, b = {g['b']:.3g}")
        ax.plot(xs, g["c_linear"] + g["a_linear"] * xs, color="k", lw=1, ls="--",
                label=f"c + a y0: a = {g['a_linear']:.3g} (R² {g['r2_linear']:.2f})")
    ax.set_xlabel(f"baseline {output_name}")
    ax.set_ylabel(f"residual ({output_name})")
    ax.set_title("Residual against baseline output (gain, curvature)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, markerscale=4)
    paths.append(save(fig, out_dir / "residual_gain.png"))

    # (d) delay: cross-correlation with du/dt, phase against frequency
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    if tg.size >= 16 and np.ptp(du) > 0:
        L = int(min(round(R.DEFAULTS["max_lag"] / dt), tg.size // 4))
        lags, cc = R.xcorr(rg, du, L)
        ax[0].plot(lags * dt * 1e3, cc, color="tab:blue", label="r with du/dt")
        lag = _get(diag, "delay", "lag")
        if lag is not None:
            ax[0].axvline(lag * 1e3, color="tab:red", ls="--", lw=1, label=f"lag y vs y0: {lag * 1e3:.2f} ms")
        ax[0].legend(loc="best", fontsize=8)
    ax[0].axhline(0, color="k", lw=0.5)
    ax[0].set_xlabel("lag [ms]")
    ax[0].set_ylabel("correlation coefficient")
    ax[0].set_title("Residual against input rate", fontsize=10)
    ax[0].grid(True, alpha=0.3)
    if tg.size >= 16 and np.ptp(y0g) > 0:
        f, H, coh, band, _ = R.transfer(tg, y0g, yg)
        if band.any():
            fb = f[band]
            ph = np.unwrap(np.angle(H[band]))
            ax[1].plot(fb, np.degrees(ph), "o", ms=3, color="tab:blue", label="phase of y / y0")
            d0 = _get(diag, "delay", "phase_delay")
            if d0 is not None:
                ff = np.linspace(0, fb.max(), 50)
                ax[1].plot(ff, np.degrees(-2 * math.pi * ff * d0), color="tab:red", lw=1,
                           label=f"-w d, d = {d0 * 1e3:.2f} ms")
            ax[1].legend(loc="best", fontsize=8)
    ax[1].set_xlabel("frequency [Hz]")
    ax[1].set_ylabel("phase [deg]")
    ax[1].set_title("Phase of measured over baseline", fontsize=10)
    ax[1].grid(True, alpha=0.3)
    paths.append(save(fig, out_dir / "residual_delay.png"))

    # (e) spectrum
    fig, ax = plt.subplots(figsize=(7, 4))
    if tg.size >= 32:
        f, P = R.residual_psd(tg, rg)
        ax.loglog(f[1:], P[1:], color="tab:blue", lw=0.9, label="measured - baseline")
        if reg is not None:
            f2, P2 = R.residual_psd(tg, reg)
            ax.loglog(f2[1:], P2[1:], color="tab:orange", lw=0.9, label="measured - extended")
        pk = _get(diag, "resonance", "peak_freq")
        if pk is not None:
            pr = _get(diag, "resonance", "prominence")
            ax.axvline(pk, color="tab:red", ls="--", lw=1,
                       label=f"peak {pk:.2f} Hz" + (f" (x{pr:.1f} over local median)" if pr else ""))
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"PSD [({output_name})²/Hz]")
    ax.set_title("Residual spectrum", fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    paths.append(save(fig, out_dir / "residual_spectrum.png"))

    # (f) creep tails
    plats = _get(diag, "creep", "plateaus") or []
    if plats:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        cmap = plt.get_cmap("viridis")
        for k, p in enumerate(plats):
            if not p.get("step_y"):
                continue
            sel = (tg >= p["t_step"]) & (tg <= p["t_end"])
            ii = np.flatnonzero(sel)
            if ii.size < 2:
                continue
            ii = ii[:: max(1, ii.size // 2000)]
            tt = tg[ii] - p["t_step"]
            col = cmap(k / max(1, len(plats) - 1))
            ax.plot(tt, (rg[ii] - p["offset"]) / p["step_y"], color=col, lw=0.7, alpha=0.8)
            ax.plot(tt, p["amplitude"] * np.exp(-tt / p["tau"]) / p["step_y"], color=col, lw=1.5, ls="--")
        tau = _get(diag, "creep", "tau_median")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("time after step [s]")
        ax.set_ylabel("(residual - final offset) / output step")
        ax.set_title("Residual at constant input after steps (dashed: exponential fit" +
                     (f", median tau {tau:.2f} s)" if tau else ")"), fontsize=10)
        ax.grid(True, alpha=0.3)
        paths.append(save(fig, out_dir / "residual_creep.png"))
    return paths


# ---------------------------------------------------------------- report.md

def plot_rotor_curve(speed, thrust, base, ext, heldout, out_dir, cause: str, excluded=None) -> Path:
    """Thrust against speed: the measured points (scored ones marked, rows the data-quality checks
    excluded crossed out), the quadratic through the origin (baseline) and the extended curve, and
    the residuals of both (rotor setup)."""
    plt = pyplot()
    n = np.asarray(speed, float) / (2 * np.pi)          # rev/s
    thrust = np.asarray(thrust, float)
    order = np.argsort(n)
    held = np.asarray(heldout, bool)
    bad = np.zeros(n.size, bool) if excluded is None else np.asarray(excluded, bool)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    fitted = ~held & ~bad
    if fitted.any():
        ax[0].plot(n[fitted], thrust[fitted], "ko", ms=4, label="measured (fitted)")
    ax[0].plot(n[held], thrust[held], "o", mfc="none", mec="tab:red", ms=7,
               label="measured (scored: each left out once)" if excluded is not None else "measured (held out)")
    if bad.any():
        ax[0].plot(n[bad], thrust[bad], "x", color="tab:orange", ms=9, mew=2,
                   label="excluded (data quality)")
        for i in np.flatnonzero(bad):
            ax[0].annotate(f"row {i + 1}", (n[i], thrust[i]), textcoords="offset points", xytext=(5, -10),
                           fontsize=7, color="tab:orange")
    ax[0].plot(n[order], np.asarray(base)[order], "-", color="tab:blue", label="baseline c_f |w| w")
    ax[0].plot(n[order], np.asarray(ext)[order], "--", color="tab:green", label=f"extended ({cause})")
    ax[0].set_xlabel("speed [rev/s]")
    ax[0].set_ylabel("thrust [N]")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3)
    ax[1].plot(n[~bad], (thrust - base)[~bad], "o", color="tab:blue", label="measured - baseline")
    ax[1].plot(n[~bad], (thrust - ext)[~bad], "s", mfc="none", color="tab:green", label="measured - extended")
    if bad.any():
        ax[1].plot(n[bad], (thrust - base)[bad], "x", color="tab:orange", ms=9, mew=2,
                   label="excluded rows (vs baseline)")
    ax[1].axhline(0, color="k", lw=0.6)
    ax[1].set_xlabel("speed [rev/s]")
    ax[1].set_ylabel("residual [N]")
    ax[1].legend(fontsize=8)
    ax[1].grid(alpha=0.3)
    fig.suptitle("Static thrust: quadratic through the origin vs the measured curve")
    return save(fig, Path(out_dir) / "thrust_curve.png")


def _fmt(x, unit: str = "", pct: bool = False) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return f"{int(x)}{unit}"
    try:
        x = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(x):
        return "–"
    if pct:
        return f"{100 * x:.3g} %"
    return f"{x:.3g}{unit}"


def _rows(diag: dict) -> list[tuple[str, str, str, str]]:
    """(signature, statistic, value, reading) rows of the diagnostics table."""
    rows = []
    D = lambda *k: _get(diag, *k)  # noqa: E731

    ratio = D("noise", "ratio")
    rows.append(("noise", "rms(residual) / noise", _fmt(ratio),
                 "–" if ratio is None else
                 ("the baseline explains the data to within the noise" if ratio < 1.5 else
                  f"the residual is {ratio:.1f} x the noise: the baseline misses something")))
    rows.append(("noise", "noise rms (2nd-difference estimate)", _fmt(D("noise", "estimate")),
                 "sensor noise, blind to slow structure" +
                 ("" if D("noise", "given") is None else f"; given {_fmt(D('noise', 'given'))}")))

    ct = D("drift", "corr_t")
    rows.append(("drift", "correlation of residual with time", _fmt(ct),
                 "–" if ct is None else ("the residual trends with time (offset drift, or a history effect "
                                         "on an up-then-down input)" if abs(ct) > 0.5 else
                                         "little trend with time")))
    rows.append(("drift", "drift over the record (y0 held out) / span", _fmt(D("drift", "total_partial_frac"), pct=True),
                 "offset change from start to end, with gain effects regressed out"))
    oc = D("drift", "offset_change_frac")
    rows.append(("drift", "offset at low input, end - start / span", _fmt(oc, pct=True),
                 "–" if oc is None else
                 f"{_fmt(D('drift', 'offset_change_noise'))} noise rms"
                 + (" (settled plateau ends)" if D("drift", "offset_settled") else "")
                 + ("; the low-load reading moved" if abs(D("drift", "offset_change_noise") or 0) > 5
                    else "; the low-load reading did not move")))

    r2l = D("gain", "r2_linear")
    a = D("gain", "a_linear")
    rows.append(("gain", "relative gain error a (r = c + a y0)", _fmt(a, pct=False),
                 "–" if r2l is None else
                 (f"explains {100 * r2l:.0f} % of the residual variance: "
                  + ("a gain error" if r2l > 0.5 else "not mainly a gain error"))))
    r2c = D("gain", "r2_curvature")
    rows.append(("gain", "curvature: variance added by b y0^2", _fmt(r2c, pct=True),
                 "–" if r2c is None else
                 (f"a static nonlinearity (parabola departs {_fmt(D('gain', 'curvature_rel'), pct=True)} of span "
                  "from its chord)" if r2c > 0.1 else "no important curvature")))

    bd = D("loop", "branch_diff_frac")
    rows.append(("loop", "loading - unloading branch / span", _fmt(bd, pct=True),
                 "the input hardly moves (no branches)" if bd is None else
                 ("branches differ: a loop (hysteresis, creep or delay)" if abs(bd) > 0.002 else
                  "single-valued: no loop")))
    la = D("loop", "loop_area_frac")
    rows.append(("loop", "loop area / (input span x output span)", _fmt(la, pct=True),
                 "–" if la is None else ("positive: the output lags the input" if la > 0 else
                                         "negative: the output leads the input")))
    sl = D("loop", "cycle_area_short_over_long")
    rows.append(("loop", "loop area, fast / slow cycles", _fmt(sl),
                 "–" if sl is None else
                 ("rate-independent loop (hysteresis)" if 0.7 < sl < 1.4 else
                  "loop grows at slow rates (creep)" if sl <= 0.7 else
                  "loop grows at fast rates (delay or dynamics)")))

    npl = D("creep", "n_plateaus")
    nf = D("creep", "n_fitted")
    tau = D("creep", "tau_median")
    rows.append(("creep", "plateaus after steps (with a tail)", f"{_fmt(npl)} ({_fmt(nf)})",
                 "no constant-input stretches after steps" if not npl else
                 ("exponential tails at constant input" if nf else "no tail above the noise")))
    if tau is not None:
        rows.append(("creep", "tail time constant tau (median)", _fmt(tau, " s"),
                     f"tail amplitude {_fmt(D('creep', 'amplitude_rel_median'), pct=True)} of the step; same sign on "
                     f"{_fmt(D('creep', 'amplitude_rel_sign_agreement'), pct=True)} of the plateaus "
                     "(creep: all)"))
    rc = D("creep", "recent_change")
    if rc:
        cp = rc.get("corr_partial")
        rows.append(("creep", "correlation with recent change lowpass(y0) - y0", _fmt(cp),
                     f"best at tau {_fmt(rc.get('tau'), ' s')}, coefficient {_fmt(rc.get('coef'))}"
                     + (" - the residual follows the input's recent history" if cp is not None and abs(cp) > 0.7
                        else "")))

    lag = D("delay", "lag")
    lc = D("delay", "lag_corr")
    rows.append(("delay", "lag of measured behind baseline", _fmt(None if lag is None else lag * 1e3, " ms"),
                 "–" if lag is None else f"cross-correlation peak (coefficient {_fmt(lc)})"))
    pdl = D("delay", "phase_delay")
    band = D("delay", "band")
    rows.append(("delay", "delay from phase slope", _fmt(None if pdl is None else pdl * 1e3, " ms"),
                 "–" if pdl is None else
                 f"over {_fmt(band[0])}-{_fmt(band[1])} Hz; |H| spread {_fmt(D('delay', 'mag_rel_spread'), pct=True)} "
                 "(flat for a pure delay)"))

    pk = D("resonance", "peak_freq")
    pr = D("resonance", "prominence")
    rows.append(("resonance", "residual spectral peak", _fmt(pk, " Hz"),
                 "–" if pr is None else
                 (f"{pr:.1f} x the local median: a resonance" if pr > 4 else
                  f"{pr:.1f} x the local median: no clear peak")))
    rf = D("resonance", "ringing", "frequency")
    rows.append(("resonance", "ringing after input steps", _fmt(rf, " Hz"),
                 f"{_fmt(D('resonance', 'ringing', 'n_ringing'))} of {_fmt(D('resonance', 'ringing', 'n_events'))} "
                 "transients ring" + ("" if rf is None else
                                      f"; log decrement {_fmt(D('resonance', 'ringing', 'log_decrement'))}, "
                                      f"zeta {_fmt(D('resonance', 'ringing', 'zeta'))}")))

    pb = D("whiteness", "baseline", "p")
    lb = D("whiteness", "baseline", "log10_p")
    rows.append(("whiteness", "Ljung-Box p, baseline residual",
                 _fmt(pb) if pb is None or pb > 1e-300 else f"1e{lb:.0f}",
                 "–" if pb is None else ("white: nothing left to explain" if pb > 0.01 else
                                         "not white: structure left in the residual")))
    pe = D("whiteness", "extended", "p")
    if D("whiteness", "extended") is not None:
        le = D("whiteness", "extended", "log10_p")
        rows.append(("whiteness", "Ljung-Box p, extended residual",
                     _fmt(pe) if pe is None or pe > 1e-300 else f"1e{le:.0f}",
                     "–" if pe is None else ("white" if pe > 0.01 else
                                             "still not white" + (f" (log10 p {lb:.0f} -> {le:.0f})"
                                                                  if lb is not None and le is not None else ""))))
    return rows


def _params_text(params) -> str:
    if not params:
        return "–"
    return ", ".join(f"{k} = {_fmt(v)}" for k, v in params.items())


def write_report(path, diagnosis: dict, diag: dict, plots: list, measurement_name: str) -> Path:
    """Write ``report.md`` at ``path``: verdict, ranking, diagnostics table, plots (relative links).

    ``diagnosis`` follows ``diagnosis.json`` of the measured-data spec
    (cause, confidence, parameters, baseline/extended {rmse, nrmse}, gain,
    heldout, ranking [{cause, score, ...}]); ``diag`` is the dict of
    :func:`flexfmu.diagnosis.residuals.diagnostics`; ``plots`` the PNG paths
    of :func:`plot_residuals`. Returns the path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    d = diagnosis or {}
    L = [f"# Diagnosis of {measurement_name}", ""]
    cause = d.get("cause", "?")
    L.append(f"**Cause: `{cause}`** (confidence {_fmt(d.get('confidence'))})")
    L.append("")
    b, e = d.get("baseline") or {}, d.get("extended") or {}
    ho = d.get("heldout")
    ho_txt = f"{_fmt(ho[0])}-{_fmt(ho[1])} s" if isinstance(ho, (list, tuple)) and len(ho) == 2 else "–"
    L += ["| | |", "|---|---|",
          f"| fitted parameters | {_params_text(d.get('parameters'))} |",
          f"| held-out span | {ho_txt} |",
          f"| baseline rmse (nrmse) | {_fmt(b.get('rmse'))} ({_fmt(b.get('nrmse'))}) |",
          f"| extended rmse (nrmse) | {_fmt(e.get('rmse'))} ({_fmt(e.get('nrmse'))}) |",
          f"| held-out gain, 1 - extended/baseline rmse | {_fmt(d.get('gain'))} |", ""]
    if d.get("scoring"):
        L += [f"Scoring: {d['scoring']}.", ""]
    cal = d.get("calibration")
    if cal:
        L += [f"Calibration: {cal['note']} (tolerance: {cal['tolerance_source']}).", ""]
    if d.get("hysteresis_form") and "hysteresis" in str(cause):
        L += [f"Hysteresis form: {d['hysteresis_form']}.", ""]
    if d.get("ambiguous"):
        L += ["Named, but the record cannot tell it from another cause (no second effect searched on it):", ""]
        L += [f"- `{c}`: {why}" for c, why in d["ambiguous"].items()] + [""]
    if d.get("not_physical"):
        L += ["Fits that are not findings (not physical, so not significant):", ""]
        L += [f"- `{c}`: {why}" for c, why in d["not_physical"].items()] + [""]
    if d.get("decimation"):
        L += [f"Decimated: {d['decimation']['reason']} "
              f"({d['decimation']['samples_used']} samples at {_fmt(d['decimation']['rate_used_hz'])} Hz).", ""]
    if cause == "none":
        why = d.get("none_reason")
        L += [f"No extension: {why}." if why else
              "No extension beat the baseline on the held-out data by more than the noise explains.", ""]
    if d.get("findings"):
        L += ["## Data quality", "", "| rows | what | treated |", "|---|---|---|"]
        for fd in d["findings"]:
            L.append(f"| {', '.join(str(r) for r in fd.get('rows', []))} | {fd.get('what', '')} | "
                     f"{fd.get('treated', '')} |")
    if d.get("contributions"):
        L += ["Two effects: held-out gain of each given the other: "
              + ", ".join(f"`{k}` {_fmt(v)}" for k, v in d["contributions"].items()) + ".", ""]
    if cause == "unexplained":
        r = d.get("residual") or {}
        L += ["The baseline misses the data by more than its noise, but no candidate (nor pair) removes "
              f"half of the excess (best try: `{d.get('partial_cause')}`). The residual:", "",
              "| | |", "|---|---|"]
        for k in ("rms_noise", "spectrum_peaks_hz", "peak_prominence", "corr_input", "corr_rate",
                  "corr_abs_rate", "corr_integral", "drift_per_s", "drift_total", "loop_area_frac"):
            v = r.get(k)
            L.append(f"| {k} | {', '.join(_fmt(x) for x in v) if isinstance(v, list) else _fmt(v)} |")
        L.append("")

    ranking = d.get("ranking") or []
    if ranking:
        extra = []
        for row in ranking:
            for k in row:
                if k not in ("cause", "score") and k not in extra:
                    extra.append(k)
        L += ["## Ranking of the candidate causes", ""]
        if (d.get("ranking_basis") or {}).get("text"):      # bench: what the ranking was made on
            L += [f"Ranked on the {d['ranking_basis']['text']}; `block_gains`: the gain "
                  "1 - rmse_candidate / rmse_baseline on each held-out block.", ""]
        L += ["| cause | score | " + " | ".join(extra) + (" |" if extra else ""),
              "|---|---|" + "---|" * len(extra)]
        for row in ranking:
            cells = [f"`{row.get('cause')}`" + (" (chosen)" if row.get("cause") == cause else ""),
                     _fmt(row.get("score"))] + [_params_text(row.get(k)) if isinstance(row.get(k), dict)
                                                else ", ".join(_fmt(x) for x in row.get(k))
                                                if isinstance(row.get(k), list) else _fmt(row.get(k))
                                                for k in extra]
            L.append("| " + " | ".join(cells) + " |")
        L.append("")

    L += ["## Residual diagnostics", "",
          "Residual = measured - baseline; span = robust span of the baseline output.", "",
          "| signature | statistic | value | reading |", "|---|---|---|---|"]
    for sig, stat, val, reading in _rows(diag or {}):
        L.append(f"| {sig} | {stat} | {val} | {reading} |")
    L.append("")

    captions = {
        "residual_time": "Measured, baseline and extended output, and the residuals, against time (drift, offset).",
        "residual_loop": "Residual against input, loading and unloading coloured: a gap between the branches "
                         "is a loop (hysteresis, creep or delay).",
        "residual_gain": "Residual against the baseline output with the gain/curvature fit: a line is a gain "
                         "error, a parabola a static nonlinearity.",
        "residual_delay": "Cross-correlation of the residual with du/dt, and the phase of measured over baseline "
                          "against frequency (a straight line through the origin is a pure delay).",
        "residual_spectrum": "Residual spectrum before and after the extension (a peak is a resonance).",
        "residual_creep": "Residual at constant input after each step, scaled by the output step, with the "
                          "exponential fits (creep tails).",
    }
    if plots:
        L += ["## Plots", ""]
        for p in plots:
            p = Path(p)
            rel = os.path.relpath(p, path.parent).replace(os.sep, "/")
            L += [f"![{p.stem}]({rel})", "", captions.get(p.stem, p.stem), ""]
    path.write_text("\n".join(L), encoding="utf-8")
    return path


def plot_flight(d, result: dict, out_dir) -> list[str]:
    """``outputs.png`` (measured, baseline, extended; held-out span grey) and ``residuals.png``
    (in noise levels) of a flight diagnosis ``d`` with its ``diagnosis.json`` ``result``;
    returns the file names."""
    plt = pyplot()
    rec, names, tmp, pngs = d.record, list(d.record.outputs), Path(out_dir), []

    units = __import__("flexfmu.sensing.flight_record", fromlist=["OUTPUTS"]).OUTPUTS
    fig, axes = plt.subplots(len(names), 1, figsize=(10, 2.2 * len(names)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, k in zip(axes, names):
        ax.plot(rec.t, rec.outputs[k], color="0.6", lw=0.8, label="measured")
        ax.plot(rec.t, d.baseline[k], color="tab:red", lw=0.9, label="baseline")
        ax.plot(rec.t, d.extended[k], color="tab:blue", lw=0.9, ls="--", label="extended")
        ax.set_ylabel(f"{k} [{units[k]}]")
        ax.axvspan(result["heldout"][0], result["heldout"][1], color="0.9", zorder=-1)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(f"{rec.name}: cause {d.cause} (held-out gain {result['gain']:.2f}; "
                      f"grey: held out; windows of {d.window:g} s)")
    axes[-1].set_xlabel("t [s]")
    save(fig, tmp / "outputs.png", tight=True)
    pngs.append("outputs.png")
    fig, axes = plt.subplots(len(names), 1, figsize=(10, 2.0 * len(names)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, k in zip(axes, names):
        ax.plot(rec.t, (rec.outputs[k] - d.baseline[k]) / d.noise[k], color="tab:red", lw=0.6,
                label="measured - baseline")
        ax.plot(rec.t, (rec.outputs[k] - d.extended[k]) / d.noise[k], color="tab:blue", lw=0.6,
                label="measured - extended")
        ax.set_ylabel(f"{k} [noise]")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    save(fig, tmp / "residuals.png", tight=True)
    pngs.append("residuals.png")
    return pngs


def write_flight_report(path, d, result: dict, pngs: list) -> Path:
    """``report.md`` of a flight diagnosis: verdict, per-output table, what was not fitted,
    the ranking, the plots."""
    import json
    rec, names = d.record, list(d.record.outputs)
    lines = [f"# Flight diagnosis: {rec.name}", "",
             f"**Cause: {d.cause}** (confidence {result['confidence']:.2f}); held-out gain "
             f"{result['gain']:.3f} (rms residual in noise levels {result['baseline']['rmse']:.3g} -> "
             f"{result['extended']['rmse']:.3g}).", "",
             f"Fitted parameters: {json.dumps(result['parameters'])}", "",
             f"Replay: windows of {d.window:g} s ({d.window_why}); {d.state_estimation}.", "",
             "| output | baseline rmse | extended rmse | held-out gain | baseline miss beyond noise "
             "[noise levels] | largest gain the noise allows | carried evidence |",
             "|---|---|---|---|---|---|---|"]
    for k in names:
        b, e = result["baseline"]["outputs"][k]["rmse"], result["extended"]["outputs"][k]["rmse"]
        ev = d.evidence.get(k, {}).get("carries_evidence", False)
        room = result["gain_room_per_output"][k]
        lines.append(f"| {k} | {b:.4g} | {e:.4g} | {result['gain_per_output'][k]:.3f} | "
                     f"{room['miss_beyond_noise']:.3g} | {room['max_gain']:.3f} | {'yes' if ev else 'no'} |")
    if d.not_identifiable:
        lines += ["", "Not fitted (cannot be seen in this record):", ""]
        lines += [f"- `{c}`: {w}" for c, w in d.not_identifiable.items()]
    lines += ["", "| rank | cause | held-out score | significant |", "|---|---|---|---|"]
    for i, r in enumerate(d.ranking):
        lines.append(f"| {i} | {r['cause']} | {r['score']:.4f} | {r.get('significant', False)} |")
    lines += [""] + [f"![{p}]({p})" for p in pngs] + [""]
    Path(path).write_text("\n".join(lines))
    return Path(path)
