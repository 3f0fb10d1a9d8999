"""The bench rule: what the simulation gets wrong about a bench record (thesis 5.2).

:func:`diagnose_bench` takes a bench :class:`flexfmu.sensing.measurement.Measurement` and

1. replays its input through the baseline model (vectorised form of the
   replay system, :mod:`flexfmu.diagnosis.bench.candidates`);
2. fits every candidate extension on the **fitting part** (the first
   70 % of the record in time), then refits every physical one on each block of a
   **blocked 5-fold in time** (each block held out once, warm-started from that fit) and
   scores it on its **pooled out-of-fold error** over all samples;
3. picks the cause with parsimony (below) on those pooled errors, and returns the result in the
   ``diagnosis.json`` form of ``shared/spec/measured-data.md`` (the held-out last 30 % is the
   reported ``gain`` and each ranking row's ``tail_score``).

:func:`flexfmu.diagnosis.api.run_diagnosis` adds the co-simulation: it writes the baseline
and the extended system files (:func:`write_systems`), runs both through the fmpy master
(the FMUs), and writes ``baseline.csv``, ``extended.csv``, ``diagnosis.json``, the plots and
``report.md``.

Selection (bench)
-----------------
``sigma`` is the noise rms, estimated from the baseline residual with a
robust second-difference estimator (MAD of r_{k+1} - 2 r_k + r_{k-1},
divided by sqrt(6)), which ignores the slow structure a model error leaves,
plus the variance the replay makes from the recorded input's own noise (the
arm's mode rings with it: :func:`input_noise_response`);
at least 1e-5 of the output span (a noiseless record still carries the
replay's discretisation error, about 1e-7 of the span at a 1 ms step) and
at least the rig's ``[readout] noise_rms`` where given. The replay's
acquisition (ADC range and bits, sample rate) is the record's
(:func:`flexfmu.diagnosis.bench.replay.bench_readout`), so a record at any
excitation and gain gets the same cause and held-out gain.
On the pooled out-of-fold error (every sample held out once, N_h = all samples), with mean
squared errors MSE_0 (baseline) and MSE_c (candidate c):

* **noise explains it**: an improvement MSE_0 - MSE_c smaller than
  ``sigma^2 * max(0.1, 6 sqrt(2/N_h))`` (six standard deviations of the
  mean square of N_h white-noise samples, at least 10 % of the noise power
  for an imperfect noise estimate) does not count. No candidate beyond
  that: cause ``none``.
* **near-equal**: a candidate whose held-out MSE exceeds the best one's
  by less than the significance threshold above, or by less than 10 % of
  what the best one leaves unexplained beyond noise (0.1 (MSE_best -
  sigma^2)), explains the data about as well; among those the one with the
  fewest parameters wins (ties: the lower MSE).

``confidence`` = E_c * (0.5 + 0.5 S): E_c the fraction of the baseline's
excess error (MSE_0 - sigma^2) the chosen cause removes on held-out data,
S its separation from the best other cause (not one containing it):
1 - (MSE_c - sigma^2) / (MSE_other - sigma^2). For ``none``: 1 minus half the
largest improvement as a fraction of the significance threshold.
``score`` in the ranking is the pooled out-of-fold gain 1 - rmse_c / rmse_0.

Then (docs/diagnosis.md): :func:`signatures` tells hysteresis from creep (holds
relax or not, the loop's area against the rate, the harmonics of a one-tone loop); a second
effect is searched greedily (:func:`flexfmu.diagnosis.bench.candidates.fit_pair`, the best second
given the first, counted only if significant on held-out data given it; cause ``a+b`` with
``contributions``); and a baseline that misses by more than noise with nothing removing half
of the excess is ``unexplained`` (:func:`describe_residual`).

The split, the threshold and the parsimony rule are :mod:`flexfmu.diagnosis.selection`'s,
shared with the rotor and flight records.

Calibration (``docs/diagnosis.md``, Selection rule): the record's sensitivity is a calibration note
inside ``SENSITIVITY_TOLERANCE`` (the baseline uses it, the candidates without a scale carry it
bounded to the tolerance); a fit that is not physical (:func:`unphysical`: a bound, a clockwise
or sub-noise loop, a resonance the record cannot show, a delay under a tenth of a sample) is not
significant; a larger candidate beats one it contains only by the nested F test
(:func:`parsimony`); every physical single and every physical pair tried is scored on the
blocked 5-fold in time (each block's fit warm-started from the fit on the first 70 % by
:func:`refit`), a candidate worse than the baseline on more than half of the blocks is not
significant (``not_significant``), and a pair's second must pass
:func:`flexfmu.diagnosis.selection.kfold_test` against its first; ``ranking_basis`` says so,
the ranking rows carry ``scored_on``, ``tail_score``, ``block_gains`` and ``blocks_failed``,
``kfold`` reports the chosen cause's blocks, ``folds`` the tail and the head.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from flexfmu.diagnosis.bench import candidates, replay
from flexfmu.diagnosis.bench.candidates import BENCH_CAUSES, NESTED, BenchChain, Config
from flexfmu.diagnosis.result import Diagnosis
from flexfmu.diagnosis.selection import (
    FIT_FRACTION,
    SENSITIVITY_TOLERANCE,
    TOLERANCE_SOURCE,
    calibration_note,
    confidence,
    excess_gain,
    kfold_test,
    nested_f_test,
    ranking,
    select,
    significance_threshold,
    time_blocks,
    within_calibration,
)
from flexfmu.diagnosis.statistics import noise_rms
from flexfmu.errors import FlexError
from flexfmu.sensing.measurement import Measurement

SIGMA_FLOOR = 1e-5        # bench: smallest noise rms, as a fraction of the output span
PAIR_SECONDS = 4          # bench: second candidates tried with each first (best single first)
PAIR_FIRSTS = 2           # bench: firsts tried: the chosen single cause and the runner-up
PAIR_SHARE = 0.2          # a second counts if it removes this share of what the first leaves (and > threshold)
#: the pairs' joint fits and the single fits of hysteresis and creep (operators that run sample by
#: sample, ``candidates.STRIDED``) use the record's samples decimated to about this rate [Hz]
#: (every k-th, k = rate // FIT_RATE; the arm still on the full grid) and are scored on all of
#: them: ten times the arm's 21.3 Hz mode, four times the Keithley's 50 Hz; creep, hysteresis,
#: drift, gain and an interpolated delay of a few ms need no more. A record at up to 400 Hz: all
FIT_RATE = 200.0
PAIR_MIN_GAIN = 0.2       # ... and its held-out gain given the first, on the error beyond noise, is at least this
SIGNATURE_MARGIN = 1.5    # the holds do not overrule a candidate whose excess error is 1.5x smaller
UNEXPLAINED_EXCESS = 1.0  # "misses by more than noise": an excess of the noise power (rms 1.41x the noise)
UNEXPLAINED_SHARE = 0.5   # nothing removing this share of the baseline's excess error: unexplained


def residual_peaks(t, r, n: int = 4) -> list:
    """Frequencies [Hz] of the ``n`` largest local maxima of the residual's Welch spectrum above 0.5 Hz."""
    from scipy.signal import find_peaks, welch
    t = np.asarray(t, float)
    if t.size < 64:
        return []
    fs = 1.0 / float(np.median(np.diff(t)))
    f, P = welch(np.asarray(r, float) - np.mean(r), fs=fs, nperseg=min(t.size, int(8 * fs)))
    keep = f > 0.5
    f, P = f[keep], P[keep]
    if f.size < 3:
        return []
    idx, _ = find_peaks(P)
    idx = idx[np.argsort(P[idx])[::-1][:n]]
    return [float(x) for x in f[idx]]


