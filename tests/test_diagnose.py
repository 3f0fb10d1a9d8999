"""Issue 4: hidden effects found by ``diagnose`` from nothing but the record.

Each record is made by the bench co-simulation (FMUs on the fmpy master, tests/hidden_effects.py)
with the variant FMU or parameter that carries the effect, at random parameters in a realistic
range, on the thesis' input profiles (0.2 Hz sine, the period sweep, the stair) and at the
thesis' noise level (-104.8 dB) and ten times it. ``diagnose`` gets only the CSV and its TOML.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from hidden_effects import record

from flexfmu.diagnosis.api import fit as diagnose
from flexfmu.diagnosis.api import run_diagnosis
from flexfmu.sensing.measurement import read

#: relative tolerance of each fitted parameter against the truth (abs floor in the second slot)
TOL = {"gain": (0.01, 0), "offset": (0.1, 2e-5), "drift": (0.25, 2e-6), "delay": (0.1, 1e-3),
       "n2": (0.25, 0.01), "fraction": (0.15, 0), "span": (0.2, 0), "amplitude": (0.15, 0),
       "tau": (0.15, 0), "f_d": (0.03, 0), "log_decrement": (0.25, 0)}

CASES = [
    ("none", "sine", 1, 11), ("none", "sine", 10, 12), ("none", "sweep", 1, 13),
    ("gain", "sine", 1, 21), ("gain", "sine", 10, 22), ("gain", "sweep", 10, 23),
    ("offset_drift", "sine", 1, 31), ("offset_drift", "sine", 10, 32), ("offset_drift", "sweep", 1, 33),
    ("delay", "sine", 1, 41), ("delay", "sine", 10, 42), ("delay", "sweep", 10, 43),
    ("nonlinearity", "sine", 1, 51), ("nonlinearity", "sine", 10, 52), ("nonlinearity", "sweep", 1, 53),
    ("hysteresis", "sine", 1, 61), ("hysteresis", "sine", 10, 62), ("hysteresis", "sweep", 10, 63),
    ("creep", "sine", 1, 71), ("creep", "stair", 10, 72), ("creep", "sweep", 1, 73),
    ("resonance", "stair", 1, 81), ("resonance", "stair", 10, 82), ("resonance", "stair", 1, 83),
]


def _make(tmp_path, fmu_dir, cause, profile, noise, seed):
    kw = {}
    if cause == "resonance":          # ringing after the steps needs a fast sample rate
        kw = dict(sample_rate=500.0, stop=20.0)
    return record(tmp_path, cause, seed, profile, noise, fmu_dir=fmu_dir, **kw)


@pytest.mark.slow
@pytest.mark.parametrize("cause, profile, noise, seed", CASES,
                         ids=[f"{c}-{p}-x{n}-{s}" for c, p, n, s in CASES])
def test_hidden_effect_is_found(tmp_path, fmu_dir, cause, profile, noise, seed):
    csv, expected = _make(tmp_path, fmu_dir, cause, profile, noise, seed)
    d = diagnose(read(csv))
    j = d.as_json()
    assert j["cause"] == cause, j["ranking"][:3]
    if cause == "none":
        assert j["gain"] == 0.0 and j["parameters"] == {}
        return
    assert j["gain"] > 0.3                      # held-out rmse down by more than 30 %
    assert 0.5 < j["confidence"] <= 1.0
    for k, v in expected.items():
        rel, floor = TOL[k]
        assert j["parameters"][k] == pytest.approx(v, rel=rel, abs=floor), k
    # the held-out part is the last 30 % of the record
    t = read(csv).t
    assert j["heldout"][0] == pytest.approx(t[0] + 0.7 * (t[-1] - t[0]), abs=2 * (t[1] - t[0]))


def test_run_diagnosis_through_the_fmus(tmp_path, fmu_dir):
    """Extended system file + FMU run: extended.csv equals the vectorised fit; files per the spec."""
    csv, expected = record(tmp_path / "rec", "creep", 7, "sine", 1.0, fmu_dir=fmu_dir)
    out = tmp_path / "dg"
    d, result = run_diagnosis(read(csv), out, fmu_dir=fmu_dir)
    assert result["cause"] == "creep"
    assert result["fmu_vs_vectorised_max_relative"] < 1e-9
    for f in ("diagnosis.json", "baseline.csv", "extended.csv", "baseline.toml", "extended.toml",
              "report.md", "residual_time.png"):
        assert (out / f).is_file(), f
    j = json.loads((out / "diagnosis.json").read_text())
    for k in ("cause", "confidence", "parameters", "baseline", "extended", "gain", "heldout", "ranking"):
        assert k in j
    assert set(j["baseline"]) >= {"rmse", "nrmse"} and j["extended"]["rmse"] < j["baseline"]["rmse"]
    assert j["gain"] == pytest.approx(1 - j["extended"]["rmse"] / j["baseline"]["rmse"])
    m = read(csv)
    for f in ("baseline.csv", "extended.csv"):
        data = np.loadtxt(out / f, delimiter=",", skiprows=1)
        head = (out / f).read_text().splitlines()[0]
        assert head == "time,voltage"
        np.testing.assert_allclose(data[:, 0], m.t, rtol=0, atol=1e-9)
    ext = np.loadtxt(out / "extended.csv", delimiter=",", skiprows=1)[:, 1]
    held = m.t > j["heldout"][0] - 1e-9
    rmse = float(np.sqrt(np.mean((m.y[held] - ext[held]) ** 2)))
    assert rmse == pytest.approx(j["extended"]["rmse"], rel=1e-6)   # scored from the FMU run
    text = (out / "extended.toml").read_text()
    assert 'fmu = "StrainSensorCreep"' in text and "creep_tau" in text
    assert j["parameters"]["tau"] == pytest.approx(expected["tau"], rel=0.15)


def test_extended_system_file_reruns(tmp_path, fmu_dir):
    """The written extended.toml is an ordinary system file: the master runs it again."""
    from flexfmu.cosim import loader, master
    csv, _ = record(tmp_path / "rec", "delay", 3, "sine", 1.0, fmu_dir=fmu_dir)
    out = tmp_path / "dg"
    run_diagnosis(read(csv), out, fmu_dir=fmu_dir, plots=False)
    r = master.simulate(loader.load(out / "extended.toml"), fmu_dir=fmu_dir)
    ext = np.loadtxt(out / "extended.csv", delimiter=",", skiprows=1)[:, 1]
    np.testing.assert_allclose(r["voltage"][::5], ext, rtol=0, atol=1e-12)
