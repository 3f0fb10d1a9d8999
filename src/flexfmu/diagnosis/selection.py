"""The selection rule every record kind shares: which candidate cause the held-out data support.

Bench (:mod:`flexfmu.diagnosis.bench`), rotor (:mod:`flexfmu.diagnosis.rotor`) and flight
records fit their candidates on one part of the record and score them on another; this module
holds what turns those scores into a verdict, the same for all kinds (``docs/diagnosis.md``):

* :data:`FIT_FRACTION` - the share of a record (in time) a candidate is fitted on when the
  record is split once (the rest is held out);
* :func:`significance_threshold` - the least held-out mean-square improvement that counts,
  given the noise power and the number of held-out samples;
* :func:`select` - significance, then parsimony among near-equal candidates (the fewest
  parameters), and the verdict's confidence;
* :func:`ranking` - the ranking rows of ``diagnosis.json``;
* :func:`excess_gain` and :func:`confidence` - the held-out gain on the error beyond noise,
  and the confidence of a chosen cause (single or ``a+b``).
* :func:`time_blocks` and :func:`kfold_test` - the blocked k-fold in time (``KFOLD_BLOCKS``
  contiguous blocks, each held out once) and the significance rule on its pooled held-out error.

``nested`` maps a candidate to the candidates it contains (bench: ``NESTED`` of
:mod:`flexfmu.diagnosis.bench.candidates`); a candidate is not counted as a rival of one it
contains when the confidence's separation is computed.
"""
from __future__ import annotations

import math

import numpy as np

#: share of the record (in time) the candidates are fitted on when it is split once
FIT_FRACTION = 0.7


def significance_threshold(sigma2: float, n_h: int) -> float:
    """The least held-out mean-square improvement that counts: noise power sigma2 times
    max(0.1, 6 sqrt(2 / N_h)) for N_h scored samples (six standard deviations of the mean
    square of N_h white-noise samples, at least 10 % of the noise power)."""
    return sigma2 * max(0.1, 6.0 * math.sqrt(2.0 / max(n_h, 1)))


def select(mse0: float, mses: dict, n_params: dict, sigma2: float, n_h: int, nested: dict | None = None):
    """Significance and parsimony -> (cause, confidence, significant {cause: mse}, threshold).

    A candidate is significant if it improves the baseline's held-out MSE ``mse0`` by more
    than :func:`significance_threshold`; none is: ``"none"``. Among the significant ones, those
    within max(threshold, 0.1 (MSE_best - sigma2)) of the best explain the data about as well,
    and the one with the fewest parameters wins (ties: the lower MSE)."""
    nested = nested or {}
    thr = significance_threshold(sigma2, n_h)
    sig = {c: m for c, m in mses.items() if mse0 - m > thr}
    if not sig:
        best_impr = max([mse0 - m for m in mses.values()] + [0.0])
        return "none", float(np.clip(1.0 - 0.5 * best_impr / thr, 0.0, 1.0)), sig, thr
    best = min(sig, key=sig.get)
    tol = max(thr, 0.1 * (sig[best] - sigma2))
    near = [c for c in sig if sig[c] <= sig[best] + tol]
    chosen = min(near, key=lambda c: (n_params[c], sig[c]))
    excess = max(mse0 - sigma2, 1e-300)
    e_c = float(np.clip((mse0 - sig[chosen]) / excess, 0.0, 1.0))
    others = [m for c, m in mses.items() if c != chosen and chosen not in nested.get(c, ())]
    if others:
        ex_c = max(sig[chosen] - sigma2, 0.0)
        ex_o = max(min(others) - sigma2, 1e-300)
        sep = float(np.clip(1.0 - ex_c / ex_o, 0.0, 1.0))
    else:
        sep = 1.0
    return chosen, e_c * (0.5 + 0.5 * sep), sig, thr


def ranking(mse0, mses, n_params, sig, chosen) -> list:
    """``diagnosis.json``'s ranking: ``none`` and every candidate with its held-out score
    1 - rmse_c / rmse_0, rmse, parameter count and significance; the chosen one first."""
    rows = [{"cause": "none", "score": 0.0, "rmse": math.sqrt(mse0), "n_params": 0, "significant": False}]
    for c, m in mses.items():
        rows.append({"cause": c, "score": 1.0 - math.sqrt(m) / math.sqrt(mse0) if mse0 > 0 else 0.0,
                     "rmse": math.sqrt(m), "n_params": n_params[c], "significant": c in sig})
    rows.sort(key=lambda r: (r["cause"] != chosen, -r["score"]))
    for r in rows:
        r["score"] = round(float(r["score"]), 6)
    return rows


