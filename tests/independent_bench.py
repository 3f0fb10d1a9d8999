"""An independent generator of bench records (issue 10 items 2-4): effects from other model forms.

Nothing here uses the project's FMU chain or its candidates. The chain is the thesis' static arm
(force -> bridge ratio through the one number ``beam.sensitivity``, Eq. 5.2, as in
``tests/test_diagnose_readout.py``), then this file's own implementation of each effect on the
bridge ratio ``x`` (its span ``xs``), white noise, the readout scaling ``excitation * gain`` and a
clipping, quantising ADC; written as CSV + rig TOML per shared/spec/measured-data.md (the rig file
gives only excitation and gain).

Effects (``EFFECTS``; each takes ``(t, x, xs, rng)`` and returns the changed ratio):

* ``bouc_wen`` (with or without its ``gamma`` term): Bouc-Wen's law with the load as the restoring
  force and the output as the displacement, so the loop runs counter-clockwise in force-vs-output
  (the output lags, as a passive gauge's; ``bouc_wen_clockwise`` is the loop the other way round),
  integrated on a 10x finer grid;
* ``backlash``: a play of its own half-width, mixed with the linear path;
* ``creep1`` / ``creep2``: one or two first-order relaxations toward the input (the output starts
  short of its final value by the creeping fraction after a step);
* ``gain``, ``delay`` (interpolated), ``offset_drift``, ``quadratic``;
* unexplained ones: ``periodic`` (a sine at 3.7 Hz, unrelated to the input), ``dead_band`` (no
  output change while the ratio moves inside a band around mid-span), ``rate`` (a term in the
  input's rate of change times the side of mid-span it is on, on a sweep: a loop whose size
  grows with the rate and whose shape is no lag's).
"""
from __future__ import annotations

import math

import numpy as np

from flexfmu.sensing import beam

S1 = beam.sensitivity(beam.PRESETS["design2"], 1.0)
FORCE_NOISE = 2e-3
SETUPS = {1: (5.0, 1.0, 0.1, 21), 50: (2.0, 50.0, 0.8, 16)}
LEVELS = [2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 10.0, 8.0, 6.0, 4.0, 2.0]


def _raised(t, t0, width):
    s = np.clip((t - t0) / width, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * s))


def profile(kind, fs, freq=0.2):
    """(t, force [N]) of the profile ``kind``: sine (0-12 N at ``freq``), stair (2-12-2 N, 5 s holds),
    sweep (0-12 N, one cycle each of periods 6, 5, 4, 3, 2.5, 2, 1.6, 1.3, 1 s)."""
    if kind == "sine":
        T = max(20.0, 4.0 / freq)
        t = np.arange(int(round(T * fs)) + 1) / fs
        return t, 6.0 * (1.0 - np.cos(2 * np.pi * freq * t))
    if kind == "stair":
        t = np.arange(int(round(55.0 * fs)) + 1) / fs
        f = np.full(t.shape, LEVELS[0])
        for k in range(1, len(LEVELS)):
            f = f + (LEVELS[k] - LEVELS[k - 1]) * _raised(t, 5.0 * k, 0.4)
        return t, f
    if kind == "sweep":
        periods = [6.0, 5.0, 4.0, 3.0, 2.5, 2.0, 1.6, 1.3, 1.0]
        T = sum(periods)
        t = np.arange(int(round(T * fs)) + 1) / fs
        edges = np.concatenate(([0.0], np.cumsum(periods)))
        k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(periods) - 1)
        phase = (t - edges[k]) / np.asarray(periods)[k]
        return t, 6.0 * (1.0 - np.cos(2 * np.pi * phase))
    raise ValueError(kind)


# ------------------------------------------------------------------ the effects' own forms

def bouc_wen(x, xs, a, beta, gamma, sub=10):
    """A Bouc-Wen loop that runs counter-clockwise in force-vs-output (the output lags the load).

    Bouc-Wen's ``dz = du - beta |du| z - gamma du |z|`` (A = 1, n = 1) is a restoring force ``z``
    against a displacement ``u``; here the load is the force, so the normalised ratio ``w`` plays
    ``z`` and the hysteretic output ``q`` the displacement: ``dq = dw / (1 - (beta sgn(dw w) +
    gamma) |w|)`` (the same law solved for the displacement; ``beta + gamma < 1``). After a
    reversal ``q`` moves slowly (it lags); moving outwards with ``gamma > 0`` it moves faster
    (a softening material's strain). ``x' = mid + xs/2 ((1 - a) w + a q)``, integrated on a
    ``sub``-times finer grid. (:func:`bouc_wen_clockwise` is the loop the other way round.)"""
    if beta + abs(gamma) >= 1.0:
        raise ValueError("bouc_wen needs beta + |gamma| < 1 (the displacement stays finite)")
    mid = 0.5 * (np.max(x) + np.min(x))
    w = (x - mid) / (0.5 * xs)
    q = np.empty_like(w)
    qk = float(w[0])
    q[0] = qk
    for k in range(1, w.size):
        dw = (w[k] - w[k - 1]) / sub
        for j in range(sub):
            wj = w[k - 1] + (j + 0.5) * dw
            qk += dw / (1.0 - (beta * math.copysign(1.0, dw * wj) + gamma) * abs(wj))
        q[k] = qk
    return mid + 0.5 * xs * ((1 - a) * w + a * q)


