import math

import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.sensing import bridge, characterise
from flexfmu.sensing.bridge import ReadoutParams, ReadoutStepper, record
from flexfmu.sensing.gauge import gauge_resistance_change

GF = -4.6741


def test_gauge_sign_convention():
    top, bottom = gauge_resistance_change(np.array([1e-3]), GF)
    assert top[0] == pytest.approx(GF * 1e-3) and bottom[0] == pytest.approx(-GF * 1e-3)


def test_equal_resistances_exact_equals_eq52():
    r = ReadoutParams(r_top=100e3, r_bottom=100e3)
    eps = np.linspace(0, 3e-3, 11)
    top, bottom = gauge_resistance_change(eps, GF)
    v = bridge.bridge_output(top, bottom, r)
    np.testing.assert_allclose(v, -GF * eps * 5.0 / 2, rtol=1e-12, atol=1e-15)   # Eq. 5.2
    np.testing.assert_allclose(v, bridge.linearised_output(top, bottom, 5.0), rtol=1e-12, atol=1e-15)
    assert np.all(v[1:] > 0)  # positive strain (thrust) -> positive voltage


def test_table45_balanced_and_slope():
    r = ReadoutParams()  # Table 4.5: 108.5 / 84.5 kOhm, balanced pot
    assert float(bridge.bridge_output([0.0], [0.0], r)[0]) == pytest.approx(0.0, abs=1e-15)
    x = 1e-6
    v = float(bridge.bridge_output([x], [-x], r)[0])
    ratio = v / float(bridge.linearised_output(x, -x, 5.0))
    assert ratio == pytest.approx(4 * 84.5 * 108.5 / 193.0**2, rel=1e-5)  # 0.9845
    # an unbalanced pot gives an offset
    off = float(bridge.bridge_output([0.0], [0.0], r.replace(pot_setting=0.5))[0])
    assert off == pytest.approx(5.0 * (84.5 / 193.0 - 0.5))


def _grid():
    t = np.concatenate([np.arange(0, 1, 1e-3), 1 + np.cumsum(np.full(300, 3.7e-3))])
    eps = 2e-3 * np.sin(2 * np.pi * 0.7 * t) ** 2
    top, bottom = gauge_resistance_change(eps, GF)
    return t, top, bottom


@pytest.mark.parametrize("preset,extra", [("keithley", {}), ("oscilloscope", {}),
                                          ("keithley", {"linearised": True, "sample_rate": None}),
                                          ("oscilloscope", {"adc_bits": None, "pot_setting": 0.45})])
def test_stepper_identical_to_vectorised(preset, extra):
    r = bridge.readout_preset(preset, seed=7, **extra)
    t, top, bottom = _grid()
    vb, vo = record(t, top, bottom, r)
    s = ReadoutStepper(r)
    res = np.array([s.step(ti, a, b) for ti, a, b in zip(t, top, bottom)])
    assert np.array_equal(res[:, 0], vo)
    assert np.array_equal(res[:, 1], vb)
    s.reset()
    assert s.step(t[0], top[0], bottom[0])[0] == vo[0]



def test_noise_off_keeps_the_draws_signed_zeros():
    """With the noise off, record draws the noise only up to the last exact-zero sample: a draw
    times 0 is a signed zero, which changes only a sample at -0 (-0 + +0 = +0). The bytes equal the
    stepper's, which draws at every sample; signs of both kinds occur (the check can fail)."""
    t = np.arange(400) * 1e-3
    top = np.where((t > 0.05) & (t < 0.09), 0.0, 1e-4 * np.sin(40 * t) + 2e-4)
    bottom = np.where(top == 0.0, -0.0, -top)           # the linearised bridge gives -0 there
    for rate in (None, 500.0):
        r = ReadoutParams(linearised=True, noise_db=None, adc_bits=None, sample_rate=rate, seed=3)
        vb, vo = record(t, top, bottom, r)
        s = ReadoutStepper(r)
        res = np.array([s.step(ti, a, b) for ti, a, b in zip(t, top, bottom)])
        assert res[:, 0].tobytes() == vo.tobytes()
        z = vb == 0.0
        assert np.all(np.signbit(vb[z]))                # -0 into the ADC
        assert np.any(np.signbit(vo[z])) and not np.all(np.signbit(vo[z]))

def test_seed_reproducible_and_distinct():
    t, top, bottom = _grid()
    a = record(t, top, bottom, ReadoutParams(seed=1))[1]
    b = record(t, top, bottom, ReadoutParams(seed=1))[1]
    c = record(t, top, bottom, ReadoutParams(seed=2))[1]
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_sample_and_hold_and_quantisation():
    t = np.arange(0, 2, 1e-3)
    top, bottom = gauge_resistance_change(1e-3 * t, GF)
    r = ReadoutParams(sample_rate=50.0, noise_db=None, adc_bits=12, adc_range=0.05)
    vb, vo = record(t, top, bottom, r)
    assert np.unique(vo).size == pytest.approx(100, abs=1)      # 50 Hz for 2 s
    assert np.all(vo[:20] == vo[0]) and vo[20] != vo[0]         # held for 20 ms
    q = r.lsb
    assert np.allclose(vo / q, np.round(vo / q))
    k = np.arange(0, t.size, 20)
    assert np.max(np.abs(vo[k] - vb[k])) <= q / 2 + 1e-15
    # clipping at the ADC range
    big = record(t, *gauge_resistance_change(np.full(t.size, 0.05), GF), r)[1]
    assert np.max(big) <= 0.05 and np.max(big) > 0.0499


def test_noise_level_convention():
    r = ReadoutParams(sample_rate=None, adc_bits=None, seed=3)
    n = 20000
    t = np.arange(n) * 0.02
    vo = record(t, np.zeros(n), np.zeros(n), r)[1]
    assert characterise.noise_power_db(vo) == pytest.approx(-104.8, abs=0.1)
    assert r.noise_rms == pytest.approx(10 ** (-104.8 / 20))


def test_gain_applies():
    t = np.arange(0, 1, 1e-3)
    top, bottom = gauge_resistance_change(np.full(t.size, 1e-3), GF)
    r1 = ReadoutParams(noise_db=None, adc_bits=None, sample_rate=None, adc_range=10)
    v1 = record(t, top, bottom, r1)[1]
    v50 = record(t, top, bottom, r1.replace(gain=50.0))[1]
    np.testing.assert_allclose(v50, 50 * v1)


def test_errors():
    with pytest.raises(FlexError, match="excitation"):
        ReadoutParams(excitation=0)
    with pytest.raises(FlexError, match="adc_bits"):
        ReadoutParams(adc_bits=2.5)
    with pytest.raises(FlexError, match="dr_top"):
        record([0, 1], [0, math.nan], [0, 0])
    with pytest.raises(FlexError, match="non-decreasing"):
        record([0, 2, 1], [0, 0, 0], [0, 0, 0])
    s = ReadoutStepper()
    s.step(1.0, 0, 0)
    with pytest.raises(FlexError, match="decrease"):
        s.step(0.5, 0, 0)
    with pytest.raises(FlexError, match="preset"):
        bridge.readout_preset("nope")
