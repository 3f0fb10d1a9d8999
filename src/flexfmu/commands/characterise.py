"""``flexfmu characterise DATA.csv [--rig DATA.toml] --out DIR``: the thesis' sensor characterisation (ch. 5).

Reads a bench measurement (``shared/spec/measured-data.md``, reader
:func:`flexfmu.sensing.measurement.read`), decides what kind of record it is from
the force signal, and computes with :mod:`flexfmu.sensing.characterise`:

* ``gauge_factor`` (Eqs. 5.5, 5.6, least squares of voltage on force) for a
  sine/sweep or a stair. Eq. 5.2 assumes equal gauge resistances; if the rig
  file's ``[readout]`` gives the base resistances ``r_top`` and ``r_bottom``
  [ohm] (Table 4.5), the fit is divided by the bridge's relative sensitivity
  ``bridge_ratio = 4 R_t R_b / (R_t + R_b)^2`` (0.9845 for 108.5 and 84.5 kOhm);
  ``gauge_factor_eq52`` is the plain Eq. 5.2 value;
* ``sinad_db`` and ``snr_db`` (MATLAB ``sinad()``/``snr()``, Fig. 5.10) for a
  sine;
* ``noise_power_db`` (Fig. 5.11 convention, 10 log10 of the mean square in
  V^2): of the whole record if the force is constant (a quiet record), of
  the part before the pulse for an impulse, of the second half of every
  level (level mean removed) for a stair, of the residual of the
  fundamental sine fit (noise + distortion) for a sine;
* ``natural_frequency_hz``, ``log_decrement`` and ``zeta`` (Eq. 3.25) of an
  impulse response (:func:`~flexfmu.sensing.characterise.impulse_metrics` on the
  voltage after a zero-phase low-pass at 5x the ringing frequency, so noise
  makes no false peaks; zero phase leaves frequency and decrement alone);
* ``stiffness`` (Sec. 5.2.2, :func:`~flexfmu.sensing.characterise.stiffness_from_deflection`)
  when the rig file names a ``deflection`` column [m] (tip deflection at the
  motor position): the least-squares deflection per newton at the largest force.

It writes ``DIR/characterisation.json`` and the plots: ``force_vs_measured.png``
(Figs. 5.6/5.8, measured force from the fitted calibration, else the design
sensitivity), ``spectrum.png`` (Fig. 5.10) and, for a stair, ``stair.png``
(Fig. 5.14). Bad input: one line naming the file/column/row, exit status 2,
nothing written.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from flexfmu.errors import FlexError
from flexfmu.outdir import output_dir
from flexfmu.sensing import characterise as ch

KINDS = ("auto", "sine", "stair", "impulse", "quiet")


def register(sub):
    p = sub.add_parser(
        "characterise", help="characterise a sensor from a bench measurement (gauge factor, SINAD, "
                             "noise, impulse response, thesis plots)",
        description=(
            "Characterise a strain sensor from a bench measurement (NAME.csv + NAME.toml, "
            "shared/spec/measured-data.md) like thesis chapter 5. The record's kind is found from "
            "the force: constant = quiet record (noise power only), a short pulse = impulse "
            "(natural frequency, log decrement, zeta), a few held levels = stair (gauge factor, "
            "creep plot), anything else = sine or sweep (gauge factor, SINAD, SNR). Writes "
            "DIR/characterisation.json (gauge_factor, sinad_db, snr_db, noise_power_db, "
            "natural_frequency_hz, log_decrement, zeta, stiffness; null where not applicable) "
            "and force_vs_measured.png (Figs. 5.6/5.8), spectrum.png (Fig. 5.10) and, for a stair, "
            "stair.png (Fig. 5.14). A file it cannot use gives one error line, exit status 2, and "
            "nothing is written."),
        epilog="Example: flexfmu bench --profile sine --out out/b && "
               "flexfmu characterise out/b/bench_sine_linear.csv --out out/char")
    p.add_argument("csv", type=Path, metavar="DATA.csv", help="the measurement's samples")
    p.add_argument("--rig", type=Path, metavar="DATA.toml",
                   help="its rig file (default: DATA.toml beside the CSV)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--kind", choices=KINDS, default="auto",
                   help="what the record is (default auto: from the force signal)")
    p.set_defaults(func=run)


# ---------------------------------------------------------------- analysis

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
    f, X = ch.spectrum(y, fs)
    f_ring = float(f[1 + int(np.argmax(X[1:]))])
    cut = min(5.0 * f_ring, 0.4 * fs)
    if cut > 0 and y.size > 30:
        y = sosfiltfilt(butter(4, cut, fs=fs, output="sos"), y)
    m = ch.impulse_metrics(ty, y, baseline=0.0)
    noise = ch.noise_power_db(pre) if pre.size >= 16 else None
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


def analyse(m, kind: str = "auto", deflection=None) -> tuple[dict, dict]:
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
        g = ch.gauge_factor(F, V, m.design, m.excitation, m.gain)
        ratio = _bridge_ratio(m)
        res["gauge_factor"] = g["GF"] / (ratio or 1.0)
        res["gauge_factor_eq52"] = g["GF"]
        res["bridge_ratio"] = ratio
        res["gauge_fit"] = {"slope_v_per_n": g["slope"], "offset_v": g["offset"], "r2": g["r2"]}
        cal = (g["slope"], g["offset"])
    if kind == "sine":
        res["sinad_db"] = ch.sinad(Vu, fs)
        res["snr_db"] = ch.snr(Vu, fs)
        fit = ch.sine_fit(Vu, fs)
        res["noise_power_db"] = 10.0 * math.log10(float(np.mean(fit["residual"] ** 2)))
        res["noise_from"] = "the residual of the fundamental sine fit (noise + distortion)"
        res["fundamental_hz"] = fit["frequency"]
    elif kind == "stair":
        parts = [V[(a + b) // 2:b] - np.mean(V[(a + b) // 2:b]) for a, b in _levels(F) if b - a >= 4]
        if parts:
            res["noise_power_db"] = ch.noise_power_db(np.concatenate(parts), remove_mean=False)
            res["noise_from"] = "the second half of every level, level mean removed"
    elif kind == "impulse":
        if np.ptp(F) == 0:
            raise FlexError(f"{m.csv_path}: --kind impulse, but the force is constant")
        im, noise, where = _impulse(t, V, F, fs)
        res.update(natural_frequency_hz=im["frequency"], log_decrement=im["log_decrement"],
                   zeta=im["zeta"], impulse_peaks=int(len(im["peak_times"])),
                   noise_power_db=noise, noise_from=where)
    else:  # quiet
        res["noise_power_db"] = ch.noise_power_db(V)
        res["noise_from"] = "the whole record (constant force)"
    if deflection is not None:
        A = np.column_stack([F, np.ones_like(F)])
        per_newton = float(np.linalg.lstsq(A, deflection, rcond=None)[0][0])
        fmax = float(np.max(np.abs(F)))
        if per_newton <= 0 or fmax <= 0:
            raise FlexError(f"{m.csv_path}: the deflection does not grow with the force "
                            f"({per_newton:g} m/N); cannot compute a stiffness")
        k = ch.stiffness_from_deflection(per_newton * fmax, fmax)
        res["stiffness"] = {"K_nm_per_rad": k["K"], "deflection_m_per_n": per_newton,
                            "at_force_n": fmax}
    if cal is not None:
        measured = (V / m.gain - cal[1]) / cal[0]
    else:
        measured = ch.measured_force(V, m.design, m.excitation, m.gain)
    return res, {"t": t, "force": F, "measured": measured, "voltage_uniform": Vu, "fs": fs}


# ---------------------------------------------------------------- command

def _deflection(m):
    name = (m.rig.get("columns") or {}).get("deflection")
    if name is None:
        return None
    if not isinstance(name, str):
        raise FlexError(f"{m.rig_path}: [columns] deflection must be a column name (text)")
    from flexfmu.sensing.measurement import column, read_table
    header, rows = read_table(m.csv_path)
    return column(m.csv_path, header, rows, name, "tip deflection [m]")


def run(args):
    from flexfmu.sensing.measurement import check_signals, read

    m = read(args.csv, args.rig)
    if m.setup != "bench":
        raise FlexError(f"{m.rig_path}: setup = {m.setup!r}: characterise needs a bench "
                        f"measurement (force and voltage)")
    check_signals(m, excitation=False)       # a quiet record (constant force) gives the noise power
    try:
        res, arr = analyse(m, args.kind, _deflection(m))
    except FlexError as exc:
        msg = str(exc)
        raise FlexError(msg if msg.startswith(str(m.csv_path)) else f"{m.csv_path}: {msg}") from None
    out = Path(args.out)
    with output_dir(out, "characterise") as tmp:
        label = f"{m.name} ({res['kind']})"
        plots = [ch.plot_force_vs_measured(arr["t"], arr["force"], arr["measured"],
                                           tmp / "force_vs_measured.png",
                                           title=f"Actuated vs measured force: {label}")]
        title = (f"SINAD: {res['sinad_db']:.2f} dB" if res["sinad_db"] is not None
                 else f"Spectrum: {label}")
        plots.append(ch.plot_spectrum(arr["voltage_uniform"], arr["fs"], tmp / "spectrum.png", title))
        if res["kind"] == "stair":
            plots.append(ch.plot_stair(arr["t"], arr["force"], arr["measured"], tmp / "stair.png",
                                       title=f"Stair with creep: {m.name}"))
        res["plots"] = [p.name for p in plots]
        (tmp / "characterisation.json").write_text(json.dumps(res, indent=2) + "\n")
    parts = [f"kind {res['kind']}"]
    if res["gauge_factor"] is not None:
        parts.append(f"GF {res['gauge_factor']:.4f}")
    if res["sinad_db"] is not None:
        parts.append(f"SINAD {res['sinad_db']:.2f} dB")
    if res["noise_power_db"] is not None:
        parts.append(f"noise {res['noise_power_db']:.1f} dB")
    if res["natural_frequency_hz"] is not None:
        parts.append(f"f {res['natural_frequency_hz']:.2f} Hz, decrement {res['log_decrement']:.4f}")
    print(f"wrote {out / 'characterisation.json'}: " + ", ".join(parts))
    return 0

