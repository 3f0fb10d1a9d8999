"""Characterisation of a sensor from measurements (thesis chapter 5), and the thesis' plots.

* :func:`gauge_factor` - GF from force and voltage by least squares (Eqs. 5.5,
  5.6): the slope V/F of the recorded voltage (divided by the amplifier gain)
  against the force, divided by the sensitivity of the design at GF = 1
  (:func:`flexfmu.sensing.beam.sensitivity`, i.e. Eqs. 3.9/3.12 with 5.1 and 5.2).
* :func:`sinad`, :func:`snr` - like MATLAB's ``sinad()``/``snr()``: the
  fundamental (largest non-DC spectral peak, frequency refined by a
  least-squares sine fit) against everything else except DC (``sinad``), or
  except DC and harmonics 2..n (``snr``, MATLAB default n = 6). Time-domain
  least squares instead of MATLAB's Kaiser-windowed periodogram; the same
  ratio for a record of several periods.
* :func:`noise_power_db` - ``10 log10(mean((x - mean x)^2))`` [dB re 1 V^2],
  the convention of :mod:`flexfmu.sensing.bridge` (thesis Fig. 5.11: -104.8 dB).
* :func:`stiffness_from_deflection` - Sec. 5.2.2: angle ``delta / arm``,
  torque ``F * lever``, ``K = torque / angle``. The thesis writes delta/L_c
  and "the arm L_c", but its numbers (beta = 0.022 rad, tau = 1.85 N m,
  K = 83.9) are those of the hinge-to-motor distance 154.2 mm (Table 6.1)
  for both: 12 * 0.1542^2 / 0.0034 = 83.9. With the rod L_c = 144.5 mm for
  both the same data give 73.7 N m/rad.
* :func:`impulse_metrics` - damped natural frequency and logarithmic
  decrement (Eq. 3.25) of an impulse response from its interpolated peaks.
* :func:`record_kind`, :func:`characterise_record` - what a bench record is (quiet, impulse,
  stair, sine) and its chapter-5 numbers, as ``flexfmu characterise`` writes them; the plots
  are :func:`flexfmu.analysis.plots.force_vs_measured`, ``stair`` and ``spectrum``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from flexfmu import _checks
from flexfmu.errors import FlexError
from flexfmu.sensing import beam
from flexfmu.sensing.measurement import column, read_table

# ---------------------------------------------------------------- gauge factor

def gauge_factor(force, voltage, design: beam.SensorDesign | None = None, excitation: float = 5.0,
                 gain: float = 1.0, strain_model: str = "thesis", intercept: bool = True) -> dict:
    """Gauge factor from force [N] and recorded voltage [V] (Eqs. 5.5, 5.6, least squares).

    Returns ``GF``, ``slope`` [V/N at the bridge], ``offset`` [V], ``r2``.
    """
    design = design or beam.PRESETS["design2"]
    F = _checks.array("force", force, ndim1=True)
    V = _checks.array("voltage", voltage, ndim1=True)
    if F.shape != V.shape:
        raise FlexError(f"force and voltage must have the same length, got {F.size} and {V.size}")
    gain = _checks.scalar("gain", gain, positive=True)
    if np.ptp(F) <= 0:
        raise FlexError("force is constant; cannot fit a gauge factor")
    Vb = V / gain
    A = np.column_stack([F, np.ones_like(F)]) if intercept else F[:, None]
    sol, *_ = np.linalg.lstsq(A, Vb, rcond=None)
    slope = float(sol[0])
    offset = float(sol[1]) if intercept else 0.0
    resid = Vb - A @ sol
    r2 = 1.0 - float(np.sum(resid**2) / np.sum((Vb - Vb.mean()) ** 2))
    s1 = beam.sensitivity(design.replace(GF=1.0), excitation, strain_model)
    return {"GF": slope / s1, "slope": slope, "offset": offset, "r2": r2}


def measured_force(voltage, design: beam.SensorDesign | None = None, excitation: float = 5.0,
                   gain: float = 1.0, strain_model: str = "thesis"):
    """Force [N] read from the recorded voltage (Eqs. 5.3, 5.4): ``V / gain / sensitivity``."""
    design = design or beam.PRESETS["design2"]
    V = _checks.array("voltage", voltage)
    return V / _checks.scalar("gain", gain, positive=True) / beam.sensitivity(design, excitation, strain_model)


# ---------------------------------------------------------------- spectra

def _harmonic_fit(x, t, f, n_harmonics):
    cols = [np.ones_like(t)]
    for k in range(1, n_harmonics + 1):
        cols += [np.cos(2 * math.pi * k * f * t), np.sin(2 * math.pi * k * f * t)]
    A = np.column_stack(cols)
    sol, *_ = np.linalg.lstsq(A, x, rcond=None)
    return sol, x - A @ sol


def sine_fit(x, fs: float, frequency: float | None = None, n_harmonics: int = 1) -> dict:
    """Least-squares fit of DC + a sine (and harmonics) to a uniformly sampled record.

    The fundamental is the largest non-DC peak of a Hann-windowed spectrum
    (parabolic interpolation), refined by minimising the fit residual,
    unless ``frequency`` [Hz] is given. Returns ``frequency``, ``dc``,
    ``amplitudes`` (per harmonic), ``residual``.
    """
    x = _checks.array("x", x, ndim1=True)
    fs = _checks.scalar("fs", fs, positive=True)
    n = x.size
    if n < 16:
        raise FlexError(f"x needs at least 16 samples, got {n}")
    t = np.arange(n) / fs
    nh = max(1, int(n_harmonics))
    if frequency is None:
        X = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(n)))
        k = int(np.argmax(X[2:])) + 2 if X.size > 3 else 1
        if 0 < k < X.size - 1:
            a, b, c = np.log(X[k - 1] + 1e-300), np.log(X[k] + 1e-300), np.log(X[k + 1] + 1e-300)
            den = a - 2 * b + c
            k = k + (0.5 * (a - c) / den if den != 0 else 0.0)
        f0 = k * fs / n
        df = fs / n
        res = minimize_scalar(lambda f: float(np.sum(_harmonic_fit(x, t, f, 1)[1] ** 2)),
                              bounds=(max(f0 - df, df / 4), f0 + df), method="bounded",
                              options={"xatol": df * 1e-6})
        frequency = float(res.x)
    else:
        frequency = _checks.scalar("frequency", frequency, positive=True)
    nh = max(1, min(nh, int((fs / 2) // frequency)))
    sol, resid = _harmonic_fit(x, t, frequency, nh)
    amps = np.hypot(sol[1::2], sol[2::2])
    return {"frequency": frequency, "dc": float(sol[0]), "amplitudes": amps, "residual": resid}


def sinad(x, fs: float, frequency: float | None = None) -> float:
    """SINAD [dB]: fundamental power over everything else except DC (MATLAB ``sinad``)."""
    fit = sine_fit(x, fs, frequency, 1)
    p_fund = fit["amplitudes"][0] ** 2 / 2.0
    return 10.0 * math.log10(p_fund / float(np.mean(fit["residual"] ** 2)))


def snr(x, fs: float, n_harmonics: int = 6, frequency: float | None = None) -> float:
    """SNR [dB]: fundamental power over everything except DC and harmonics 2..n (MATLAB ``snr``)."""
    f = sine_fit(x, fs, frequency, 1)["frequency"]
    fit = sine_fit(x, fs, f, n_harmonics)
    p_fund = fit["amplitudes"][0] ** 2 / 2.0
    return 10.0 * math.log10(p_fund / float(np.mean(fit["residual"] ** 2)))


def noise_power_db(x, remove_mean: bool = True) -> float:
    """Noise power [dB re 1 V^2] of a quiet record: ``10 log10(mean(x^2))`` (after removing the mean)."""
    x = _checks.array("x", x, ndim1=True)
    if remove_mean:
        x = x - x.mean()
    p = float(np.mean(x**2))
    if p <= 0:
        raise FlexError("x has zero power; noise power in dB is -inf")
    return 10.0 * math.log10(p)


def spectrum(x, fs: float):
    """One-sided amplitude spectrum (Hann window, amplitude-corrected): (frequency [Hz], amplitude)."""
    x = _checks.array("x", x, ndim1=True)
    fs = _checks.scalar("fs", fs, positive=True)
    w = np.hanning(x.size)
    X = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    return np.fft.rfftfreq(x.size, 1.0 / fs), X


# ---------------------------------------------------------------- stiffness, damping

def stiffness_from_deflection(deflection: float = 0.0034, force: float = 12.0,
                              lever: float = beam.THESIS["lever_table61"], arm: float | None = None) -> dict:
    """Hinge stiffness from a tip deflection (Sec. 5.2.2, Eq. 3.18).

    angle = deflection / arm, torque = force * lever, K = torque / angle
    (``arm`` defaults to ``lever``). Thesis: 3.4 mm at 12 N with 154.2 mm ->
    beta = 0.022 rad, tau = 1.85 N m, K = 83.9 N m/rad.
    """
    deflection = _checks.scalar("deflection", deflection, positive=True)
    force = _checks.scalar("force", force, positive=True)
    lever = _checks.scalar("lever", lever, positive=True)
    arm = lever if arm is None else _checks.scalar("arm", arm, positive=True)
    beta = deflection / arm
    torque = force * lever
    return {"beta": beta, "torque": torque, "K": torque / beta}


def log_decrement(x1: float, x2: float) -> float:
    """Logarithmic decrement ln(x1/x2) of two successive peaks (Eq. 3.25)."""
    x1 = _checks.scalar("x1", abs(x1), positive=True)
    x2 = _checks.scalar("x2", abs(x2), positive=True)
    return math.log(x1 / x2)


def impulse_metrics(t, x, baseline: float | None = None, min_fraction: float = 0.05) -> dict:
    """Damped natural frequency [Hz], logarithmic decrement and zeta of an impulse response.

    Peaks of ``x - baseline`` (baseline default x[0], the rest value before
    the impulse) from the largest one on, parabolically interpolated, down
    to ``min_fraction`` of the first. Frequency = peaks per time; decrement
    = minus the slope of ln(peak) against the peak index (Eq. 3.25 over
    all peaks); zeta by Eq. 3.25.
    """
    t = _checks.time_grid("t", t)
    x = _checks.array("x", x, ndim1=True)
    _checks.same_length(t, x=x)
    y = x - (x[0] if baseline is None else _checks.scalar("baseline", baseline))
    i0 = int(np.argmax(y))
    idx = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    idx = idx[idx >= i0]
    if idx.size < 3:
        raise FlexError("impulse response has fewer than 3 peaks; cannot estimate frequency and decrement")
    tp, vp = [], []
    for i in idx:
        a, b, c = y[i - 1], y[i], y[i + 1]
        den = a - 2 * b + c
        off = 0.5 * (a - c) / den if den != 0 else 0.0
        tp.append(t[i] + off * (t[i + 1] - t[i - 1]) / 2)
        vp.append(b - 0.25 * (a - c) * off)
    tp, vp = np.array(tp), np.array(vp)
    keep = vp >= min_fraction * vp[0]
    stop = np.argmin(keep) if not keep.all() else keep.size
    tp, vp = tp[:stop], vp[:stop]
    if tp.size < 3:
        raise FlexError("fewer than 3 peaks above min_fraction; cannot estimate frequency and decrement")
    n = np.arange(tp.size)
    slope = np.polyfit(n, np.log(vp), 1)[0]
    freq = (tp.size - 1) / (tp[-1] - tp[0])
    dec = -float(slope)
    return {"frequency": float(freq), "log_decrement": dec, "zeta": float(beam.damping_ratio(max(dec, 0.0))),
            "peak_times": tp, "peak_values": vp}


def loop_area(x, y) -> float:
    """Area enclosed by the curve (x, y) [units x * units y]: ``|sum (y_i + y_{i+1})/2 (x_{i+1} - x_i)|`` over the closed path."""
    x = _checks.array("x", x, ndim1=True)
    y = _checks.array("y", y, ndim1=True)
    xc = np.append(x, x[0])
    yc = np.append(y, y[0])
    return abs(float(np.sum(0.5 * (yc[1:] + yc[:-1]) * np.diff(xc))))


def loop_width(reference, estimate, bins: int = 20, keep=None) -> float:
    """Width of a hysteresis loop [units of the estimate]: over ``bins`` equal bins of the
    reference (the applied force), the largest |mean error on the rising branch - mean error on
    the falling branch| (error = estimate - reference; the branch is the sign of the reference's
    last change, so a stair's held levels belong to the branch they were reached on).
    ``keep`` (boolean, optional) selects the samples used (e.g. settled stair levels)."""
    ref = _checks.array("reference", reference, ndim1=True)
    est = _checks.array("estimate", estimate, ndim1=True)
    _checks.same_length(ref, estimate=est)
    d = np.sign(np.concatenate([[0.0], np.diff(ref)]))
    idx_nz = np.where(d != 0, np.arange(d.size), 0)
    branch = d[np.maximum.accumulate(idx_nz)]                 # last nonzero change, forward-filled
    sel = branch != 0 if keep is None else (branch != 0) & np.asarray(keep, bool)
    ref, err, branch = ref[sel], (est - _checks.array("reference", reference))[sel], branch[sel]
    edges = np.linspace(ref.min(), ref.max(), int(bins) + 1)
    idx = np.clip(np.digitize(ref, edges) - 1, 0, int(bins) - 1)
    width = 0.0
    for b in range(int(bins)):
        up = (idx == b) & (branch > 0)
        down = (idx == b) & (branch < 0)
        if up.any() and down.any():
            width = max(width, abs(float(err[up].mean() - err[down].mean())))
    return width


# ---------------------------------------------------------------- a bench record's characterisation (flexfmu characterise)

#: the kinds of bench record :func:`record_kind` tells apart
RECORD_KINDS = ("sine", "stair", "impulse", "quiet")


def record_kind(force) -> str:
    """``quiet`` (constant force), ``impulse`` (one level holds >= 95 % of the
    samples), ``stair`` (held levels: the force changes at < 2 % of the
    samples) or ``sine`` (anything else: sine, sweep, arbitrary)."""
    F = np.asarray(force, dtype=float)
    if np.ptp(F) == 0:
        return "quiet"
    changes = np.count_nonzero(np.diff(F))
    if changes < 0.02 * (F.size - 1):
        vals, counts = np.unique(F, return_counts=True)
        return "impulse" if counts.max() >= 0.95 * F.size else "stair"
    return "sine"


def _uniform(t, *signals):
    """(fs, signals on a uniform grid): resampled linearly if the sample times jitter by > 1 %."""
    dt = np.diff(t)
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) <= 0.01 * h:
        return 1.0 / h, signals, False
    tu = t[0] + np.arange(int(math.floor((t[-1] - t[0]) / h)) + 1) * h
    return 1.0 / h, tuple(np.interp(tu, t, s) for s in signals), True


def _levels(F):
    """(start, stop) index ranges of the constant stretches of F."""
    edges = np.flatnonzero(np.diff(F)) + 1
    bounds = np.concatenate(([0], edges, [F.size]))
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]


def _impulse(t, V, F, fs):
    """Impulse metrics of the voltage after the pulse (sign-normalised, zero-phase low-passed)."""
    from scipy.signal import butter, sosfiltfilt

    base_level = np.median(F)
    pulse = np.flatnonzero(F != base_level)
    i0, i1 = int(pulse[0]), int(pulse[-1]) + 1
    pre = V[:i0]
    baseline = float(np.mean(pre)) if pre.size else float(V[0])
    y = V[i1:] - baseline
    ty = t[i1:]
    if y.size < 16:
        raise FlexError("the record ends too soon after the pulse to see the ringing")
    sign = 1.0 if np.max(y) >= -np.min(y) else -1.0
    y = sign * y
    f, X = spectrum(y, fs)
    f_ring = float(f[1 + int(np.argmax(X[1:]))])
    cut = min(5.0 * f_ring, 0.4 * fs)
    if cut > 0 and y.size > 30:
        y = sosfiltfilt(butter(4, cut, fs=fs, output="sos"), y)
    m = impulse_metrics(ty, y, baseline=0.0)
    noise = noise_power_db(pre) if pre.size >= 16 else None
    return m, noise, "the samples before the pulse" if noise is not None else None


def _bridge_ratio(m):
    """4 R_t R_b / (R_t + R_b)^2 from ``[readout] r_top, r_bottom`` [ohm] of the rig file, else None.

    The half bridge with unequal base resistances (Table 4.5) is that much less
    sensitive than Eq. 5.2 assumes (d/d(dR/R) of R_b / (R_t + R_b)); the
    gauge factor is the Eq. 5.2 fit divided by it.
    """
    ro = m.rig.get("readout") or {}
    if "r_top" not in ro and "r_bottom" not in ro:
        return None
    r = []
    for k in ("r_top", "r_bottom"):
        v = ro.get(k)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise FlexError(f"{m.rig_path}: [readout] {k} = {v!r} must be a resistance > 0 [ohm] "
                            f"(give both r_top and r_bottom, or neither)")
        r.append(float(v))
    return 4.0 * r[0] * r[1] / (r[0] + r[1]) ** 2


def characterise_record(m, kind: str = "auto", deflection=None) -> tuple[dict, dict]:
    """Characterisation of a bench :class:`flexfmu.sensing.measurement.Measurement`.

    Returns (result dict for the JSON, arrays for the plots).
    """
    t, F, V = m.t, m.u, m.y
    kind = record_kind(F) if kind == "auto" else kind
    fs, (Fu, Vu), resampled = _uniform(t, F, V)
    res = {"measurement": str(m.csv_path), "rig": str(m.rig_path), "kind": kind,
           "samples": int(t.size), "duration_s": float(t[-1] - t[0]), "sample_rate_hz": fs,
           "resampled": resampled, "sensor": m.design.name, "excitation_v": m.excitation,
           "gain": m.gain, "gauge_factor": None, "gauge_fit": None, "sinad_db": None, "snr_db": None,
           "gauge_factor_eq52": None, "bridge_ratio": None,
           "noise_power_db": None, "noise_from": None, "natural_frequency_hz": None,
           "log_decrement": None, "zeta": None, "stiffness": None}
    cal = None
    if kind in ("sine", "stair"):
        g = gauge_factor(F, V, m.design, m.excitation, m.gain)
        ratio = _bridge_ratio(m)
        res["gauge_factor"] = g["GF"] / (ratio or 1.0)
        res["gauge_factor_eq52"] = g["GF"]
        res["bridge_ratio"] = ratio
        res["gauge_fit"] = {"slope_v_per_n": g["slope"], "offset_v": g["offset"], "r2": g["r2"]}
        cal = (g["slope"], g["offset"])
    if kind == "sine":
        res["sinad_db"] = sinad(Vu, fs)
        res["snr_db"] = snr(Vu, fs)
        fit = sine_fit(Vu, fs)
        res["noise_power_db"] = 10.0 * math.log10(float(np.mean(fit["residual"] ** 2)))
        res["noise_from"] = "the residual of the fundamental sine fit (noise + distortion)"
        res["fundamental_hz"] = fit["frequency"]
    elif kind == "stair":
        parts = [V[(a + b) // 2:b] - np.mean(V[(a + b) // 2:b]) for a, b in _levels(F) if b - a >= 4]
        if parts:
            res["noise_power_db"] = noise_power_db(np.concatenate(parts), remove_mean=False)
            res["noise_from"] = "the second half of every level, level mean removed"
    elif kind == "impulse":
        if np.ptp(F) == 0:
            raise FlexError(f"{m.csv_path}: --kind impulse, but the force is constant")
        im, noise, where = _impulse(t, V, F, fs)
        res.update(natural_frequency_hz=im["frequency"], log_decrement=im["log_decrement"],
                   zeta=im["zeta"], impulse_peaks=int(len(im["peak_times"])),
                   noise_power_db=noise, noise_from=where)
    else:  # quiet
        res["noise_power_db"] = noise_power_db(V)
        res["noise_from"] = "the whole record (constant force)"
    if deflection is not None:
        A = np.column_stack([F, np.ones_like(F)])
        per_newton = float(np.linalg.lstsq(A, deflection, rcond=None)[0][0])
        fmax = float(np.max(np.abs(F)))
        if per_newton <= 0 or fmax <= 0:
            raise FlexError(f"{m.csv_path}: the deflection does not grow with the force "
                            f"({per_newton:g} m/N); cannot compute a stiffness")
        k = stiffness_from_deflection(per_newton * fmax, fmax)
        res["stiffness"] = {"K_nm_per_rad": k["K"], "deflection_m_per_n": per_newton,
                            "at_force_n": fmax}
    if cal is not None:
        measured = (V / m.gain - cal[1]) / cal[0]
    else:
        measured = measured_force(V, m.design, m.excitation, m.gain)
    return res, {"t": t, "force": F, "measured": measured, "voltage_uniform": Vu, "fs": fs}


def deflection_column(m):
    """The rig file's ``[columns] deflection`` (tip deflection [m]) of ``m``, or None."""
    name = (m.rig.get("columns") or {}).get("deflection")
    if name is None:
        return None
    if not isinstance(name, str):
        raise FlexError(f"{m.rig_path}: [columns] deflection must be a column name (text)")
    header, rows = read_table(m.csv_path)
    return column(m.csv_path, header, rows, name, "tip deflection [m]")