def input_noise_response(m: Measurement, grid, chain: BenchChain, acq) -> dict:
    """The share of the noise floor that the replay makes from the recorded input's noise.

    The baseline replays the recorded force, its noise included; the clamped arm's lightly
    damped 21.3 Hz mode rings with that noise, and no cause removes it. Its power is mostly
    near the mode, where the second-difference estimator of :func:`noise_rms` sees little of
    it (a factor (2 pi f dt)^2), so it is added here: the input's white-noise rms ``rms_input``
    (the same estimator on the force's fourth differences, which a smooth force's own curvature
    does not reach: ``noise_rms(order=4)``), a white sequence of that rms (seed 0) replayed through
    the baseline, and the variance of the response less the part the estimator already sees
    from the residual. A record with a noiseless input (a stair of exact levels) adds 0.
    """
    su = noise_rms(m.u, order=4)
    out = {"rms_input": su, "variance": 0.0, "rms_response": 0.0}
    if not su > 0 or m.u.size < 5:
        return out
    n = np.random.default_rng(0).standard_normal(m.u.size) * su
    noisy = BenchChain(grid.t, grid.from_record(m.u + n), m.design, m.excitation, m.gain, every=grid.every,
                       bridge_fields=m.readout, **acq.chain_fields())
    resp = (grid.to_record(noisy.voltage(Config(), quantise=False))
            - grid.to_record(chain.voltage(Config(), quantise=False)))
    out["rms_response"] = float(np.std(resp))
    out["variance"] = max(float(np.var(resp)) - noise_rms(resp) ** 2, 0.0)
    return out