def bouc_wen_clockwise(x, xs, a, beta, gamma, sub=10):
    """Bouc-Wen's ``z`` driven by the normalised ratio as its displacement: the output *leads* the
    input, a loop that runs clockwise in force-vs-output, which no passive gauge does (kept to test
    that such a loop is not named hysteresis). ``x' = mid + xs/2 ((1 - a) u + a z)``."""
    mid = 0.5 * (np.max(x) + np.min(x))
    u = (x - mid) / (0.5 * xs)
    z = np.empty_like(u)
    zk = u[0] / (1.0 + (beta + gamma) * abs(u[0])) if beta + gamma > 0 else u[0]
    z[0] = zk
    for k in range(1, u.size):
        du = (u[k] - u[k - 1]) / sub
        for _ in range(sub):
            zk += du - beta * abs(du) * zk - gamma * du * abs(zk)
        z[k] = zk
    return mid + 0.5 * xs * ((1 - a) * u + a * z)


def backlash(x, r):
    out = np.empty_like(x)
    p = float(x[0])
    for k, v in enumerate(x):
        p = min(max(p, v - r), v + r)
        out[k] = p
    return out


def first_order(t, x, tau):
    a = math.exp(-(t[1] - t[0]) / tau)
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(1, x.size):
        y[k] = a * y[k - 1] + (1 - a) * x[k - 1]
    return y


def creep(t, x, terms):
    """``x`` with creeping fractions ``c_i`` relaxing with ``tau_i``: (1 - sum c) x + sum c_i lag_i(x)."""
    c = sum(ci for ci, _ in terms)
    return (1 - c) * x + sum(ci * first_order(t, x, tau) for ci, tau in terms)


def dead_band(x, xs, w):
    """The output does not follow the ratio inside +-w xs/2 around the mid-span (then continues)."""
    mid = 0.5 * (np.max(x) + np.min(x))
    d = x - mid
    half = w * 0.5 * xs
    return mid + np.sign(d) * np.maximum(np.abs(d) - half, 0.0) / (1 - w)


def _pm(rng, lo, hi):
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(lo, hi))


def draw(cause, rng):
    """(function (t, x, xs) -> x', truth dict) for the cause ``cause`` at random parameters."""
    if cause == "gain":
        g = 1.0 + _pm(rng, 0.04, 0.1)
        return (lambda t, x, xs: g * x), {"gain": g}
    if cause == "offset_drift":
        o, d = _pm(rng, 0.01, 0.03), _pm(rng, 0.001, 0.003)
        return (lambda t, x, xs: x + xs * (o + d * t)), {"offset": o, "drift": d}
    if cause == "delay":
        d = float(rng.uniform(0.015, 0.04))
        return (lambda t, x, xs: np.interp(t - d, t, x)), {"delay": d}
    if cause == "nonlinearity":
        q = _pm(rng, 0.04, 0.08)
        return (lambda t, x, xs: x + q * x * x / xs), {"q": q}
    if cause == "hysteresis":           # Bouc-Wen, no or mild saturation, or a backlash
        kind = rng.integers(3)
        if kind == 0:
            a, b = float(rng.uniform(0.2, 0.3)), float(rng.uniform(0.3, 0.5))      # gamma = -beta: no saturation
            return (lambda t, x, xs: bouc_wen(x, xs, a, b, -b)), {"form": "bouc_wen", "a": a, "beta": b}
        if kind == 1:
            a, b, g = float(rng.uniform(0.2, 0.35)), float(rng.uniform(0.3, 0.6)), float(rng.uniform(0.1, 0.2))
            return (lambda t, x, xs: bouc_wen(x, xs, a, b, g)), {"form": "bouc_wen_sat", "a": a, "beta": b}
        w, r = float(rng.uniform(0.08, 0.15)), float(rng.uniform(0.04, 0.1))
        return (lambda t, x, xs: (1 - w) * x + w * backlash(x, r * xs)), {"form": "backlash", "w": w, "r": r}
    if cause == "creep":                # one or two first-order terms
        if rng.integers(2) == 0:
            c, tau = float(rng.uniform(0.03, 0.07)), float(rng.uniform(0.8, 3.0))
            return (lambda t, x, xs: creep(t, x, [(c, tau)])), {"form": "creep1", "c": c, "tau": tau}
        c1, c2 = float(rng.uniform(0.02, 0.04)), float(rng.uniform(0.02, 0.04))
        t1, t2 = float(rng.uniform(0.3, 0.8)), float(rng.uniform(2.0, 5.0))
        return (lambda t, x, xs: creep(t, x, [(c1, t1), (c2, t2)])), {"form": "creep2"}
    if cause == "periodic":
        a = float(rng.uniform(0.01, 0.02))
        return (lambda t, x, xs: x + a * xs * np.sin(2 * np.pi * 3.7 * t + 0.3)), {}
    if cause == "dead_band":
        w = float(rng.uniform(0.3, 0.4))
        return (lambda t, x, xs: dead_band(x, xs, w)), {}
    if cause == "rate":
        k = _pm(rng, 0.01, 0.02)        # [s]: a term k * dx/dt
        return (lambda t, x, xs: x + k * np.gradient(x, t) * np.sign(x - 0.5 * (x.max() + x.min()))), {}
    raise ValueError(cause)


