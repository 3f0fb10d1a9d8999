"""The Readout's first-order lag: exact for an input linear between the time points (first-order
hold, ``bridge.lag_coefficients``), checked against independent solutions of ``lag dl/dt = v - l``.

What is asserted:
* sympy: ``lag_step`` with ``lag_coefficients`` is the ODE's solution over a step of a ramp input;
* against a 1000x oversampled RK4 solution of the ODE for inputs linear between the samples
  (a ramp, a ramp then a hold, random samples on a non-uniform grid), at dt/lag 0.01 to 2: equal
  to 1e-12 of the input's scale (1), where the old zero-order-hold form (input held at the step's
  end value) is off by more than 1e-4;
* against scipy's DOP853 solution for a sine with 400 steps a period, dt/lag 0.01 to 2: the error
  is at most the input's own interpolation error (h w)^2 / 8 (a lag has a positive impulse
  response of unit area: it cannot grow an input error) and at least 100x below the old form's;
* the lag evaluated on every 5th point of a grid equals the one on the grid at those points
  to 1e-4 of the amplitude (no shift: the old form shifted by 2 grid steps, 40x more);
* a step at a time point (the time given twice) is ``1 - exp(-(t - t_j) / lag)`` to 1e-15; DC
  gain 1 (a constant stays bit for bit in the stepper, to 1e-15 on the uniform-grid filter);
* ``ReadoutStepper`` equals ``record``: bit for bit off a uniform grid, to 1e-15 V on one
  (``scipy.signal.lfilter``), and the Readout FMU through fmpy equals the stepper bit for bit.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.sensing import bridge

RATIOS = (0.01, 0.1, 0.5, 1.0, 2.0)          # dt / lag
H = 1e-3


def _zoh(t, v, lag):
    """The form before (the input held over each step at its end value), written out here."""
    out = np.empty_like(v)
    out[0] = v[0]
    for k in range(1, v.size):
        out[k] = out[k - 1] + (1 - math.exp(-(t[k] - t[k - 1]) / lag)) * (v[k] - out[k - 1])
    return out


def _rk4_linear_between(t, v, lag, sub=1000):
    """RK4 with ``sub`` steps per sample interval of ``lag l' = u - l``, ``u`` linear between the
    samples; from rest at v[0]."""
    out = [float(v[0])]
    y = float(v[0])
    for k in range(1, len(t)):
        h = (t[k] - t[k - 1]) / sub
        if h == 0:
            out.append(y)
            continue
        u0, du = float(v[k - 1]), float(v[k] - v[k - 1]) / sub
        for i in range(sub):
            ua, um, ub = u0 + i * du, u0 + (i + 0.5) * du, u0 + (i + 1) * du
            k1 = (ua - y) / lag
            k2 = (um - (y + 0.5 * h * k1)) / lag
            k3 = (um - (y + 0.5 * h * k2)) / lag
            k4 = (ub - (y + h * k3)) / lag
            y += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(y)
    return np.array(out)


def test_the_step_is_the_odes_solution_for_a_ramp_sympy():
    import sympy as sp
    s, h, tau = sp.symbols("s h tau", positive=True)
    l0, v0, v1 = sp.symbols("l0 v0 v1", real=True)
    l = sp.Function("l")
    sol = sp.dsolve(sp.Eq(tau * l(s).diff(s), v0 + (v1 - v0) * s / h - l(s)), l(s), ics={l(0): l0}).rhs
    x = h / tau
    c_hold, c_ramp = 1 - sp.exp(-x), 1 - (1 - sp.exp(-x)) / x          # the docstring's coefficients
    assert sp.simplify(sol.subs(s, h) - bridge.lag_step(l0, v0, v1, c_hold, c_ramp)) == 0
    # and the numbers lag_coefficients gives are those to 40 digits, closed form and series alike
    for r in (1e-9, 1e-4, 0.0099, 0.0101, 0.3, 2.0, 50.0):
        ch, cr = bridge.lag_coefficients(r, 1.0)
        xr = sp.Float(r, 40)
        assert float(ch) == pytest.approx(float(sp.N(c_hold.subs({h: xr, tau: 1}), 40)), rel=1e-15)
        assert float(cr) == pytest.approx(float(sp.N(c_ramp.subs({h: xr, tau: 1}), 40)), rel=1e-13)


@pytest.mark.parametrize("r", RATIOS)
def test_inputs_linear_between_samples_are_exact_where_the_hold_was_not(r):
    lag = H / r
    n = 30
    t = np.arange(n + 1) * H
    rng = np.random.default_rng(int(r * 1000))
    cases = {"ramp": 2.0 * t / t[-1] - 1.0,
             "ramp_hold": np.minimum(t, 10 * H) / (10 * H),
             "random": rng.normal(size=t.size)}
    tn = np.concatenate(([0.0], np.cumsum(H * rng.uniform(0.2, 1.8, n))))   # a non-uniform grid
    for name, v in cases.items():
        ref = _rk4_linear_between(t, v, lag)
        new = bridge.lagged(t, v, lag)
        np.testing.assert_allclose(new, ref, rtol=0, atol=1e-12, err_msg=name)
        assert np.max(np.abs(_zoh(t, v, lag) - ref)) > 1e-4, name
    v = cases["random"]
    np.testing.assert_allclose(bridge.lagged(tn, v, lag), _rk4_linear_between(tn, v, lag), rtol=0, atol=1e-12)


@pytest.mark.parametrize("r", RATIOS)
def test_a_sine_is_within_its_interpolation_error_and_far_below_the_hold(r):
    from scipy.integrate import solve_ivp
    lag = H / r
    ppp = 400                                           # steps a period
    w = 2 * math.pi / (ppp * H)
    t = np.arange(ppp + 1) * H
    v = np.sin(w * t)
    ref = solve_ivp(lambda s, y: (math.sin(w * s) - y) / lag, (0.0, t[-1]), [0.0], method="DOP853",
                    t_eval=t, rtol=1e-12, atol=1e-14, max_step=min(H, lag)).y[0]
    err_new = np.max(np.abs(bridge.lagged(t, v, lag) - ref))
    err_old = np.max(np.abs(_zoh(t, v, lag) - ref))
    assert err_new <= (H * w) ** 2 / 8, (err_new, (H * w) ** 2 / 8)
    assert err_new < 1e-2 * err_old, (err_new, err_old)


def test_the_lag_on_every_fifth_point_is_the_lag_on_the_grid():
    """What the bench fit relies on (it evaluates on the record's samples, the prediction is on the
    master's grid): a 200 Hz sample of a 1 kHz grid, an 8 ms lag of a 1 Hz sine."""
    t = np.arange(2001) * H
    v = np.sin(2 * math.pi * t)
    fine, coarse = bridge.lagged(t, v, 8e-3)[::5], bridge.lagged(t[::5], v[::5], 8e-3)
    dev = np.max(np.abs(coarse - fine))
    assert dev < 1e-4
    old = np.max(np.abs(_zoh(t[::5], v[::5], 8e-3) - _zoh(t, v, 8e-3)[::5]))
    assert old > 40 * dev                # the old form: 2 grid steps of lead more on the samples


def test_step_response_and_dc_gain_are_exact():
    lag = 7e-3
    t = np.concatenate((np.arange(0, 11) * H, np.arange(10, 60) * H))      # 10 ms twice: the step
    t.sort()
    v = np.where(np.arange(t.size) > 10, 1.0, 0.0)                        # 0 up to the first 10 ms
    got = bridge.lagged(t, v, lag)
    after = np.arange(t.size) > 10
    np.testing.assert_allclose(got[after], -np.expm1(-(t[after] - 10 * H) / lag), rtol=0, atol=1e-15)
    assert np.all(got[~after] == 0.0)
    st = bridge.ReadoutStepper(bridge.ReadoutParams(sample_rate=None, adc_bits=None, noise_db=None, lag=lag,
                                                    linearised=True, excitation=4.0, adc_range=10.0))
    got_st = np.array([st.step(tk, -vk, vk)[0] for tk, vk in zip(t, v)])   # 4 (v + v) / 4 = 2 v
    np.testing.assert_array_equal(got_st, 2.0 * bridge.lagged(t, v, lag))
    # DC gain 1: a constant input stays (bit for bit per step; to rounding through lfilter)
    c = np.full(500, 0.0123)
    tu = np.arange(500) * H
    for r in RATIOS:
        assert np.all(bridge.lagged(tu + 1e-7 * (np.arange(500) % 2), c, H / r) == 0.0123)   # non-uniform
        np.testing.assert_allclose(bridge.lagged(tu, c, H / r), 0.0123, rtol=1e-15)


def test_stepper_equals_record_with_a_lag():
    rng = np.random.default_rng(5)
    n = 600
    tu = np.arange(n) * H
    tn = np.concatenate(([0.0], np.cumsum(H * rng.uniform(0.0, 2.0, n - 1))))     # non-uniform
    tn[100] = tn[99]                                                               # a repeat
    t2 = np.concatenate(([0.0], tn[:-1]))                                          # t0 twice
    top = -2e-3 * (1 + np.sin(9 * tu)) + 1e-5 * rng.standard_normal(n)
    lag = bridge.ReadoutParams(sample_rate=None, adc_bits=None, noise_db=None, lag=4e-3)
    more = bridge.ReadoutParams(sample_rate=None, adc_bits=None, seed=2, lag=0.5e-3, delay=3e-3, offset=1e-4)
    # (not t0 twice with a delay: delayed() holds the first value before t0, the stepper the last at t0)
    for t, exact, params in ((tu, False, (lag, more)), (tn, True, (lag, more)), (t2, True, (lag,))):
        for p in params:
            vb, vo = bridge.record(t, top, -top, p)
            st = bridge.ReadoutStepper(p)
            got = np.array([st.step(tk, a, -a) for tk, a in zip(t, top)])
            np.testing.assert_array_equal(got[:, 1], vb)
            if exact:
                np.testing.assert_array_equal(got[:, 0], vo)
            else:
                np.testing.assert_allclose(got[:, 0], vo, rtol=0, atol=1e-15)
            assert np.max(np.abs(vo - bridge.record(t, top, -top, p.replace(lag=0.0))[1])) > 1e-6   # it lags


def test_readout_fmu_with_a_lag_equals_the_stepper(runner):
    p = dict(sample_rate=0.0, adc_bits=0.0, noise_db=-400.0, lag=6e-3, delay=2e-3)
    lib = bridge.ReadoutParams(sample_rate=None, adc_bits=None, noise_db=None, lag=6e-3, delay=2e-3)
    t = np.arange(301) * H
    top = -2e-3 * (1 + np.sin(2 * math.pi * 5 * t))
    r = runner("Readout", p)
    r.set(dr_top=top[0], dr_bottom=-top[0])
    got = [r.get("v_out")[0]]
    te = [0.0]
    for k in range(1, t.size):
        r.set(dr_top=top[k], dr_bottom=-top[k])
        r.step(H)
        te.append(r.t)
        got.append(r.get("v_out")[0])
    st = bridge.ReadoutStepper(lib)
    ref = [st.step(tk, a, -a)[0] for tk, a in zip(te, top)]
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_allclose(got, bridge.record(np.array(te), top, -top, lib)[1], rtol=0, atol=1e-15)
