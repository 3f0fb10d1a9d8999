import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.sensing import hysteresis as hy
from flexfmu.sensing.characterise import loop_area

MODEL = hy.PrandtlIshlinskii((0.0, 0.1, 0.2, 0.3, 0.4), (0.6, 0.15, 0.1, 0.1, 0.05))


def _sine(f, fs=2000.0, cycles=3):
    t = np.arange(0, cycles / f, 1 / fs)
    return 0.5 * (1 - np.cos(2 * np.pi * f * t))


def test_play_operator():
    w = hy.play_outputs([0.0, 1.0, 0.8, 0.5, 1.2], [0.25])[:, 0]
    np.testing.assert_allclose(w, [0.0, 0.75, 0.75, 0.75, 0.95])


def test_rate_independent():
    areas = []
    for f in (0.1, 1.0):
        u = _sine(f)
        y = hy.simulate(MODEL, u)
        n = u.size // 3
        areas.append(loop_area(u[n:2 * n], y[n:2 * n]))  # second cycle
    assert areas[0] > 0.01
    assert areas[0] == pytest.approx(areas[1], rel=1e-3)
    # the branches coincide point by point (second cycle, rising half)
    branches = []
    for f in (0.1, 1.0):
        u = _sine(f)
        y = hy.simulate(MODEL, u)
        n = u.size // 3
        rise = slice(n, n + n // 2)
        branches.append(np.interp(np.linspace(0.05, 0.95, 19), u[rise], y[rise]))
    np.testing.assert_allclose(branches[0], branches[1], atol=1e-4)


def test_return_point_memory():
    a = np.array([0.0, 1.0, 0.2, 0.8])
    b = np.array([0.0, 1.0, 0.2, 0.6, 0.35, 0.6, 0.8])
    ya, yb = hy.simulate(MODEL, a), hy.simulate(MODEL, b)
    assert yb[5] == pytest.approx(yb[3], abs=1e-14)      # minor loop closes
    assert yb[-1] == pytest.approx(ya[-1], abs=1e-14)    # and is wiped out
    assert yb[4] != pytest.approx(np.interp(0.35, [0.2, 0.6], [yb[2], yb[3]]))  # it was a loop


def test_stepper_identical():
    rng = np.random.default_rng(0)
    u = np.cumsum(rng.normal(size=500)) * 0.05
    s = hy.PIStepper(MODEL)
    y = np.array([s.step(x) for x in u])
    assert np.array_equal(y, hy.simulate(MODEL, u))


def test_fit_recovers_weights():
    rng = np.random.default_rng(1)
    u = np.concatenate([_sine(1.0, 200, 2), 0.3 + 0.4 * _sine(2.0, 200, 2), rng.uniform(0, 1, 200)])
    y = hy.simulate(MODEL, u)
    fitted = hy.fit(u, y, thresholds=MODEL.thresholds)
    np.testing.assert_allclose(fitted.weights, MODEL.weights, atol=1e-8)
    fitted2 = hy.fit(u, y, n=10, r_max=0.5)
    np.testing.assert_allclose(hy.simulate(fitted2, u), y, atol=1e-8)


def test_uniform_model():
    m = hy.uniform_model(0.1, 0.3, 8)
    assert m.branch_gain == pytest.approx(1.0)
    u = np.concatenate([np.linspace(0, 1, 501), np.linspace(1, 0, 501)])
    y = hy.simulate(m, u)
    gap = np.interp(0.5, u[501:][::-1], y[501:][::-1]) - np.interp(0.5, u[:501], y[:501])
    assert gap == pytest.approx(0.1 * 0.3, rel=0.05)  # opening ~ fraction * r_max


def test_errors():
    with pytest.raises(FlexError, match="same length"):
        hy.PrandtlIshlinskii((0.0, 0.1), (1.0,))
    with pytest.raises(FlexError, match="increasing"):
        hy.PrandtlIshlinskii((0.1, 0.1), (1.0, 1.0))
    with pytest.raises(FlexError, match="u holds a non-finite"):
        hy.simulate(MODEL, [0.0, np.nan])
