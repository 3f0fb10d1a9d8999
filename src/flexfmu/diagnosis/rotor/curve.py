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
degrees of freedom taken off (n - 3), the level the selection's threshold
(:func:`flexfmu.diagnosis.selection.select`) is measured in.
"""
from __future__ import annotations

import math

import numpy as np

N_CURVE = 3          # thrust_curve parameters p2, p1, p0
MIN_ROWS = 6         # usable rows needed to score by leave-one-out (5 to fit 3 parameters, 1 scored)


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
