"""flexfmu diagnose -> hysteresis compensator (issue 12.4): a bench record from the independent
generator (tests/independent_bench.py: its own backlash form, not the project's FMU
chain) is diagnosed; the compensator file it writes, loaded into the HysteresisCompensator FMU
through fmpy, shrinks the loop of a held-out record of the same gauge at another sample rate and
profile (sweep at 100 Hz, fit on a sine at 200 Hz). No file when the cause is not hysteresis."""
import json
import tomllib

import independent_bench as ib
import numpy as np
import pytest

from flexfmu.diagnosis import compensator
from flexfmu.diagnosis.api import run_diagnosis
from flexfmu.sensing import characterise, hysteresis, measurement

FORMS = {   # the gauge's own hysteresis, on the bridge ratio x of span xs
    "backlash": lambda t, x, xs: 0.88 * x + 0.12 * ib.backlash(x, 0.07 * xs),
    # the same loop turned over (2 x - backlash): clockwise, the output leading the input
    "clockwise": lambda t, x, xs: 0.88 * x + 0.12 * (2 * x - ib.backlash(x, 0.07 * xs)),
}
#: loop width on the held-out sweep falls by at least this factor (measured 30x backlash)
LOOP_FACTOR = 10.0


def _signed_area(x, y):
    """Shoelace area of the loop (x, y): > 0 counter-clockwise (the output lags the input)."""
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def test_a_clockwise_loop_is_not_physical_hysteresis(tmp_path, fmu_dir):
    """A loop that runs clockwise (the output leads the input: no passive material does; so does
    independent_bench's ``bouc_wen_clockwise``, its ``bouc_wen`` the other way) is not named hysteresis, and no compensator
    is written: the fit bounds the play weights to a counter-clockwise loop."""
    t = np.linspace(0, 10, 2001)
    x = 0.5 * (1 - np.cos(2 * np.pi * 0.2 * t))
    assert _signed_area(x[t > 5], FORMS["backlash"](t, x, 1.0)[t > 5]) > 0
    assert _signed_area(x[t > 5], FORMS["clockwise"](t, x, 1.0)[t > 5]) < 0
    assert _signed_area(x[t > 5], ib.bouc_wen_clockwise(x, 1.0, 0.25, 0.4, -0.4)[t > 5]) < 0
    assert _signed_area(x[t > 5], ib.bouc_wen(x, 1.0, 0.25, 0.4, -0.4)[t > 5]) > 0
    csv, _ = ib.make_record(tmp_path, "cw", ["hysteresis"], seed=1, prof="sine", fs=200.0,
                            effects=[(FORMS["clockwise"], {})])
    d, result = run_diagnosis(measurement.read(csv), tmp_path / "diag", fmu_dir=fmu_dir, plots=False)
    assert "hysteresis" not in d.cause.split("+"), d.cause
    assert "compensator" not in result


def _fmu_compensate(runner, values, v):
    r = runner("HysteresisCompensator", compensator.fmu_parameters(values))
    r.set(v_in=v[0])
    out = [r.get("v_out")[0]]
    for x in v[1:]:
        r.set(v_in=x)
        r.step(0.01)
        out.append(r.get("v_out")[0])
    return np.array(out)


