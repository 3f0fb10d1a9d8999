"""Hysteresis compensation (issue 12.4): the analytic Prandtl-Ishlinskii inverse is exact, and
the inverse of a model fitted on one record shrinks the loop and the force error on another
(held-out) record with minor loops. The bench numbers: orchestration/hysteresis_compensation.py."""
import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.sensing import characterise, hysteresis


@pytest.mark.parametrize("model", [
    hysteresis.uniform_model(0.1, 0.3, 8),
    hysteresis.uniform_model(0.4, 1.0, 5, shape=-2.0),
    hysteresis.PrandtlIshlinskii((0.0, 0.1, 0.2, 0.5), (0.7, 0.1, 0.0, 0.2)),
])
def test_inverse_is_exact(model):
    u = np.cumsum(np.random.default_rng(0).standard_normal(3000)) * 0.05
    inv = hysteresis.inverse(model)
    assert np.abs(hysteresis.simulate(inv, hysteresis.simulate(model, u)) - u).max() < 1e-12
    assert np.abs(hysteresis.simulate(model, hysteresis.simulate(inv, u)) - u).max() < 1e-12


def test_inverse_needs_an_invertible_model():
    with pytest.raises(FlexError, match="p_0 > 0"):
        hysteresis.inverse(hysteresis.PrandtlIshlinskii((0.0, 0.1), (1.0, -0.1)))


def test_loop_width_of_a_known_play():
    """A single play of threshold r on a 0..U..0 sweep: the branches are 2 r apart."""
    F = np.concatenate([np.linspace(0, 10, 501), np.linspace(10, 0, 501)[1:]])
    est = hysteresis.simulate(hysteresis.PrandtlIshlinskii((0.5,), (1.0,)), F)
    assert characterise.loop_width(F, est, bins=10) == pytest.approx(1.0, abs=1e-9)


def test_compensation_on_a_held_out_record():
    truth = hysteresis.uniform_model(0.1, 3.6, 8)                  # the gauge (force units)
    rng = np.random.default_rng(1)
    t = np.arange(0, 20, 0.02)
    fit_F = 6 + 6 * np.sin(2 * np.pi * 0.2 * t - np.pi / 2)         # the fit record: 0..12 N sine
    fit_y = hysteresis.simulate(truth, fit_F) + 0.003 * rng.standard_normal(t.size)
    model = hysteresis.fit(fit_F, fit_y, n=10)
    inv = hysteresis.inverse(model)
    # held out: a decaying oscillation with minor loops
    F = 6 + 5 * np.exp(-t / 8) * np.sin(2 * np.pi * 0.35 * t) + 1.0 * np.sin(2 * np.pi * 1.1 * t)
    y = hysteresis.simulate(truth, F) + 0.003 * rng.standard_normal(t.size)
    comp = hysteresis.simulate(inv, y)
    rms = lambda e: float(np.sqrt(np.mean(e ** 2)))                  # noqa: E731
    assert rms(comp - F) * 3 < rms(y - F)
    assert characterise.loop_width(F, comp) * 3 < characterise.loop_width(F, y)


def test_compensate_from_a_relaxed_start():
    """A sensor that settled at its first load (plays at the first input, as StrainSensor
    starts) is inverted exactly by compensate(), which starts the inverse's plays there."""
    model = hysteresis.uniform_model(0.2, 2.0, 6)
    u = 3.0 + np.cumsum(np.random.default_rng(5).standard_normal(2000)) * 0.05
    y = hysteresis.simulate(model, u, w0=np.full(model.r.shape, u[0]))
    assert np.abs(hysteresis.compensate(hysteresis.inverse(model), y) - u).max() < 1e-12
