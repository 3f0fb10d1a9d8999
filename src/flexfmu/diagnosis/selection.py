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
