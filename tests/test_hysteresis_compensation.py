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
    hysteresis.uniform_model(-0.3, 1.0, 8, shape=0.5),        # negative weights, partial sums > 0
])
def test_inverse_is_exact(model):
    u = np.cumsum(np.random.default_rng(0).standard_normal(3000)) * 0.05
    inv = hysteresis.inverse(model)
    assert np.abs(hysteresis.simulate(inv, hysteresis.simulate(model, u)) - u).max() < 1e-12
    assert np.abs(hysteresis.simulate(model, hysteresis.simulate(inv, u)) - u).max() < 1e-12


def test_inverse_needs_an_invertible_model():
    with pytest.raises(FlexError, match="p_0 > 0"):
        hysteresis.inverse(hysteresis.PrandtlIshlinskii((0.0, 0.1), (1.0, -1.2)))   # a falling branch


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


def _backlash_gauge(F, thresholds, weights, start):
    """An independent generator of a hysteretic reading: a weighted sum of backlash elements
    written out here (each output stays within +-r of the force, moving only when pushed)."""
    out = []
    w = [start] * len(thresholds)
    for f in F:
        for i, r in enumerate(thresholds):
            if f - w[i] > r:
                w[i] = f - r
            elif w[i] - f > r:
                w[i] = f + r
        out.append(sum(p * wi for p, wi in zip(weights, w)))
    return np.array(out)


COMP_MODEL = hysteresis.PrandtlIshlinskii((0.0, 0.05, 0.1, 0.2, 0.4), (0.8, 0.05, 0.05, 0.06, 0.04))
SCALE_IN, SCALE_OUT = 2.05e-3, 2.071e-3       # [V/N]


def test_compensator_parameters_round_trip():
    assert hysteresis.from_parameters(hysteresis.to_parameters(COMP_MODEL)) == COMP_MODEL
    big = hysteresis.uniform_model(0.1, 1.0, hysteresis.MAX_PLAYS + 1)
    with pytest.raises(FlexError, match="at most"):
        hysteresis.to_parameters(big)


def test_compensator_fmu_equals_the_library_and_removes_an_independent_gauges_hysteresis(runner):
    """Through fmpy: the HysteresisCompensator FMU equals compensate_voltage (and the Compensator
    stepper) sample by sample; on a reading from the independent backlash generator with the
    same plays, its output over scale_out is the force (to rounding), while the raw reading is
    up to the loop's half width off."""
    t = np.arange(0, 3, 1e-3)
    F = 1.3 + 0.3 * np.sin(2 * np.pi * 1.0 * t) + 0.1 * np.sin(2 * np.pi * 7.0 * t)
    v = SCALE_IN * _backlash_gauge(F, COMP_MODEL.thresholds, COMP_MODEL.weights, F[0])
    ref = hysteresis.compensate_voltage(COMP_MODEL, v, SCALE_IN, SCALE_OUT)
    st = hysteresis.Compensator(COMP_MODEL, SCALE_IN, SCALE_OUT)
    assert [st.step(x) for x in v[:200]] == pytest.approx(ref[:200], rel=1e-13)
    params = {**hysteresis.to_parameters(COMP_MODEL), "scale_in": SCALE_IN, "scale_out": SCALE_OUT}
    r = runner("HysteresisCompensator", params)
    r.set(v_in=v[0])
    got = [r.get("v_out")[0]]
    for x in v[1:]:
        r.set(v_in=x)
        r.step(1e-3)
        got.append(r.get("v_out")[0])
    got = np.array(got)
    assert got == pytest.approx(ref, rel=1e-12, abs=1e-15)
    assert np.abs(got / SCALE_OUT - F).max() < 1e-9
    assert np.abs(v / SCALE_IN - F).max() > 0.02


def test_compensator_fmu_default_passes_the_voltage_through(runner):
    r = runner("HysteresisCompensator")
    for x in (1e-3, 2e-3, 1.5e-3):
        r.set(v_in=x)
        r.step(1e-3)
        assert r.get("v_out")[0] == pytest.approx(x, rel=1e-12)


def test_compensator_in_flight_lowers_the_observer_error(fmu_dir):
    """traj3_observer_hysteresis (hysteretic gauges, the shipped bench fit in HysteresisCompensator
    FMUs between the Readouts and the ThrustObserver), 3.5 s. With the observer's external-load
    states off (``disturbance`` false: the filter whose error is the gauges' 10 % under-read) the
    rms thrust error falls with the compensators in the chain (the plays flexfmu diagnose identified
    on the bench sine; measured 1.48 / 1.46 -> 0.64 / 0.75 mN, rotor 1 / 2). With them on (the
    default) the filter's own lag on T3's collective (about 1.4 mN) dominates and the compensators
    are neutral (measured 1.42 / 1.60 mN without, 1.59 / 1.83 mN with, 1.7-2.0 % of the 83 mN
    change): both within 3 % (orchestration/hysteresis_compensation.py on 10 s: 0.72 / 0.70 %
    without, 0.85 / 0.82 % with)."""
    import flexfmu
    from flexfmu.analysis import observer
    s = observer.hysteresis_flight_system(stop=3.5)
    assert ("observer", "v1", "compensator1", "v_out") in s.connections
    assert ("compensator2", "v_in", "readout2", "v_out") in s.connections
    e = {}
    for dist in (False, True):
        for c in (False, True):
            sy = observer.hysteresis_flight_system(c, stop=3.5)
            sy.set_parameter("observer", "disturbance", dist)
            e[dist, c] = observer.thrust_errors(flexfmu.simulate(sy, fmu_dir=fmu_dir))
    for rot in ("rotor1", "rotor2"):
        assert e[False, True][rot]["observer_rms_N"] < 0.6 * e[False, False][rot]["observer_rms_N"], (rot, e)
        for c in (False, True):
            assert e[True, c][rot]["observer_rms_percent"] < 3.0, (rot, c, e[True, c])
