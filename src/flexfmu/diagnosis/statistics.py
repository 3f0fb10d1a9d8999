"""Noise and whiteness statistics of a residual.

:func:`noise_d2` is the project's one white-noise estimator (the diagnosis,
its residual diagnostics and the reports all use it); :func:`noise_rms` is its
robust (MAD) value, or that of a higher order of differences where the residual carries structure
near the sample rate. :func:`ljung_box` tests a residual for whiteness.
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


#: orders of the differences :func:`noise_rms` tries, lowest first, and by how much a higher order's
#: estimate must undercut the lower one's to be taken (white noise gives the same value at every
#: order, to a few % at 2000 samples; structure gives a value that falls with the order)
NOISE_ORDERS = (2, 4, 6)
NOISE_ORDER_STEP = 1.25


def diff_noise(r, order: int) -> float:
    """1.4826 MAD of the ``order``-th differences of ``r`` / sqrt(C(2 order, order)): the white-noise
    rms seen through them (white noise: variance C(2k, k) sigma^2; a tone at f keeps
    (2 sin(pi f dt))^k of its amplitude, so structure at a tenth of the sample rate, the clamped
    arm's 21.3 Hz mode on a 200 Hz record, keeps 0.44 of it through k = 2, 0.19 through 4, 0.08
    through 6)."""
    d = np.diff(np.asarray(r, float), n=order)
    return MAD_TO_SIGMA * float(np.median(np.abs(d - np.median(d)))) / math.sqrt(math.comb(2 * order, order))


def noise_rms(r, order: int | None = None) -> float:
    """Robust white-noise rms of a residual; the plain standard deviation for fewer than 5 samples.

    Default (``order`` None): :func:`diff_noise` of order 2 (1.4826 MAD of the second differences /
    sqrt(6), :func:`noise_d2`'s robust value), unless a higher order of :data:`NOISE_ORDERS` (4, 6)
    reads less by more than :data:`NOISE_ORDER_STEP` (1.25x) than the order before it: then that
    order (and so on). White noise reads the same at every order; a residual that carries
    structure near the sample rate (the ringing of the arm's 21.3 Hz mode after the steps of a
    200 Hz stair record: 4.5e-5 V on second differences against 5.75e-6 V of noise, 6.4e-6 V on
    sixth) reads less at each higher order. ``order`` 2, 4 or 6: that order alone (4: for a
    signal, like a recorded input, whose own curvature is not small against its noise at the
    sample rate)."""
    r = np.asarray(r, float)
    if r.size < 5:
        return float(np.std(r))
    if order is not None:
        if order == 2:
            return noise_d2(r)[1]
        if r.size < 2 * order + 1:
            return float(np.std(r))
        return diff_noise(r, order)
    est = noise_d2(r)[1]
    for k in NOISE_ORDERS[1:]:
        if r.size < 4 * k:
            break
        nxt = diff_noise(r, k)
        if not nxt * NOISE_ORDER_STEP < est:
            break
        est = nxt
    return est
