"""Name only what is there: the bench diagnosis' precision on records made elsewhere.

The generator is written here, apart from the project's chain, its candidates and
``tests/independent_bench.py``: the force is turned into a bridge ratio by the thesis'
clamped arm (its measured 21.3 Hz mode, decrement 0.1094, by scipy's ``lsim``; one strain per
newton, Eq. 3.12 with the thesis' numbers, not the project's beam model), through
one of two bridge conventions, and each effect is applied in forms neither the candidates nor
``independent_bench`` use (three or more per effect where physics gives more than one):

* gain: a gauge-factor error, an excitation error, an amplifier-gain error (a scale, three ways);
* offset_drift: linear, exponential (thermal, tau 15-60 s) and square-root warm-up drift;
* delay: a pure fractional delay by FFT phase, a first-order lag plus a delay, a
  sample-and-hold acquisition latency;
* nonlinearity: quadratic, an odd cubic softening, a tanh saturation;
* hysteresis: a Preisach model of relays (straight centre line), a Dahl model (saturating
  branches), a Masing loop on a tanh backbone (saturating centre line);
* creep: one and two time constants by exact convolution, and Findley's power law
  J(t) ~ t^n by Boltzmann superposition.

Bridge conventions: ``lin`` - Eq. 5.2, V/V_ex = GF eps / 2; ``exact`` - the half bridge of the
thesis' unequal base resistances (108.5 and 84.5 kOhm, Table 4.5), whose slope is 1.56 % below
Eq. 5.2's: a calibration-level difference the diagnosis must not call ``gain``. Noise and
acquisition are the thesis rig's: gain 1 (Keithley, 5 V, 21 bits, +-0.1 V, bridge noise
-104.8 dB = 5.75 uV rms, Fig. 5.11) and gain 50 (oscilloscope, 2 V, 16 bits, +-0.8 V). The rig file
gives excitation and gain only. Truth is scored against the generator's own list of effects.

What is asserted (the same thresholds as ``docs/diagnosis.md``):
* single-effect records (24): none gets a cause that is not there (``none``,
  ``unexplained`` and the right cause are not wrong causes), all 24 are exactly right, and the 6
  records without an effect are ``none`` (not ``unexplained``);
* two-effect records (8): none gets a cause that is not there, at least 5 of 8 are
  named exactly, and all 8 name one of their two true causes (a miss is counted too);
* Findley creep on a stair is ``creep`` in its ``power_law`` form with its creep after 30 s within
  10 % and its exponent within 0.03 of the truth, and beside a gain ``creep`` + ``gain``; the lag
  plus delay is ``delay`` in its ``lag_delay`` form (lag + delay within 3 ms, the lag within a
  factor 2); the tanh saturation is ``nonlinearity`` in its ``with_offset`` form, |n2|, |n3| inside
  the map bound, and on the held-out part the extension is within 2 noise rms of the generator's
  noise-free record and removes at least 90 % of the baseline's error against it;
* records whose only difference is within the calibration tolerance (bridge convention, a 1 %
  gauge factor): no cause at all, and ``calibration`` carries the fitted sensitivity.
"""
from __future__ import annotations

import math
import zlib
from pathlib import Path

import numpy as np
import pytest

# ------------------------------------------------------------------ the generator (written apart)

E, GF = 2.3e9, -4.6741                   # the thesis' modulus [Pa] and design-2 gauge factor (5.2.2)
LS, LC, B, D, ECC = 0.019, 0.1445, 0.013, 0.013, 0.0065   # design 2 [m]: Ls, Lc, b, d, e (chapter 4)
I_SEC = B * D ** 3 / 12.0
STRAIN_PER_N = ECC * (3 * LS + 8 * LC) / (8 * E * I_SEC)    # Eq. 3.12: eps / F [1/N]
RIGS = {1: dict(excitation=5.0, gain=1.0, bits=21, rng=0.1, noise=5.75e-6, fs=100.0),
        50: dict(excitation=2.0, gain=50.0, bits=16, rng=0.8, noise=5.75e-6, fs=200.0)}
R_TOP, R_BOT = 108.5e3, 84.5e3