def excess_gain(mse, ref, sigma2):
    """Held-out gain on the error beyond noise: 1 - sqrt((MSE - sigma^2) / (MSE_ref - sigma^2)).

    The rmse gain 1 - sqrt(MSE / MSE_ref) counts the noise, which no cause removes: a second
    effect that takes a pair down to the noise gains 0.13 in rmse at 3e-3 of the span (a creep
    of 2 noise rms per hold) but 0.8 on the error beyond noise. Equal to the rmse gain on a
    noiseless record."""
    ex_ref = ref - sigma2
    if ex_ref <= 0:
        return 0.0
    return 1.0 - math.sqrt(max(mse - sigma2, 0.0) / ex_ref)


def confidence(mse0, mses, chosen, sigma2, nested: dict | None = None):
    """E (0.5 + 0.5 S) for the cause ``chosen`` (single or ``a+b``): E the share of the
    baseline's excess error it removes, S its separation from the best rival (not one of its
    parts, nor one that contains it)."""
    nested = nested or {}
    excess = max(mse0 - sigma2, 1e-300)
    e_c = float(np.clip((mse0 - mses[chosen]) / excess, 0.0, 1.0))
    parts = set(chosen.split("+"))
    others = [m for c, m in mses.items() if c != chosen and not set(c.split("+")) <= parts
              and not any(p in nested.get(c, ()) for p in parts) and chosen not in nested.get(c, ())]
    if not others:
        return e_c
    sep = float(np.clip(1.0 - max(mses[chosen] - sigma2, 0.0) / max(min(others) - sigma2, 1e-300), 0.0, 1.0))
    return e_c * (0.5 + 0.5 * sep)


# ------------------------------------------------------------------ calibration tolerance

#: default calibration tolerance of a sensitivity [-]: the thesis' own calibration scatter. The
#: same printed strain gauge gave GF = -4.7101 and -4.8303 (design 1, the two mini prototypes,
#: 5.2.1) and -4.6741 (design 2, 5.2.2): mean 4.738, sample standard deviation 0.0818, 1.73 % of
#: the mean. A fitted sensitivity within this of the rig's is a calibration note, not a cause
#: (overridable per rig: ``[readout] sensitivity_tolerance``).
SENSITIVITY_TOLERANCE = 0.0173
TOLERANCE_SOURCE = ("thesis 5.2.1-5.2.2: sample standard deviation of the three calibrated gauge "
                    "factors of the same strain gauge (-4.7101, -4.8303, -4.6741), 1.73 % of their mean")


def within_calibration(sensitivity: float, tolerance: float) -> bool:
    """True if a fitted sensitivity ratio (1 = the rig's calibration) is inside ``tolerance``."""
    return bool(math.isfinite(sensitivity) and abs(sensitivity - 1.0) <= tolerance)


def calibration_note(sensitivity: float, tolerance: float, source: str, applied: bool) -> dict:
    """``diagnosis.json``'s ``calibration``: the fitted sensitivity ratio, the tolerance and where
    it comes from, and whether the baseline was recalibrated by it (inside the tolerance)."""
    return {"sensitivity": float(sensitivity), "tolerance": float(tolerance), "tolerance_source": source,
            "within_tolerance": within_calibration(sensitivity, tolerance), "applied": bool(applied),
            "note": (f"sensitivity {sensitivity:.4f} of the rig's calibration, within its tolerance "
                     f"+-{tolerance:.2%}: a calibration note, not a cause (the baseline uses it, and the "
                     f"candidates carry the sensitivity inside the tolerance)" if applied else
                     f"sensitivity {sensitivity:.4f} of the rig's calibration, outside its tolerance "
                     f"+-{tolerance:.2%}: the baseline uses the tolerance's edge; a model error the "
                     f"candidates may name")}


# ------------------------------------------------------------------ parsimony between nested candidates

#: significance level of the nested-model F test: a larger candidate beats one it contains only
#: if the held-out improvement is this unlikely under the smaller one
NESTED_ALPHA = 1e-3


def effective_samples(residual) -> float:
    """N (1 - rho) / (1 + rho) for a residual with lag-one autocorrelation rho >= 0: the number
    of independent samples a serially correlated held-out residual is worth (AR(1))."""
    r = np.asarray(residual, float)
    n = r.size
    if n < 3:
        return float(n)
    r = r - r.mean()
    d = float(r @ r)
    rho = float(r[1:] @ r[:-1]) / d if d > 0 else 0.0
    rho = min(max(rho, 0.0), 0.999)
    return max(n * (1.0 - rho) / (1.0 + rho), 2.0)