def diagnose_bench(m: Measurement, causes=BENCH_CAUSES, progress=None) -> Diagnosis:
    grid = replay.bench_grid(m)
    replay.sensor_parameters(m.design)       # a supported sensor, or a clear error
    acq = replay.bench_readout(m, grid)      # the record's acquisition, never narrower than the record
    chain = BenchChain(grid.t, grid.from_record(m.u), m.design, m.excitation, m.gain, every=grid.every,
                       bridge_fields=m.readout, **acq.chain_fields())
    n = m.t.size
    split_t = m.t[0] + FIT_FRACTION * (m.t[-1] - m.t[0])
    held = m.t > split_t
    train = ~held
    if held.sum() < 10 or train.sum() < 10:
        raise FlexError(f"{m.csv_path}: too short to diagnose ({n} samples; needs 10 in each part)")
    # calibration tolerance: the record's sensitivity is fitted first (linear least squares with an
    # offset and a drift beside it, the commonest confounders of a scale); the baseline uses it,
    # clipped to the tolerance, and every candidate without a scale of its own carries it as a
    # nuisance parameter inside the tolerance (candidates.CALIBRATED): a sensitivity within the
    # tolerance is a calibration note, never a cause
    tol = (m.sensitivity_tolerance if m.sensitivity_tolerance is not None else SENSITIVITY_TOLERANCE)
    tol_src = ("rig file ([readout] sensitivity_tolerance)" if m.sensitivity_tolerance is not None
               else TOLERANCE_SOURCE)
    b0 = grid.to_record(chain.voltage(Config(), quantise=False))
    X = np.column_stack([b0, np.ones_like(b0), m.t - m.t[0]])[train]
    g_cal = float(np.linalg.lstsq(X, m.y[train], rcond=None)[0][0]) if float(b0[train] @ b0[train]) > 0 else 1.0
    g_base = float(np.clip(g_cal, 1.0 - tol, 1.0 + tol))
    applied = within_calibration(g_cal, tol)
    base_cfg = Config(sensor={"GF": m.design.GF * g_base}) if g_base != 1.0 else Config()
    calibration = calibration_note(g_cal, tol, tol_src, applied)
    calibration["baseline_sensitivity"] = g_base
    base = chain.voltage(base_cfg)
    base_rec = grid.to_record(base)
    # the noise, floored at 1e-5 of the output span: a noiseless record still leaves the
    # replay's discretisation (~1e-7 of the span at 1 ms, first-order hold), which no cause explains
    # plus what the replay makes of the recorded input's own noise (input_noise_response)
    noise_in = input_noise_response(m, grid, chain, acq)
    sigma = max(math.sqrt(noise_rms(m.y - base_rec) ** 2 + noise_in["variance"]),
                SIGMA_FLOOR * float(np.ptp(m.y)), acq.noise_rms or 0.0)
    hints = {"frequencies": residual_peaks(m.t, m.y - base_rec), "sensitivity_tolerance": tol}
    # the sample-by-sample candidates and the pairs fit on the record decimated to about FIT_RATE
    rate = 1.0 / float(np.median(np.diff(m.t)))
    fit_stride = max(1, int(rate / FIT_RATE + 1e-6)) if grid.on_record else 1
    fits = {}
    for i, c in enumerate(causes):
        fits[c] = candidates.fit(chain, m.y, train, c, to_record=grid.to_record, hints=hints, stride=fit_stride)
        if progress:
            progress(f"fitting {c}", (i + 1) / len(causes))
    y_h = m.y[held]
    preds = {c: grid.to_record(f.prediction) for c, f in fits.items()}
    # the held-out tail (the fits' own split): kept for the physicality checks, the report's gain
    # and the ranking's tail_score; the ranking itself is on the pooled blocked k-fold (below)
    mse0_tail = float(np.mean((y_h - base_rec[held]) ** 2))
    mses_tail = {c: float(np.mean((y_h - p[held]) ** 2)) for c, p in preds.items()}
    n_params = {c: f.n_params for c, f in fits.items()}
    # the noise level: the estimator, unless a model leaves less on held-out data
    sigma2 = sigma ** 2
    not_physical = {c: why for c, f in fits.items()
                    if (why := unphysical(chain, f, preds[c], grid, sigma, hints))}
    # the timing a delay candidate finds is its delay plus its lag (a first-order lag delays a slow
    # signal by its time constant: a pure delay may be fitted as a lag with no delay)
    timing = (fits["delay"].parameters["delay"] + fits["delay"].parameters.get("lag", 0.0)
              if "delay" in fits else 0.0)
    if "delay" in fits and "delay" not in not_physical and timing < 0.1 / rate:
        not_physical["delay"] = (f"{timing * 1e3:.3g} ms of delay and lag, under a tenth of the sample "
                                 f"interval ({1e3 / rate:.3g} ms): within the record's timing resolution")
    # the replay rings with the recorded force's own noise (input_noise_response); a resonance that
    # removes no more than that ringing plus the threshold has found the replay's artefact, not the rig
    if "resonance" in mses_tail and "resonance" not in not_physical:
        thr0 = significance_threshold(sigma ** 2, int(held.sum()))
        ring = noise_in["rms_response"] ** 2
        f_d = fits["resonance"].parameters["f_d"]
        if f_d >= 0.5 * rate:
            not_physical["resonance"] = (f"mode at {f_d:.4g} Hz, above the record's Nyquist frequency "
                                         f"{0.5 * rate:.4g} Hz: the record cannot show it")
        elif mse0_tail - mses_tail["resonance"] <= thr0 + ring:
            not_physical["resonance"] = (f"removes {(mse0_tail - mses_tail['resonance']) / sigma ** 2:.2g} noise "
                                         f"powers, no more than the ringing the replayed force noise makes "
                                         f"({ring / sigma ** 2:.2g}) plus the threshold")
    # a resonance is a finding only if the record's own free ringing after its steps is that mode
    # (candidates.resonance_unseen: a stair's holds ring at the rig's mode whatever the fit says)
    if "resonance" in fits and "resonance" not in not_physical:
        why = candidates.resonance_unseen(fits["resonance"], m.t, m.u, m.y, sigma)
        if why:
            not_physical["resonance"] = why
    # blocked k-fold in time (selection.time_blocks): each block held out once, the candidate
    # refitted on the other blocks from its fit on the fitting part (refit); every physical single
    # candidate (and every pair tried) is ranked on its pooled out-of-fold error over all samples
    blocks = time_blocks(m.t)
    cv_cache = {}

    def cv_pred(key, theta):
        """The candidate ``key`` ("a" or "a+b") on the record, block i predicted by its refit without block i."""
        if key not in cv_cache:
            out = np.empty(n)
            for blk in blocks:
                out[blk] = refit(chain, m.y, ~blk, tuple(key.split("+")), theta, to_record=grid.to_record,
                                 hints=hints, stride=fit_stride)[blk]
            cv_cache[key] = out
        return cv_cache[key]

    def pooled(f):
        """The out-of-fold prediction of the fit ``f`` and its pooled mean square error."""
        p = cv_pred(candidates.fit_key(f), f.theta)
        return p, float(np.mean((m.y - p) ** 2))

    # the baseline is fitted on nothing but its calibration (on the fitting part): its own prediction
    mse0 = float(np.mean((m.y - base_rec) ** 2))
    n_h = n
    oof, mses = {}, {}
    for c, f in fits.items():
        if c not in not_physical:
            oof[c], mses[c] = pooled(f)
    # hysteresis with a saturating centre line: the play operators with a nonlinear output map (the
    # nonlinearity's n2, n3 after the plays), fitted jointly from the two single fits; it is the
    # `hysteresis` candidate if physical and better, by the nested F test on the pooled out-of-fold
    # error, than each of the two physical candidates it contains
    nested = dict(NESTED)
    pair_fits = fits
    hyst_form = "straight centre line (play operators)"
    sat_info = None
    if "hysteresis" in fits and "nonlinearity" in fits:
        pair_fits = dict(fits)
        sat = candidates.fit_pair(chain, m.y, train, candidates.pair_part(fits["nonlinearity"], "hysteresis"),
                                  fits["hysteresis"], to_record=grid.to_record, hints=hints, stride=fit_stride)
        sp = grid.to_record(sat.prediction)
        why = unphysical(chain, sat, sp, grid, sigma, hints)
        if why:
            mse_sat, tests = float(np.mean((y_h - sp[held]) ** 2)), {}
        else:
            sp_oof, mse_sat = pooled(sat)
            tests = {c: nested_f_test(mses[c], mse_sat, n_params[c], sat.n_params, m.y - sp_oof, held_out=True)
                     for c in ("hysteresis", "nonlinearity") if c not in not_physical}
        sat_info = {"mse": mse_sat, "scored_on": "held-out tail" if why else f"pooled {len(blocks)}-fold",
                    "not_physical": why, "f_tests": tests,
                    "parameters": {k: v if isinstance(v, str) else float(v) for k, v in sat.parameters.items()}}
        if not why and all(t["passes"] for t in tests.values()) and mse_sat < mses.get("hysteresis", math.inf):
            sat.cause, sat.parts = "hysteresis", ()
            pair_fits["hysteresis"] = fits["hysteresis"]       # the pairs start from the straight loop
            fits["hysteresis"], preds["hysteresis"], oof["hysteresis"] = sat, sp, sp_oof
            mses["hysteresis"], n_params["hysteresis"] = mse_sat, sat.n_params
            mses_tail["hysteresis"] = float(np.mean((y_h - sp[held]) ** 2))
            not_physical.pop("hysteresis", None)
            nested["hysteresis"] = ("gain", "nonlinearity")
            hyst_form = "saturating centre line (play operators, nonlinear output map)"
    # the blocks-failed rule: a candidate worse than the baseline on more than half of the blocks is
    # not significant, however much it gains on the others
    cand_kfold, not_significant = {}, {}
    for c in mses:
        kt = kfold_test(m.y, blocks, base_rec, oof[c], 0, n_params[c], sigma2, use_f_test=False)
        cand_kfold[c] = kt
        if 2 * kt["blocks_failed"] > kt["k"]:
            not_significant[c] = (f"worse than the baseline on {kt['blocks_failed']} of {kt['k']} blocks of the "
                                  f"pooled {kt['k']}-fold")
        elif mse0 - mses[c] <= kt["threshold"]:
            not_significant[c] = (f"lowers the baseline's pooled error by {(mse0 - mses[c]) / sigma2:.2g} noise powers, "
                                  f"under the threshold {kt['threshold'] / sigma2:.2g} of its out-of-fold residual's "
                                  f"{kt['effective_samples']:.0f} effective samples (of {kt['samples']})")
    residuals = {c: m.y - p for c, p in oof.items()}
    ok = {c: v for c, v in mses.items() if c not in not_physical and c not in not_significant}
    cause, conf, sig, thr = select(mse0, ok, n_params, sigma2, n_h, nested)
    cause, nested_tests = parsimony(cause, sig, mses, n_params, residuals, nested)
    extras = {"significance_threshold_mse": thr, "readout": acq.as_json(), "calibration": calibration,
              "input_noise": {k: float(v) for k, v in noise_in.items()}, "fit_stride": fit_stride,
              "not_physical": not_physical, "not_significant": not_significant, "nested_tests": nested_tests,
              "hysteresis_saturating": sat_info}
    # hysteresis or creep: what the holds and the rates say about hysteresis against creep
    from flexfmu.diagnosis.residuals import diagnostics
    diag0 = diagnostics(m.t, m.u, m.y, base_rec, noise_rms=sigma)
    sigs = signatures(m.t, m.u, m.y - base_rec, sigma, diag0)
    extras["signatures"] = sigs
    banned = set(sigs["banned"])
    # no relaxation seen in the holds (noise-limited for a slow creep) decides between candidates
    # that fit about as well, not against a clearly better one
    if sigs["prefer"] in mses and sigs.get("source") == "holds":
        ex = {c: max(v - sigma2, 1e-300) for c, v in mses.items()}
        overruled = [c for c in banned if c in ex and SIGNATURE_MARGIN * ex[c] < ex[sigs["prefer"]]]
        if overruled:
            banned -= set(overruled)
            sigs["overruled"] = overruled
            sigs["prefer"] = None
    pref = sigs["prefer"]
    if cause in banned:                      # the best of the others, by the same rule
        alt = {c: v for c, v in sig.items() if c not in banned}
        cause = select(mse0, alt, n_params, sigma2, n_h, nested)[0] if alt else "none"
        cause = parsimony(cause, alt, mses, n_params, residuals, nested)[0]
    if (cause in ("hysteresis", "creep") and pref in sig and pref not in (cause, *banned)
            and not (sigs.get("source") == "holds"
                     and SIGNATURE_MARGIN * max(mses[cause] - sigma2, 0.0) < mses[pref] - sigma2)):
        cause = pref                         # the signature's choice between the two
    if cause == "gain" and within_calibration(fits["gain"].parameters["gain"], tol):
        not_physical["gain"] = "within the calibration tolerance: a calibration note, not a cause"
    if cause in not_physical:
        cause = "none"
    # the chosen single's k-fold test (every candidate in the selection passed the blocks-failed rule
    # and the threshold of the pooled count; kept as `head_checks` for diagnosis.json's readers)
    extras["head_checks"] = ([{"cause": cause, "holds": bool(cand_kfold[cause]["passes"]), "kfold": cand_kfold[cause]}]
                             if cause != "none" else [])
    extras["ranking_basis"] = {
        "k": len(blocks), "samples": n,
        "text": (f"pooled out-of-fold error of the blocked {len(blocks)}-fold in time over all {n} samples "
                 f"(each block held out once, every physical candidate refitted on the other blocks from its "
                 f"fit on the first {FIT_FRACTION:.0%}); the held-out tail ({int(held.sum())} samples) "
                 f"is the report's gain and each row's tail_score")}
    if cause in not_physical:
        cause = "none"
    if cause != "none":
        conf = confidence(mse0, mses, cause, sigma2, nested)
    # two effects: a second effect, greedy: the best second given the first, if significant given it
    best_single = cause
    mse_final = mses[cause] if cause != "none" else mse0
    pair_rows = []
    # the holds' ban (no relaxation seen) is about the first cause; a second must earn its place
    banned2 = banned - ({"creep"} if sigs.get("source") == "holds" else set())
    # a creep that ends with the arm's free ringing is also what a rate-independent loop does on that
    # ringing (candidates.creep_within_ringing): a note, the cause stays, and no second is searched on
    # its residual (what is left there is the misattributed loop's shape, not a second effect:
    # a second only where the first is not in doubt)
    ambiguous = {}
    if cause == "creep" and "creep" in fits:
        why = candidates.creep_within_ringing(fits["creep"], m.t, m.u, m.y, sigma)
        if why:
            ambiguous["creep"] = why
    if ambiguous:
        extras["ambiguous"] = ambiguous
    if cause not in ("none", *not_physical) and mses[cause] - sigma2 > thr and not ambiguous:
        # the first: the chosen single, and the runner-up (a first fitted with a second effect in the
        # data can be beaten by a simpler one that happens to generalise: a beam of two)
        firsts = [cause] + [c for c in sorted(sig, key=sig.get) if c != cause and c not in banned
                            and candidates.can_pair(cause, c)][:PAIR_FIRSTS - 1]
        accepted = []
        for c1 in firsts:
            if accepted:                     # the runner-up only when the first found no second
                break
            rows = []
            # a second whose single fit ran into a bound of its search (fitted alone on data that
            # carry the first effect too) is still tried: the pair's joint fit is judged instead
            # (in the order of the pooled ranking; a candidate that was not refitted, not physical, by
            # its tail score scaled to the pooled baseline)
            order = {c: mses.get(c, mse0 * mses_tail[c] / mse0_tail if mse0_tail > 0 else math.inf) for c in fits}
            seconds = [c for c in sorted(order, key=order.get) if candidates.can_pair(c1, c) and c not in banned2
                       and (c not in not_physical or not_physical[c].startswith(BOUND_REASON))
                       and c not in nested.get(c1, ()) and c1 not in nested.get(c, ())]
            for c2 in seconds[:PAIR_SECONDS]:
                if any(set(r["fit"].parts) == {c1, c2} for r in pair_rows):
                    continue
                pf = candidates.fit_pair(chain, m.y, train, candidates.pair_part(pair_fits[c1], c2),
                                         candidates.pair_part(pair_fits[c2], c1), to_record=grid.to_record,
                                         hints=hints, stride=fit_stride)
                pp = grid.to_record(pf.prediction)
                why = unphysical(chain, pf, pp, grid, sigma, hints)
                if not why and "gain" in pf.parts:
                    g_all = pf.parameters.get("gain.gain", pf.parameters.get("gain", 1.0))
                    if within_calibration(g_all, tol):
                        why = (f"its gain {g_all:.4f} (with the record's calibration) is within the calibration "
                               f"tolerance +-{tol:.2%}: a calibration note, not a cause")
                if c2 not in mses:               # a second at a bound of its single search: refitted now
                    oof[c2], mses[c2] = pooled(fits[c2])
                if why:                          # never accepted: scored on the tail, not refitted
                    mse12, r12, scored_on = float(np.mean((y_h - pp[held]) ** 2)), y_h - pp[held], "held-out tail"
                    ref1 = float(np.mean((y_h - grid.to_record(pair_fits[c1].prediction)[held]) ** 2))
                    ref2 = mses_tail[c2]
                else:                            # the pair on the pooled k-fold, as the singles
                    pp_oof, mse12 = pooled(pf)
                    r12, scored_on = m.y - pp_oof, f"pooled {len(blocks)}-fold"
                    ref1 = pooled(pair_fits[c1])[1]
                    ref2 = mses[c2]
                f_test = nested_f_test(ref1, mse12, pair_fits[c1].n_params, pf.n_params, r12, held_out=True)
                # the first must still be needed given the second (not a part the second makes redundant)
                f_test2 = nested_f_test(ref2, mse12, n_params[c2], pf.n_params, r12, held_out=True)
                rows.append({"cause": pf.cause, "mse": mse12, "fit": pf, "pred": pp, "first": c1,
                             "not_physical": why, "f_test": f_test, "f_test_second": f_test2,
                             "scored_on": scored_on})
            pair_rows += rows
            ids = {id(r) for r in rows}
            rows += [r for r in pair_rows if c1 in r["fit"].parts and id(r) not in ids]   # fitted from the other first
            rows = [r for r in rows if not r["not_physical"] and r["f_test"]["passes"]
                    and r["f_test_second"]["passes"]]
            rows.sort(key=lambda r: r["mse"])
            if not rows:
                continue
            # near-equal pairs (as for single causes): the fewest parameters
            tol = max(thr, 0.1 * (rows[0]["mse"] - sigma2))
            near = [r for r in rows if r["mse"] <= rows[0]["mse"] + tol]
            best = min(near, key=lambda r: (r["fit"].n_params, r["mse"]))
            # significant given its first, and better than the chosen single by as much
            ref = min(mses[c1], mses[cause])
            need = max(thr, PAIR_SHARE * (ref - sigma2))
            if ref - best["mse"] > need and excess_gain(best["mse"], ref, sigma2) >= PAIR_MIN_GAIN:
                accepted.append(best)
        pair_rows.sort(key=lambda r: r["mse"])
        extras["pair_search"] = {"firsts": firsts, "fit_stride": fit_stride, "tried": [
            {"cause": r["cause"], "score": round(1.0 - math.sqrt(r["mse"] / mse0), 6),
             "gain_given_first": round(1.0 - math.sqrt(r["mse"] / mses[r["first"]]), 6),
             "excess_gain_given_first": round(excess_gain(r["mse"], mses[r["first"]], sigma2), 6),
             "f_test_given_first": r["f_test"], "f_test_given_second": r["f_test_second"],
             "not_physical": r["not_physical"], "scored_on": r["scored_on"]}
            for r in pair_rows]}
        if accepted:
            # near-equal accepted pairs: the fewest parameters (as within one first)
            lo_mse = min(r["mse"] for r in accepted)
            tol = max(thr, 0.1 * (lo_mse - sigma2))
            best = min((r for r in accepted if r["mse"] <= lo_mse + tol), key=lambda r: (r["fit"].n_params, r["mse"]))
            # the second must hold on the other fold too: refitted on the last 70 % and scored on the
            # first 30 %, the pair against its first, pooled with the tail (two blocks in time)
            c1, c2 = best["fit"].parts
            kt = kfold_test(m.y, blocks, cv_pred(candidates.fit_key(pair_fits[c1]), pair_fits[c1].theta),
                            cv_pred(candidates.fit_key(best["fit"]), best["fit"].theta),
                            pair_fits[c1].n_params, best["fit"].n_params, sigma2, share=PAIR_SHARE,
                            min_excess_gain=PAIR_MIN_GAIN)
            back = {"first": c1, "second": c2, "pooled_mse_first": kt["pooled_mse_smaller"],
                    "pooled_mse_pair": kt["pooled_mse_larger"], "threshold": kt["threshold"],
                    "f_test": kt["f_test"], "kfold": kt, "passes": kt["passes"]}
            extras["pair_folds"] = back
            if not back["passes"]:
                accepted = []
        if accepted:
            mse12 = best["mse"]
            c1, c2 = best["fit"].parts
            contrib = {c1: 1.0 - math.sqrt(mse12 / mses[c2]), c2: 1.0 - math.sqrt(mse12 / mses[c1])}
            a, b = sorted(contrib, key=contrib.get, reverse=True)
            fits[f"{a}+{b}"] = best["fit"]
            preds[f"{a}+{b}"] = best["pred"]
            mses[f"{a}+{b}"] = mse12
            n_params[f"{a}+{b}"] = best["fit"].n_params
            sig[f"{a}+{b}"] = mse12
            cause = f"{a}+{b}"
            if {a, b} == {"hysteresis", "nonlinearity"} and "nonlinearity" not in nested.get("hysteresis", ()):
                # play operators with a nonlinear output map: one hysteresis whose centre line
                # saturates (a nonlinearity that bends the loop's ends is the loop's), not two causes
                cause = "hysteresis"
                fits[cause], preds[cause], mses[cause], n_params[cause] = (best["fit"], best["pred"], mse12,
                                                                             best["fit"].n_params)
                sig[cause] = mse12
                hyst_form = "saturating centre line (play operators, nonlinear output map)"
            mse_final = mse12
            extras["contributions"] = {k: float(v) for k, v in contrib.items()}
            conf = confidence(mse0, mses, cause, sigma2, nested)
    # unexplained: the baseline misses by more than noise, but nothing removes half of the excess
    excess = mse0 - sigma2
    best_any = min([mse_final] + [v for c, v in mses.items() if c not in not_physical])
    if excess > max(thr, UNEXPLAINED_EXCESS * sigma2) and (mse0 - best_any) < UNEXPLAINED_SHARE * excess:
        extras["partial_cause"] = cause
        extras["residual"] = describe_residual(m.t, m.u, m.y - base_rec, sigma, diag0)
        cause, conf = "unexplained", float(np.clip(1.0 - (mse0 - best_any) / (UNEXPLAINED_SHARE * excess),
                                                      0.0, 1.0))
    # the ranking: every single on its pooled out-of-fold error (a candidate not refitted, not
    # physical: its tail score, scaled to the pooled baseline), with its tail score and per-block gains
    singles = {c: mses.get(c, mse0 * mses_tail[c] / mse0_tail if mse0_tail > 0 else math.inf)
               for c in fits if "+" not in c}
    rows_ranked = ranking(mse0, singles, n_params, sig, cause)
    for r in pair_rows:
        rows_ranked.append({"cause": r["cause"], "score": round(1.0 - math.sqrt(r["mse"] / mse0), 6),
                        "rmse": math.sqrt(r["mse"]), "n_params": r["fit"].n_params,
                        "significant": r["cause"] == cause or "+".join(reversed(r["cause"].split("+"))) == cause,
                        "scored_on": r["scored_on"]})
    for r in rows_ranked:
        c = r["cause"]
        if c == "none":
            r["scored_on"] = f"pooled {len(blocks)}-fold"
            r["tail_score"] = 0.0
        elif "+" not in c:
            r["scored_on"] = f"pooled {len(blocks)}-fold" if c in oof else "held-out tail (not refitted)"
            r["tail_score"] = round(1.0 - math.sqrt(mses_tail[c] / mse0_tail), 6) if mse0_tail > 0 else 0.0
        if c in oof:
            kt = cand_kfold.get(c) or kfold_test(m.y, blocks, base_rec, oof[c], 0, n_params[c], sigma2,
                                                 use_f_test=False)
            r["block_gains"] = [round(b["gain"], 6) for b in kt["blocks"]]
            r["blocks_failed"] = kt["blocks_failed"]
        if c in not_significant:
            r["significant"], r["not_significant"] = False, not_significant[c]
    if "hysteresis" in cause.split("+"):
        extras["hysteresis_form"] = hyst_form
    if cause in ("none", "unexplained"):
        ext, params, cfg = base_rec, {}, base_cfg
    else:
        ext, params, cfg = preds[cause], fits[cause].parameters, fits[cause].config
    if cause not in ("none", "unexplained"):
        parts = candidates.fit_key(fits[cause])
        head = m.t < m.t[0] + (1.0 - FIT_FRACTION) * (m.t[-1] - m.t[0])
        pb = refit(chain, m.y, ~head, tuple(parts.split("+")), fits[cause].theta, to_record=grid.to_record,
                   hints=hints, stride=fit_stride)
        extras["folds"] = [fold_row(m.t, m.y, held, base_rec, preds[cause], ~held),
                           fold_row(m.t, m.y, head, base_rec, pb, ~head)]
        pcv = cv_pred(candidates.fit_key(fits[cause]), fits[cause].theta)
        kb = [fold_row(m.t, m.y, blk, base_rec, pcv, ~blk) for blk in blocks]
        for row, blk in zip(kb, blocks):
            row["fitted_on"] = "the other blocks"
        rb, re_ = (float(np.sqrt(np.mean((m.y - p_) ** 2))) for p_ in (base_rec, pcv))
        extras["kfold"] = {"k": len(blocks), "blocks": kb, "rmse_baseline": rb, "rmse_extended": re_,
                           "gain": 1.0 - re_ / rb if rb > 0 else 0.0,
                           "excess_gain": excess_gain(re_ ** 2, rb ** 2, sigma2),
                           "refit": (f"each block held out once; the cause refitted on the other blocks from its "
                                     f"fit on the first {FIT_FRACTION:.0%} (at most {KFOLD_NFEV} least-squares "
                                     f"evaluations per parameter, every {fit_stride}th sample)")}
    extras["best_single"] = best_single
    extras["evaluations"] = chain.evaluations
    for r in rows_ranked:
        if r["cause"] in not_physical:
            r["significant"], r["not_physical"] = False, not_physical[r["cause"]]
    return Diagnosis(m, cause, conf, params, base_rec, ext, held, rows_ranked, sigma, fits, cfg, base_cfg, grid,
                     extras=extras, readout=acq)