F_D, LOG_DEC = 21.3, 0.1094          # the clamped arm's mode: damped frequency [Hz], decrement (5.3)


def arm(t, f):
    """The clamped arm as the thesis measured it: a second-order mode of unit static gain at f_d
    21.3 Hz and logarithmic decrement 0.1094 (Eq. 3.25 for zeta), by scipy's lsim."""
    from scipy.signal import lsim
    zeta = LOG_DEC / math.sqrt(4 * math.pi ** 2 + LOG_DEC ** 2)
    wn = 2 * math.pi * F_D / math.sqrt(1 - zeta ** 2)
    return lsim(([wn ** 2], [1.0, 2 * zeta * wn, wn ** 2]), f - f[0], t)[1] + f[0]   # at rest at f[0]


def bridge_ratio(eps, convention):
    """V_o / V_ex for strain eps: Eq. 5.2 (``lin``) or the exact unequal half bridge (``exact``),
    balanced at zero strain; positive for a positive force (GF < 0, top gauge compressed)."""
    a = -GF * eps
    if convention == "lin":
        return a / 2.0
    rt, rb = R_TOP * (1 - a), R_BOT * (1 + a)
    return rb / (rt + rb) - R_BOT / (R_TOP + R_BOT)


def profile(kind, fs, seconds=30.0):
    t = np.arange(int(round(seconds * fs)) + 1) / fs
    if kind == "sine":                   # 0..12 N at 0.2 Hz
        return t, 6.0 * (1.0 - np.cos(2 * np.pi * 0.2 * t))
    if kind == "stair":                  # 2..12..2 N, holds of 2.7 s, smooth 0.3 s ramps
        levels = [2, 4, 6, 8, 10, 12, 10, 8, 6, 4, 2]
        dwell = seconds / len(levels)
        f = np.full(t.shape, float(levels[0]))
        for k in range(1, len(levels)):
            s = np.clip((t - k * dwell) / 0.3, 0, 1)
            f += (levels[k] - levels[k - 1]) * s * s * (3 - 2 * s)
        return t, f
    if kind == "sweep":                  # a chirp 0.1 -> 1 Hz, 0..12 N
        ph = 2 * np.pi * (0.1 * t + 0.5 * (0.9 / seconds) * t * t)
        return t, 6.0 * (1.0 - np.cos(ph))
    raise ValueError(kind)


def _lag(t, x, tau):
    """Exact first-order lag (time constant tau) of the input linear between samples."""
    h = t[1] - t[0]
    a = math.exp(-h / tau)
    b = 1 - tau / h * (1 - a)
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(1, x.size):
        y[k] = a * y[k - 1] + (1 - a) * x[k - 1] + b * (x[k] - x[k - 1])
    return y


def _fft_delay(t, x, d):
    n = x.size
    pad = np.concatenate([x, np.full(n, x[-1]), np.full(n, x[0])])   # no wrap of the end into the start
    f = np.fft.rfftfreq(pad.size, t[1] - t[0])
    y = np.fft.irfft(np.fft.rfft(pad - x[0]) * np.exp(-2j * np.pi * f * d), pad.size)[:n] + x[0]
    return y


def _relays(u, n=60):
    """Preisach: relays (alpha > beta) on a uniform triangle over 0..1, each +1 above alpha, -1 below beta."""
    a, b = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    keep = a > b + 1e-9
    a, b = a[keep], b[keep]
    s = np.where(u[0] >= 0.5 * (a + b), 1.0, -1.0)
    out = np.empty_like(u)
    for k, v in enumerate(u):
        s = np.where(v >= a, 1.0, np.where(v <= b, -1.0, s))
        out[k] = s.mean()
    return out


def _dahl(u, sigma):
    """Dahl: dz/du = sigma (1 - z sgn(du)), a loop with exponentially saturating branches."""
    z = np.empty_like(u)
    zk = 0.0
    for k in range(u.size):
        du = u[k] - u[k - 1] if k else 0.0
        for _ in range(4):
            zk += sigma * (du / 4) * (1 - zk * np.sign(du))
        z[k] = zk
    return z