@pytest.mark.parametrize("form", ["backlash"])
def test_diagnose_writes_a_compensator_that_shrinks_a_held_out_loop(tmp_path, fmu_dir, runner, form):
    fn = FORMS[form]
    csv, _ = ib.make_record(tmp_path, "fit", ["hysteresis"], seed=1, prof="sine", fs=200.0, effects=[(fn, {})])
    d, result = run_diagnosis(measurement.read(csv), tmp_path / "diag", fmu_dir=fmu_dir, plots=False)
    assert d.cause == "hysteresis"
    out = tmp_path / "diag"
    assert result["compensator"]["file"] == "compensator_parameters.json"
    assert json.loads((out / "diagnosis.json").read_text())["compensator"]["system_snippet"] == "compensator.toml"
    values = json.loads((out / "compensator_parameters.json").read_text())
    assert values["source"] == "diagnosis"          # the diagnosis' own PI model, inverted
    snip = tomllib.loads((out / "compensator.toml").read_text())["components"]["compensator"]
    assert snip["fmu"] == "HysteresisCompensator"
    assert snip["parameters"] == pytest.approx(compensator.fmu_parameters(values))
    # a held-out record of the same gauge: another profile, another rate, another noise
    csv2, _ = ib.make_record(tmp_path, "held", ["hysteresis"], seed=2, prof="sweep", fs=100.0, effects=[(fn, {})])
    m2 = measurement.read(csv2)
    F, v = m2.u, m2.y
    got = _fmu_compensate(runner, values, v)
    ref = hysteresis.compensate_voltage(hysteresis.law_from_parameters(values), v, values["scale_in"],
                                        values["scale_out"])
    assert got == pytest.approx(ref, rel=1e-12, abs=1e-15)
    lin, comp = v / values["scale_in"], got / values["scale_out"]
    w_lin, w_comp = characterise.loop_width(F, lin), characterise.loop_width(F, comp)
    assert w_comp * LOOP_FACTOR < w_lin, (w_lin, w_comp)
    rms = lambda e: float(np.sqrt(np.mean(e ** 2)))     # noqa: E731
    assert rms(comp - F) * 3 < rms(lin - F)


def test_no_compensator_when_the_cause_is_not_hysteresis(tmp_path, fmu_dir):
    csv, _ = ib.make_record(tmp_path, "gain", ["gain"], seed=3, fs=100.0)
    d, result = run_diagnosis(measurement.read(csv), tmp_path / "diag", fmu_dir=fmu_dir, plots=False)
    assert d.cause == "gain"
    assert "compensator" not in result
    assert not (tmp_path / "diag" / "compensator_parameters.json").exists()
    assert not (tmp_path / "diag" / "compensator.toml").exists()
    assert compensator.parameters(d) is None


def test_a_model_without_analytic_inverse_falls_back_to_an_nnls_fit(tmp_path):
    """fraction = 1 (no linear share: p_0 = 0, no inverse): the PI model is fitted by NNLS on the
    record's fitting part instead (source pi_fit), and its inverse still shrinks the loop on the
    held-out part; a pair naming hysteresis gets a compensator too."""
    from types import SimpleNamespace

    from flexfmu.diagnosis.bench import replay
    from flexfmu.diagnosis.bench.candidates import Config
    csv, _ = ib.make_record(tmp_path, "fit", ["hysteresis"], seed=4, prof="sine", fs=100.0,
                            effects=[(FORMS["backlash"], {})])
    m = measurement.read(csv)
    held = m.t > m.t[0] + 0.7 * (m.t[-1] - m.t[0])
    cfg = Config("hysteresis_creep", sensor={"hysteresis_fraction": 1.0, "hysteresis_span": 0.1,
                                             "hysteresis_shape": 0.0, "creep_amplitude": 0.01, "creep_tau": 1.0})
    d = SimpleNamespace(measurement=m, cause="creep+hysteresis", config=cfg, heldout_mask=held,
                        readout=replay.bench_readout(m, replay.bench_grid(m)))
    values = compensator.parameters(d)
    assert values["source"] == "pi_fit" and values["n_plays"] == compensator.FALLBACK_PLAYS
    pi = hysteresis.from_parameters(values)
    F, v = m.u[held], m.y[held]
    comp = hysteresis.compensate_voltage(pi, v, values["scale_in"], values["scale_out"]) / values["scale_out"]
    w_lin, w_comp = characterise.loop_width(F, v / values["scale_in"]), characterise.loop_width(F, comp)
    assert w_comp * 5 < w_lin, (w_lin, w_comp)      # measured 0.207 -> 0.019 N
    d.cause = "creep"
    assert compensator.parameters(d) is None
