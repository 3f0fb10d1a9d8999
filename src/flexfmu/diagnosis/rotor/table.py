"""Static thrust-stand records (``setup = "rotor"``, one steady operating point a row).

The baseline is the quadratic through the origin f = c_f |w| w with c_f fitted (Eq. 3.26,
what the thesis simulated); ``thrust_curve`` is the measured-curve form of Eq. 5.7,
f = p2 n^2 + p1 n + p0 (n in rev/s), also fitted by least squares. Rows with a speed reading
~0 while the thrust shows the motor spinning, and rows at the ESC's current limit (speed
falls while the command rises), are listed in ``findings`` and excluded
(:mod:`flexfmu.diagnosis.rotor.quality`). Each of the N usable rows is predicted by both
models fitted on the other N - 1 (leave-one-out, :mod:`flexfmu.diagnosis.rotor.curve`);
MSE_0 and MSE_c are over those N predictions. The curve is named when MSE_0 - MSE_c is
significant by the paired test of :func:`flexfmu.diagnosis.rotor.curve.paired_test`
(one-sided 5 %; the noise common to both left-out errors cancels), with the shared
confidence (:func:`flexfmu.diagnosis.selection.confidence`) and ranking. The noise level is
the curve's residual on the usable rows (N - 3 degrees of freedom). With fewer than
``curve.MIN_ROWS`` (6) usable rows nothing can be told: a one-line error names the file, the
usable and excluded rows and the number needed (no ``none``, nothing written).
"""
from __future__ import annotations

import math

import numpy as np

from flexfmu.diagnosis.result import Diagnosis, metrics
from flexfmu.diagnosis.rotor import curve, quality
from flexfmu.diagnosis.rotor.replay import RotorConfig, rotor_grid, rotor_thrust
from flexfmu.diagnosis.selection import confidence, ranking
from flexfmu.errors import FlexError
from flexfmu.sensing.measurement import Measurement


def diagnose_rotor(m: Measurement, progress=None) -> Diagnosis:
    """Rotor: data-quality checks, fits on the usable rows, leave-one-out scores (module docstring)."""
    grid = rotor_grid(m)
    w, y = m.u, m.y
    excluded, findings = quality.check(m)
    rows = np.flatnonzero(~excluded)
    fit_rows = rows if rows.size else np.arange(w.size)
    # baseline: f = c_f |w| w through the origin; thrust_curve: f = p2 n^2 + p1 n + p0 (n in rev/s)
    c_f = curve.fit_quadratic(w, y, fit_rows)
    base_cfg = RotorConfig("Rotors", {"c_f": c_f})
    base = rotor_thrust(w, base_cfg)
    p2, p1, p0 = curve.fit_curve(w, y, fit_rows) if fit_rows.size >= curve.N_CURVE else (0.0, 0.0, 0.0)
    cfg = RotorConfig("PropellerRotors", {"p2": p2, "p1": p1, "p0": p0, "idle_speed": 0.0})
    ext = rotor_thrust(w, cfg)
    scored = np.zeros(w.size, bool)
    span = float(np.ptp(y[fit_rows])) if fit_rows.size else 0.0
    if rows.size < curve.MIN_ROWS:           # "cannot tell" is not "none": one line, nothing written
        left = (f" ({int(excluded.sum())} more left out by the data-quality checks: rows "
                f"{', '.join(str(int(i) + 1) for i in np.flatnonzero(excluded))})" if excluded.any() else "")
        raise FlexError(f"{m.csv_path}: {rows.size} usable operating points{left}; the thrust-stand "
                        f"diagnosis needs at least {curve.MIN_ROWS} (the {curve.N_CURVE}-parameter curve "
                        f"fitted on all but one, each point left out once)")
    scored[rows] = True
    l0, l1 = curve.loo(w, y, rows)
    sigma = curve.noise(w, y, rows, floor=1e-9 * max(span, 1e-300))
    y_h = y[rows]
    mse0 = float(np.mean((y_h - l0) ** 2))
    mses = {"thrust_curve": float(np.mean((y_h - l1) ** 2))}
    test = curve.paired_test(y_h, l0, l1, sigma)
    thr = test["threshold_mse"]
    if test["significant"]:
        cause, sig = "thrust_curve", dict(mses)
        conf = confidence(mse0, mses, cause, sigma ** 2)
    else:                                    # as the shared rule: 1 with no improvement, 0.5 at the line
        cause, sig = "none", {}
        conf = float(np.clip(1.0 - 0.5 * max(test["improvement_mse"], 0.0) / thr, 0.0, 1.0)) if thr > 0 else 1.0
    reason = None
    if cause == "none":
        reason = ("curve no better on left-out points" if mses["thrust_curve"] >= mse0 else
                  "curve better on left-out points by less than the noise explains")
    rows_ranked = ranking(mse0, mses, {"thrust_curve": curve.N_CURVE}, sig, cause)
    if progress:
        progress("thrust_curve", 1.0)
    params = {"p2": p2, "p1": p1, "p0": p0} if cause != "none" else {}
    sp = max(float(np.ptp(y[scored])), 0.0)
    b_m = metrics(y[scored], l0, sp)
    e_m = metrics(y[scored], l1 if cause != "none" else l0, sp)
    gain = 1.0 - e_m["rmse"] / b_m["rmse"] if b_m["rmse"] > 0 else 0.0
    extras = {"significance_threshold_mse": thr,
              "significance_test": {"name": "paired leave-one-out z test (noise common to both errors cancels)",
                                    **{k: test[k] for k in ("improvement_mse", "noise_sd_mse", "z", "p", "alpha")}},
              "baseline_parameters": {"c_f": c_f},
              "units": {"speed": "rad/s (input converted from " + m.units.get("speed", "?") + ")",
                        "thrust": "N", "p2": "N/(rev/s)^2", "p1": "N/(rev/s)", "p0": "N"},
              # leave-one-out scores (vectorised library models; the FMU runs replay the full fits)
              "baseline": b_m, "extended": e_m, "gain": float(gain),
              "scoring": (f"leave-one-out over the {int(scored.sum())} usable operating points: each is "
                          f"predicted by both models fitted on the others"),
              "findings": findings, "excluded_rows": [int(i) + 1 for i in np.flatnonzero(excluded)],
              "usable_rows": int(rows.size)}
    if reason:
        extras["none_reason"] = reason
    return Diagnosis(m, cause, conf, params, base, ext if cause != "none" else base, scored, rows_ranked, sigma,
                     {"thrust_curve": cfg}, cfg if cause != "none" else base_cfg, base_cfg, grid, extras,
                     excluded=excluded)


def write_systems(d: Diagnosis, tmp):
    """The baseline and extended system files of ``d`` in ``tmp`` -> (baseline, extended) paths."""
    from flexfmu.diagnosis.rotor.replay import write_rotor_system
    m = d.measurement
    sb = write_rotor_system(tmp / "baseline.toml", m, d.grid, d.baseline_config,
                            f"Baseline model of {m.name} (quadratic through the origin)")
    se = write_rotor_system(tmp / "extended.toml", m, d.grid, d.config,
                            f"Extended model of {m.name}: cause {d.cause}")
    return sb, se