def _masing(u, s):
    """Masing: backbone f(v) = s tanh(v / s); after a reversal at (u_r, y_r), y = y_r + 2 f((u - u_r) / 2)."""
    y = np.empty_like(u)
    ur, yr, d = u[0], s * math.tanh(u[0] / s), 0.0
    for k, v in enumerate(u):
        dk = np.sign(v - u[k - 1]) if k else 0.0
        if dk and d and dk != d:
            ur, yr = u[k - 1], y[k - 1]
        if dk:
            d = dk
        y[k] = yr + 2 * s * math.tanh((v - ur) / (2 * s))
    return y


def _power_creep(t, x, c, n, T=10.0):
    """Findley: each increment of x creeps by c ((t - t_k) / T)^n after it (Boltzmann superposition)."""
    dx = np.diff(x, prepend=x[0])
    kern = c * ((t - t[0]) / T) ** n
    return x + np.convolve(dx, kern)[: x.size]


def effect(cause, form, rng):
    """(function (t, x, xs) -> x', truth) for a cause in the named form at random parameters."""
    pm = lambda lo, hi: float(rng.choice([-1, 1]) * rng.uniform(lo, hi))   # noqa: E731
    if cause == "gain":
        g = 1 + pm(0.04, 0.1)
        return (lambda t, x, xs: g * x), {"gain": g}
    if cause == "offset_drift":
        a = pm(0.02, 0.05)
        if form == "linear":
            return (lambda t, x, xs: x + a * xs * t / t[-1]), {}
        if form == "exponential":
            tau = float(rng.uniform(15, 60))
            return (lambda t, x, xs: x + a * xs * (1 - np.exp(-t / tau)) / (1 - math.exp(-t[-1] / tau))), {"tau": tau}
        return (lambda t, x, xs: x + a * xs * np.sqrt(t / t[-1])), {}
    if cause == "delay":
        d = float(rng.uniform(0.015, 0.04))
        if form == "pure":
            return (lambda t, x, xs: _fft_delay(t, x, d)), {"delay": d}
        if form == "lag_delay":
            tau = float(rng.uniform(0.008, 0.02))
            return (lambda t, x, xs: _fft_delay(t, _lag(t, x, tau), d)), {"delay": d, "lag": tau}
        hold = 2 * d                          # sample-and-hold at 1 / (2 d): a mean latency of d
        return (lambda t, x, xs: x[np.maximum(np.searchsorted(t, np.floor(t / hold) * hold), 0)]), {"delay": d}
    if cause == "nonlinearity":
        q = pm(0.04, 0.08)
        if form == "quadratic":
            return (lambda t, x, xs: x * (1 + q * (x - x.min()) / xs)), {}
        if form == "cubic":
            def cub(t, x, xs):
                v = 2 * (x - x.min()) / xs - 1
                return x + abs(q) * xs * 0.5 * (v - v ** 3) * 0.8
            return cub, {}
        k = float(rng.uniform(0.5, 0.8))
        def sat(t, x, xs):
            v = 2 * (x - x.min()) / xs - 1
            return x.min() + 0.5 * xs * (1 + np.tanh(k * v) / math.tanh(k))
        return sat, {}
    if cause == "hysteresis":           # the loop part h(u), its straight trend on u removed (no gain change),
        #                                 turned to run counter-clockwise: the output lags (a passive loop)
        w = float(rng.uniform(0.05, 0.1))
        if form == "preisach":
            h = lambda u: _relays(u)                            # noqa: E731
        elif form == "dahl":
            sg = float(rng.uniform(4, 8))
            h = lambda u: _dahl(u, sg)                          # noqa: E731
        else:
            s = float(rng.uniform(0.3, 0.5))
            h = lambda u: _masing(u, s)                         # noqa: E731

        def loop(t, x, xs):
            u = (x - x.min()) / xs
            z = h(u)
            z = z - np.polyval(np.polyfit(u, z, 1), u)
            area = 0.5 * float(np.sum(u[:-1] * z[1:] - u[1:] * z[:-1]))     # > 0: counter-clockwise
            return x + np.sign(area or 1.0) * w * xs * z / max(float(np.ptp(z)), 1e-12)
        return loop, {"width": w}
    if cause == "creep":
        if form == "one":
            c, tau = float(rng.uniform(0.03, 0.07)), float(rng.uniform(0.8, 3.0))
            return (lambda t, x, xs: (1 - c) * x + c * _lag(t, x, tau)), {}
        if form == "two":
            c1, c2 = float(rng.uniform(0.02, 0.04)), float(rng.uniform(0.02, 0.04))
            t1, t2 = float(rng.uniform(0.3, 0.8)), float(rng.uniform(2.0, 5.0))
            return (lambda t, x, xs: (1 - c1 - c2) * x + c1 * _lag(t, x, t1) + c2 * _lag(t, x, t2)), {}
        c, n = float(rng.uniform(0.03, 0.06)), float(rng.uniform(0.2, 0.35))
        return (lambda t, x, xs: _power_creep(t, x, c, n)), {"c": c, "n": n, "T": 10.0}
    raise ValueError(cause)


