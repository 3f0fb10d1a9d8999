"""Rotor (static thrust stand) fits and their leave-one-out scores.

The baseline is the quadratic through the origin f = c_f |w| w (Eq. 3.26,
c_f by least squares); the candidate ``thrust_curve`` is f = p2 n^2 + p1 n +
p0 with n = w / 2 pi in rev/s (the Eq. 5.7 form, no idle clip on a stand).

A static record has one row per operating point, about 11 on the RC
Benchmark files. Holding out every third row scored three points, which gave
the significance test almost no power. :func:`loo` instead leaves each
usable row out once, fits both models on the others and predicts it, so
every usable row is scored (``heldout_rows``) by a model that did not see it.
:func:`noise` is the curve's residual rms on the usable rows with the
degrees of freedom taken off (n - 3).

:func:`paired_test` decides whether the curve's left-out errors are smaller than the
quadratic's by more than the noise explains. The two models predict the same left-out
point, so that point's noise is common to both errors and cancels in their difference
except through its product with the difference of the two predictions: with
e_j = y - l_j and y = mu + eps,

    e_0^2 - e_1^2 = (l_1 - l_0) (2 mu - l_0 - l_1) + 2 eps (l_1 - l_0),

and eps is independent of l_0 and l_1 (both are fitted without that point). The noise term
of the mean over N points has standard deviation s = 2 sigma rms(l_1 - l_0) / sqrt(N). The
curve is significant when MSE_0 - MSE_1 > z s with z the one-sided 5 % point of the normal
(:data:`Z_ALPHA`, the level of the Wilcoxon reference). Under the quadratic (the nested
model: p1 = p0 = 0) the first term is on average negative (the 3-parameter prediction
scatters more), so the test errs on the side of ``none``.

The bench's threshold (:func:`flexfmu.diagnosis.selection.significance_threshold`, six
standard deviations of the mean square of N white-noise samples, sigma^2 6 sqrt(2 / N)) is
the spread of one model's held-out mean square, not of a paired difference in which the
noise cancels: on 10 operating points it asked for an improvement of 2.7 sigma^2, which
named the curve only when its left-out rmse was about 30 % lower (docs/diagnosis.md,
"All 96 real thrust-stand records").
"""
from __future__ import annotations

import math

import numpy as np

N_CURVE = 3          # thrust_curve parameters p2, p1, p0
MIN_ROWS = 6         # usable rows needed to score by leave-one-out (5 to fit 3 parameters, 1 scored)
ALPHA = 0.05         # one-sided level of :func:`paired_test` (that of the Wilcoxon reference)
Z_ALPHA = 1.6448536269514722   # the normal's one-sided 5 % point, scipy.stats.norm.isf(ALPHA)


def _hz(w) -> np.ndarray:
    return np.asarray(w, float) / (2.0 * math.pi)


def fit_quadratic(w, f, rows) -> float:
    """c_f of f = c_f |w| w by least squares on ``rows`` (indices or mask)."""
    w = np.asarray(w, float)
    x = (np.abs(w) * w)[rows]
    den = float(np.dot(x, x))
    return float(np.dot(x, np.asarray(f, float)[rows]) / den) if den > 0 else 0.0


def fit_curve(w, f, rows) -> tuple[float, float, float]:
    """(p2, p1, p0) of f = p2 n^2 + p1 n + p0 (n in rev/s) by least squares on ``rows``."""
    n = _hz(w)[rows]
    X = np.column_stack([n ** 2, n, np.ones_like(n)])
    p = np.linalg.lstsq(X, np.asarray(f, float)[rows], rcond=None)[0]
    return float(p[0]), float(p[1]), float(p[2])


def curve(w, p) -> np.ndarray:
    n = _hz(w)
    return p[0] * n ** 2 + p[1] * n + p[2]


def quadratic(w, c_f) -> np.ndarray:
    w = np.asarray(w, float)
    return c_f * np.abs(w) * w


def loo(w, f, rows) -> tuple[np.ndarray, np.ndarray]:
    """Leave-one-out predictions (baseline, curve) at each of ``rows`` (indices), each from fits
    on the other rows."""
    rows = np.asarray(rows, int)
    p0 = np.empty(rows.size)
    p1 = np.empty(rows.size)
    for k, i in enumerate(rows):
        rest = np.delete(rows, k)
        p0[k] = quadratic(w[i], fit_quadratic(w, f, rest))
        p1[k] = curve(w[i], fit_curve(w, f, rest))
    return p0, p1


def noise(w, f, rows, floor: float = 0.0) -> float:
    """Residual rms of the curve fitted on ``rows``, with n - 3 degrees of freedom."""
    rows = np.asarray(rows, int)
    p = fit_curve(w, f, rows)
    r = np.asarray(f, float)[rows] - curve(np.asarray(w, float)[rows], p)
    dof = max(rows.size - N_CURVE, 1)
    return max(float(np.sqrt(np.sum(r ** 2) / dof)), floor)


def paired_test(y, l0, l1, sigma: float) -> dict:
    """Is the curve's leave-one-out MSE lower than the quadratic's beyond the noise? (module
    docstring). ``y`` the measured thrust at the N left-out rows, ``l0``/``l1`` the quadratic's
    and the curve's leave-one-out predictions there, ``sigma`` the noise rms
    (:func:`noise`). Returns the improvement MSE_0 - MSE_1, its noise standard deviation s, z,
    the one-sided p-value, the threshold ``Z_ALPHA s`` [N^2] and ``significant``."""
    from scipy.stats import norm
    y, l0, l1 = (np.asarray(a, float) for a in (y, l0, l1))
    n = max(y.size, 1)
    impr = float(np.mean((y - l0) ** 2 - (y - l1) ** 2))
    s = 2.0 * float(sigma) * math.sqrt(float(np.mean((l1 - l0) ** 2))) / math.sqrt(n)
    if s > 0:
        z = impr / s
    else:
        z = math.inf if impr > 0 else (-math.inf if impr < 0 else 0.0)
    return {"improvement_mse": impr, "noise_sd_mse": s, "z": float(z), "p": float(norm.sf(z)),
            "alpha": ALPHA, "threshold_mse": Z_ALPHA * s, "significant": bool(impr > 0 and z > Z_ALPHA)}