#: why a fit with a parameter on a bound of its search is not a finding (:func:`unphysical`)
BOUND_REASON = "parameter at a bound of its search"

#: a loop whose largest departure from its own branch-gain line is below this many noise rms is
#: narrower than the noise
LOOP_NOISE = 2.0


def fold_row(t, y, scored, base, ext, fitted) -> dict:
    """One cross-validation block of ``diagnosis.json``'s ``folds``: the span scored, the span
    fitted, the held-out rmse of baseline and extension there and the gain 1 - rmse_e / rmse_b."""
    rb = float(np.sqrt(np.mean((y[scored] - base[scored]) ** 2)))
    re = float(np.sqrt(np.mean((y[scored] - ext[scored]) ** 2)))
    ts, tf = t[scored], t[fitted]
    return {"span": [float(ts[0]), float(ts[-1])], "fitted_on": [float(tf[0]), float(tf[-1])],
            "rmse_baseline": rb, "rmse_extended": re, "gain": 1.0 - re / rb if rb > 0 else 0.0}


def unphysical(chain: BenchChain, fit_, pred_rec, grid, sigma: float, hints: dict | None = None) -> str | None:
    """Why the fit ``fit_`` (single or pair) is not a finding, or None if it is physical.

    * a nonlinear parameter on a bound of its search (:func:`candidates.at_bounds`);
    * hysteresis: play weights whose sum (``fraction``) is negative - the loop runs clockwise,
      the output leading the input, which no passive material does; or a loop narrower than
      the noise (its largest departure from the same model without plays below
      :data:`LOOP_NOISE` noise rms);
    * a gain (alone or in a pair) within the calibration tolerance is not reached here: the
      chain is recalibrated first (``calibration``).
    """
    walls = candidates.at_bounds(chain, fit_, hints)
    if walls:
        return f"{BOUND_REASON}: {', '.join(walls)}"
    if "hysteresis" not in (fit_.parts or (fit_.cause,)):
        return None
    s = fit_.config.sensor
    frac = float(s.get("hysteresis_fraction", 0.0))
    if frac < 0:
        return (f"play weights sum to fraction {frac:.3g} < 0: the loop runs clockwise (the output "
                f"leads the input), which no passive material does")
    lin = Config(fit_.config.sensor_variant if fit_.config.sensor_variant != "hysteresis" else "linear",
                 dict(fit_.config.arm), {k: v for k, v in s.items() if not k.startswith("hysteresis_")},
                 dict(fit_.config.readout))
    if lin.sensor_variant == "hysteresis_creep":
        lin.sensor_variant = "creep"
    width = float(np.max(np.abs(pred_rec - grid.to_record(chain.voltage(lin, quantise=False)))))
    if width < LOOP_NOISE * sigma:
        return (f"loop narrower than the noise: it departs from its own branch line by at most "
                f"{width / sigma:.2g} noise rms (needs {LOOP_NOISE:g})")
    return None


