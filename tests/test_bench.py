import math

import numpy as np
import pytest
from scipy.signal import StateSpace, lsim

from flexfmu.errors import FlexError
from flexfmu.sensing import characterise
from flexfmu.sensing import rig as bench


def test_impulse_frequency_and_decrement():
    arm = bench.ClampedArm()
    t = np.arange(0, 1.5, 1e-4)
    out = arm.simulate(t, bench.impulse(t))
    # after the pulse the arm rings freely at the configured f_d = 21.3 Hz and decrement 0.1094
    # (zeta = 0.1094 / sqrt(4 pi^2 + 0.1094^2) = 0.017409); without noise the peak estimates agree
    # to 2e-9 (measured): 1e-6
    zeta = 0.1094 / math.sqrt(4 * math.pi**2 + 0.1094**2)
    assert arm.params.zeta == pytest.approx(zeta, rel=1e-12)
    for key in ("beta", "moment"):
        m = characterise.impulse_metrics(t, out[key])
        assert m["frequency"] == pytest.approx(21.3, rel=1e-6)
        assert m["log_decrement"] == pytest.approx(0.1094, rel=1e-6)
        assert m["zeta"] == pytest.approx(zeta, rel=1e-6)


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
    # a step from rest rings around the new equilibrium and settles: on the grid the force ramps
    # from 0 to 12 N over [0.1, 0.101] s (first-order hold), i.e. 12/h times the difference of two
    # unit ramps; the ramp response of I b'' + c b' + K b = F lever is closed form (below)
    F = np.where(t > 0.1, 12.0, 0.0)
    out = arm.simulate(t, F)
    beta_ref, rate_ref = _ramp_step(t, 0.1, 1e-3, 12.0, arm.params)
    assert out["beta"][0] == 0.0
    # the discretisation is exact for this force, so the two agree to the closed form's own rounding
    # (the difference of two ramps over h = 1 ms cancels ~1.9 s / 1 ms: measured 3.6e-13 of
    # beta_inf): 1e-10
    np.testing.assert_allclose(out["beta"], beta_ref, rtol=0, atol=1e-10 * beta)
    np.testing.assert_allclose(out["beta_dot"], rate_ref, rtol=0, atol=1e-10 * beta * arm.params.omega_n)
    np.testing.assert_allclose(out["moment"], 83.9 * beta_ref + arm.params.damping * rate_ref,
                               rtol=0, atol=1e-10 * 12 * arm.params.lever)
    # overshoot of a step 1 + exp(-pi zeta / sqrt(1 - zeta^2)) = 1.9468; the 1 ms ramp lowers it by
    # 0.947 (w_d h)^2 / 24 = 3.6e-4 of beta_inf and the 1 ms grid can miss the peak by 0.5 ms,
    # 0.947 (w_d 0.5 ms)^2 / 2 = 1.1e-3 of it at most (measured 1.9461, 3.7e-4 below): 2e-3
    zeta = arm.params.zeta
    assert out["beta"].max() / beta == pytest.approx(1 + math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)),
                                                     rel=2e-3)


def _ramp_step(t, t0, h, amplitude, p):
    """beta and beta' of the arm at rest for a force rising linearly from 0 at t0 to
    ``amplitude`` at t0 + h and held: amplitude/h [r(t - t0) - r(t - t0 - h)] with the unit-ramp
    response of w_n^2 / (s^2 + 2 zeta w_n s + w_n^2) times lever/K,
    r(s) = s - 2 zeta/w_n + e^{-zeta w_n s} [(2 zeta/w_n) cos(w_d s) + ((2 zeta^2 - 1)/w_d) sin(w_d s)],
    whose derivative is the unit-step response 1 - e^{-zeta w_n s} [cos(w_d s) + zeta w_n/w_d sin(w_d s)]."""
    wn = math.sqrt(p.K / p.I)
    zeta = p.damping / (2 * math.sqrt(p.K * p.I))
    wd = wn * math.sqrt(1 - zeta**2)

    def ramp(s):
        s = np.maximum(s, 0.0)
        e = np.exp(-zeta * wn * s)
        y = s - 2 * zeta / wn + e * (2 * zeta / wn * np.cos(wd * s) + (2 * zeta**2 - 1) / wd * np.sin(wd * s))
        dy = 1 - e * (np.cos(wd * s) + zeta * wn / wd * np.sin(wd * s))
        return y, dy

    (y1, d1), (y2, d2) = ramp(t - t0), ramp(t - t0 - h)
    g = amplitude / h * p.lever / p.K
    return g * (y1 - y2), g * (d1 - d2)


def _lsim(p, t, force):
    """beta and the moment K beta + c beta' from scipy.signal.lsim of I b'' + c b' + K b = F lever,
    with the force interpolated linearly between the samples (interp=True, a first-order hold),
    starting at the static equilibrium under the first force (the rig's convention)."""
    A = [[0.0, 1.0], [-p.K / p.I, -p.damping / p.I]]
    sys_ = StateSpace(A, [[0.0], [p.lever / p.I]], [[1.0, 0.0], [p.K, p.damping]], [[0.0], [0.0]])
    _, y, _ = lsim(sys_, force, t, X0=[force[0] * p.lever / p.K, 0.0], interp=True)
    return y[:, 0], y[:, 1]


def test_stepper_and_simulate_against_lsim():
    arm = bench.ClampedArm()
    p = arm.params
    # the stepper on an irregular grid (steps 0.5, 1 and 2 ms): lsim needs a uniform grid, so it
    # runs on the 0.5 ms lattice every point lies on, with the same piecewise-linear force
    rng = np.random.default_rng(0)
    t = np.concatenate([[0.0], np.cumsum(rng.choice([1e-3, 2e-3, 5e-4], 1000))])
    F = bench.sweep(t, periods=(0.5, 0.2), cycles=2)
    res = [arm.step(t[0], 0.0, F[0])] + [arm.step(t[k - 1], t[k] - t[k - 1], F[k]) for k in range(1, t.size)]
    res = np.array(res)
    lattice = np.arange(round(t[-1] / 5e-4) + 1) * 5e-4
    k = np.rint(t / 5e-4).astype(int)
    assert np.max(np.abs(lattice[k] - t)) < 1e-12
    beta, moment = (x[k] for x in _lsim(p, lattice, np.interp(lattice, t, F)))
    # both integrate the same force exactly: measured 2.4e-13 of the range after 1000 steps: 1e-11
    np.testing.assert_allclose(res[:, 0], beta, rtol=0, atol=1e-11 * np.ptp(beta))
    np.testing.assert_allclose(res[:, 1], moment, rtol=0, atol=1e-11 * np.ptp(moment))
    np.testing.assert_allclose(res[:, 2], p.lever * np.sin(res[:, 0]), rtol=1e-15)
    # the vectorised run on a uniform grid (a linear filter): measured 1.1e-14 of the range
    tu = np.arange(0, 1.0, 1e-3)
    Fu = bench.sweep(tu, periods=(0.5, 0.2), cycles=2)
    out = arm.simulate(tu, Fu)
    beta, moment = _lsim(p, tu, Fu)
    np.testing.assert_allclose(out["beta"], beta, rtol=0, atol=1e-11 * np.ptp(beta))
    np.testing.assert_allclose(out["moment"], moment, rtol=0, atol=1e-11 * np.ptp(moment))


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
