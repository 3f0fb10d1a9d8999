"""FMI conformance of every FMU from ``build_all``: modelDescription validity,
repeated and concurrent instances in one process, truthful capability flags."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

import flexfmu.fmu.base as fmi
from flexfmu.fmu.build import MODELS, build_all, default_out


@pytest.fixture(scope="module")
def fmus():
    return {p.stem: p for p in build_all(default_out(), names=list(MODELS))}


class _Run:
    """One fmpy instance of an FMU, stepped with fixed inputs."""

    def __init__(self, path, name, unzip):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip, instanceName=name,
                           modelIdentifier=self.md.coSimulation.modelIdentifier)
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()

    def step(self, t, h, inputs=None):
        if inputs:
            self.s.setReal([self.vr[k] for k in inputs], list(inputs.values()))
        self.s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return self.s.getReal([self.vr[k] for k in self.outs])

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


#: every FMU's variables as main built them before the parameters moved onto their dataclass
#: fields (name, type, unit, causality, variability, start, description, in value-reference order;
#: the 3D craft's FMUs as main built them at 1743441, before theirs moved)
BEFORE = Path(__file__).parent / "data" / "fmi2_model_descriptions_before.json"
#: descriptions that changed since on purpose, (FMU, variable) -> now: a port declared from a
#: shared field takes that field's one wording (Rotors' c_f is RotorEffectsParams.c_f)
DESCRIBED_SINCE = {("Rotors", "c_f"): "lift coefficient (Eq. 3.26)"}


def test_model_variables_are_those_of_the_build_before_the_codec(fmus):
    """Declaring the parameter ports from the dataclass fields (flexfmu.fmu.codec) kept every
    FMU's variables: names, types, units, causality, variability, start values (as written in
    the XML), descriptions and their order (the value references); a port added since
    (FlexibleAirframe's ``integrator``) comes after them, so no value reference moved."""
    before = json.loads(BEFORE.read_text())
    assert set(before) <= set(MODELS)              # FMUs added since are not in the snapshot
    changed = {}
    for name in before:
        md = read_model_description(str(fmus[name]))
        now = [{"name": v.name, "type": v.type, "unit": v.unit, "causality": v.causality,
                "variability": v.variability, "start": v.start, "description": v.description}
               for v in md.modelVariables]
        was = [dict(v, description=DESCRIBED_SINCE.get((name, v["name"]), v["description"]))
               for v in before[name]["variables"]]
        if now[:len(was)] != was:                  # ports added since come after the old ones
            changed[name] = [(a, b) for a, b in zip(now, was) if a != b] or \
                f"{len(now)} variables, were {len(was)}"
    assert not changed, changed


@pytest.mark.parametrize("name", list(MODELS))
def test_validate_fmu(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


@pytest.mark.parametrize("name", list(MODELS))
def test_capabilities_declared(fmus, name):
    cs = read_model_description(str(fmus[name])).coSimulation
    assert cs.needsExecutionTool is False                  # runs in any FMI host with libpython
    assert cs.canHandleVariableCommunicationStepSize is True
    # truthful because FlexSlave puts its model into the state (see the test below)
    assert cs.canGetAndSetFMUstate is True


@pytest.mark.parametrize("name", list(MODELS))
def test_load_init_step_terminate_twice(fmus, name, tmp_path):
    results = []
    for k in range(2):                                      # two lifetimes in one process
        unzip = extract(str(fmus[name]), unzipdir=str(tmp_path / f"u{k}"))
        r = _Run(fmus[name], f"{name}_{k}", unzip)
        out = [r.step(i * 1e-3, 1e-3) for i in range(20)]
        r.close()
        shutil.rmtree(unzip)
        assert np.all(np.isfinite(out))
        results.append(out)
    np.testing.assert_array_equal(results[0], results[1])


@pytest.mark.parametrize("name, inputs", [
    ("FlexibleAirframe", ({"f1": 2.4, "f2": 2.2}, {"f1": 2.1, "f2": 2.5})),
    ("Rotors", ({"u1": 1700.0, "u2": 1900.0}, {"u1": 2000.0, "u2": 1600.0})),
])
def test_two_instances_at_once(fmus, name, inputs, tmp_path):
    """Two instances (say one per arm) interleaved in one process behave like two solo runs."""
    unzip = extract(str(fmus[name]), unzipdir=str(tmp_path / "u"))

    def solo(inp, tag):
        r = _Run(fmus[name], tag, unzip)
        out = [r.step(i * 1e-3, 1e-3, inp) for i in range(50)]
        r.close()
        return out

    ref = [solo(inp, f"solo{k}") for k, inp in enumerate(inputs)]
    a, b = (_Run(fmus[name], f"arm{k}", unzip) for k in (1, 2))
    got_a, got_b = [], []
    for i in range(50):
        got_a.append(a.step(i * 1e-3, 1e-3, inputs[0]))
        got_b.append(b.step(i * 1e-3, 1e-3, inputs[1]))
    a.close()
    b.close()
    np.testing.assert_array_equal(got_a, ref[0])
    np.testing.assert_array_equal(got_b, ref[1])
    assert not np.allclose(got_a, got_b)


def _rollback_error(path, tmp_path, tag):
    md = read_model_description(str(path))
    r = _Run(path, tag, extract(str(path), unzipdir=str(tmp_path / tag)))
    for i in range(100):
        r.step(i * 1e-3, 1e-3, {"f1": 2.5, "f2": 2.3})
    state = r.s.getFMUstate()
    a = [r.step(0.1 + i * 1e-3, 1e-3, {"f1": 2.6, "f2": 2.2}) for i in range(100)]
    r.s.setFMUstate(state)
    b = [r.step(0.1 + i * 1e-3, 1e-3, {"f1": 2.6, "f2": 2.2}) for i in range(100)]
    r.s.freeFMUstate(state)
    r.close()
    assert md.coSimulation.canGetAndSetFMUstate
    return float(np.max(np.abs(np.array(a) - np.array(b))))


def test_fmu_state_needs_the_model_in_the_state(fmus, tmp_path, monkeypatch):
    """pythonfmu --handle-state saves only the registered variables; the airframe's
    integrator state lives in ``self.model``, so a rollback is silently wrong unless
    FlexSlave adds the model to the state (``FlexSlave._get_fmu_state``). Both halves on
    the shipped FMU: with pythonfmu's own state functions put back on FlexSlave (the FMU
    runs in this process and uses this process' flexfmu, so the patch reaches it) the
    rollback is wrong by centimetres; with FlexSlave's it replays bit for bit."""
    assert "_get_fmu_state" in fmi.FlexSlave.__dict__ and "_set_fmu_state" in fmi.FlexSlave.__dict__
    path = fmus["FlexibleAirframe"]
    with monkeypatch.context() as m:
        m.setattr(fmi.FlexSlave, "_get_fmu_state", fmi.Fmi2Slave._get_fmu_state)
        m.setattr(fmi.FlexSlave, "_set_fmu_state", fmi.Fmi2Slave._set_fmu_state)
        assert _rollback_error(path, tmp_path, "variables_only") > 1e-3
    assert fmi.FlexSlave._get_fmu_state is not fmi.Fmi2Slave._get_fmu_state      # undone
    assert _rollback_error(path, tmp_path, "with_model") == 0.0