def parsimony(cause: str, sig: dict, mses: dict, n_params: dict, residuals: dict,
              nested: dict | None = None) -> tuple[str, list]:
    """A candidate that contains a significant smaller one (``NESTED``) wins only if it beats it
    by the nested-model F test on held-out data (:func:`flexfmu.diagnosis.selection.nested_f_test`);
    otherwise the smaller one is the cause. Returns (cause, the tests made)."""
    tests = []
    for small in (nested or NESTED).get(cause, ()):
        if small not in sig:
            continue
        t = nested_f_test(mses[small], mses[cause], n_params[small], n_params[cause], residuals[cause],
                          held_out=True)
        tests.append({"larger": cause, "smaller": small, **t})
        if not t["passes"]:
            return small, tests
    return cause, tests


def signatures(t, u, r, sigma, diag) -> dict:
    """Hysteresis or creep? What the holds and the rates of the input show in the residual ``r``.

    * **Holds** (a stair: at least 3 plateaus after steps): creep relaxes during a hold, hysteresis
      stays flat. ``relaxing`` is the share of plateaus whose residual tail changes by more than
      3 noise rms (an exponential fit, ``residuals`` creep section); ``hold_branch_noise`` the
      mean difference of the residual at the end of the holds between a level reached from below
      and the same level reached from above, in noise rms of that mean (hysteresis keeps it, a
      relaxed creep does not). Relaxing on at least half of the plateaus: creep is there; on
      fewer than a quarter: creep is not (banned).
    * **Rates** (cycles of at least two periods 1.5x apart, ``loop`` section): the loop area of
      the faster over the slower cycles. Between 0.7 and 1.4 the loop does not change with the
      rate: hysteresis is preferred to creep; outside, creep to hysteresis.
    """
    out = {"n_plateaus": 0, "relaxing": None, "hold_branch_noise": None, "area_short_over_long": None,
           "prefer": None, "banned": []}
    cr = diag.get("creep", {}) or {}
    plats = cr.get("plateaus") or []
    if len(plats) >= 3:
        out["n_plateaus"] = len(plats)
        rel = float(np.mean([bool(p.get("significant")) for p in plats]))
        out["relaxing"] = rel
        t = np.asarray(t, float)
        ends, levels, dirs = [], [], []
        for p in plats:
            sel = (t > p["t_end"] - 0.2 * (p["t_end"] - p["t_step"])) & (t <= p["t_end"])
            if sel.sum() >= 3:
                ends.append(float(np.mean(np.asarray(r)[sel])))
                levels.append(float(np.mean(np.asarray(u)[sel])))
                dirs.append(np.sign(p["step_u"]))
        diffs = []
        span_u = float(np.ptp(u)) or 1.0
        for i in range(len(ends)):
            for j in range(len(ends)):
                if dirs[i] > 0 > dirs[j] and abs(levels[i] - levels[j]) < 0.05 * span_u:
                    diffs.append(ends[i] - ends[j])
        if diffs and sigma > 0:
            n_per = max(1, int(np.median([((t > p["t_end"] - 0.2 * (p["t_end"] - p["t_step"]))
                                            & (t <= p["t_end"])).sum() for p in plats])))
            out["hold_branch_noise"] = float(np.mean(diffs) / (sigma * math.sqrt(2.0 / n_per)
                                                                 / math.sqrt(len(diffs))))
        out["source"] = "holds"
        if rel >= 0.5:
            out["prefer"] = "creep"
        elif rel < 0.25:
            out["banned"].append("creep")
            out["prefer"] = "hysteresis"
    lp = diag.get("loop", {}) or {}
    ratio = lp.get("cycle_area_short_over_long")
    if out["n_plateaus"] < 3 and ratio is None and (lp.get("n_cycles") or 0) >= 2:
        # one rate only (a sine): a lag (creep) of a single tone is that tone; a rate-independent
        # loop is not linear and puts power into the harmonics of the input
        h = harmonic_share(t, u, r, sigma)
        out["harmonic_share"] = h
        out["source"] = "harmonics"
        if h is not None and h > 0.01:
            out["prefer"] = "hysteresis"
            out["banned"] += ["creep", "delay"]       # a lag of one tone is that tone
        elif h is not None and h < 0.003:
            out["prefer"] = "creep"
    if out["n_plateaus"] < 3 and ratio is not None and lp.get("cycle_area_median"):
        out["area_short_over_long"] = float(ratio)
        out["source"] = "rates"
        rate_independent = 0.7 <= ratio <= 1.4
        out["prefer"] = "hysteresis" if rate_independent else "creep"
        out["banned"].append("creep" if rate_independent else "hysteresis")
    return out


