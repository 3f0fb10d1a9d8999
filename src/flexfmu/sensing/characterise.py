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
* Plots (matplotlib, Agg, PNG): force vs measured force coloured by time
  (Figs. 5.6, 5.8), stair with creep (Fig. 5.14), spectrum (Fig. 5.10).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from flexfmu import _checks
from flexfmu.errors import FlexError
from flexfmu.sensing import beam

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


# ---------------------------------------------------------------- plots

def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_force_vs_measured(t, force, measured, path, title: str = "Actuated vs measured force"):
    """Figs. 5.6/5.8: measured force against actuated force, coloured by time. Returns the path."""
    plt = _pyplot()
    t = _checks.array("t", t, ndim1=True)
    fig, ax = plt.subplots(figsize=(5, 4.5))
    sc = ax.scatter(force, measured, c=t, s=3, cmap="viridis")
    lo = float(min(np.min(force), np.min(measured)))
    hi = float(max(np.max(force), np.max(measured)))
    ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
    ax.set_xlabel("actuated force [N]")
    ax.set_ylabel("measured force [N]")
    ax.set_title(title)
    fig.colorbar(sc, ax=ax, label="time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_stair(t, force, measured, path, title: str = "Stair with creep"):
    """Fig. 5.14: actuated (blue) and measured (orange) force over time. Returns the path."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(t, force, color="tab:blue", label="actuated")
    ax.plot(t, measured, color="tab:orange", label="measured")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_spectrum(x, fs: float, path, title: str | None = None):
    """Fig. 5.10: amplitude spectrum in dB with the SINAD in the title. Returns the path."""
    plt = _pyplot()
    f, X = spectrum(x, fs)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.semilogx(f[1:], 20 * np.log10(X[1:] + 1e-300))
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("amplitude [dB re 1 V]")
    ax.set_title(title or f"SINAD: {sinad(x, fs):.2f} dB")
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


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