#: (name, causes, forms, profile, rig gain, bridge convention): 24 single-effect records
SINGLES = [
    ("gain_a", ["gain"], ["-"], "sine", 1, "lin"), ("gain_b", ["gain"], ["-"], "stair", 50, "exact"),
    ("gain_c", ["gain"], ["-"], "sweep", 1, "exact"),
    ("drift_lin", ["offset_drift"], ["linear"], "sine", 50, "lin"),
    ("drift_exp", ["offset_drift"], ["exponential"], "sine", 1, "exact"),
    ("drift_sqrt", ["offset_drift"], ["sqrt"], "stair", 1, "lin"),
    ("delay_pure", ["delay"], ["pure"], "sweep", 1, "lin"),
    ("delay_lag", ["delay"], ["lag_delay"], "sweep", 50, "exact"),
    ("delay_hold", ["delay"], ["hold"], "sweep", 1, "exact"),
    ("nl_quad", ["nonlinearity"], ["quadratic"], "sine", 1, "lin"),
    ("nl_cubic", ["nonlinearity"], ["cubic"], "sine", 50, "exact"),
    ("nl_tanh", ["nonlinearity"], ["tanh"], "stair", 1, "exact"),
    ("hyst_preisach", ["hysteresis"], ["preisach"], "sine", 1, "lin"),
    ("hyst_dahl", ["hysteresis"], ["dahl"], "sweep", 50, "exact"),
    ("hyst_masing", ["hysteresis"], ["masing"], "sine", 1, "exact"),
    ("creep_one", ["creep"], ["one"], "stair", 1, "lin"),
    ("creep_two", ["creep"], ["two"], "stair", 50, "exact"),
    ("creep_power", ["creep"], ["power"], "stair", 1, "exact"),
    ("none_sine", [], [], "sine", 1, "lin"), ("none_stair", [], [], "stair", 50, "lin"),
    ("none_sweep", [], [], "sweep", 1, "lin"),
    ("cal_bridge", [], [], "sine", 1, "exact"), ("cal_bridge50", [], [], "stair", 50, "exact"),
    ("cal_gf", ["calibration"], ["-"], "sine", 1, "exact"),
]
#: two effects each (8)
PAIRS = [
    ("delay+creep", ["delay", "creep"], ["pure", "one"], "stair", 1, "lin"),
    ("gain+delay", ["gain", "delay"], ["-", "lag_delay"], "sweep", 1, "exact"),
    ("hysteresis+creep", ["hysteresis", "creep"], ["preisach", "one"], "stair", 1, "lin"),
    ("nonlinearity+creep", ["nonlinearity", "creep"], ["quadratic", "two"], "stair", 50, "lin"),
    ("offset_drift+hysteresis", ["offset_drift", "hysteresis"], ["exponential", "masing"], "sine", 1, "lin"),
    ("gain+creep", ["gain", "creep"], ["-", "power"], "stair", 1, "exact"),
    ("offset_drift+delay", ["offset_drift", "delay"], ["linear", "pure"], "sweep", 50, "lin"),
    ("nonlinearity+delay", ["nonlinearity", "delay"], ["cubic", "hold"], "sweep", 1, "lin"),
]