def harmonic_share(t, u, r, sigma):
    """Share of the residual's power at 2 and 3 times the input's fundamental, of 1-3 times.

    The fundamental is the input's largest spectral line; the residual (a straight line in time
    removed) is regressed on sine and cosine at 1, 2, 3 times it. None if the input is no tone
    (its fundamental's line carries < 80 % of its variance) or the residual's tone parts are
    below 5 noise rms.
    """
    t, u, r = (np.asarray(a, float) for a in (t, u, r))
    if t.size < 64:
        return None
    fs = 1.0 / float(np.median(np.diff(t)))
    uu = u - u.mean()
    F = np.fft.rfft(uu * np.hanning(uu.size))
    k = int(np.argmax(np.abs(F[1:]))) + 1
    f0 = k * fs / uu.size
    X1 = np.column_stack([np.sin(2 * np.pi * f0 * t), np.cos(2 * np.pi * f0 * t), np.ones_like(t)])
    cu = np.linalg.lstsq(X1, u, rcond=None)[0]
    if np.var(u - X1 @ cu) > 0.2 * np.var(u):
        return None
    cols = [np.ones_like(t), t - t.mean()]
    for m in (1, 2, 3):
        cols += [np.sin(2 * np.pi * m * f0 * t), np.cos(2 * np.pi * m * f0 * t)]
    c = np.linalg.lstsq(np.column_stack(cols), r, rcond=None)[0]
    p = [c[2 + 2 * i] ** 2 + c[3 + 2 * i] ** 2 for i in range(3)]
    tot = sum(p)
    if tot <= 0 or math.sqrt(tot / 2) < 5 * sigma / math.sqrt(t.size):
        return None
    return float((p[1] + p[2]) / tot)


