"""Issue 4: diagnose records whose effect comes from *other* models of the same physics.

The generator here is not the project's variant FMUs: backlash operators on the output with
their own thresholds and weights instead of the sensor's uniform Prandtl-Ishlinskii on the strain,
a two-term creep instead of one Prony term, a tanh saturation instead of a
polynomial, an exponential warm-up instead of a linear drift, a whole-sample shift instead of
an interpolated delay, a second-order sensor mode instead of the rig's. The diagnosis must still
name the effect and gain on held-out data (it is built for the physics, not the generator).
(A Bouc-Wen loop with strong saturation is not in this list: it mixes hysteresis with a
saturating nonlinearity, and neither single-effect candidate explains it well; see
docs/diagnosis.md.)
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from flexfmu.diagnosis.bench.candidates import BenchChain, Config
from flexfmu.diagnosis.api import fit as diagnose
from flexfmu.sensing import beam
from flexfmu.sensing import rig as bench
from flexfmu.sensing.measurement import read, write_bench

NOISE = 5.75e-6 * 10          # ten times the thesis' -104.8 dB


def _base(profile, fs, T):
    """Force and effect-free voltage sampled at fs from a 1 ms simulation of the rig (steps timed to 1 ms)."""
    tf = np.arange(int(T * 1000) + 1) / 1000.0
    f = bench.force_profile(profile, tf)
    y0 = BenchChain(tf, f, beam.PRESETS["design2"]).voltage(Config())
    k = int(round(1000 / fs))
    return tf[::k], f[::k], y0[::k]


def backlash_sum(y0, r=(0.015, 0.04, 0.09, 0.17), w=(0.05, 0.05, 0.04, 0.03)):
    """A rate-independent loop from the test's own play operators: thresholds off the project's grid
    (fractions of the output span), unequal weights, unity branch gain, plays relaxed at the start."""
    span = np.ptp(y0)
    out = (1.0 - sum(w)) * y0
    for ri, wi in zip(r, w):
        x = float(y0[0])
        col = np.empty_like(y0)
        for k, v in enumerate(y0):
            x = min(max(x, v - ri * span), v + ri * span)
            col[k] = x
        out = out + wi * col
    return out


def two_term_creep(t, y0, c=(0.03, 0.03), tau=(1.0, 6.0)):
    h = t[1] - t[0]
    y = (1 - sum(c)) * y0
    for ci, ti in zip(c, tau):
        a = np.exp(-h / ti)
        x = lfilter([1 - a], [1, -a], y0 - y0[0]) + y0[0]
        y = y + ci * x
    return y


def sensor_mode(t, y0, f_n=9.0, zeta=0.04):
    from scipy.signal import cont2discrete
    w = 2 * np.pi * f_n
    b, a, _ = cont2discrete(([w * w], [1, 2 * zeta * w, w * w]), t[1] - t[0], method="bilinear")
    return lfilter(np.ravel(b), a, y0 - y0[0]) + y0[0]


CASES = {
    "hysteresis": ("sine", 200.0, 20.0, lambda t, y0: backlash_sum(y0)),
    "creep": ("stair", 100.0, 55.0, two_term_creep),
    "nonlinearity": ("sine", 200.0, 20.0, lambda t, y0: 0.03 * np.tanh(y0 / 0.03)),
    "offset_drift": ("sine", 200.0, 20.0, lambda t, y0: y0 + 4e-4 * (1 - np.exp(-t / 15.0))),
    "delay": ("sine", 200.0, 20.0, lambda t, y0: np.concatenate((np.full(5, y0[0]), y0[:-5]))),
    "gain": ("sine", 200.0, 20.0, lambda t, y0: 0.94 * y0),
    "resonance": ("stair", 500.0, 20.0, sensor_mode),
}


#: known misses (docs/diagnosis.md, Limits); none since the drift candidate has its exponential form
#: (issue 17 item 4: the warm-up used to be named creep+delay)
_KNOWN_MISS: dict = {}


@pytest.mark.parametrize("cause", [pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=_KNOWN_MISS[c]))
                                   if c in _KNOWN_MISS else c for c in CASES])
def test_other_model_of_the_effect(tmp_path, cause):
    profile, fs, T, effect = CASES[cause]
    t, f, y0 = _base(profile, fs, T)
    y = effect(t, y0) + np.random.default_rng(5).standard_normal(t.size) * NOISE
    d = diagnose(read(write_bench(tmp_path, cause, t, f, y)))
    j = d.as_json()
    assert j["cause"] == cause, j["ranking"][:3]
    assert j["gain"] > 0.3
    if cause == "delay":
        assert j["parameters"]["delay"] == pytest.approx(5 / fs, rel=0.05)
        assert j["parameters"]["form"] == "pure"
    if cause == "offset_drift":          # the warm-up 4e-4 (1 - exp(-t / 15 s)) [V]: its form and constant
        assert j["parameters"]["form"] == "exponential"
        assert j["parameters"]["tau"] == pytest.approx(15.0, rel=0.3)
    if cause == "resonance":
        assert j["parameters"]["f_d"] == pytest.approx(9.0 * np.sqrt(1 - 0.04 ** 2), rel=0.05)


def test_jittered_time_stamps(tmp_path):
    """A record whose sample times jitter (a logger's time stamps): the replay interpolates."""
    rng = np.random.default_rng(9)
    t = np.arange(2001) / 200.0 + rng.uniform(-1e-3, 1e-3, 2001)
    t[0] = 0.0
    f = bench.force_profile("sine", t)
    truth = Config(sensor={"GF": beam.PRESETS["design2"].GF * 1.05})
    y = BenchChain(t, f, beam.PRESETS["design2"]).voltage(truth) + rng.standard_normal(t.size) * NOISE
    d = diagnose(read(write_bench(tmp_path, "jitter", t, f, y)))
    assert not d.grid.on_record
    assert d.cause == "gain" and d.parameters["gain"] == pytest.approx(1.05, rel=2e-3)


@pytest.mark.parametrize("cause", ["none", "gain"])
def test_noiseless_record(tmp_path, cause):
    """No noise at all, made at 0.1 ms and sampled at 200 Hz: the noise floor keeps 'none' honest."""
    tf = np.arange(200001) / 1e4
    f = bench.force_profile("sine", tf)
    g = 1.0 if cause == "none" else 1.02
    y = BenchChain(tf, f, beam.PRESETS["design2"]).voltage(Config(sensor={"GF": beam.PRESETS["design2"].GF * g}))
    d = diagnose(read(write_bench(tmp_path, cause, tf[::50], f[::50], y[::50])))
    assert d.cause == cause, d.ranking[:3]
