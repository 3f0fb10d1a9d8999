"""Issue 10 item 1: the replay's readout comes from the record, not from the Keithley defaults.

A record made with the thesis' oscilloscope set-up (``[readout] excitation = 2.0, gain = 50.0``)
peaks near 0.5 V. The replay used to clip it at the default ADC range of 0.1 V, so the baseline
was wrong by a factor of about 4, the cause was ``gain`` whatever the effect, and no extension
could fix it. Here every cause the project names is hidden once in a gain-1 record (5 V
excitation, the Keithley) and once in a gain-50 record (2 V, the oscilloscope) with the same
effect; both must get the same cause and the same held-out gain.

The records come from an INDEPENDENT generator written here, not from the project's FMU chain
or candidates: the thesis chain force -> bridge ratio through one constant sensitivity
(``beam.sensitivity`` used only as a number, Eqs. 5.1-5.4: a static arm, Eq. 5.2 bridge), then
this file's own implementation of the effect, white noise, the readout scaling
``excitation * gain``, and a clipping, quantising ADC; written as CSV + rig TOML per
shared/spec/measured-data.md. The rig files give only excitation and gain (and the gauges'
equal base resistances, which make the project's exact bridge equal to Eq. 5.2): the ADC
range, bits and sample rate must come from the record.
"""
from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from independent_bench import backlash, first_order  # the generator's own effect models

from flexfmu.diagnosis.bench.candidates import BENCH_CAUSES
from flexfmu.diagnosis.api import run_diagnosis
from flexfmu.sensing import beam
from flexfmu.sensing.measurement import read

#: bridge output per volt of excitation per newton at the motor [1/N]: a plain number from here on
S1 = beam.sensitivity(beam.PRESETS["design2"], 1.0)
NOISE_REL = 1e-3       # white noise rms as a fraction of the effect-free bridge ratio's span (~4x the thesis)
FORCE_NOISE = 2e-3     # load-cell noise [N] rms on the recorded force
#: the two acquisition set-ups of the thesis: (excitation [V], gain, ADC range [V], ADC bits)
SETUPS = {1: (5.0, 1.0, 0.1, 21), 50: (2.0, 50.0, 0.8, 16)}


# ------------------------------------------------------------------ the independent generator

def _raised(t, t0, width):
    """0 before t0, 1 after t0 + width, a raised cosine between."""
    s = np.clip((t - t0) / width, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * s))


def force_profile(kind, t):
    if kind == "sine":                        # 0-12 N at 0.2 Hz, starting at 0 with zero slope
        return 6.0 * (1.0 - np.cos(2 * np.pi * 0.2 * t))
    levels = [2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 10.0, 8.0, 6.0, 4.0, 2.0]
    if kind == "stair":                       # 2-12-2 N, 5 s a level, 0.4 s raised-cosine ramps
        f = np.full(t.shape, levels[0])
        for k in range(1, len(levels)):
            f = f + (levels[k] - levels[k - 1]) * _raised(t, 5.0 * k, 0.4)
        return f
    if kind == "steps":                       # sharp steps (one sample) every 2 s, to excite a mode
        k = np.clip(np.floor(t / 2.0).astype(int), 0, len(levels) - 1)
        return np.asarray(levels)[k]
    raise ValueError(kind)






def second_order(t, x, f_n, zeta):
    """x through w^2 / (s^2 + 2 zeta w s + w^2): exact discretisation for x held between samples."""
    from scipy.linalg import expm
    w = 2 * np.pi * f_n
    A = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    B = np.array([0.0, w * w])
    h = t[1] - t[0]
    M = expm(np.block([[A, B[:, None]], [np.zeros((1, 3))]]) * h)
    Ad, Bd = M[:2, :2], M[:2, 2]
    s = np.array([x[0], 0.0])
    y = np.empty_like(x)
    for k in range(x.size):
        y[k] = s[0]
        s = Ad @ s + Bd * x[k]
    return y