def describe_residual(t, u, r, sigma, diag) -> dict:
    """What an unexplained residual looks like: spectrum, input, rate, integral, drift, loop."""
    t, u, r = (np.asarray(a, float) for a in (t, u, r))
    du = np.gradient(u, t)
    iu = np.concatenate(([0.0], np.cumsum(0.5 * (u[1:] + u[:-1] - 2 * np.mean(u)) * np.diff(t))))

    def corr(a, b):
        a, b = a - a.mean(), b - b.mean()
        d = math.sqrt(float(a @ a) * float(b @ b))
        return float(a @ b / d) if d > 0 else 0.0

    slope = float(np.polyfit(t, r, 1)[0]) if t.size > 2 else 0.0
    lp = diag.get("loop", {}) or {}
    res = diag.get("resonance", {}) or {}
    return {"rms": float(np.sqrt(np.mean(r ** 2))), "rms_noise": float(np.sqrt(np.mean(r ** 2)) / sigma),
            "spectrum_peaks_hz": residual_peaks(t, r),
            "peak_prominence": res.get("prominence"),
            "corr_input": corr(r, u), "corr_rate": corr(r, du), "corr_abs_rate": corr(r, np.abs(du)),
            "corr_integral": corr(r, iu), "drift_per_s": slope, "drift_total": slope * float(t[-1] - t[0]),
            "loop_area_frac": lp.get("loop_area_frac")}


#: the bench rig's bandwidth: the clamped arm rings at 21.3 Hz and the readout samples at 50 Hz
#: (1 kHz for impulses). A long record (more than DECIMATE_SAMPLES samples) sampled faster than
#: 2 x DECIMATE_RATE is decimated (every k-th sample, as if the readout sampled slower) to about
#: DECIMATE_RATE before the fits and replays, which then cost what the bandwidth needs, not what
#: the logger's rate makes them cost; diagnosis.json and report.md say so ("decimation").
DECIMATE_RATE = 1000.0
DECIMATE_SAMPLES = 200_000


