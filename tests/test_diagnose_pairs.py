"""Issue 10 items 2-4: creep and hysteresis told apart, two effects at once, and `unexplained`.

The records come from ``tests/independent_bench.py``: effects from model forms the project's
candidates do not have (Bouc-Wen with and without saturation, backlash, one- and two-term creep,
a quadratic, an interpolated delay, a periodic disturbance, a dead band, a rate term), through the
thesis' static arm and an ADC of its own. Short records (200 Hz). Gains that a test asserts are
recomputed from the written ``baseline.csv`` / ``extended.csv``.
"""
from __future__ import annotations

import json
import tomllib

import independent_bench as ib
import numpy as np
import pytest

from flexfmu.diagnosis.api import fit as diagnose
from flexfmu.diagnosis.api import run_diagnosis
from flexfmu.sensing.measurement import read


def _diag(tmp_path, name, causes, **kw):
    csv, truth = ib.make_record(tmp_path, name, causes, **kw)
    m = read(csv)
    return m, diagnose(m).as_json(), truth


# ------------------------------------------------------------------ item 2

@pytest.mark.parametrize("form,seed", [("creep1", 11), ("creep2", 12)])
def test_creep_on_a_stair_is_creep(tmp_path, form, seed):
    terms = [(0.05, 1.5)] if form == "creep1" else [(0.03, 0.5), (0.03, 3.0)]
    fx = (lambda t, x, xs: ib.creep(t, x, terms), {})
    _, j, _ = _diag(tmp_path, form, ["creep"], seed=seed, effects=[fx])
    assert j["cause"] == "creep", j["ranking"]
    assert j["signatures"]["relaxing"] >= 0.5 and j["gain"] > 0.5


@pytest.mark.parametrize("args, prof", [((0.3, 0.6, 0.2), "sine"), ((0.25, 0.4, -0.4), "sweep")])
def test_independent_bench_bouc_wen_runs_clockwise_and_is_not_hysteresis(tmp_path, args, prof):
    """A Bouc-Wen loop turned to run clockwise (``ib.bouc_wen_clockwise``: the output leads the
    input; the shoelace area of the loop is negative), which no passive material does, is not named
    hysteresis (issue 17: a fit is a finding only if it is physical; before, negative play weights
    fitted it). ``ib.bouc_wen`` itself runs counter-clockwise."""
    t = np.linspace(0, 10, 2001)
    x = 0.5 * (1 - np.cos(2 * np.pi * 0.2 * t))
    y = ib.bouc_wen_clockwise(x, 1.0, *args)
    sel = t > 5
    area = lambda y: 0.5 * float(np.sum(x[sel][:-1] * y[sel][1:] - x[sel][1:] * y[sel][:-1]))   # noqa: E731
    assert area(y) < 0 < area(ib.bouc_wen(x, 1.0, *args))
    fx = (lambda t, x, xs: ib.bouc_wen_clockwise(x, xs, *args), {})
    _, j, _ = _diag(tmp_path, "bw", ["hysteresis"], seed=21, prof=prof, effects=[fx])
    assert "hysteresis" not in j["cause"].split("+"), j["cause"]


def test_rate_independent_loop_at_several_rates_is_hysteresis(tmp_path):
    """A sweep (periods 6 s to 1 s): the loop area does not change with the rate."""
    fx = (lambda t, x, xs: 0.88 * x + 0.12 * ib.backlash(x, 0.07 * xs), {})
    _, j, _ = _diag(tmp_path, "backlash", ["hysteresis"], seed=31, prof="sweep", effects=[fx])
    assert j["cause"] == "hysteresis", j["ranking"]
    assert j["gain"] > 0.5


@pytest.mark.parametrize("freq", [0.15, 0.4])
def test_backlash_on_sines_of_two_rates_is_hysteresis(tmp_path, freq):
    fx = (lambda t, x, xs: 0.9 * x + 0.1 * ib.backlash(x, 0.08 * xs), {})
    _, j, _ = _diag(tmp_path, f"bl{freq}", ["hysteresis"], seed=41, freq=freq, effects=[fx])
    assert j["cause"] == "hysteresis", j["ranking"]


# ------------------------------------------------------------------ item 3

PAIRS = list(ib.PAIRS)


def _pair_effects(pair, seed):
    """Drawn effects, the hysteresis a backlash (a saturating Bouc-Wen inside a pair: a limit)."""
    rng = np.random.default_rng(seed)
    out = []
    for c in pair:
        if c == "hysteresis":
            w, r = float(rng.uniform(0.08, 0.15)), float(rng.uniform(0.04, 0.1))
            out.append((lambda t, x, xs, w=w, r=r: (1 - w) * x + w * ib.backlash(x, r * xs), {}))
        else:
            out.append(ib.draw(c, rng))
    return out


