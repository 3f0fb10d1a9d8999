"""Residual diagnostics (issue 4, item 3) and the human report: each statistic answers its effect, not the others.

Synthetic bench records with numpy only: a 0.2 Hz raised-cosine 0-12 N force
or the 2-12-2 N stair, baseline y0 = 2.1e-3 V/N x force, white noise 6 uV.
"""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from flexfmu.diagnosis.report import plot_residuals, write_report
from flexfmu.diagnosis.residuals import diagnostics, ljung_box, xcorr

FS = 1000.0
SENS = 2.1e-3     # V/N
NOISE = 6e-6      # V rms


def _t(duration=60.0):
    return np.arange(int(round(duration * FS))) / FS


def _cosine(t, f=0.2):
    return 6.0 * (1.0 - np.cos(2 * math.pi * f * t))


def _stair(t):
    levels = np.concatenate((np.arange(2.0, 13.0, 2.0), np.arange(10.0, 1.0, -2.0)))
    return levels[np.clip(np.floor(t / 5.0 + 1e-12).astype(int), 0, levels.size - 1)]


def _noise(n, seed=0):
    return np.random.default_rng(seed).normal(0.0, NOISE, n)


def _lag(x, tau):
    """First-order lag tau x_f' = x - x_f, exact for a held input, starting at rest."""
    from scipy.signal import lfilter
    a = math.exp(-1.0 / (FS * tau))
    return lfilter([1 - a], [1, -a], x, zi=[a * x[0]])[0]


def _play(F, h):
    w = np.empty_like(F)
    p = F[0]
    for i, f in enumerate(F):
        p = max(f - h, min(f + h, p))
        w[i] = p
    return w


def _ringing(t, y0, f=12.0, zeta=0.03, rel=0.05):
    out = np.zeros_like(t)
    for i in np.flatnonzero(np.diff(y0) != 0) + 1:
        tt = t[i:] - t[i]
        out[i:] += (y0[i] - y0[i - 1]) * rel * np.exp(-zeta * 2 * math.pi * f * tt) * np.sin(2 * math.pi * f * tt)
    return out


@pytest.fixture(scope="module")
def cos_records():
    t = _t()
    F = _cosine(t)
    y0 = SENS * F
    n = t.size
    recs = {
        "none": y0 + _noise(n, 1),
        "drift": y0 + 2e-5 + 1e-6 * t + _noise(n, 2),
        "gain": 1.03 * y0 + _noise(n, 3),
        "curvature": y0 + 0.5 * y0**2 + _noise(n, 4),
        "hysteresis": SENS * (F + 0.05 * (_play(F, 1.0) - F)) + _noise(n, 5),
        "delay": np.interp(t - 0.02, t, y0) + _noise(n, 6),
    }
    return t, F, y0, {k: diagnostics(t, F, y, y0) for k, y in recs.items()}


@pytest.fixture(scope="module")
def stair_records():
    t = _t()
    F = _stair(t)
    y0 = SENS * F
    n = t.size
    recs = {
        "none": y0 + _noise(n, 11),
        "creep": y0 + 0.05 * (_lag(y0, 3.0) - y0) + _noise(n, 12),
        "ringing": y0 + _ringing(t, y0) + _noise(n, 13),
    }
    return t, F, y0, recs, {k: diagnostics(t, F, y, y0) for k, y in recs.items()}


def _no_errors(d):
    assert set(d) >= {"noise", "drift", "gain", "loop", "creep", "delay", "resonance", "whiteness"}
    for name, sec in d.items():
        assert "error" not in sec, (name, sec)
    json.dumps(d, allow_nan=False)


def test_all_sections_present_and_json(cos_records, stair_records):
    for d in list(cos_records[3].values()) + list(stair_records[4].values()):
        _no_errors(d)


def test_noise_estimate_ignores_slow_structure():
    t = _t()
    F = _cosine(t)
    y0 = SENS * F
    y = y0 + 1e-4 * np.sin(2 * math.pi * 0.2 * t) + 3e-5 * np.sin(2 * math.pi * 0.6 * t) + _noise(t.size, 21)
    d = diagnostics(t, F, y, y0)
    assert d["noise"]["estimate"] == pytest.approx(NOISE, rel=0.10)
    assert d["noise"]["rms_d2"] == pytest.approx(NOISE, rel=0.10)
    assert d["noise"]["ratio"] > 5
    given = diagnostics(t, F, y, y0, noise_rms=1e-5)["noise"]
    assert given["used"] == 1e-5 and given["ratio"] == pytest.approx(given["residual_rms"] / 1e-5)


def test_none_is_noise_level(cos_records, stair_records):
    for d in (cos_records[3]["none"], stair_records[4]["none"]):
        assert d["noise"]["ratio"] == pytest.approx(1.0, abs=0.05)
        assert abs(d["drift"]["corr_t"]) < 0.05
        assert d["gain"]["r2_quadratic"] < 0.01


