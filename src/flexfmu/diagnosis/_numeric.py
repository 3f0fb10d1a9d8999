"""Small numerical helpers of the diagnosis: JSON-safe floats, BLAS-free dot
products and least squares (threaded BLAS stalls on a loaded machine for long
vectors), correlation and a robust span."""
from __future__ import annotations

import math

import numpy as np


def _f(x):
    """float or None (for NaN/inf) - JSON-safe."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def json_safe(obj):
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _f(obj)
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    return obj


def dot(a, b) -> float:
    """1-D dot product without BLAS (multithreaded BLAS stalls on a loaded machine for long vectors)."""
    return float(np.einsum("i,i->", a, b))


def lstsq(X, y):
    """Least squares for a tall, thin X by its (column-scaled) normal equations, without threaded BLAS."""
    nrm = np.sqrt(np.einsum("ij,ij->j", X, X))
    nrm[nrm == 0] = 1.0
    Xs = X / nrm
    G = np.einsum("ij,ik->jk", Xs, Xs)
    h = np.einsum("ij,i->j", Xs, y)
    sol = np.linalg.lstsq(G, h, rcond=None)[0]
    return sol / nrm


def matvec(X, s):
    return np.einsum("ij,j->i", X, s)


def corr(a, b):
    a = a - a.mean()
    b = b - b.mean()
    den = math.sqrt(dot(a, a) * dot(b, b))
    return dot(a, b) / den if den > 0 else None


def robust_span(x):
    """Robust span: 99.5th minus 0.5th percentile (the full span for short records)."""
    if x.size < 50:
        return float(np.ptp(x))
    lo, hi = np.percentile(x, [0.5, 99.5])
    return float(hi - lo)