#: backlash with an offset drift on a sine (offset_drift+hysteresis, seed 53) was `unexplained` while the
#: candidates were ranked on the held-out tail: offset + drift = (0.0244 - 0.00166 t / s) of the span
#: crosses zero at 14.7 s, next to the 14 s split, so the tail carried almost none of it and every
#: candidate was worse than the baseline there. Ranked on the pooled blocked 5-fold (every block held
#: out once) it is named (docs/diagnosis.md, Cross-validation).
@pytest.mark.parametrize("pair", PAIRS, ids=["+".join(p) for p in PAIRS])
def test_two_effects_are_both_named(tmp_path, pair):
    seed = 51 + PAIRS.index(pair)
    _, j, truth = _diag(tmp_path, "_".join(pair), list(pair), seed=seed, noise_rel=1e-3,
                        effects=_pair_effects(pair, seed))
    assert set(j["cause"].split("+")) == set(pair), (j["cause"], j.get("pair_search"), truth)
    c = j["contributions"]
    a, b = j["cause"].split("+")
    assert set(c) == set(pair) and c[a] >= c[b] > 0.2
    assert j["gain"] > 0.5


def test_a_pair_runs_through_the_fmus_with_both_effects(tmp_path, fmu_dir):
    pair = ["offset_drift", "hysteresis"]
    csv, _ = ib.make_record(tmp_path, "od_h", pair, seed=3, noise_rel=1e-3, effects=_pair_effects(pair, 3))
    m = read(csv)
    out = tmp_path / "out"
    run_diagnosis(m, out, fmu_dir=fmu_dir, plots=False)
    j = json.loads((out / "diagnosis.json").read_text())
    assert set(j["cause"].split("+")) == set(pair)
    g = ib.heldout_gain(out, m)
    assert g > 0.5 and j["gain"] == pytest.approx(g, abs=1e-9)
    ext = tomllib.loads((out / "extended.toml").read_text())
    comps = ext["components"]
    assert "Hysteresis" in comps["sensor"]["fmu"]
    assert {"offset", "drift"} <= set(comps["readout"]["parameters"])


def test_a_small_creep_beside_a_backlash_at_high_noise_is_named(tmp_path):
    """A creep whose relaxation per hold (3.4 % of a 2 N step, 0.2 of the span) is ~2 noise rms
    at 3e-3 of the span: no single hold shows it, the held-out error beyond noise does."""
    c, tau, noise = 0.034, 2.1, 3e-3
    fx = [(lambda t, x, xs: 0.9 * x + 0.1 * ib.backlash(x, 0.09 * xs), {}),
          (lambda t, x, xs: ib.creep(t, x, [(c, tau)]), {})]
    assert c * 0.2 / noise < 3.0
    _, j, _ = _diag(tmp_path, "bl_cr", ["hysteresis", "creep"], seed=72, noise_rel=noise, effects=fx)
    assert set(j["cause"].split("+")) == {"hysteresis", "creep"}, (j["cause"], j.get("pair_search"))
    assert j["parameters"]["amplitude"] == pytest.approx(c, rel=0.3)


def test_the_replayed_input_noise_is_part_of_the_noise_floor(tmp_path):
    """The generator's arm is static, the replay's rings at 21.3 Hz with the recorded force's
    noise (2e-3 N): that share of the residual is noise no cause removes, not a second effect."""
    fx = (lambda t, x, xs: ib.creep(t, x, [(0.068, 1.12)]), {})
    _, j, _ = _diag(tmp_path, "cr_in", ["creep"], seed=73, noise_rel=1e-3, effects=[fx])
    assert j["cause"] == "creep", (j["ranking"], j.get("pair_search"))
    n = j["input_noise"]
    assert n["rms_input"] == pytest.approx(ib.FORCE_NOISE, rel=0.1)
    assert n["variance"] > 0.2 * (j["noise_rms"] ** 2 - n["variance"])   # a share the d2 estimator misses


def test_a_single_effect_is_not_made_a_pair(tmp_path):
    _, j, _ = _diag(tmp_path, "g", ["gain"], seed=61)
    assert j["cause"] == "gain" and "contributions" not in j


# ------------------------------------------------------------------ item 4

@pytest.mark.parametrize("cause", ["periodic", "dead_band", "rate"])
def test_nothing_explains_it(tmp_path, cause):
    _, j, _ = _diag(tmp_path, cause, [cause], seed=71)
    assert j["cause"] == "unexplained", j["ranking"]
    r = j["residual"]
    assert {"spectrum_peaks_hz", "corr_input", "corr_rate", "corr_abs_rate", "corr_integral",
            "drift_per_s", "loop_area_frac", "rms_noise"} <= set(r)
    assert r["rms_noise"] > 2
    if cause == "periodic":
        assert min(abs(f - 3.7) for f in r["spectrum_peaks_hz"]) < 0.3
    if cause == "rate":
        assert r["loop_area_frac"] is not None


def test_unexplained_report(tmp_path, fmu_dir):
    csv, _ = ib.make_record(tmp_path, "periodic", ["periodic"], seed=72)
    m = read(csv)
    out = tmp_path / "out"
    run_diagnosis(m, out, fmu_dir=fmu_dir, plots=True)
    j = json.loads((out / "diagnosis.json").read_text())
    assert j["cause"] == "unexplained" and j["gain"] == pytest.approx(0.0, abs=1e-12)
    text = (out / "report.md").read_text()
    assert "spectrum_peaks_hz" in text and "half of the excess" in text