def make(tmp: Path, spec, seed: int = 0):
    """Write the record of ``spec`` (a row of SINGLES / PAIRS) -> (csv path, set of true causes)."""
    name, causes, forms, prof, setup, conv = spec
    rng = np.random.default_rng(zlib.crc32(name.encode()) + seed)
    rig = RIGS[setup]
    t, f = profile(prof, rig["fs"])
    ratio = bridge_ratio(STRAIN_PER_N * arm(t, f), conv)
    xs = float(np.ptp(ratio))
    truth = set()
    for c, form in zip(causes, forms):
        if c == "calibration":            # a 1 % gauge-factor difference: inside the thesis' scatter
            ratio = ratio * 1.01
            continue
        fn, _ = effect(c, form, rng)
        ratio = fn(t, ratio, xs)
        truth.add(c)
    clean = rig["excitation"] * ratio * rig["gain"]       # the noise-free record: what a gain is scored against
    v = rig["excitation"] * (ratio + rig["noise"] / rig["excitation"] * rng.standard_normal(t.size)) * rig["gain"]
    lsb = 2 * rig["rng"] / 2 ** rig["bits"]
    v = np.clip(np.round(np.clip(v, -rig["rng"], rig["rng"]) / lsb), -2 ** (rig["bits"] - 1),
                2 ** (rig["bits"] - 1) - 1) * lsb
    f_rec = f + 2e-3 * rng.standard_normal(t.size)
    csv = tmp / f"{name.replace('+', '_')}.csv"
    np.save(tmp / f"{csv.stem}.clean.npy", clean)
    np.savetxt(csv, np.column_stack([t, f_rec, v]), delimiter=",", header="time,force,voltage",
               comments="", fmt=("%.6f", "%.6f", "%.10g"))
    (tmp / f"{csv.stem}.toml").write_text(
        'setup = "bench"\nsensor = "design2"\n\n[columns]\ntime = "time"\nforce = "force"\n'
        f'voltage = "voltage"\n\n[readout]\nexcitation = {rig["excitation"]}\ngain = {rig["gain"]}\n')
    return csv, truth


def score(truth: set, cause: str) -> dict:
    """hit: the named causes are the truth; wrong: the names that are not there."""
    named = set() if cause in ("none", "unexplained") else set(cause.split("+"))
    return {"hit": named == truth, "wrong": sorted(named - truth), "missed": sorted(truth - named)}


def against_truth(csv: Path, d) -> dict:
    """The diagnosis ``d`` of the record ``csv`` scored on its held-out part against the generator's
    noise-free record (``make`` writes it beside the csv): baseline and extension rms errors [V], the
    gain 1 - rmse_e / rmse_b, and the extension's error in noise rms of the record."""
    clean = np.load(csv.with_name(f"{csv.stem}.clean.npy"))
    h = d.heldout_mask
    rb = float(np.sqrt(np.mean((d.baseline_pred[h] - clean[h]) ** 2)))
    re = float(np.sqrt(np.mean((d.extended_pred[h] - clean[h]) ** 2)))
    return {"rmse_baseline": rb, "rmse_extended": re, "gain": 1.0 - re / rb if rb > 0 else 0.0,
            "rmse_noise": re / float(d.noise)}


# ------------------------------------------------------------------ the tests

MAX_WRONG_SINGLES = 0       # of 24 (before the Findley form on the calibration's instantaneous response: 1)
#: of 24: the effect named alone, or nothing on the 6 records without one (before the nonlinearity's
#: with_offset form: 23, the tanh saturation unexplained)
MIN_EXACT_SINGLES = 24
#: of 8 (before: 1, a gain with Findley creep on a stair named hysteresis: docs/diagnosis.md)
MAX_WRONG_PAIRS = 0
MIN_EXACT_PAIRS = 5         # of 8: both causes named, nothing else
MIN_ONE_TRUE_PAIRS = 8      # of 8: at least one of the two true causes named
MIN_MEDIAN_GAIN = 0.5       # median held-out gain over the records with an effect


