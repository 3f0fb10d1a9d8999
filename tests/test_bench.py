import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.sensing import characterise
from flexfmu.sensing import rig as bench


def test_impulse_frequency_and_decrement():
    arm = bench.ClampedArm()
    t = np.arange(0, 1.5, 1e-4)
    out = arm.simulate(t, bench.impulse(t))
    for key in ("beta", "moment"):
        m = characterise.impulse_metrics(t, out[key])
        assert m["frequency"] == pytest.approx(21.3, abs=0.3)
        assert m["log_decrement"] == pytest.approx(0.109, abs=0.005)
        assert m["zeta"] == pytest.approx(0.0174, abs=2e-4)


def test_parameters_consistent():
    p = bench.ClampedArmParams()
    assert p.K == 83.9
    assert p.lever * 1e3 == pytest.approx(154.2, abs=0.05)
    assert p.I == pytest.approx(p.K / p.omega_n**2)
    assert p.damping == pytest.approx(2 * p.zeta * np.sqrt(p.K * p.I))
    assert p.damping == pytest.approx(0.0218, abs=2e-4)


def test_static_response_and_outputs():
    arm = bench.ClampedArm()
    t = np.linspace(0, 2, 2001)
    out = arm.simulate(t, np.full(t.size, 12.0))
    beta = 12 * arm.params.lever / 83.9
    np.testing.assert_allclose(out["beta"], beta, rtol=1e-12)
    np.testing.assert_allclose(out["moment"], 12 * arm.params.lever, rtol=1e-12)
    np.testing.assert_allclose(out["tip_deflection"], arm.params.lever * np.sin(beta))
    # a step from rest rings around the new equilibrium and settles
    F = np.where(t > 0.1, 12.0, 0.0)
    out = arm.simulate(t, F)
    assert out["beta"][0] == 0.0
    assert out["beta"].max() > 1.8 * beta
    assert abs(out["beta"][-1] - beta) < 0.2 * beta


def test_stepper_identical():
    arm = bench.ClampedArm()
    rng = np.random.default_rng(0)
    t = np.concatenate([[0.0], np.cumsum(rng.choice([1e-3, 2e-3, 5e-4], 1000))])
    F = bench.sweep(t, periods=(0.5, 0.2), cycles=2)
    ref = arm.simulate(t, F)
    res = [arm.step(t[0], 0.0, F[0])] + [arm.step(t[k - 1], t[k] - t[k - 1], F[k]) for k in range(1, t.size)]
    res = np.array(res)
    for i, key in enumerate(("beta", "moment", "tip_deflection")):
        assert np.array_equal(res[:, i], ref[key])


def test_exact_discretisation_step_independent():
    # first-order hold: a force linear between the coarse samples is integrated exactly at any step
    arm = bench.ClampedArm()
    tf = np.arange(0, 0.5, 1e-4)
    tc = tf[::10]
    F = lambda t: 5.0 * np.clip((t - 0.1) / 0.05, 0.0, 1.0)  # noqa: E731  (knots on the coarse grid)
    bf = arm.simulate(tf, F(tf))["beta"]
    bc = arm.simulate(tc, F(tc))["beta"]
    np.testing.assert_allclose(bf[::10], bc, rtol=1e-9, atol=1e-12)


def test_no_half_step_bias():
    # a sampled continuous force gives the same moment at a 20 ms step as at 0.1 ms (to 1e-4)
    fine = np.arange(0, 10, 1e-4)
    coarse = fine[::200]
    F = lambda t: 6.0 + 6.0 * np.sin(2 * np.pi * 0.2 * t)  # noqa: E731
    mf = bench.ClampedArm().simulate(fine, F(fine))["moment"][::200]
    mc = bench.ClampedArm().simulate(coarse, F(coarse))["moment"]
    assert np.max(np.abs(mc - mf)) < 1e-4 * np.ptp(mf)


def test_profiles():
    t = np.arange(0, 140, 0.01)
    s = bench.sine(t)
    assert s.min() == pytest.approx(0.0, abs=1e-9) and s.max() == pytest.approx(12.0, abs=1e-3)
    assert s[0] == 0.0 and s[np.searchsorted(t, 2.5)] == pytest.approx(12.0)  # 0.2 Hz
    sw = bench.sweep(t)
    assert bench.sweep_duration() == pytest.approx(4 * 32.57)
    assert sw[np.searchsorted(t, 5.0)] == pytest.approx(12.0)                # first period 10 s
    assert sw[np.searchsorted(t, 40.0)] == pytest.approx(0.0, abs=1e-9)      # 40 s = end of the 10 s block
    assert sw[np.searchsorted(t, 135.0)] == 0.0                              # after the sweep
    st = bench.stair(np.arange(0, 70, 1.0))
    levels = st[::5][:11]
    np.testing.assert_array_equal(levels, [2, 4, 6, 8, 10, 12, 10, 8, 6, 4, 2])
    assert st[-1] == 2
    imp = bench.impulse(t, amplitude=3, width=0.05, t0=1.0)
    assert imp.max() == 3 and np.count_nonzero(imp) == 5
    np.testing.assert_array_equal(bench.force_profile("stair", t), bench.stair(t))
    with pytest.raises(FlexError, match="profile"):
        bench.force_profile("square", t)


def test_propeller_eq57_and_idle():
    assert float(bench.thrust_eq57(16.0)) == pytest.approx(0.33, abs=0.015)  # idle 16 Hz (speed in Hz)
    assert float(bench.thrust_eq57(90.0)) == pytest.approx(11.36, abs=0.01)
    F = np.array([0.5, 5.0, 11.0])
    np.testing.assert_allclose(bench.thrust_eq57(bench.speed_for_thrust(F)), F, rtol=1e-12)
    t = np.arange(0, 10, 0.005)
    w = bench.propeller_sine_speed(t)
    thrust = bench.thrust_eq57(w)
    assert w.min() == 16.0
    assert thrust.min() == pytest.approx(0.3216, abs=1e-4)
    assert thrust.max() == pytest.approx(11.0, abs=1e-3)
    clean = bench.sine(t, 0.2, 0, 11)
    above = clean > 0.33
    np.testing.assert_allclose(thrust[above], clean[above], rtol=1e-10)
    with pytest.raises(FlexError, match="speed_hz"):
        bench.thrust_eq57(-1.0)
