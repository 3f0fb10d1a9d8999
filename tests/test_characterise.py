import math

import numpy as np
import pytest
from closed_forms import half_bridge_slope

from flexfmu.errors import FlexError
from flexfmu.sensing import beam, bridge
from flexfmu.sensing import characterise as ch
from flexfmu.sensing import rig as bench
from flexfmu.sensing.strain_sensor import StrainSensor

#: the clamped arm's in-phase gain at 0.2 Hz, 1 + (f/f_n)^2 (f_n = 21.3 Hz): the moment's sine is
#: that much larger than the force's, and so is the fitted gauge factor
ARM_GAIN = 1 + (0.2 / 21.3) ** 2
#: the noise on a fitted slope: 5.75 uV / (std(F) sqrt(n) * slope), std(F) = 6/sqrt(2) N, at 2.104 mV/N
#: (5 V): 1.3e-5 relative for 2500 samples (50 s at 50 Hz)
SLOPE_SIGMA = 10 ** (-104.8 / 20) / (6 / math.sqrt(2) * math.sqrt(2500) * 2.104e-3)


def _bench_sine(readout, duration=50.0):
    t = np.arange(0, duration, 1e-3)
    F = bench.sine(t, 0.2, 0, 12)
    arm = bench.ClampedArm().simulate(t, F)
    top, bottom, _ = StrainSensor().simulate(t, arm["moment"])
    v = bridge.record(t, top, bottom, readout)[1]
    k = slice(0, None, 20)  # the 50 Hz samples
    return t[k], F[k], v[k]


def test_gauge_factor_recovered_equal_resistances():
    r = bridge.ReadoutParams(r_top=100e3, r_bottom=100e3, seed=5)
    t, F, v = _bench_sine(r)
    g = ch.gauge_factor(F, v, excitation=5.0)
    # equal base resistances: the exact bridge is exactly linear; measured 1.0000845 of the GF,
    # derived ARM_GAIN = 1.0000881: 4 sigma of the noise on the slope
    assert g["GF"] == pytest.approx(-4.6741 * ARM_GAIN, rel=4 * SLOPE_SIGMA)
    # 1 - r2 = noise / signal power = 3.31e-11 / ((6 * 2.104e-3)^2 / 2) = 4.16e-7 (measured 4.153e-7);
    # the noise power of 2500 samples is known to sqrt(2/2500) = 2.8 %: 4 sigma
    assert 1 - g["r2"] == pytest.approx(10 ** (-10.48) / ((6 * 2.104e-3 * ARM_GAIN) ** 2 / 2), rel=0.12)


def test_gauge_factor_table45_bridge_bias():
    # with the gauges' own base resistances the Eq. 5.2 fit sees 0.9845 of the GF
    t, F, v = _bench_sine(bridge.ReadoutParams(seed=5))
    g = ch.gauge_factor(F, v, excitation=5.0)
    # the least-squares slope through a symmetric sine is the exact bridge's slope at the mid-force
    # 6 N (its curvature term is uncorrelated with F): 0.98454 * 1.001257 * ARM_GAIN = 0.985861 of the
    # equal-resistance Eq. 5.2 slope; measured 0.985879 (seeds 0-4: -9e-6 .. +1.9e-5): 4 sigma
    spn = beam.strain_per_newton(beam.PRESETS["design2"])
    mid = half_bridge_slope(6 * spn, -4.6741, 5.0, 108.5e3, 84.5e3) / half_bridge_slope(0, -4.6741, 5.0, 1e5, 1e5)
    assert 4 * 84.5 * 108.5 / 193**2 == pytest.approx(0.98454, rel=1e-5)
    assert mid / (4 * 84.5 * 108.5 / 193**2) == pytest.approx(1.001257, rel=1e-6)
    assert g["GF"] / -4.6741 == pytest.approx(mid * ARM_GAIN, rel=4 * SLOPE_SIGMA)
    # and through the oscilloscope chain (2 V, x50): 2/5 of the slope, 500 samples (10 s), so the
    # noise on the slope is 5/2 sqrt(5) = 5.6 times larger (the 16-bit ADC adds lsb/sqrt(12) =
    # 0.14 uV at the bridge, negligible); measured 1.000105 of the GF
    t, F, v = _bench_sine(bridge.readout_preset("oscilloscope", r_top=1e5, r_bottom=1e5), duration=10)
    assert ch.gauge_factor(F, v, excitation=2.0, gain=50.0)["GF"] == pytest.approx(
        -4.6741 * ARM_GAIN, rel=4 * 2.5 * math.sqrt(5) * SLOPE_SIGMA)


def test_sinad_analytic():
    rng = np.random.default_rng(0)
    fs, n = 1000.0, 20000
    t = np.arange(n) / fs
    A, sigma = 1.3, 0.05
    x = 0.7 + A * np.sin(2 * np.pi * 3.17 * t + 0.4) + sigma * rng.normal(size=n)
    expected = 10 * math.log10(A**2 / 2 / sigma**2)
    # the noise power of 20000 samples is known to sqrt(2/20000) = 1 %, 0.043 dB (seeds 0-5: -0.061 ..
    # +0.053 dB): 0.2 dB is 4.6 sigma
    assert ch.sinad(x, fs) == pytest.approx(expected, abs=0.2)
    # Cramer-Rao: sigma_f = sqrt(12) sigma / (2 pi A T sqrt(n)) = 7.5e-6 Hz, 2.4e-6 relative (seeds
    # 0-5: up to 4.2e-6): 1e-5
    assert ch.sine_fit(x, fs)["frequency"] == pytest.approx(3.17, rel=1e-5)
    # a harmonic counts as distortion in sinad, not in snr: its power 0.1^2/2 joins the noise's
    # 0.05^2, 20.52 dB instead of 25.29 dB
    y = x + 0.1 * np.sin(2 * np.pi * 2 * 3.17 * t)
    assert ch.sinad(y, fs) == pytest.approx(10 * math.log10(A**2 / 2 / (sigma**2 + 0.1**2 / 2)), abs=0.2)
    assert ch.snr(y, fs) == pytest.approx(expected, abs=0.2)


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
    from flexfmu.analysis import plots
    t = np.arange(0, 10, 0.02)
    F = bench.sine(t)
    meas = F * 1.02 + 0.1 * np.sin(2 * np.pi * 0.2 * t + 1)
    for fn, args in ((plots.force_vs_measured, (t, F, meas)), (plots.stair, (t, F, meas))):
        p = fn(*args, tmp_path / f"{fn.__name__}.png")
        assert p.read_bytes()[:4] == b"\x89PNG"
    p = plots.spectrum(meas, 50.0, tmp_path / "spec.png")
    assert p.stat().st_size > 1000