@pytest.fixture(scope="module")
def singles(tmp_path_factory):
    from flexfmu.diagnosis.api import fit
    from flexfmu.sensing.measurement import read
    tmp = tmp_path_factory.mktemp("precision")
    out = {}
    for spec in SINGLES:
        csv, truth = make(tmp, spec)
        d = fit(read(csv))
        j = d.as_json()
        j["against_truth"] = against_truth(csv, d)
        out[spec[0]] = (truth, j)
        print(spec[0], sorted(truth), "->", j["cause"], f"gain {j['gain']:.3f}",
              f"against truth {j['against_truth']['gain']:.3f}", j.get("parameters"))
    return out


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    from flexfmu.diagnosis.api import fit
    from flexfmu.sensing.measurement import read
    tmp = tmp_path_factory.mktemp("precision_pairs")
    out = {}
    for spec in PAIRS:
        csv, truth = make(tmp, spec)
        out[spec[0]] = (truth, fit(read(csv)).as_json())
        print(spec[0], sorted(truth), "->", out[spec[0]][1]["cause"], f"gain {out[spec[0]][1]['gain']:.3f}",
              out[spec[0]][1].get("parameters"))
    return out


def test_the_generator_is_not_the_project_chain():
    """The two conventions differ by the unequal resistances' 1.56 %; the strain per newton is the
    thesis' Eq. 3.12 number (about 25 mV at 12 N and 5 V, the thesis measured 24.55 mV)."""
    eps = STRAIN_PER_N * 12.0
    assert 5.0 * bridge_ratio(eps, "lin") == pytest.approx(24.55e-3, rel=0.05)
    slope = bridge_ratio(1e-7, "exact") / bridge_ratio(1e-7, "lin")
    assert slope == pytest.approx(4 * R_TOP * R_BOT / (R_TOP + R_BOT) ** 2, rel=1e-4)
    assert 0.98 < slope < 0.99


@pytest.mark.slow
def test_single_effect_records_get_no_cause_that_is_not_there(singles):
    wrong = {k: (sorted(tr), j["cause"]) for k, (tr, j) in singles.items() if score(tr, j["cause"])["wrong"]}
    assert len(wrong) <= MAX_WRONG_SINGLES, wrong
    # misses count too: the effect named alone (or nothing where there is none)
    exact = [k for k, (tr, j) in singles.items() if score(tr, j["cause"])["hit"]]
    assert len(exact) >= MIN_EXACT_SINGLES, sorted(set(singles) - set(exact))
    assert float(np.median([j["gain"] for tr, j in singles.values() if tr])) >= MIN_MEDIAN_GAIN
    # every single with an effect is scored against the generator's noise-free record too: the
    # extension is closer to it on the held-out part than the baseline (against_truth gain > 0)
    worse = {k: j["against_truth"] for k, (tr, j) in singles.items() if tr and not j["against_truth"]["gain"] > 0}
    assert not worse, worse
    # the 6 records without an effect are `none`, not `unexplained` (before the ranking on the pooled
    # 5-fold: none_sweep was `unexplained`)
    assert {k: j["cause"] for k, (tr, j) in singles.items() if not tr} == {k: "none" for k, (tr, _) in singles.items()
                                                                           if not tr}


@pytest.mark.slow
def test_calibration_level_differences_are_notes_not_causes(singles):
    for k in ("cal_bridge", "cal_bridge50", "cal_gf", "none_sine", "none_stair"):
        tr, j = singles[k]
        assert j["cause"] == "none", (k, j["cause"])
        cal = j["calibration"]
        assert cal["within_tolerance"] and cal["applied"], (k, cal)
        assert abs(cal["sensitivity"] - 1) <= cal["tolerance"] == pytest.approx(0.0173)
    # the record's gauge factor 1 % above the rig's (the bridge the replay's own)
    assert singles["cal_gf"][1]["calibration"]["sensitivity"] == pytest.approx(1.01, abs=0.004)
    # Eq. 5.2's bridge is 1.56 % more sensitive than the unequal exact half bridge the replay uses
    assert singles["none_sine"][1]["calibration"]["sensitivity"] == pytest.approx(1.0156, abs=0.004)