#: cause -> (force profile, sample rate [Hz], length [s], effect on the bridge ratio x(t))
EFFECTS = {
    "gain": ("sine", 100.0, 20.0, lambda t, x, xs: 0.93 * x),
    "offset_drift": ("sine", 100.0, 20.0, lambda t, x, xs: x + xs * (0.01 + 0.0015 * t)),
    "delay": ("sine", 100.0, 20.0, lambda t, x, xs: np.interp(t - 0.02, t, x)),
    "nonlinearity": ("sine", 100.0, 20.0, lambda t, x, xs: x + 0.06 * x * x / xs),
    "hysteresis": ("sine", 100.0, 20.0, lambda t, x, xs: 0.88 * x + 0.12 * backlash(x, 0.08 * xs)),
    "creep": ("stair", 100.0, 55.0, lambda t, x, xs: 0.95 * x + 0.05 * first_order(t, x, 2.0)),
    "resonance": ("steps", 500.0, 20.0, lambda t, x, xs: second_order(t, x, 8.0, 0.03)),
}


def make_record(tmp, cause, setup, seed):
    """Write ``tmp/NAME.csv`` + ``.toml`` with ``cause`` hidden in it, made with the set-up 1 or 50."""
    profile, fs, T, effect = EFFECTS[cause]
    excitation, gain, adc_range, adc_bits = SETUPS[setup]
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(T * fs)) + 1) / fs
    f = force_profile(profile, t)
    x = S1 * f                                  # bridge output / excitation, Eq. 5.2 with a static arm
    xs = float(np.ptp(x))
    x = effect(t, x, xs) + NOISE_REL * xs * rng.standard_normal(t.size)
    v = excitation * gain * x
    lsb = 2 * adc_range / 2 ** adc_bits
    v = np.clip(np.round(np.clip(v, -adc_range, adc_range) / lsb), -2 ** (adc_bits - 1),
                2 ** (adc_bits - 1) - 1) * lsb
    f_rec = f + (FORCE_NOISE * rng.standard_normal(t.size) if profile != "steps" else 0.0)
    name = f"{cause}_g{setup}"
    csv = tmp / f"{name}.csv"
    with open(csv, "w") as fh:
        fh.write("time,force,voltage\n")
        for row in zip(t, f_rec, v):
            fh.write("%.6f,%.6f,%.9g\n" % row)
    (tmp / f"{name}.toml").write_text(
        'setup = "bench"\nsensor = "design2"\n\n[columns]\ntime = "time"\nforce = "force"\n'
        'voltage = "voltage"\n\n[readout]\n'
        f"excitation = {excitation}\ngain = {gain}\nr_top = 100e3\nr_bottom = 100e3\n")
    return csv