#: the bench profile that shows each effect best (pairs: the issue's)
PROFILE = {"gain": "sine", "offset_drift": "sine", "delay": "sweep", "nonlinearity": "sine",
           "hysteresis": "sine", "creep": "stair", "periodic": "sine", "dead_band": "sine", "rate": "sweep"}
PAIRS = {("hysteresis", "creep"): "stair", ("gain", "delay"): "sweep",
         ("offset_drift", "hysteresis"): "sine", ("nonlinearity", "creep"): "stair"}


def make_record(tmp, name, causes, setup=1, seed=0, prof=None, fs=200.0, noise_rel=1e-3, freq=0.2,
                effects=None):
    """Write ``tmp/NAME.csv`` + ``.toml`` with the effects of ``causes`` applied in order.

    ``effects``: explicit functions instead of drawn ones. Returns (csv path, truths)."""
    rng = np.random.default_rng(seed)
    prof = prof or PAIRS.get(tuple(causes)) or PROFILE[causes[0]]
    excitation, gain, adc_range, adc_bits = SETUPS[setup]
    t, f = profile(prof, fs, freq)
    x = S1 * f
    xs = float(np.ptp(x))
    truths = []
    for i, c in enumerate(causes):
        fn, tr = effects[i] if effects else draw(c, rng)
        x = fn(t, x, xs)
        truths.append(tr)
    x = x + noise_rel * xs * rng.standard_normal(t.size)
    v = excitation * gain * x
    lsb = 2 * adc_range / 2 ** adc_bits
    v = np.clip(np.round(np.clip(v, -adc_range, adc_range) / lsb), -2 ** (adc_bits - 1),
                2 ** (adc_bits - 1) - 1) * lsb
    f_rec = f + FORCE_NOISE * rng.standard_normal(t.size)
    csv = tmp / f"{name}.csv"
    np.savetxt(csv, np.column_stack([t, f_rec, v]), delimiter=",", header="time,force,voltage",
               comments="", fmt=("%.6f", "%.6f", "%.9g"))
    (tmp / f"{name}.toml").write_text(
        'setup = "bench"\nsensor = "design2"\n\n[columns]\ntime = "time"\nforce = "force"\n'
        'voltage = "voltage"\n\n[readout]\n'
        f"excitation = {excitation}\ngain = {gain}\nr_top = 100e3\nr_bottom = 100e3\n")
    return csv, truths


def heldout_gain(out, m):
    """1 - rmse(extended) / rmse(baseline) on the held-out last 30 %, from the written CSVs."""
    base = np.loadtxt(out / "baseline.csv", delimiter=",", skiprows=1)
    ext = np.loadtxt(out / "extended.csv", delimiter=",", skiprows=1)
    held = m.t > m.t[0] + 0.7 * (m.t[-1] - m.t[0])
    rb = float(np.sqrt(np.mean((m.y[held] - base[held, 1]) ** 2)))
    re = float(np.sqrt(np.mean((m.y[held] - ext[held, 1]) ** 2)))
    return 1.0 - re / rb
