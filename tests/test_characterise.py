import math

import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.sensing import beam, bridge
from flexfmu.sensing import characterise as ch
from flexfmu.sensing import rig as bench
from flexfmu.sensing.strain_sensor import StrainSensor


def _bench_sine(readout, duration=50.0):
    t = np.arange(0, duration, 1e-3)
    F = bench.sine(t, 0.2, 0, 12)
    arm = bench.ClampedArm().simulate(t, F)
    top, bottom, _ = StrainSensor().simulate(t, arm["moment"])
    v = bridge.record(t, top, bottom, readout)[1]
    k = slice(0, None, 20)  # the 50 Hz samples
    return t[k], F[k], v[k]


def test_gauge_factor_recovered_equal_resistances():
    r = bridge.Readout(r_top=100e3, r_bottom=100e3, seed=5)
    t, F, v = _bench_sine(r)
    g = ch.gauge_factor(F, v, excitation=5.0)
    assert g["GF"] == pytest.approx(-4.6741, rel=0.005)
    assert g["r2"] > 0.999


def test_gauge_factor_table45_bridge_bias():
    # with the gauges' own base resistances the Eq. 5.2 fit sees 0.9845 of the GF
    t, F, v = _bench_sine(bridge.Readout(seed=5))
    g = ch.gauge_factor(F, v, excitation=5.0)
    assert g["GF"] / -4.6741 == pytest.approx(4 * 84.5 * 108.5 / 193**2, rel=0.005)
    # and through the oscilloscope chain (2 V, x50)
    t, F, v = _bench_sine(bridge.readout_preset("oscilloscope", r_top=1e5, r_bottom=1e5), duration=10)
    assert ch.gauge_factor(F, v, excitation=2.0, gain=50.0)["GF"] == pytest.approx(-4.6741, rel=0.005)


def test_sinad_analytic():
    rng = np.random.default_rng(0)
    fs, n = 1000.0, 20000
    t = np.arange(n) / fs
    A, sigma = 1.3, 0.05
    x = 0.7 + A * np.sin(2 * np.pi * 3.17 * t + 0.4) + sigma * rng.normal(size=n)
    expected = 10 * math.log10(A**2 / 2 / sigma**2)
    assert ch.sinad(x, fs) == pytest.approx(expected, abs=0.5)
    assert ch.sine_fit(x, fs)["frequency"] == pytest.approx(3.17, rel=1e-4)
    # a harmonic counts as distortion in sinad, not in snr
    y = x + 0.1 * np.sin(2 * np.pi * 2 * 3.17 * t)
    assert ch.sinad(y, fs) < expected - 3
    assert ch.snr(y, fs) == pytest.approx(expected, abs=0.5)


def test_noise_power_db():
    rng = np.random.default_rng(1)
    x = 3e-3 + 10 ** (-104.8 / 20) * rng.normal(size=50000)
    assert ch.noise_power_db(x) == pytest.approx(-104.8, abs=0.05)


def test_stiffness_from_deflection_thesis_arithmetic():
    k = ch.stiffness_from_deflection(0.0034, 12.0)
    assert k["beta"] == pytest.approx(0.022, abs=5e-4)
    assert k["torque"] == pytest.approx(1.85, abs=0.005)
    assert k["K"] == pytest.approx(83.9, abs=0.1)
    assert ch.stiffness_from_deflection(0.0034, 12.0, lever=0.1445)["K"] == pytest.approx(73.7, abs=0.1)


def test_impulse_metrics_synthetic():
    fs = 5000.0
    t = np.arange(0, 2, 1 / fs)
    zeta, fd = 0.02, 15.0
    wn = 2 * np.pi * fd / math.sqrt(1 - zeta**2)
    x = 1.0 + np.exp(-zeta * wn * t) * np.sin(2 * np.pi * fd * t)
    m = ch.impulse_metrics(t, x, baseline=1.0)
    assert m["frequency"] == pytest.approx(fd, rel=1e-4)
    assert m["log_decrement"] == pytest.approx(float(beam.log_decrement_from_ratio(zeta)), rel=1e-3)
    assert m["zeta"] == pytest.approx(zeta, rel=1e-3)
    assert ch.log_decrement(1.0, math.exp(-0.1094)) == pytest.approx(0.1094)
    with pytest.raises(FlexError, match="peaks"):
        ch.impulse_metrics(t[:10], x[:10])


def test_loop_area():
    th = np.linspace(0, 2 * np.pi, 2001)[:-1]
    assert ch.loop_area(np.cos(th), np.sin(th)) == pytest.approx(np.pi, rel=1e-5)


def test_measured_force_inverts_sensitivity():
    F = np.array([0.0, 6.0, 12.0])
    v = F * beam.sensitivity(beam.PRESETS["design2"], 5.0) * 50
    np.testing.assert_allclose(ch.measured_force(v, gain=50), F)


def test_plots(tmp_path):
    t = np.arange(0, 10, 0.02)
    F = bench.sine(t)
    meas = F * 1.02 + 0.1 * np.sin(2 * np.pi * 0.2 * t + 1)
    for fn, args in ((ch.plot_force_vs_measured, (t, F, meas)), (ch.plot_stair, (t, F, meas))):
        p = fn(*args, tmp_path / f"{fn.__name__}.png")
        assert p.read_bytes()[:4] == b"\x89PNG"
    p = ch.plot_spectrum(meas, 50.0, tmp_path / "spec.png")
    assert p.stat().st_size > 1000