def nested_f_test(mse_small: float, mse_big: float, p_small: int, p_big: int, residual_big,
                  held_out: bool = False) -> dict:
    """The nested-model F test: does the larger candidate (``p_big`` parameters) beat the one it
    contains (``p_small``) by more than chance?

    F = ((SSE_small - SSE_big) / (p_big - p_small)) / (SSE_big / dof) with the sums of squares
    over the N scored samples, N the effective sample count of the larger candidate's residual
    (:func:`effective_samples`). On the samples the candidates were fitted on (``held_out``
    False: :func:`flexfmu.diagnosis.bench.candidates.choose_form`) the fit used p_big degrees of
    freedom of the residual, dof = N - p_big; on held-out samples (``held_out`` True: the tail,
    the pooled out-of-fold error) nothing was fitted there, dof = N. ``passes``: p-value below
    :data:`NESTED_ALPHA`."""
    from scipy.stats import f as f_dist
    n = effective_samples(residual_big)
    dp = max(int(p_big) - int(p_small), 1)
    dof = max(n if held_out else n - p_big, 1.0)
    if not mse_big > 0:
        return {"F": math.inf, "p": 0.0, "n_eff": n, "passes": mse_small > mse_big}
    F = (mse_small - mse_big) * n / dp / (mse_big * n / dof)
    p = float(f_dist.sf(F, dp, dof)) if F > 0 else 1.0
    return {"F": float(F), "p": p, "n_eff": float(n), "passes": bool(p < NESTED_ALPHA)}


# ------------------------------------------------------------------ blocked k-fold in time

#: contiguous blocks in time of the k-fold: each is held out once, the candidate refitted on the rest
KFOLD_BLOCKS = 5


def time_blocks(t, k: int = KFOLD_BLOCKS) -> list:
    """``k`` contiguous blocks of equal duration over the record times ``t`` -> boolean masks
    (every sample in exactly one block; fewer blocks if a block would hold under 10 samples)."""
    t = np.asarray(t, float)
    k = int(max(1, min(k, t.size // 10)))
    edges = t[0] + (t[-1] - t[0]) * np.arange(1, k) / k
    idx = np.searchsorted(edges, t, side="right")
    return [idx == i for i in range(k)]


def kfold_test(y, blocks, pred_small, pred_big, p_small: int, p_big: int, sigma2: float,
               share: float = 0.0, min_excess_gain: float = 0.0, use_f_test: bool = True) -> dict:
    """Does the larger model beat the smaller on the pooled held-out error of a blocked k-fold?

    ``pred_small`` and ``pred_big`` are record-length predictions in which block i's samples come
    from the model fitted without block i (a model fitted on nothing, the baseline: its own
    prediction). Pooled over all blocks (every sample held out once), with MSE_s and MSE_b the
    held-out mean squares: the larger passes if

    * MSE_s - MSE_b > max(:func:`significance_threshold` of the pooled residual's effective sample
      count (:func:`effective_samples` of the larger's out-of-fold residual), ``share`` (MSE_s - sigma^2));
    * the nested-model F test (:func:`nested_f_test`) on the pooled residual passes (if
      ``use_f_test``: between two candidates; against the baseline a larger residual that is a
      second effect's slow curve is worth few effective samples, and the threshold decides);
    * its excess gain (:func:`excess_gain`) is at least ``min_excess_gain``;
    * it is not worse than the smaller on most blocks: a block *fails* if the larger's held-out
      MSE there is not below the smaller's; more than half failing: not significant.

    Returns the pooled numbers, the test, the per-block rows and ``passes``."""
    y = np.asarray(y, float)
    ps, pb = np.asarray(pred_small, float), np.asarray(pred_big, float)
    r_s, r_b = y - ps, y - pb
    m_s, m_b = float(np.mean(r_s ** 2)), float(np.mean(r_b ** 2))
    n = int(y.size)
    # the pooled count as independent samples: the larger model's out-of-fold residual is worth
    # effective_samples of them (white where it reaches the noise; fewer where a misfit is left)
    n_eff = effective_samples(r_b)
    thr = significance_threshold(sigma2, n_eff)
    need = max(thr, share * (m_s - sigma2))
    ft = nested_f_test(m_s, m_b, p_small, p_big, r_b, held_out=True)
    rows = []
    for b in blocks:
        ms_i, mb_i = float(np.mean(r_s[b] ** 2)), float(np.mean(r_b[b] ** 2))
        rows.append({"samples": int(b.sum()), "mse_smaller": ms_i, "mse_larger": mb_i,
                     "gain": 1.0 - math.sqrt(mb_i / ms_i) if ms_i > 0 else 0.0, "better": bool(mb_i < ms_i)})
    fails = sum(not r["better"] for r in rows)
    eg = excess_gain(m_b, m_s, sigma2)
    ok = bool(m_s - m_b > need and (ft["passes"] or not use_f_test) and eg >= min_excess_gain and 2 * fails <= len(rows))
    return {"k": len(rows), "pooled_mse_smaller": m_s, "pooled_mse_larger": m_b, "threshold": thr,
            "samples": n, "effective_samples": float(n_eff),
            "needed": need, "excess_gain": eg, "f_test": ft, "f_test_used": bool(use_f_test), "blocks_failed": fails, "blocks": rows,
            "passes": ok}