@pytest.mark.slow
def test_two_effect_records_get_no_cause_that_is_not_there(pairs):
    answers = {k: (sorted(tr), j["cause"]) for k, (tr, j) in pairs.items()}
    wrong = {k: a for k, a in answers.items() if score(pairs[k][0], a[1])["wrong"]}
    assert len(wrong) <= MAX_WRONG_PAIRS, wrong
    # and the misses: both named exactly on half, at least one true cause on 7 of 8
    exact = [k for k, (tr, j) in pairs.items() if score(tr, j["cause"])["hit"]]
    one = [k for k, (tr, j) in pairs.items() if set(tr) - set(score(tr, j["cause"])["missed"])]
    assert len(exact) >= MIN_EXACT_PAIRS and len(one) >= MIN_ONE_TRUE_PAIRS, answers
    assert float(np.median([j["gain"] for _, j in pairs.values()])) >= MIN_MEDIAN_GAIN


@pytest.mark.slow
def test_a_named_pair_holds_on_the_blocked_k_fold(pairs):
    """Every named pair passed the k-fold of its second given its first: 5 blocks, the pooled
    held-out error by the threshold, the F test at p < 1e-3, at most 2 of 5 blocks failed; and the
    chosen cause's k-fold blocks cover the record, each held out once."""
    named = 0
    for k, (tr, j) in pairs.items():
        if "+" not in j["cause"]:
            continue
        named += 1
        kt = j["pair_folds"]["kfold"]
        assert kt["passes"] and kt["k"] == 5 and kt["blocks_failed"] <= 2, (k, kt)
        assert kt["f_test"]["p"] < 1e-3
        assert kt["pooled_mse_smaller"] - kt["pooled_mse_larger"] > kt["threshold"]
        spans = [b["span"] for b in j["kfold"]["blocks"]]
        assert len(spans) == 5 and all(a[1] < b[0] for a, b in zip(spans, spans[1:])), (k, spans)
        assert j["kfold"]["gain"] > 0.5, (k, j["kfold"])
    assert named >= MIN_EXACT_PAIRS


@pytest.mark.slow
def test_every_named_cause_carries_its_folds_and_calibration(singles):
    """Each named cause reports both blocks in time (``folds``), the k-fold's five blocks
    (``kfold``) and the calibration note; gains scored on the blocks are those of the written spans;
    the single cause passed its k-fold check (``head_checks``' last try holds)."""
    for k, (tr, j) in singles.items():
        assert "calibration" in j and 0 < j["calibration"]["tolerance"] < 0.05
        if j["cause"] not in ("none", "unexplained"):
            spans = [f["span"] for f in j["folds"]]
            assert len(spans) == 2 and spans[0][0] > spans[1][1], (k, spans)     # tail, then head
            assert j["folds"][0]["gain"] == pytest.approx(j["gain"], abs=1e-9)
            kb = j["kfold"]["blocks"]
            assert len(kb) == 5 and kb[0]["span"][0] == 0.0, (k, kb)
            assert j["head_checks"][-1]["holds"], (k, j["head_checks"])


@pytest.mark.slow
def test_every_single_is_ranked_on_the_pooled_k_fold(singles):
    """The ranking is made on the pooled out-of-fold error of the blocked 5-fold (issue 17 item 5):
    every single candidate's row says what it was scored on; each one refitted carries its five
    per-block gains; a named single's score is its pooled k-fold gain 1 - rmse_e / rmse_b over all
    samples (``kfold``: the same out-of-fold prediction), its block gains are the k-fold blocks',
    and it is worse than the baseline on at most 2 of the 5 blocks."""
    for k, (tr, j) in singles.items():
        assert j["ranking_basis"]["k"] == 5, (k, j["ranking_basis"])
        rows = {r["cause"]: r for r in j["ranking"] if "+" not in r["cause"]}
        assert len(rows) >= 7, (k, sorted(rows))            # none and every single candidate
        for c, r in rows.items():
            assert r["scored_on"] in ("pooled 5-fold", "held-out tail (not refitted)"), (k, c, r)
            if r["scored_on"] == "pooled 5-fold" and c != "none":
                assert len(r["block_gains"]) == 5, (k, c, r)
            if r["scored_on"] != "pooled 5-fold":
                assert r.get("not_physical"), (k, c, r)     # only a fit that is not physical is not refitted
        c = j["cause"]
        if c not in ("none", "unexplained") and "+" not in c:
            r = rows[c]
            assert r["score"] == pytest.approx(j["kfold"]["gain"], abs=2e-6), (k, r, j["kfold"])
            assert r["block_gains"] == pytest.approx([b["gain"] for b in j["kfold"]["blocks"]], abs=2e-6)
            assert r["blocks_failed"] <= 2, (k, r)


