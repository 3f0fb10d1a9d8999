"""Noise and whiteness statistics of a residual.

:func:`noise_d2` is the project's one white-noise estimator (the diagnosis,
its residual diagnostics and the reports all use it); :func:`noise_rms` is its
robust (MAD) value alone. :func:`ljung_box` tests a residual for whiteness.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.stats import chi2

from flexfmu.diagnosis._numeric import dot

#: standard deviation of a normal variable per unit median absolute deviation, 1 / Phi^-1(3/4)
MAD_TO_SIGMA = 1.482602218505602


def noise_d2(x) -> tuple[float | None, float | None]:
    """White-noise rms of ``x`` from its second differences: (rms estimator, MAD estimator).

    ``d2 = x[i+1] - 2 x[i] + x[i-1]`` has variance ``6 sigma^2`` for white
    noise and nearly none from slow structure (a sine of frequency f loses a
    factor (2 pi f dt)^2). ``sqrt(mean(d2^2)/6)`` and the robust
    ``1.4826 MAD(d2)/sqrt(6)`` (insensitive to the spikes steps leave).
    """
    x = np.asarray(x, dtype=float)
    if x.size < 5:
        return None, None
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    rms = math.sqrt(float(np.mean(d2**2)) / 6.0)
    mad = MAD_TO_SIGMA * float(np.median(np.abs(d2 - np.median(d2)))) / math.sqrt(6.0)
    return rms, mad


def ljung_box(x, lags: int = 20) -> dict:
    """Ljung-Box portmanteau test of whiteness.

    ``Q = n (n + 2) sum_{k=1..h} rho_k^2 / (n - k)`` with ``rho_k`` the
    sample autocorrelation; under whiteness Q ~ chi2(h). Returns ``q``,
    ``lags`` (h), ``p`` (chi2 survival), ``log10_p`` (for p below double
    precision), ``rho1``.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    h = int(min(lags, n // 5))
    if h < 1:
        return {"q": None, "lags": 0, "p": None, "log10_p": None, "rho1": None}
    x = x - x.mean()
    den = dot(x, x)
    if den <= 0:
        return {"q": 0.0, "lags": h, "p": 1.0, "log10_p": 0.0, "rho1": 0.0}
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    X = np.fft.rfft(x, nfft)
    ac = np.fft.irfft(X * np.conj(X), nfft)[: h + 1] / den
    rho = ac[1:]
    q = n * (n + 2) * float(np.sum(rho**2 / (n - np.arange(1, h + 1))))
    lp = float(chi2.logsf(q, h))
    if not math.isfinite(lp):  # beyond double precision: leading term of the upper incomplete gamma
        lp = (h / 2 - 1) * math.log(q / 2) - q / 2 - math.lgamma(h / 2)
    return {"q": q, "lags": h, "p": float(chi2.sf(q, h)), "log10_p": lp / math.log(10), "rho1": float(rho[0])}


def noise_rms(r, order: int = 2) -> float:
    """Robust white-noise rms of a residual: 1.4826 MAD of its second differences / sqrt(6)
    (:func:`noise_d2`); the plain standard deviation for fewer than 5 samples.

    ``order`` 4: of its fourth differences, / sqrt(70) (white noise: variance C(8, 4) sigma^2;
    a smooth signal of frequency f loses (2 pi f dt)^4): for a signal, like a recorded input,
    whose own curvature is not small against its noise at the sample rate."""
    r = np.asarray(r, float)
    if r.size < 5 or (order != 2 and r.size < 2 * order + 1):
        return float(np.std(r))
    if order == 2:
        return noise_d2(r)[1]
    d = np.diff(r, n=order)
    return MAD_TO_SIGMA * float(np.median(np.abs(d - np.median(d)))) / math.sqrt(math.comb(2 * order, order))