def test_drift_slope(cos_records):
    d = cos_records[3]
    assert d["drift"]["drift"]["slope"] == pytest.approx(1e-6, rel=0.02)
    assert d["drift"]["drift"]["slope_partial"] == pytest.approx(1e-6, rel=0.02)
    assert d["drift"]["drift"]["corr_t"] > 0.9
    # end - start of the low-input offset: the slope times about 48 s between the two windows
    assert d["drift"]["drift"]["offset_change"] == pytest.approx(48e-6, rel=0.1)
    # not drift: gain, curvature, hysteresis
    for k in ("gain", "curvature", "none"):
        assert abs(d[k]["drift"]["slope_partial"]) < 5e-8, k
    # drift is not a gain error, nor a loop
    assert d["drift"]["gain"]["r2_linear"] < 0.05
    assert abs(d["drift"]["loop"]["branch_diff_frac"]) < 5e-4


def test_gain_and_curvature(cos_records):
    d = cos_records[3]
    g = d["gain"]["gain"]
    assert g["a_linear"] == pytest.approx(0.03, rel=0.01)
    assert g["a"] == pytest.approx(0.03, rel=0.02)
    assert g["r2_linear"] > 0.99 and g["r2_curvature"] < 1e-3
    c = d["curvature"]["gain"]
    assert c["b"] == pytest.approx(0.5, rel=0.03)
    assert abs(c["a"]) < 1e-3
    assert c["r2_curvature"] > 0.03 and c["r2_quadratic"] > 0.99
    # no loop from a static error
    for k in ("gain", "curvature"):
        assert abs(d[k]["loop"]["branch_diff_frac"]) < 5e-4, k
        assert abs(d[k]["delay"]["lag"]) < 1e-3, k


def test_hysteresis_gives_a_loop_not_a_gain(cos_records):
    d = cos_records[3]
    h = d["hysteresis"]
    # play of half-width 1 N weighted 0.05: branches 2 x 0.05 x 1 N x 2.1e-3 V/N apart, about 0.8 % of the span
    assert h["loop"]["branch_diff_frac"] < -0.005
    assert h["loop"]["loop_area_frac"] > 0.004
    assert h["loop"]["n_cycles"] >= 10 and h["loop"]["cycle_area_median"] > 0.004
    assert h["gain"]["r2_linear"] < 0.5 and h["gain"]["r2_curvature"] < 0.01
    assert abs(h["gain"]["a"]) < 0.01
    assert abs(d["gain"]["loop"]["branch_diff_frac"]) < 0.05 * abs(h["loop"]["branch_diff_frac"])


def test_creep_tails(stair_records):
    d = stair_records[4]["creep"]["creep"]
    assert d["n_plateaus"] == 10
    assert d["n_fitted"] >= 8
    assert d["tau_median"] == pytest.approx(3.0, rel=0.15)
    # the output starts short of its final value by about c = 0.05 of the step (plus the previous tail)
    assert -0.09 < d["amplitude_rel_median"] < -0.04
    assert d["amplitude_rel_sign_agreement"] == 1.0
    rc = d["recent_change"]
    assert rc["tau"] == 3.0 and rc["corr_partial"] > 0.95 and rc["coef"] == pytest.approx(0.05, rel=0.05)
    # the creep tail after the last unloading is not taken for a drift of the low-load reading
    dr = stair_records[4]["creep"]["drift"]
    assert dr["offset_settled"] and abs(dr["offset_change_frac"]) < 0.002
    # plateaus without a tail: nothing fitted
    none = stair_records[4]["none"]["creep"]
    assert none["n_plateaus"] == 10 and none["n_fitted"] == 0 and none["tau_median"] is None


def test_no_steps_no_plateaus(cos_records):
    c = cos_records[3]["none"]["creep"]
    assert c["n_plateaus"] == 0 and c["n_fitted"] == 0
    assert c["tau_median"] is None and c["amplitude_rel_median"] is None and c["plateaus"] == []


def test_delay(cos_records):
    d = cos_records[3]["delay"]["delay"]
    assert d["lag"] == pytest.approx(0.020, abs=0.002)
    assert d["lag_corr"] > 0.99
    assert d["phase_delay"] == pytest.approx(0.020, abs=0.002)
    assert d["mag_rel_spread"] < 0.01
    assert d["r_du_corr"] < -0.9          # r = y0(t - d) - y0 ~ -d dy0/dt
    assert abs(cos_records[3]["none"]["delay"]["lag"]) < 1e-3


def test_resonance_and_ringing(stair_records):
    d = stair_records[4]["ringing"]["resonance"]
    assert d["peak_freq"] == pytest.approx(12.0, abs=0.5)
    assert d["prominence"] > 10
    ring = d["ringing"]
    assert ring["n_ringing"] >= 8
    assert ring["frequency"] == pytest.approx(12.0, abs=0.2)
    # zeta 0.03 -> log decrement 2 pi zeta / sqrt(1 - zeta^2) = 0.189
    assert ring["log_decrement"] == pytest.approx(2 * math.pi * 0.03 / math.sqrt(1 - 0.03**2), rel=0.15)
    for k in ("none", "creep"):
        r = stair_records[4][k]["resonance"]
        assert r["prominence"] < 4, k
        assert r["ringing"]["n_ringing"] == 0, k


