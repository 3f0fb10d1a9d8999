import numpy as np
import pytest
from closed_forms import (
    pi_cycle_area,
    pi_first_cycle_gap,
    pi_uniform,
    prony_continuous,
    prony_zoh,
    sine_loop_area,
)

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


def _loop(variant, f, periods=3):
    t = np.arange(0, periods / f, 1 / (500 * f))
    F = bench.sine(t, f, 0, 12)
    s = StrainSensor(variant=variant)
    eps = s.simulate(t, F * LEVER)[2]
    n = 500
    return loop_area(F[-n:], eps[-n:])


def test_hysteresis_rate_independent_creep_not():
    # the PI output depends only on the input sequence, and both rates sample the same 500
    # points per period: equal to rounding
    h1, h2 = _loop("hysteresis", 0.1), _loop("hysteresis", 1.0)
    assert h1 == pytest.approx(h2, rel=1e-12)
    # the settled cycle (the third) of the default model (fraction 0.1, 8 plays up to 0.3 of full
    # scale): sum p_i 2 r_i (U - 2 r_i) = 0.01875 U^2, 4.8610e-4 N in (force, strain); measured
    # 1.8e-5 below it (the polygon cuts the parallelograms' corners, O(1/N^2)): 1e-4
    spn = beam.strain_per_newton(D2)
    r, p = pi_uniform(0.1, 0.3 * 12.0, 8)
    assert h1 == pytest.approx(spn * pi_cycle_area(r, p, 12.0), rel=1e-4)
    # creep (c = 0.03, tau = 2 s): the Prony term's loop on the grid, c A^2 (N sin(2 pi/N)/2)
    # |Im H_zoh| with A = 6 N; 40 s so the start-up transient is gone (exp(-20)); measured
    # 7e-8 and 5e-9 off: 1e-6
    c1, c2 = _loop("creep", 0.1, 4), _loop("creep", 1.0, 40)
    for c, f in ((c1, 0.1), (c2, 1.0)):
        assert c == pytest.approx(spn * 0.03 * sine_loop_area(6.0, 500, prony_zoh(f, 2.0, 500)), rel=1e-6)
    # ratio 6.16 in continuous time (w tau / (1 + (w tau)^2)), 6.133 on the grid (measured 6.133)
    assert c1 / c2 == pytest.approx(prony_continuous(0.1, 2.0).imag / prony_continuous(1.0, 2.0).imag,
                                    rel=0.01)
    # the linear sensor draws no loop: 3.6e-15 of h1 is rounding
    assert _loop("linear", 0.2) < 1e-12 * h1


def test_hysteresis_magnitude_a_few_percent():
    t = np.arange(0, 10, 0.01)
    F = bench.sine(t, 0.2, 0, 12)
    eps = StrainSensor(variant="hysteresis").simulate(t, F * LEVER)[2]
    fs_strain = beam.strain_per_newton(D2) * 12
    up = slice(0, 250)
    down = slice(250, 500)
    gap = np.interp(6.0, F[down][::-1], eps[down][::-1]) - np.interp(6.0, F[up], eps[up])
    # first cycle from rest, at half scale: play i opens by min(2 r_i, U/2) (tests/closed_forms.py),
    # (0.1/7)(0.075 * 21 + 0.5) = 0.029643 of full scale. The samples hit 6 N and 12 N and the
    # branches are piecewise linear between play corners, so it is exact to rounding (measured
    # 1e-15 off): 1e-9
    r, p = pi_uniform(0.1, 0.3, 8)
    assert pi_first_cycle_gap(r, p, 1.0) == pytest.approx(0.1 / 7 * (0.075 * 21 + 0.5), rel=1e-12)
    assert gap / fs_strain == pytest.approx(pi_first_cycle_gap(r, p, 1.0), rel=1e-9)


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
