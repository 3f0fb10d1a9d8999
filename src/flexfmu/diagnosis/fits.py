"""Small nonlinear fits of the residual diagnostics: an exponential tail at
constant input (creep) and a damped sine after a transient (ringing, Eq. 3.25)."""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from flexfmu.diagnosis._numeric import dot, matvec


def fit_exp_tail(tt, rr, tau_lo, tau_hi):
    """Least squares ``rr = a + b exp(-tt/tau)``: (a, b, tau, sse, sse_const)."""
    if tt.size > 400:
        m = tt.size // 400
        k = (tt.size // m) * m
        tt = tt[:k].reshape(-1, m).mean(1)
        rr = rr[:k].reshape(-1, m).mean(1)
    rc = rr - rr.mean()
    sst = dot(rc, rc)

    def fit(tau):
        e = np.exp(-tt / tau)
        ec = e - e.mean()
        see = dot(ec, ec)
        if see <= 0:
            return sst, 0.0, float(rr.mean())
        b = dot(ec, rc) / see
        return sst - b * dot(ec, rc), b, float(rr.mean()) - b * float(e.mean())

    taus = np.geomspace(tau_lo, tau_hi, 48)
    E = np.exp(-tt[None, :] / taus[:, None])
    Ec = E - E.mean(1, keepdims=True)
    see = np.einsum("ij,ij->i", Ec, Ec)
    ser = matvec(Ec, rc)
    with np.errstate(divide="ignore", invalid="ignore"):
        sse = np.where(see > 0, sst - ser**2 / see, sst)
    k = int(np.argmin(sse))
    lo, hi = math.log(taus[max(k - 1, 0)]), math.log(taus[min(k + 1, taus.size - 1)])
    if hi > lo:
        res = minimize_scalar(lambda q: fit(math.exp(q))[0], bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-4})
        tau = math.exp(float(res.x))
    else:
        tau = float(taus[k])
    s_, b, a = fit(tau)
    return a, b, tau, s_, sst


def damped_sine_fit(tt, x, f_guess, f_lo, f_hi):
    """``x = exp(-sigma tt) (A cos 2 pi f tt + B sin 2 pi f tt) + c0``: (f, sigma, amplitude, r2).

    Variable projection: Nelder-Mead on (f, log sigma), the linear part by
    its 3 x 3 normal equations.
    """
    n = tt.size
    xc = x - x.mean()
    sst = dot(xc, xc)
    sx = float(x.sum())
    xx = dot(x, x)

    def solve(f, sig):
        e = np.exp(-sig * tt)
        w = 2 * math.pi * f * tt
        ec, es = e * np.cos(w), e * np.sin(w)
        G = np.array([[dot(ec, ec), dot(ec, es), ec.sum()],
                      [0.0, dot(es, es), es.sum()],
                      [0.0, 0.0, float(n)]])
        G[1, 0], G[2, 0], G[2, 1] = G[0, 1], G[0, 2], G[1, 2]
        rhs = np.array([dot(ec, x), dot(es, x), sx])
        try:
            sol = np.linalg.solve(G, rhs)
        except np.linalg.LinAlgError:
            return sst, np.zeros(3)
        return max(xx - float(np.sum(sol * rhs)), 0.0), sol

    def sse(p):
        f, ls = p
        if not (f_lo <= f <= f_hi) or not (-20 < ls < 20):
            return sst * 10 + 1.0
        return solve(f, math.exp(ls))[0]

    T = float(tt[-1] - tt[0]) if n > 1 else 1.0
    h = n // 2
    r1 = math.sqrt(float(np.mean(xc[:h] ** 2)) + 1e-300)
    r2_ = math.sqrt(float(np.mean(xc[h:] ** 2)) + 1e-300)
    sig0 = min(max(2.0 * math.log(max(r1 / r2_, 1.0001)) / T, 0.2 / T), 50.0 / T)
    best = None
    for s0 in (sig0, 5.0 / T):
        res = minimize(sse, [f_guess, math.log(s0)], method="Nelder-Mead",
                       options={"xatol": 1e-5, "fatol": 1e-10 * max(sst, 1e-300), "maxiter": 200})
        if best is None or res.fun < best.fun:
            best = res
        if sst > 0 and best.fun < 0.5 * sst:  # a good fit from the envelope guess: done
            break
    f, ls = best.x
    sig = math.exp(ls)
    e_, sol = solve(f, sig)
    return float(f), sig, float(math.hypot(sol[0], sol[1])), 1.0 - e_ / sst if sst > 0 else 0.0
