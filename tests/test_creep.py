import numpy as np
import pytest
from closed_forms import prony_continuous, prony_zoh, sine_loop_area

from flexfmu.errors import FlexError
from flexfmu.sensing import creep
from flexfmu.sensing.characterise import loop_area


def test_step_relaxes_with_tau():
    m = creep.from_creep((0.05,), (2.5,))
    t = np.arange(0, 20, 0.01)
    u = (t >= 1.0).astype(float)
    y = creep.simulate(m, t, u)
    k = np.searchsorted(t, 1.0)
    # u_k is held over the step ending at t_k, so the first sample at 1.0 has crept for one step
    assert y[k] == pytest.approx(0.95 + 0.05 * (1 - np.exp(-0.01 / 2.5)), rel=1e-12)
    assert y[k - 1] == 0.0
    sel = (t > 1.5) & (t < 10)
    slope = np.polyfit(t[sel], np.log(1.0 - y[sel]), 1)[0]
    assert -1 / slope == pytest.approx(2.5, rel=1e-3)
    assert y[-1] == pytest.approx(1.0, abs=1e-3)        # unity DC gain


def test_exact_zoh_independent_of_step():
    m = creep.Prony(G=0.9, c=(0.06, 0.04), tau=(0.5, 5.0))
    tf = np.linspace(0, 10, 10001)
    tc = tf[::50]
    yf = creep.simulate(m, tf, np.ones_like(tf) * 2)
    yc = creep.simulate(m, tc, np.ones_like(tc) * 2)
    np.testing.assert_allclose(yf[::50], yc, rtol=1e-12)  # constant input: exact at any step


def test_rate_dependent_loop():
    m = creep.from_creep((0.05,), (2.0,))
    areas = []
    for f in (0.1, 1.0):
        # 40 s at both rates: the start-up transient (states at rest at u = 0, mean 0.5) has
        # decayed to exp(-20) = 2e-9 in the last period
        t = np.arange(0, 40.0, 1 / (400 * f))
        u = 0.5 * (1 - np.cos(2 * np.pi * f * t))
        y = creep.simulate(m, t, u)
        n = 400
        areas.append(loop_area(u[-n:], y[-n:]))
        # y = G u + c x: G u draws no loop; c x on 400 samples per period has exactly the area
        # c A^2 (N sin(2 pi/N)/2) |Im H_zoh| (tests/closed_forms.py); measured 7e-8 and 5e-9 off
        assert areas[-1] == pytest.approx(0.05 * sine_loop_area(0.5, n, prony_zoh(f, 2.0, n)), rel=1e-6)
    # continuous time: loop ~ w tau / (1 + (w tau)^2), 0.487 at 0.1 Hz and 0.0791 at 1 Hz, ratio
    # 6.1615; the zero-order hold's half-step lead (w h / 2 = pi/400) lowers it to 6.133
    # (measured 6.1326): within 1 % of the continuous value
    cont = prony_continuous(0.1, 2.0).imag / prony_continuous(1.0, 2.0).imag
    assert cont == pytest.approx(6.1615, rel=1e-4)
    assert areas[0] / areas[1] == pytest.approx(cont, rel=0.01)


def test_stepper_identical_variable_dt():
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.001, 0.05, 400))
    t = np.insert(t, 5, t[4])  # a zero-length step
    u = np.sin(t) + rng.normal(size=t.size) * 0.1
    m = creep.Prony(G=0.8, c=(0.1, 0.1), tau=(0.3, 3.0))
    s = creep.PronyStepper(m)
    y = [s.step(t[0], 0.0, u[0])] + [s.step(t[k - 1], t[k] - t[k - 1], u[k]) for k in range(1, t.size)]
    assert np.array_equal(np.array(y), creep.simulate(m, t, u))


def test_fit_recovers():
    m = creep.Prony(G=0.92, c=(0.03, 0.05), tau=(0.5, 5.0))
    t = np.arange(0, 60, 0.02)
    u = np.floor(t / 4) % 3 + 0.3 * np.sin(0.7 * t)
    y = creep.simulate(m, t, u)
    f = creep.fit(t, u, y, (0.5, 5.0))
    assert f.G == pytest.approx(0.92, abs=1e-8)
    np.testing.assert_allclose(f.c, (0.03, 0.05), atol=1e-8)
    np.testing.assert_allclose(creep.tau_grid(0.1, 10), [0.1, 1, 10])


def test_errors():
    with pytest.raises(FlexError, match="tau"):
        creep.Prony(G=1.0, c=(0.1,), tau=(-1.0,))
    with pytest.raises(FlexError, match="dt"):
        creep.PronyStepper(creep.Prony()).step(0.0, -1.0, 1.0)