def _truth(name, cause, form):
    """The parameters ``effect`` drew for the record ``name`` (its first effect: the same draws as ``make``)."""
    return effect(cause, form, np.random.default_rng(zlib.crc32(name.encode())))[1]


@pytest.mark.slow
def test_findley_creep_is_named_creep_in_its_power_law_form(singles, pairs):
    """Findley's creep (each increment creeps by c (t / 10 s)^n) on a stair is ``creep``, form
    ``power_law``, its creep after a load held for the record (30 s) within 10 % of c 3^n and its
    exponent within 0.03 of n; beside a gain, the two are named (before, both were
    ``hysteresis``: the creep forms kept a unity static gain, docs/diagnosis.md)."""
    tr, j = singles["creep_power"]
    assert j["cause"] == "creep" and j["parameters"]["form"] == "power_law", (j["cause"], j["parameters"])
    d = _truth("creep_power", "creep", "power")
    assert j["parameters"]["amplitude"] == pytest.approx(d["c"] * (30.0 / d["T"]) ** d["n"], rel=0.1)
    assert j["parameters"]["exponent"] == pytest.approx(d["n"], abs=0.03)
    tr, j = pairs["gain+creep"]
    assert set(j["cause"].split("+")) == {"gain", "creep"}, j["cause"]
    assert j["parameters"]["form"] == "power_law", j["parameters"]


@pytest.mark.slow
def test_a_lag_plus_delay_is_named_in_its_lag_delay_form(singles):
    """A first-order lag (8.0 ms) before a 34.4 ms delay, on a gain-50 sweep: ``delay`` in the
    ``lag_delay`` form (the nested F test on the fitting part), the lag plus the delay within 3 ms
    of the truth's and the lag within a factor 2 of it (the two trade against each other on a
    sweep up to 1 Hz; docs/diagnosis.md)."""
    tr, j = singles["delay_lag"]
    p = j["parameters"]
    assert j["cause"] == "delay" and p["form"] == "lag_delay", (j["cause"], p)
    d = _truth("delay_lag", "delay", "lag_delay")
    assert p["delay"] + p["lag"] == pytest.approx(d["delay"] + d["lag"], abs=3e-3)
    assert 0.5 * d["lag"] < p["lag"] < 2.0 * d["lag"]
    # and a pure delay is named in its pure form: its lag would remove under LAG_MIN_EXCESS_GAIN of
    # the pure form's error beyond noise (candidates.form_unresolved; before: lag_delay, lag 1.3 ms)
    tr, j = singles["delay_pure"]
    assert j["cause"] == "delay" and j["parameters"]["form"] == "pure", (j["cause"], j["parameters"])


@pytest.mark.slow
def test_a_tanh_saturation_is_named_nonlinearity_in_its_offset_form(singles):
    """A tanh about the record's mid-span (the generator's ``sat``: 2-12 N on a stair, exact bridge)
    is, about zero strain, a cubic with a constant term: ``nonlinearity`` in its ``with_offset``
    form (before it, ``unexplained``: the map through zero left 2.6e-4 V against the baseline's
    3.4e-4 V), |n2|, |n3| inside MAP_BOUND, and the extended model within 2 noise rms of the
    generator's noise-free record on the held-out part, 90 % of the baseline's error there removed
    (docs/diagnosis.md, Forms of one cause)."""
    from flexfmu.diagnosis.bench.candidates import MAP_BOUND
    tr, j = singles["nl_tanh"]
    p = j["parameters"]
    assert j["cause"] == "nonlinearity" and p["form"] == "with_offset", (j["cause"], p)
    assert max(abs(p["n2"]), abs(p["n3"])) < MAP_BOUND
    t = j["against_truth"]
    assert t["gain"] >= 0.9 and t["rmse_noise"] <= 2.0, t
