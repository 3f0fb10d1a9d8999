"""Diagnosis of a recorded flight: what the flight model gets wrong, named, fixed, measured.

The baseline is the replay of :mod:`flexfmu.diagnosis.flights.model` with the record's
airframe preset. Each candidate is that replay with a few parameters free:

=====================  =========================  =====================================
cause                  parameters                 outputs that can show it
=====================  =========================  =====================================
``thrust_coefficient`` k1, k2 (per rotor)         motion, IMU, arm voltages
``rotor_lag``          tau_m [s]                  motion, IMU, arm voltages
``ground_effect``      R [m] (Cheeseman-Bennett)  as above, only with flight below 3 R
``mass``               m [kg]                     motion, IMU, arm voltages
``cog_offset``         cog [m] along body x       motion (phi), gyro, voltages
``drag``               drag [N s/m]               motion, IMU
``sensor_gain``        sensor_gain [-]            arm voltages only
``arm_stiffness``      K [N m/rad] (both hinges)  arm voltages only, and only where the
                                                  flight excites the hinge modes
=====================  =========================  =====================================

A cause is scored by blocked cross-validation over the whole record: the
windows form :data:`N_FOLDS` contiguous blocks in time, each block is predicted by the
parameters fitted on the other blocks (refitted from the whole-record fit by a Gauss-Newton step
with that fit's Jacobian, :data:`FOLD_STEPS`), and the pooled
out-of-fold residual of every window is scored with the shared rule
(:func:`flexfmu.diagnosis.selection.select`) on the mean over the outputs of the squared
residual in units of each output's noise (so every output weighs by its information); a
manoeuvre anywhere in the record can confirm a cause. ``folds`` in diagnosis.json gives each
block's span, scores, gain and fitted parameters; the reported parameters are the fit on every
window. Two causes are searched greedily (the best single, then the best second given it:
screened first by a score test, the drop of the whole-record score one Gauss-Newton step from
the single's fit predicts, at least :data:`SCREEN_MARGIN` of the significance threshold; then by
the whole-record pair fit; kept only if significant on the pooled out-of-fold score).
Calibration: a sensor gain or a mass (thrust-to-weight) within the calibration
tolerance (:data:`flexfmu.diagnosis.selection.SENSITIVITY_TOLERANCE`, or the rig's
``[readout] sensitivity_tolerance``) that changes the score significantly goes into the
baseline and is a note in ``calibration``, not a cause; a candidate whose fit lies within it
(a gain, the thrust factor both rotors share and their half difference, a mass) is not a cause
either (``calibration``, ``calibration_level`` in the ranking). With a cause named, the applied
calibrations are nuisances of the extended model too: refitted jointly with the cause's
parameters, within the tolerance (``with_cause`` in ``calibration``), so that a calibration fitted
before any cause does not keep part of the cause's signature.
If the baseline misses by more than noise and nothing removes half of the excess, the
cause is ``unexplained``. The IMU's biases are nuisance offsets of every model (their mean
residual over the fit windows), and so are the windows' start states
(:class:`flexfmu.diagnosis.flights.model.StartStateFit`: 6 per window, refined on the
window's own samples, held-out windows included, while the cause's parameters stay those
fitted on the other blocks). Causes the record's outputs cannot show are not fitted
(``not_identifiable``): ``sensor_gain`` without v1/v2; ``ground_effect`` without flight
below 3 R_max; ``arm_stiffness`` without v1/v2, with a rigid preset, or when the flight does
not excite the hinge modes: the gauges read the hinge moment K beta + c beta', whose
quasi-static part does not depend on K, so K shows only through the modes
(:mod:`flexfmu.diagnosis.flights.model`). The test: if halving or doubling K changes the
held-out score (mean square over the outputs, noise units) by less than the significance
threshold, K is not identifiable from this record, and the report gives both numbers.
Unlike a sensor gain, which scales the whole voltage (its large static part included), a
stiffness error leaves the static part alone, so the two never share a signature.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from flexfmu.diagnosis.flights import model as fm
from flexfmu.diagnosis.selection import (
    SENSITIVITY_TOLERANCE,
    TOLERANCE_SOURCE,
    select,
    significance_threshold,
    within_calibration,
)
from flexfmu.diagnosis.statistics import noise_rms
from flexfmu.errors import FlexError

R_MAX = 0.3   # largest rotor radius the ground-effect candidate may fit [m]
#: blocked cross-validation: the windows in this many contiguous blocks in time; each block is
#: scored by the parameters fitted on the others (a manoeuvre anywhere in the record can confirm)
N_FOLDS = 4
#: a second cause is fitted only if the score test predicts a drop of at least this fraction of the
#: significance threshold (:func:`diagnose_flight`, ``predicted_drop``)
SCREEN_MARGIN = 0.5
#: Gauss-Newton steps of a fold's refit from the whole-record fit, with that fit's Jacobian
FOLD_STEPS = 1
#: causes fitted first as calibrations: inside the calibration tolerance they go into the baseline
CALIBRATION_CAUSES = ("sensor_gain", "mass")

#: cause -> (parameters, start values, lower bounds, upper bounds)
CANDIDATES = {
    "thrust_coefficient": (("k1", "k2"), (1.0, 1.0), (0.3, 0.3), (2.0, 2.0)),
    "rotor_lag": (("tau_m",), (0.02,), (0.0,), (0.5,)),
    "ground_effect": (("R",), (0.1,), (0.0,), (R_MAX,)),
    "mass": (("mass",), (None,), (None,), (None,)),
    "cog_offset": (("cog",), (0.0,), (-0.1,), (0.1,)),
    "drag": (("drag",), (0.05,), (0.0,), (5.0,)),
    "sensor_gain": (("sensor_gain",), (1.0,), (0.2,), (5.0,)),
    "arm_stiffness": (("K",), (None,), (None,), (None,)),
}
FLIGHT_CAUSES = tuple(CANDIDATES)


@dataclass
class FlightDiagnosis:
    record: object
    cause: str
    confidence: float
    parameters: dict
    baseline: dict              # output -> prediction on the record's grid
    extended: dict
    heldout_mask: np.ndarray
    noise: dict
    window: float
    window_why: str
    state_estimation: str
    ranking: list
    evidence: dict = field(default_factory=dict)
    contributions: dict = field(default_factory=dict)
    not_identifiable: dict = field(default_factory=dict)
    hinge_excitation: dict = field(default_factory=dict)   # K x 0.5, K x 2 -> held-out changes
    scores: dict = field(default_factory=dict)
    replays: dict = field(default_factory=dict)    # name -> (model parameters, IMU biases, start states)
    starts: np.ndarray | None = None              # window start samples
    baseline_cv: dict | None = None               # pooled out-of-fold predictions (the scores' basis)
    extended_cv: dict | None = None
    folds: list = field(default_factory=list)     # per block: span, scores, gain, fitted parameters
    calibration: dict = field(default_factory=dict)   # calibration-level fits (notes, not causes)

    def as_json(self) -> dict:
        h = self.heldout_mask
        y = self.record.outputs

        def metrics(pred):
            per = {}
            for k in y:
                r = y[k][h] - pred[k][h]
                rmse = float(np.sqrt(np.mean(r * r)))
                span = float(np.ptp(y[k][h]))
                per[k] = {"rmse": rmse, "nrmse": rmse / span if span > 0 else None}
            norm = float(np.sqrt(np.mean([(per[k]["rmse"] / self.noise[k]) ** 2 for k in y])))
            return {"rmse": norm, "nrmse": None, "unit": "noise levels (rms over the outputs)",
                    "outputs": per}

        b = metrics(self.baseline_cv if self.baseline_cv is not None else self.baseline)
        e = metrics(self.extended_cv if self.extended_cv is not None else self.extended)
        gain = 1.0 - e["rmse"] / b["rmse"] if b["rmse"] > 0 else 0.0
        t = self.record.t[h]
        return {
            "cause": self.cause, "confidence": round(float(self.confidence), 4),
            "parameters": {k: float(v) for k, v in self.parameters.items()},
            "baseline": b, "extended": e, "gain": float(gain),
            "gain_per_output": {k: (1.0 - e["outputs"][k]["rmse"] / b["outputs"][k]["rmse"]
                                    if b["outputs"][k]["rmse"] > 0 else 0.0) for k in y},
            "gain_room_per_output": {k: gain_room(b["outputs"][k]["rmse"], self.noise[k]) for k in y},
            "heldout": [float(t[0]), float(t[-1])],
            "folds": self.folds, "calibration": self.calibration,
            "heldout_how": (f"blocked cross-validation: the windows in {len(self.folds)} contiguous blocks in "
                            f"time, each scored by the parameters fitted on the other blocks"),
            "contributions": self.contributions, "evidence": self.evidence,
            "not_identifiable": self.not_identifiable, "ranking": self.ranking,
            "hinge_excitation": self.hinge_excitation,
            "noise_rms": {k: float(v) for k, v in self.noise.items()},
            "window_s": self.window, "window_choice": self.window_why,
            "state_estimation": self.state_estimation, "setup": "flight",
            "airframe": self.record.airframe, "measurement": str(self.record.csv_path),
            "findings": [],
        }


def gain_room(baseline_rmse: float, noise: float) -> dict:
    """How far an output's baseline misses beyond its noise, and so how much held-out gain the
    noise leaves room for: ``baseline_over_noise`` (held-out baseline rmse / noise rms),
    ``miss_beyond_noise`` (sqrt(max(ratio^2 - 1, 0)): the rms of the residual's part that is not
    noise, in noise levels) and ``max_gain`` (1 - noise / baseline rmse, at least 0: the gain of an
    extended model whose residual is noise alone). An output the cause hardly affects (a miss of
    1-2 noise levels) has little room (max_gain 0.3-0.55), whatever the model."""
    r = baseline_rmse / noise if noise > 0 else 0.0
    return {"baseline_over_noise": float(r), "miss_beyond_noise": float(math.sqrt(max(r * r - 1.0, 0.0))),
            "max_gain": float(max(1.0 - 1.0 / r, 0.0)) if r > 0 else 0.0}


def _noise(record) -> dict:
    out = {}
    for k, y in record.outputs.items():
        out[k] = max(noise_rms(y), 1e-5 * float(np.ptp(y)), 1e-12)
    return out


def _identifiable(record) -> dict:
    """cause -> why it cannot be seen in this record (absent: it can)."""
    y = record.outputs
    no = {}
    if "v1" not in y and "v2" not in y:
        no["sensor_gain"] = "not identifiable from these outputs: needs the arm voltages v1, v2"
        no["arm_stiffness"] = "not identifiable from these outputs: needs the arm voltages v1, v2"
    elif record.airframe != "flexible":
        no["arm_stiffness"] = "the record's airframe preset is rigid: it has no hinges"
    if "z" not in y or float(np.min(y["z"])) > 3 * R_MAX:
        no["ground_effect"] = (f"not identifiable from these outputs: the craft never flies below "
                               f"{3 * R_MAX:g} m, where the ground effect would exceed 0.6 %")
    return no


def _params_of(base: fm.FlightModelParams, names, values) -> fm.FlightModelParams:
    return base.with_(**dict(zip(names, values)))


def diagnose_flight(record, causes=None, progress=None) -> FlightDiagnosis:
    """Diagnose a :class:`flexfmu.sensing.flight_record.FlightRecord`."""
    y = record.outputs
    missing = [k for k in fm.MOTION if k not in y]
    if missing:
        raise FlexError(f"{record.csv_path}: the flight replay restarts each window from the recorded "
                        f"pose and needs x, z and phi (motion capture); missing {', '.join(missing)}")
    dts = np.diff(record.t)
    if np.ptp(dts) > 1e-6 * np.median(dts) + 1e-12:
        raise FlexError(f"{record.csv_path}: the flight diagnosis needs a uniform time grid "
                        f"(steps from {dts.min():g} to {dts.max():g} s)")
    noise = _noise(record)
    window, why = fm.choose_window(record.t, y, noise)
    win = fm.window_starts(record.t, y, window)
    names = list(y)
    base = fm.baseline_params(record)
    n = len(record.t)
    nw = len(win.starts)
    k_folds = min(N_FOLDS, nw)
    if nw < 3:
        raise FlexError(f"{record.csv_path}: {record.duration:g} s is too short for {window:g} s windows "
                        f"(needs 3 windows: blocked cross-validation fits on two blocks and scores the third)")
    fold_of = np.minimum((np.arange(nw) * k_folds) // nw, k_folds - 1)     # contiguous blocks in time

    def mask(wsel):
        m = np.zeros(n, bool)
        for s0 in win.starts[wsel]:
            m[s0:min(s0 + win.length, n)] = True
        return m

    all_m = mask(np.ones(nw, bool))
    folds = [(mask(fold_of != b), mask(fold_of == b)) for b in range(k_folds)]

    def resid(pred, m):
        return np.concatenate([(y[k][m] - pred[k][m]) / noise[k] for k in names])

    def mse(pred, m):
        r = resid(pred, m)
        return float(np.mean(r * r))

    imu = [k for k in ("acc_x", "acc_z", "gyro") if k in names]
    starts = fm.StartStateFit(record, base, win, names, noise)

    def predict(params, fit_m=None, nuisances: bool = False):
        """The replay with the IMU biases as nuisance offsets (the mean residual over the fit
        windows ``fit_m``, default all: every IMU has a bias, 20 mg and 0.5 dps for the
        ICM-42688-P) and the start states refined; with ``nuisances`` also (biases, refined
        start states)."""
        return finish(raw_replay(params), fit_m, nuisances)

    thrust_memo: dict = {}

    def raw_replay(params):
        """The replay without nuisances; the rotor thrusts are kept for the last few rotor
        parameter sets (most candidates leave the rotors alone)."""
        key = fm.rotor_key(params)
        if key not in thrust_memo:
            if len(thrust_memo) >= 8:
                thrust_memo.pop(next(iter(thrust_memo)))
            thrust_memo[key] = fm.thrusts(record, params)
        return fm.replay(record, params, win, names, f=thrust_memo[key])

    def finish(raw, fit_m=None, nuisances: bool = False):
        """A raw replay with the IMU biases over ``fit_m`` and the start states refined."""
        fit_m = all_m if fit_m is None else fit_m
        pr = dict(raw)                      # the biased outputs are new arrays
        bias = {}
        for k in imu:
            bias[k] = float(np.mean(y[k][fit_m] - pr[k][fit_m]))
            pr[k] = pr[k] + bias[k]
        if nuisances:
            return starts.correct(y, pr), bias, win.x0 + starts.refine(y, pr)
        return starts.correct(y, pr)

    def pooled(param_sets):
        """Out-of-fold prediction: each block from the parameters fitted without it."""
        out = {k: np.zeros(n) for k in names}
        raws = {}                            # folds with the same parameters share one replay
        for (fit_m, held), par in zip(folds, param_sets):
            if par not in raws:
                raws[par] = raw_replay(par)
            pr = finish(raws[par], fit_m)
            for k in names:
                out[k][held] = pr[k][held]
        return out

    n_h = int(all_m.sum()) * len(names)
    thr0 = significance_threshold(1.0, n_h)                  # outputs in noise units
    no = _identifiable(record)

    def spec(c, b, calibrated=()):
        pn, x0, lo, hi = CANDIDATES[c]
        if c in calibrated:                 # a calibration refitted with a cause: within its tolerance
            p0_ = base0.sensor_gain if c == "sensor_gain" else base0.body.m
            v0 = b.sensor_gain if c == "sensor_gain" else b.body.m
            return pn, (v0,), (p0_ * (1 - tol),), (p0_ * (1 + tol),)
        if c == "mass":
            m0 = b.body.m
            lo = 0.3 * m0 if b.flex is None else max(0.3 * m0, 2 * b.flex.m_a + 0.02)  # m_b > 0
            return pn, (m0,), (lo,), (3.0 * m0,)
        if c == "arm_stiffness":
            K0 = b.flex.K
            return pn, (K0,), (0.2 * K0,), (5.0 * K0,)
        return pn, x0, lo, hi

    def fit(cs, start=None, fit_m=None, b=None, nfev=60, with_jacobian=False, calibrated=()):
        b = base if b is None else b
        fit_m = all_m if fit_m is None else fit_m
        pn, x0, lo, hi = [], [], [], []
        for c in cs:
            a_, b_, cl, ch = spec(c, b, calibrated)
            pn += a_
            x0 += b_
            lo += cl
            hi += ch
        if start:
            x0 = [start.get(k, v) for k, v in zip(pn, x0)]
        scale = np.maximum(np.abs(np.array(hi) - np.array(lo)), 1e-6)

        def f(z):
            return resid(predict(_params_of(b, pn, z), fit_m), fit_m)

        sol = least_squares(f, np.clip(x0, lo, hi), bounds=(lo, hi), x_scale=scale, diff_step=1e-4,
                            max_nfev=nfev)
        par = dict(zip(pn, map(float, sol.x)))
        if with_jacobian:
            return par, (pn, sol.x, sol.jac, np.array(lo, float), np.array(hi, float))
        return par

    n_all = int(all_m.sum())
    jacobians = {}                           # causes -> (parameter names, Jacobian at the whole-record fit)

    def nominal(b, k):
        return b.body.m if k == "mass" else b.flex.K if k == "K" else getattr(b, k)

    def predicted_drop(first, params, r, c):
        """Score test of adding ``c`` to the fitted ``first``: the drop of the whole-record mean
        square that one Gauss-Newton step from the fit (``c`` at its baseline value, residual
        ``r``) predicts, with ``first``'s Jacobian from its fit and ``c``'s columns by a secant to
        its start value (or a 1 % step where the start is the baseline value). For a model linear
        in the parameters it is the drop the full fit gives."""
        _, J1 = jacobians[(first,)]
        names_c, x0c, lo_c, hi_c = spec(c, base)
        cols = []
        for k, x0_, lo_, hi_ in zip(names_c, x0c, lo_c, hi_c):
            v0 = nominal(base, k)
            v1 = x0_ if abs(x0_ - v0) > 1e-12 else (v0 + 0.01 * (abs(v0) if v0 else hi_ - lo_))
            q = {**params, k: v1}
            cols.append((resid(predict(_params_of(base, list(q), list(q.values()))), all_m) - r) / (v1 - v0))
        J = np.column_stack([J1] + cols)
        return float(np.sum((J @ np.linalg.lstsq(J, r, rcond=None)[0]) ** 2)) / r.size
    # rows of the whole-record residual (outputs stacked, each over all_m) that a fold fits on
    fold_sel = [np.concatenate([np.flatnonzero(fit_m[all_m]) + j * n_all for j in range(len(names))])
                 for fit_m, _ in folds]

    def cross_validated(cs, start=None, calibrated=()):
        """(parameters fitted on every window, their prediction, per-fold parameters, pooled
        out-of-fold prediction). Each fold is refitted from the whole-record fit by
        :data:`FOLD_STEPS` Gauss-Newton steps with the whole-record fit's Jacobian restricted to
        the fold's rows (a chord method: the residuals are the fold's own, exact; only the
        Jacobian is shared); the first step needs no replay (the whole-record replay with the
        fold's IMU biases)."""
        par, (pn, z, J, lo, hi) = fit(cs, start, with_jacobian=True, calibrated=calibrated)
        jacobians[tuple(cs)] = (pn, J)
        raw = raw_replay(_params_of(base, pn, z))
        per = []
        for (fit_m, _), rows in zip(folds, fold_sel):
            Jf, zf = J[rows], z.copy()
            r = resid(finish(raw, fit_m), fit_m)
            for step in range(FOLD_STEPS):
                dz = np.linalg.lstsq(Jf, -r, rcond=None)[0]
                zf = np.clip(zf + dz, lo, hi)
                if step + 1 < FOLD_STEPS:
                    r = resid(predict(_params_of(base, pn, zf), fit_m), fit_m)
            per.append(dict(zip(pn, map(float, zf))))
        return par, finish(raw), per, pooled([_params_of(base, list(q), list(q.values())) for q in per])

    # calibration: a sensitivity or a thrust-to-weight (mass) offset within the calibration
    # tolerance is a note and goes into the baseline, not a cause
    tol = record.sensitivity_tolerance if record.sensitivity_tolerance is not None else SENSITIVITY_TOLERANCE
    tol_src = ("rig file ([readout] sensitivity_tolerance)" if record.sensitivity_tolerance is not None
               else TOLERANCE_SOURCE)
    calibration = {}
    base0 = base
    p_full0 = predict(base)
    for c in CALIBRATION_CAUSES:
        if c in no or (causes is not None and c not in causes):
            continue
        par = fit([c])
        ratio = par["sensor_gain"] if c == "sensor_gain" else par["mass"] / base.body.m
        pr = predict(_params_of(base, list(par), list(par.values())))
        gain_in = mse(p_full0, all_m) - mse(pr, all_m)
        applied = within_calibration(ratio, tol) and gain_in > thr0
        calibration[c] = {"fitted": par, "ratio": float(ratio), "tolerance": float(tol), "tolerance_source": tol_src,
                          "within_tolerance": within_calibration(ratio, tol), "applied": bool(applied),
                          "note": (f"{c} {ratio:.4f} of the preset, within the calibration tolerance "
                                   f"+-{tol:.2%}: a calibration note, not a cause; the baseline and every "
                                   f"candidate use it" if applied else
                                   f"{c} {ratio:.4f} of the preset" + (
                                       ", within the calibration tolerance but no significant change: left out"
                                       if within_calibration(ratio, tol) else
                                       f", outside the calibration tolerance +-{tol:.2%}: a candidate cause"))}
        if applied:
            base = _params_of(base, list(par), list(par.values()))
            p_full0 = predict(base)
    p0 = p_full0
    p0_cv = pooled([base] * k_folds)
    mse0_h = mse(p0_cv, all_m)
    excitation = {}
    if "arm_stiffness" not in no and (causes is None or "arm_stiffness" in causes):
        K0 = base.flex.K
        vs = [k for k in ("v1", "v2") if k in names]
        for f in (0.5, 2.0):
            pk = predict(base.with_(K=f * K0))
            d = {k: (pk[k] - p0[k])[all_m] / noise[k] for k in names}
            excitation[f"K x {f:g}"] = {
                "heldout_mse_change": float(np.mean(np.concatenate(list(d.values())) ** 2)),
                **{f"{k}_rms_change_noise": float(np.sqrt(np.mean(d[k] ** 2))) for k in vs}}
        best = max(e["heldout_mse_change"] for e in excitation.values())
        if best < thr0:
            ch = "; ".join(f"{w}: " + ", ".join(f"{k} {e[f'{k}_rms_change_noise']:.3g}" for k in vs)
                           for w, e in excitation.items())
            no["arm_stiffness"] = (
                f"not identifiable from this record: the gauges read the hinge moment, whose "
                f"quasi-static part does not depend on K, and this flight excites the hinge modes "
                f"too little: halving or doubling K moves the held-out score by at most {best:.2g} "
                f"(significance threshold {thr0:.2g}; rms change in noise levels, {ch})")
    applied = {c for c, v in calibration.items() if v["applied"]}
    todo = [c for c in (causes or CANDIDATES) if c in CANDIDATES and c not in no and c not in applied]

    fits = {}
    for i, c in enumerate(todo):
        if progress:
            progress(c, i / max(len(todo), 1))
        fits[c] = cross_validated([c])
    mses = {c: mse(f[3], all_m) for c, f in fits.items()}
    # a fit whose parameters are all within the calibration tolerance is a calibration note
    calib_level = {c: _calibration_level(c, f[0], base, tol) for c, f in fits.items()}
    for c, why_c in calib_level.items():
        if why_c:
            calibration.setdefault(c, {"fitted": fits[c][0], "tolerance": float(tol), "tolerance_source": tol_src,
                                       "within_tolerance": True, "applied": False,
                                       "note": why_c + ": a calibration note, not a cause"})
    eligible = {c: m for c, m in mses.items() if not calib_level[c]}
    n_params = {c: len(CANDIDATES[c][0]) for c in fits}
    cause, conf, sigset, thr = select(mse0_h, eligible, n_params, 1.0, n_h)
    params, ext, ext_cv, fold_params = {}, p0, p0_cv, [{} for _ in folds]
    contributions = {}
    if cause != "none":
        params, ext, fold_params, ext_cv = fits[cause]
        # a second cause, given the first: screened on the whole record, cross-validated if it passes
        best2 = None
        in1 = mse(ext, all_m)
        r1 = resid(ext, all_m)
        for c in todo:
            if c == cause or calib_level.get(c):
                continue
            # the score test first: a second cause whose one-step predicted drop is below half the
            # significance threshold is not fitted (a full fit could only drop less than that
            # when the model is near linear in its parameters, as every candidate is near the fit)
            if predicted_drop(cause, params, r1, c) <= SCREEN_MARGIN * thr:
                continue
            par2 = fit([cause, c], start=params)
            pr2 = predict(_params_of(base, list(par2), list(par2.values())))
            if in1 - mse(pr2, all_m) <= thr:
                continue
            cv2 = cross_validated([cause, c], start=par2)
            m2 = mse(cv2[3], all_m)
            if _calibration_level(c, {k: v for k, v in cv2[0].items() if k in CANDIDATES[c][0]}, base, tol):
                continue
            if mses[cause] - m2 > thr and (best2 is None or m2 < best2[1]):
                best2 = (c, m2, cv2)
        if best2 is not None:
            c2, m12, cv2 = best2
            g_first = 1 - math.sqrt(m12) / math.sqrt(mses[c2]) if mses[c2] > 0 else 0.0
            g_second = 1 - math.sqrt(m12) / math.sqrt(mses[cause]) if mses[cause] > 0 else 0.0
            first, second = (cause, c2) if g_first >= g_second else (c2, cause)
            contributions = {cause: float(g_first), c2: float(g_second)}
            cause = f"{first}+{second}"
            params, ext, fold_params, ext_cv = cv2
        excess = mse0_h - 1.0
        if excess > 0 and (mse0_h - mse(ext_cv, all_m)) < 0.5 * excess and mse0_h > 1.0 + thr:
            cause = "unexplained"
    elif mse0_h > 1.0 + thr:
        best = min(mses.values()) if mses else mse0_h
        if mse0_h - best < 0.5 * (mse0_h - 1.0):
            cause, conf = "unexplained", 0.5
    if cause == "unexplained":
        params, ext, ext_cv, fold_params = {}, p0, p0_cv, [{} for _ in folds]
    # a calibration is a nuisance of every model: with a cause named, the applied calibrations
    # are refitted jointly with its parameters (within their tolerance), so that a calibration
    # fitted without the cause does not keep part of the cause's signature (a frame drag's
    # voltage signature went into a sensor gain of 1.009 and the drag came out 16 % low)
    model_params = dict(params)
    joint = [c for c in CALIBRATION_CAUSES if calibration.get(c, {}).get("applied")]
    if cause not in ("none", "unexplained") and joint:
        start = {**params, **{k: v for c in joint for k, v in calibration[c]["fitted"].items()}}
        model_params, ext, fold_params, ext_cv = cross_validated(cause.split("+") + joint, start=start,
                                                                 calibrated=joint)
        cal_names = {k for c in joint for k in CANDIDATES[c][0]}
        params = {k: v for k, v in model_params.items() if k not in cal_names}
        for c in joint:
            (k,) = CANDIDATES[c][0]
            v = model_params[k]
            r = v if c == "sensor_gain" else v / base0.body.m
            calibration[c]["with_cause"] = {k: float(v), "ratio": float(r)}
            calibration[c]["note"] += (f"; refitted jointly with the cause's parameters (within the "
                                       f"tolerance): {c} {r:.4f} of the preset")
    evidence = {}
    if cause not in ("none", "unexplained"):
        for k in names:
            m0k = float(np.mean(((y[k] - p0_cv[k])[all_m] / noise[k]) ** 2))
            m1k = float(np.mean(((y[k] - ext_cv[k])[all_m] / noise[k]) ** 2))
            evidence[k] = {"heldout_mse_baseline": m0k, "heldout_mse_extended": m1k,
                           "carries_evidence": bool(m0k - m1k > 1.0 * max(0.1, 6 * math.sqrt(2 / all_m.sum())))}
    fold_rows = []
    for b, ((_, held), par) in enumerate(zip(folds, fold_params)):
        m0b, m1b = mse(p0_cv, held), mse(ext_cv, held)
        tb = record.t[held]
        fold_rows.append({"block": b, "t": [float(tb[0]), float(tb[-1])], "windows": int((fold_of == b).sum()),
                          "heldout_mse_baseline": m0b, "heldout_mse_extended": m1b,
                          "gain": float(1.0 - math.sqrt(m1b / m0b)) if m0b > 0 else 0.0,
                          "parameters": {k: float(v) for k, v in par.items()}})
    ranking = [{"cause": "none", "score": 0.0, "heldout_mse": mse0_h}]
    for c, m in sorted(mses.items(), key=lambda kv: kv[1]):
        row = {"cause": c, "score": 1.0 - math.sqrt(m / mse0_h) if mse0_h > 0 else 0.0,
               "heldout_mse": m, "significant": c in sigset, "parameters": fits[c][0]}
        if calib_level[c]:
            row["calibration_level"] = True
        ranking.append(row)
    if progress:
        progress("done", 1.0)
    p_ext = _params_of(base, list(model_params), list(model_params.values())) if model_params else base
    _, b0, x00 = predict(base, nuisances=True)
    _, b1, x01 = predict(p_ext, nuisances=True)
    return FlightDiagnosis(record=record, cause=cause, confidence=conf, parameters=params,
                           baseline=p0, extended=ext, heldout_mask=all_m, noise=noise,
                           window=window, window_why=why, state_estimation=win.how,
                           ranking=ranking, evidence=evidence, contributions=contributions,
                           not_identifiable=no, hinge_excitation=excitation,
                           replays={"baseline": (base, b0, x00), "extended": (p_ext, b1, x01)},
                           starts=win.starts, baseline_cv=p0_cv, extended_cv=ext_cv, folds=fold_rows,
                           calibration=calibration)


def _calibration_level(cause: str, par: dict, base, tol: float) -> str:
    """Why the fitted ``par`` of ``cause`` is within the calibration tolerance ``tol`` (empty: it is
    not): a sensor gain, the thrust factor both rotors share and their half difference, a mass."""
    if cause == "sensor_gain" and within_calibration(par["sensor_gain"], tol):
        return f"sensor_gain {par['sensor_gain']:.4f} within the calibration tolerance +-{tol:.2%}"
    if cause == "thrust_coefficient":
        common, half = 0.5 * (par["k1"] + par["k2"]), 0.5 * abs(par["k1"] - par["k2"])
        if within_calibration(common, tol) and half <= tol:
            return (f"thrust_coefficient k1 {par['k1']:.4f}, k2 {par['k2']:.4f}: shared part {common:.4f} and "
                    f"half difference {half:.4f} within the calibration tolerance +-{tol:.2%}")
    if cause == "mass" and within_calibration(par["mass"] / base.body.m, tol):
        return (f"mass {par['mass']:.4g} kg, {par['mass'] / base.body.m:.4f} of the preset, within the "
                f"calibration tolerance +-{tol:.2%} (it mirrors a thrust or sensitivity calibration)")
    return ""


def write_outputs(d: FlightDiagnosis, tmp: Path, plots: bool = True, fmus: bool = True,
                  fmu_dir: Path | None = None) -> dict:
    """diagnosis.json, baseline.csv, extended.csv (every output column), the replay system
    files, report.md and plots. With ``fmus`` the CSVs come from the system files run on the
    fmpy master (:mod:`flexfmu.diagnosis.flights.replay`), and ``fmu_vs_vectorised_max`` says
    how far they are from the vectorised replay the scores come from (in noise levels)."""
    rec = d.record
    result = d.as_json()
    names = list(rec.outputs)
    if fmus and d.replays:
        from flexfmu.diagnosis.flights import replay as flight_replay
        dev = 0.0
        for kind in ("baseline", "extended"):
            params, bias, x0 = d.replays[kind]
            path = flight_replay.write_system(
                tmp / f"{kind}.toml", rec, params, d.starts, x0, bias,
                f"{kind.capitalize()} flight model of {rec.name}" + (f": cause {d.cause}" if kind == "extended" else ""))
            fmu = flight_replay.run(path, rec, fmu_dir)
            vec = d.baseline if kind == "baseline" else d.extended
            dev = max(dev, max(float(np.max(np.abs(fmu[k] - vec[k]))) / d.noise[k] for k in names))
            if kind == "baseline":
                d.baseline = fmu
            else:
                d.extended = fmu
        result["fmu_vs_vectorised_max"] = dev
        result["fmu_vs_vectorised_unit"] = "noise levels (largest over the outputs and samples)"
    for fn, pred in (("baseline.csv", d.baseline), ("extended.csv", d.extended)):
        np.savetxt(tmp / fn, np.column_stack([rec.t] + [pred[k] for k in names]), delimiter=",",
                   header=",".join(["time"] + names), comments="", fmt="%.12g")
    from flexfmu.diagnosis import report
    pngs = report.plot_flight(d, result, tmp) if plots else []
    report.write_flight_report(tmp / "report.md", d, result, pngs)
    (tmp / "diagnosis.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def run_flight_diagnosis(record, out, plots: bool = True, progress=None) -> dict:
    """Diagnose and write every output into ``out`` (whole or not at all); returns diagnosis.json."""
    from flexfmu.outdir import check_target, output_dir

    check_target(Path(out))
    d = diagnose_flight(record, progress=progress)
    with output_dir(out, "diagnose") as tmp:
        result = write_outputs(d, tmp, plots)
    return result