def test_whiteness():
    x = np.random.default_rng(31).normal(size=60000)
    assert ljung_box(x, 20)["p"] > 0.01
    t = _t()
    structured = x + 0.3 * np.sin(2 * math.pi * 0.2 * t)
    lb = ljung_box(structured, 20)
    assert lb["p"] < 1e-6 and lb["log10_p"] < -6
    F = _cosine(t)
    y0 = SENS * F
    y = 1.03 * y0 + _noise(t.size, 32)
    d = diagnostics(t, F, y, y0, y_ext=1.03 * y0)["whiteness"]
    assert d["baseline"]["p"] < 1e-6
    assert d["extended"]["p"] > 0.01


def test_xcorr_sign_and_subsample():
    t = _t(10)
    a = np.sin(2 * math.pi * 1.3 * t) + np.sin(2 * math.pi * 3.1 * t)
    b = np.interp(t - 0.0074, t, a)          # b lags a by 7.4 ms
    lags, c = xcorr(b, a, 50)
    assert lags[np.argmax(c)] in (7, 8)


def test_short_nonuniform_and_constant_records():
    rng = np.random.default_rng(41)
    t = np.cumsum(rng.uniform(1.5, 2.3, 12))
    w = np.linspace(0, 400, 12)
    y0 = 1e-4 * w**2
    d = diagnostics(t, w, 1.05 * y0 + rng.normal(0, 0.05, 12), y0)
    _no_errors(d)
    assert d["record"]["uniform"] is False
    assert d["gain"]["a_linear"] == pytest.approx(0.05, abs=0.01)
    _no_errors(diagnostics([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], [0.0, 1.1, 2.2], [0.0, 1.0, 2.0]))
    t = _t(5)
    d = diagnostics(t, np.ones_like(t), 1e-3 + _noise(t.size), np.full(t.size, 1e-3))
    _no_errors(d)
    assert d["gain"]["a"] is None and d["loop"]["branch_diff"] is None and d["creep"]["n_plateaus"] == 0


def test_nonuniform_grid_delay():
    rng = np.random.default_rng(42)
    t = np.sort(_t(30) + rng.uniform(-2e-4, 2e-4, 30000))
    F = _cosine(t)
    y0 = SENS * F
    d = diagnostics(t, F, np.interp(t - 0.02, t, y0) + _noise(t.size), y0)
    _no_errors(d)
    assert d["delay"]["lag"] == pytest.approx(0.02, abs=0.002)
    assert d["noise"]["estimate"] == pytest.approx(NOISE, rel=0.15)


def test_plots_and_report(tmp_path, stair_records):
    t, F, y0, recs, diags = stair_records
    y = recs["creep"]
    y_ext = y0 + 0.05 * (_lag(y0, 3.0) - y0)
    diag = diagnostics(t, F, y, y0, y_ext=y_ext)
    plots = plot_residuals(t, F, y, y0, y_ext, tmp_path / "plots", "force [N]", "voltage [V]", diag)
    names = {p.name for p in plots}
    assert {"residual_time.png", "residual_loop.png", "residual_gain.png", "residual_delay.png",
            "residual_spectrum.png", "residual_creep.png"} <= names
    for p in plots:
        assert p.exists() and p.stat().st_size > 1000
    diagnosis = {"cause": "creep", "confidence": 0.93, "parameters": {"tau": 3.01, "c": 0.05},
                 "baseline": {"rmse": 1.2e-4, "nrmse": 0.006}, "extended": {"rmse": 6.1e-6, "nrmse": 3e-4},
                 "gain": 0.95, "heldout": [42.0, 60.0],
                 "ranking": [{"cause": "creep", "score": 0.95, "rmse": 6.1e-6, "n_params": 2},
                             {"cause": "hysteresis", "score": 0.4, "rmse": 7e-5, "n_params": 3},
                             {"cause": "none", "score": 0.0}]}
    rep = write_report(tmp_path / "report.md", diagnosis, diag, plots, "stair_creep")
    text = rep.read_text()
    assert "creep" in text and "stair_creep" in text and "0.95" in text and "hysteresis" in text
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) == len(plots)
    for link in links:
        assert not link.startswith("/") and (rep.parent / link).exists()
    # the plots also work without an extended model and on a record without plateaus
    t2 = _t(10)
    F2 = _cosine(t2)
    d2 = diagnostics(t2, F2, 1.02 * SENS * F2 + _noise(t2.size), SENS * F2)
    p2 = plot_residuals(t2, F2, 1.02 * SENS * F2, SENS * F2, None, tmp_path / "p2", "force [N]", "voltage [V]", d2)
    assert "residual_creep.png" not in {p.name for p in p2} and all(p.exists() for p in p2)