def decimate(m: Measurement) -> tuple[Measurement, dict | None]:
    """``m`` itself, or every k-th sample of a long, fast bench record, with what was done."""
    n = m.t.size
    rate = 1.0 / float(np.median(np.diff(m.t)))
    k = int(rate / DECIMATE_RATE + 1e-6)     # 9999.9999 Hz is 10 kHz
    if m.setup != "bench" or n <= DECIMATE_SAMPLES or k < 2:
        return m, None
    u = m.u[::k]
    if replay.piecewise_constant(m.u):      # held input: a jump lands on the nearest kept sample
        u = m.u[np.minimum(np.arange(0, n, k) + k // 2, n - 1)]   # (no bias: no sham delay)
    d = replace(m, t=m.t[::k].copy(), u=u.copy(), y=m.y[::k].copy())
    info = {"factor": k, "samples_in_record": int(n), "samples_used": int(d.t.size),
            "record_rate_hz": rate, "rate_used_hz": rate / k,
            "reason": (f"the record has {n} samples at {rate:.4g} Hz; the rig's bandwidth (21.3 Hz arm "
                       f"resonance, 50 Hz readout) needs {DECIMATE_RATE:g} Hz, so every {k}th sample "
                       f"is used")}
    return d, info


#: a bench record of more than LONG_RECORD_SAMPLES samples (after decimation; 2 min at 1 kHz) is
#: fitted on its first LONG_FIT_SAMPLES samples and scored on all (a 27-minute record at
#: 1 kHz has 1.6 M samples; the fits need enough data to be significant, not every sample):
#: 60 s at 1 kHz, the size whose diagnosis benchmarks/bench_diagnose.py times
LONG_RECORD_SAMPLES = 120_000
LONG_FIT_SAMPLES = 60_001


def score_on_all(d: Diagnosis, m: Measurement) -> dict:
    """The baseline and the chosen extension of ``d`` (fitted on a subset) replayed by the
    vectorised chain over the whole record ``m``: rms residual of each, and the gain, on all
    samples and on the samples after the subset (never fitted)."""
    grid = replay.bench_grid(m)
    acq = replay.bench_readout(m, grid)
    chain = BenchChain(grid.t, grid.from_record(m.u), m.design, m.excitation, m.gain, every=grid.every,
                       bridge_fields=m.readout, **acq.chain_fields())
    base = grid.to_record(chain.voltage(d.baseline_config or Config()))
    ext = grid.to_record(chain.voltage(d.config)) if d.cause not in ("none", "unexplained") else base
    out = {}
    for where, sel in (("all", np.ones(m.t.size, bool)), ("after_subset", m.t > d.measurement.t[-1])):
        rb = float(np.sqrt(np.mean((m.y[sel] - base[sel]) ** 2)))
        re = float(np.sqrt(np.mean((m.y[sel] - ext[sel]) ** 2)))
        out[where] = {"samples": int(sel.sum()), "baseline_rmse": rb, "extended_rmse": re,
                      "gain": 1.0 - re / rb if rb > 0 else 0.0}
    return out


def diagnose(m: Measurement, progress=None) -> Diagnosis:
    """A bench record: decimated to the rig's bandwidth if long and fast (:func:`decimate`),
    then :func:`diagnose_bench`; the diagnosis holds the measurement it used and says so. A
    record of more than :data:`LONG_RECORD_SAMPLES` samples is diagnosed on its first LONG_FIT_SAMPLES
    samples (the stated subset: its outputs and FMU replays) and scored on all
    (:func:`score_on_all`, ``subset`` in diagnosis.json)."""
    m, info = decimate(m)
    if info and progress:
        progress(f"decimated {info['samples_in_record']} -> {info['samples_used']} samples", 0.0)
    full = m
    if m.t.size > max(LONG_RECORD_SAMPLES, LONG_FIT_SAMPLES):
        m = replace(m, t=m.t[:LONG_FIT_SAMPLES].copy(), u=m.u[:LONG_FIT_SAMPLES].copy(),
                    y=m.y[:LONG_FIT_SAMPLES].copy())
        if progress:
            progress(f"long record: fitting on the first {LONG_FIT_SAMPLES} of {full.t.size} samples "
                     f"({m.duration:.4g} of {full.duration:.4g} s)", 0.0)
    d = diagnose_bench(m, progress=progress)
    if info:
        d.extras["decimation"] = info
    if full is not m:
        if progress:
            progress(f"scoring on all {full.t.size} samples", 1.0)
        d.extras["subset"] = {
            "samples_in_record": int(full.t.size), "samples_fitted": int(m.t.size),
            "span_s": [float(m.t[0]), float(m.t[-1])],
            "reason": (f"the record has {full.t.size} samples; the fits need enough data to be significant, "
                       f"not every sample: the first {LONG_FIT_SAMPLES} ({m.duration:.4g} s) are fitted and "
                       f"scored as a record of their own (its held-out part, outputs and FMU replays), and "
                       f"the result is replayed over the whole record"),
            "score_on_all": score_on_all(d, full)}
    return d


def write_systems(d: Diagnosis, tmp):
    """The baseline and extended system files of ``d`` in ``tmp`` -> (baseline, extended) paths."""
    m = d.measurement
    sb = replay.write_bench_system(tmp / "baseline.toml", m, d.grid, d.baseline_config,
                                   f"Baseline model of {m.name}", readout=d.readout)
    se = replay.write_bench_system(tmp / "extended.toml", m, d.grid, d.config,
                                   f"Extended model of {m.name}: cause {d.cause}", readout=d.readout)
    return sb, se


#: a fold's refit: bounded least squares from the full fit's parameters, at most this many
#: evaluations per parameter (the full fits' grids are not searched again)
KFOLD_NFEV = 3


def refit(chain: BenchChain, y_record, train, parts, theta, to_record=None, hints: dict | None = None,
          stride: int = 1) -> np.ndarray:
    """The candidate made of ``parts`` (one cause, or two as a pair's merged configuration)
    refitted on the record samples ``train``, warm-started from ``theta`` (its fit on the fitting
    part) -> its prediction on the record. The fold's fit uses every ``stride``-th sample of
    ``train`` (``candidates.fit_samples``, as the full fits) and at most :data:`KFOLD_NFEV`
    evaluations per parameter; the prediction covers every sample."""
    from scipy.optimize import least_squares
    to_record = to_record or (lambda v: v)
    dur = float(chain.t[-1] - chain.t[0])
    specs = candidates.specs(chain, hints)
    ss = [specs[p] for p in parts]
    sizes = [len(s.names) for s in ss]
    lo = np.concatenate([np.asarray(s.bounds[0], float) for s in ss])
    hi = np.concatenate([np.asarray(s.bounds[1], float) for s in ss])
    y, _, simulate = candidates.fit_samples(chain, y_record, np.asarray(train, bool), to_record, stride)
    scale = max(float(np.std(y)), 1e-12)

    def config(th):
        cfgs, i = [], 0
        for s, k in zip(ss, sizes):
            cfgs.append(s.to_config(th[i:i + k]))
            i += k
        return cfgs[0] if len(cfgs) == 1 else candidates.merge_configs(cfgs[0], cfgs[1], chain.design.GF)

    residual = candidates.scaled_residual(simulate, config, y, scale)

    th0 = np.clip(np.asarray(theta, float), lo, hi)
    x_scale = np.maximum(np.abs(hi - lo) / 20.0, 1e-9)
    i = 0
    for p, k in zip((s.cause for s in ss), sizes):
        if p == "offset_drift":
            x_scale[i:i + 2] = np.array([scale, scale / max(dur, 1e-9)]) / chain.gain
        if p == "hysteresis":
            x_scale[i + 4] = scale / chain.gain
        i += k
    th = th0
    try:
        res = least_squares(residual, th0, bounds=(lo, hi), x_scale=x_scale, method="trf",
                            max_nfev=KFOLD_NFEV * th0.size, xtol=1e-8, ftol=1e-10)
        if float(np.sum(res.fun ** 2)) <= float(np.sum(residual(th0) ** 2)):
            th = res.x
    except Exception:  # noqa: BLE001 - the warm start stands
        pass
    return to_record(chain.voltage(config(th)))
