import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.sensing import beam, bridge
from flexfmu.sensing import rig as bench
from flexfmu.sensing.characterise import loop_area
from flexfmu.sensing.strain_sensor import VARIANTS, StrainSensor, StrainSensorParams

D2 = beam.PRESETS["design2"]
LEVER = beam.lever_arm(D2)


def test_linear_baseline_numbers():
    s = StrainSensor()
    top, bottom, eps = s.simulate(np.array([0.0, 1.0]), np.array([0.0, 12.0 * LEVER]))
    assert eps[1] == pytest.approx(beam.strain_per_newton(D2) * 12.0, rel=1e-12)   # Eq. 3.12
    assert top[1] == pytest.approx(-4.6741 * eps[1]) and bottom[1] == pytest.approx(4.6741 * eps[1])  # Eq. 5.1
    v = bridge.linearised_output(top, bottom, 5.0)
    assert v[1] * 1e3 == pytest.approx(25.2, abs=0.1)
    np.testing.assert_array_equal(eps, beam.moment_to_strain([0.0, 12.0 * LEVER], D2))


@pytest.mark.parametrize("variant", VARIANTS)
def test_stepper_identical(variant):
    rng = np.random.default_rng(2)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(1e-3, 2e-2, 600))])
    m = LEVER * (6 + 6 * np.sin(2 * np.pi * 0.5 * t) + 0.2 * rng.normal(size=t.size))
    s = StrainSensor(variant=variant)
    ref = s.simulate(t, m)
    out = [s.step(t[0], 0.0, 0.01, m[0])] + [s.step(t[k - 1], t[k] - t[k - 1], 0.01, m[k]) for k in range(1, t.size)]
    out = np.array(out)
    for i in range(3):
        assert np.array_equal(out[:, i], ref[i])
    s.reset()
    assert s.step(t[0], 0.0, 0.0, m[0])[2] == ref[2][0]


def test_reading_follows_moment_not_beta():
    s = StrainSensor(variant="hysteresis_creep")
    a = s.simulate([0, 0.1, 0.2], [0.5, 1.0, 1.5], beta=[0, 0, 0])
    b = s.simulate([0, 0.1, 0.2], [0.5, 1.0, 1.5], beta=[0.1, -0.2, 0.3])
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_same_moment_bench_or_flight():
    # bench: a static force on the clamped arm; flight: the same hinge moment from the airframe
    arm = bench.ClampedArm()
    t = np.linspace(0, 0.5, 501)
    moment_bench = arm.simulate(t, np.full(t.size, 8.0))["moment"]
    s = StrainSensor()
    eps_bench = s.simulate(t, moment_bench)[2]
    eps_flight = s.simulate(t, np.full(t.size, 8.0 * LEVER))[2]
    np.testing.assert_allclose(eps_bench, eps_flight, rtol=1e-12)


def _loop(variant, f):
    t = np.arange(0, 3 / f, 1 / (500 * f))
    F = bench.sine(t, f, 0, 12)
    s = StrainSensor(variant=variant)
    eps = s.simulate(t, F * LEVER)[2]
    n = 500
    return loop_area(F[-n:], eps[-n:])


def test_hysteresis_rate_independent_creep_not():
    h1, h2 = _loop("hysteresis", 0.1), _loop("hysteresis", 1.0)
    assert h1 > 0 and h1 == pytest.approx(h2, rel=1e-3)
    c1, c2 = _loop("creep", 0.1), _loop("creep", 1.0)
    assert c1 > 3 * c2
    assert _loop("linear", 0.2) < 1e-3 * h1


def test_hysteresis_magnitude_a_few_percent():
    t = np.arange(0, 10, 0.01)
    F = bench.sine(t, 0.2, 0, 12)
    eps = StrainSensor(variant="hysteresis").simulate(t, F * LEVER)[2]
    fs_strain = beam.strain_per_newton(D2) * 12
    up = slice(0, 250)
    down = slice(250, 500)
    gap = np.interp(6.0, F[down][::-1], eps[down][::-1]) - np.interp(6.0, F[up], eps[up])
    assert 0.01 < gap / fs_strain < 0.06


def test_stair_creep_relaxes_with_tau():
    tau = 3.0
    s = StrainSensor(variant="creep", creep_amplitudes=(0.04,), creep_taus=(tau,))
    t = np.arange(0, 80, 0.01)
    F = bench.stair(t)                      # ends at 2 N after t = 50 s
    eps = s.simulate(t, F * LEVER)[2]
    final = beam.strain_per_newton(D2) * 2.0
    sel = (t > 51) & (t < 65)
    dev = eps[sel] - final
    assert np.all(dev > 0)                  # still creeping down to 2 N after the last step
    slope = np.polyfit(t[sel], np.log(dev), 1)[0]
    assert -1 / slope == pytest.approx(tau, rel=1e-3)


def test_errors():
    with pytest.raises(FlexError, match="variant"):
        StrainSensorParams(variant="magic")
    s = StrainSensor()
    with pytest.raises(FlexError, match="moment"):
        s.step(0.0, 0.01, 0.0, float("nan"))
    with pytest.raises(FlexError, match="beta"):
        s.step(0.0, 0.01, float("inf"), 1.0)
    with pytest.raises(FlexError, match="shape"):
        s.simulate([0, 1], [0.0])