def heldout_gain(out, m):
    """1 - rmse(extended) / rmse(baseline) on the held-out last 30 %, from the written CSVs."""
    base = np.loadtxt(out / "baseline.csv", delimiter=",", skiprows=1)
    ext = np.loadtxt(out / "extended.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(base[:, 0], m.t, rtol=0, atol=1e-9)
    held = m.t > m.t[0] + 0.7 * (m.t[-1] - m.t[0])
    rb = float(np.sqrt(np.mean((m.y[held] - base[held, 1]) ** 2)))
    re = float(np.sqrt(np.mean((m.y[held] - ext[held, 1]) ** 2)))
    return 1.0 - re / rb, base[:, 1], int(held.sum())


# ------------------------------------------------------------------ the tests

def _tolerance(g1, g50, n_held):
    """How far the two held-out gains may differ: the noise of two independent records.

    g = 1 - rmse_e / rmse_b with rmse_e about the noise rms; the rms of N_h white samples has a
    relative standard deviation 1/sqrt(2 N_h), so each g scatters by (1 - g)/sqrt(2 N_h) and their
    difference by (1 - g)/sqrt(N_h). Four of those, plus 0.005 for the fitted parameters (fitted on
    the other 70 %, so their share is smaller than the scoring's) and the ADC steps (the scope's
    24 uV step is 1/20 of its noise rms, a 1e-4 change of the noise power).
    """
    return 4.0 * (1.0 - min(g1, g50)) / math.sqrt(n_held) + 0.005


def _replay_readout(path):
    return tomllib.loads(path.read_text())["components"]["readout"]["parameters"]


@pytest.mark.slow
@pytest.mark.parametrize("cause", BENCH_CAUSES)
def test_gain_1_and_gain_50_get_the_same_diagnosis(tmp_path, fmu_dir, cause):
    seed = 1000 + BENCH_CAUSES.index(cause)
    got = {}
    for setup in (1, 50):
        csv = make_record(tmp_path, cause, setup, seed + 17 * setup)    # independent noise per record
        m = read(csv)
        out = tmp_path / f"out{setup}"
        _, result = run_diagnosis(m, out, fmu_dir=fmu_dir, plots=False)
        j = json.loads((out / "diagnosis.json").read_text())
        g, base, n_held = heldout_gain(out, m)          # from the written CSVs, not diagnosis.json
        assert j["gain"] == pytest.approx(g, abs=1e-9)
        # the baseline is not clipped: its range holds the record, its peak is the record's to the effect
        ro, ro_ext = _replay_readout(out / "baseline.toml"), _replay_readout(out / "extended.toml")
        acquisition = ("excitation", "gain", "adc_range", "adc_bits", "sample_rate", "noise_db")
        assert {k: ro[k] for k in acquisition} == {k: ro_ext[k] for k in acquisition}
        assert (ro["excitation"], ro["gain"]) == SETUPS[setup][:2] and ro["noise_db"] <= -300
        y_max = float(np.max(np.abs(m.y)))
        assert ro["adc_range"] >= y_max
        assert np.max(np.abs(base)) < 0.999 * ro["adc_range"]
        assert np.max(np.abs(base)) == pytest.approx(y_max, rel=0.1)
        # the replay's step is not coarser than the record's ADC step, its rate is the record's
        lsb_record = 2 * SETUPS[setup][2] / 2 ** SETUPS[setup][3]
        assert 0 < 2 * ro["adc_range"] / 2 ** ro["adc_bits"] <= lsb_record * (1 + 1e-6)
        assert ro["sample_rate"] == pytest.approx(EFFECTS[cause][1], rel=1e-9)
        got[setup] = (j["cause"], g, n_held)
    (c1, g1, n_h), (c50, g50, _) = got[1], got[50]
    assert c1 == c50 == cause, got
    assert g1 > 0.3 and g50 > 0.3, got
    assert abs(g1 - g50) <= _tolerance(g1, g50, n_h), got


def test_rig_readout_keys_are_taken_and_never_narrower_than_the_record(tmp_path):
    from flexfmu.diagnosis.bench import replay
    csv = make_record(tmp_path, "gain", 50, 5)
    m = read(csv)
    r = replay.bench_readout(m, replay.bench_grid(m))
    assert r.source["adc_range"].startswith("record") and r.adc_range >= np.max(np.abs(m.y))
    assert r.record_step == pytest.approx(2 * 0.8 / 2 ** 16, rel=1e-6) and r.lsb <= r.record_step
    assert r.sample_rate == pytest.approx(100.0, rel=1e-9)
    rig = csv.with_suffix(".toml")
    text = rig.read_text()
    rig.write_text(text + "adc_range = 0.8\nadc_bits = 16\nsample_rate = 50.0\nnoise_rms = 1e-3\n")
    r = replay.bench_readout(read(csv))
    assert (r.adc_range, r.adc_bits, r.sample_rate, r.noise_rms) == (0.8, 16, 50.0, 1e-3)
    assert set(r.source.values()) <= {"rig", "rig (at least the estimate)"}
    # a rig range narrower than the record (the Keithley's 0.1 V under a 0.5 V record): the record's
    rig.write_text(text + "adc_range = 0.1\n")
    r = replay.bench_readout(read(csv))
    assert r.adc_range == pytest.approx(np.max(np.abs(m.y))) and r.lsb <= r.record_step
    # the bits alone: the range is the record's step times 2**(bits-1)
    rig.write_text(text + "adc_bits = 16\n")
    r = replay.bench_readout(read(csv))
    assert r.adc_range == pytest.approx(0.8, rel=1e-6) and r.adc_bits == 16
    rig.write_text(text + "adc_bits = 12.5\n")
    with pytest.raises(Exception, match="adc_bits"):
        read(csv)


def test_record_step():
    from flexfmu.diagnosis.bench.replay import record_step
    rng = np.random.default_rng(3)
    y = 0.02 + 0.01 * rng.standard_normal(3000)
    text = lambda v: np.array(["%.9g" % x for x in v], float)    # noqa: E731 - the CSV's rounding
    assert record_step(text(y)) is None
    for q, gain in ((2 * 0.8 / 2 ** 16, 50.0), (2 * 0.1 / 2 ** 21, 1.0)):      # the scope, the Keithley
        assert record_step(text(np.round(gain * y / q) * q)) == pytest.approx(q, rel=1e-6)
