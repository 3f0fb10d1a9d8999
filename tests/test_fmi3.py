"""FMI 3.0 twins (``flexfmu build --fmi 3``): every FMU passes fmpy's validation, declares the
variables of its FMI 2 twin (names, value references, units, causality, variability, start,
description) plus the independent ``time``, and gives the same outputs as its FMI 2 twin on the
same input signal through ``fmpy.simulate_fmu`` (to 1e-12 of each output's scale)."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from flexfmu.fmu.build import MODELS, build_all

#: FMI 2 type -> FMI 3 type of a twin's variable
TYPES = {"Real": "Float64", "Boolean": "Boolean", "String": "String"}
STOP, STEP = 0.2, 1e-3


@pytest.fixture(scope="module")
def twins(tmp_path_factory):
    """Both builds of every FMU (from the content-hash cache), built once for this module."""
    d = tmp_path_factory.mktemp("twins")
    two = {p.stem: p for p in build_all(d / "fmi2")}
    three = {p.stem: p for p in build_all(d / "fmi3", fmi=3)}
    return two, three


def _signal(md, t):
    """Every input moves: start + 10 % of max(|start|, 1) times a 5 Hz sine (phase per input)."""
    ins = [v for v in md.modelVariables if v.causality == "input"]
    sig = np.zeros(t.size, dtype=[("time", float)] + [(v.name, float) for v in ins])
    sig["time"] = t
    for k, v in enumerate(ins):
        s0 = float(v.start or 0.0)
        sig[v.name] = s0 + 0.1 * max(abs(s0), 1.0) * np.sin(2 * np.pi * 5 * t + k)
    return sig if ins else None


def _moves(md):
    """A trajectory (an FMU with no inputs) moves within the run: every ``*_end`` parameter
    0.5 from its start, the move from t = 0 over 0.5 s. The ThrustObserver runs with its
    weighed total mass on."""
    pars = {v.name: v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"}
    if "m_total" in pars:       # ThrustObserver: the weighed total mass, off at 0; on, m_a_hat moves
        return {"m_total": float(pars["m_b"].start) + 2 * float(pars["m_a"].start) + 0.01}
    if any(v.causality == "input" for v in md.modelVariables):
        return {}
    out = {n: float(v.start) + 0.5 for n, v in pars.items() if n.endswith("_end")}
    out.update({n: x for n, x in (("t_start", 0.0), ("duration", 0.5)) if n in pars})
    return out


def _variables(md):
    return {v.name: v for v in md.modelVariables}


def test_every_twin_validates_declares_and_matches_its_fmi2_twin(twins, tmp_path):
    """One pass over all FMUs: validation, the variable lists, and the outputs on one signal."""
    two, three = twins
    assert sorted(two) == sorted(three) == sorted(MODELS)
    csv = tmp_path / "rec.csv"                  # the players play something that moves
    t = np.arange(0.0, 1.0, 1e-3)
    np.savetxt(csv, np.column_stack([t, 3 + np.sin(9 * t), 1800 + 50 * np.sin(7 * t)]),
               delimiter=",", header="time,force,u", comments="")
    starts = {"Playback": {"file": str(csv)}, "PlaybackCommand": {"file": str(csv)},
              "ForceProfile": {"f_max": 5.0, "frequency": 4.0}}
    moved, worst = {}, {}
    for name in MODELS:
        assert validate_fmu(str(three[name])) == [], name
        md2, md3 = read_model_description(str(two[name])), read_model_description(str(three[name]))
        assert md3.fmiVersion == "3.0" and md2.fmiVersion == "2.0"
        assert md3.modelName == md2.modelName
        assert md3.coSimulation.modelIdentifier == md2.coSimulation.modelIdentifier
        assert md3.coSimulation.canGetAndSetFMUstate is True
        assert md3.coSimulation.canHandleVariableCommunicationStepSize is True
        v2, v3 = _variables(md2), _variables(md3)
        assert set(v3) == set(v2) | {"time"}, name
        assert v3["time"].causality == "independent" and v3["time"].unit == "s"
        for n, a in v2.items():
            b = v3[n]
            assert (b.type, b.valueReference, b.causality, b.variability, b.unit, b.description) == \
                (TYPES[a.type], a.valueReference, a.causality, a.variability, a.unit, a.description), \
                f"{name}.{n}"
            if a.type == "Real" and a.start is not None:
                assert float(b.start) == float(a.start), f"{name}.{n}"
            else:
                assert str(b.start).lower() == str(a.start).lower(), f"{name}.{n}"
        kw = dict(stop_time=STOP, step_size=STEP, output_interval=STEP,
                  input=_signal(md2, np.arange(0.0, STOP + STEP / 2, STEP)),
                  start_values={**_moves(md2), **starts.get(name, {})})
        r2, r3 = simulate_fmu(str(two[name]), **kw), simulate_fmu(str(three[name]), **kw)
        outs = [v.name for v in md2.modelVariables if v.causality == "output"]
        assert len(r2) == len(r3) == round(STOP / STEP) + 1, name
        np.testing.assert_array_equal(r2["time"], r3["time"])
        for o in outs:
            scale = max(1.0, float(np.max(np.abs(r2[o]))))
            worst[f"{name}.{o}"] = float(np.max(np.abs(r3[o] - r2[o]))) / scale
            moved[f"{name}.{o}"] = float(np.ptp(r2[o])) > 0
    assert max(worst.values()) <= 1e-12, max(worst, key=worst.get)
    # the comparison sees signals, not constants: every output moves on this signal but the
    # hinge angles and rates of the rigid airframes (0 by construction; the 3D ones also have
    # lead-lag hinges)
    still = sorted(k for k, m in moved.items() if not m)
    hinge = ("beta", "gamma")                   # flap and lead-lag hinge coordinates
    assert [k for k in still if not (k.startswith("Rigid") and k.split(".")[1].startswith(hinge))] == []
    assert "RigidAirframe.beta1" in still


def test_fmu_state_rolls_back_the_model(twins, tmp_path):
    """canGetAndSetFMUState is truthful in the FMI 3 twin: a rollback replays bit for bit."""
    path = twins[1]["FlexibleAirframe"]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=str(tmp_path / "u")),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="rollback")
    s.instantiate()
    s.enterInitializationMode()
    s.exitInitializationMode()
    outs = [vr[n] for n in ("x", "z", "phi", "beta1", "beta2")]

    def run(t0, n, f1, f2):
        got = []
        for i in range(n):
            s.setFloat64([vr["f1"], vr["f2"]], [f1, f2])
            s.doStep(t0 + i * 1e-3, 1e-3)
            got.append(s.getFloat64(outs))
        return np.array(got)

    run(0.0, 100, 2.5, 2.3)
    state = s.getFMUState()
    a = run(0.1, 100, 2.6, 2.2)
    s.setFMUState(state)
    b = run(0.1, 100, 2.6, 2.2)
    s.freeFMUState(state)
    assert s.getFloat64([vr["time"]]) == [pytest.approx(0.2)]
    s.terminate()
    s.freeInstance()
    assert np.ptp(a, axis=0).min() > 1e-6               # every output moves over the replay
    np.testing.assert_array_equal(a, b)


def test_a_model_error_is_an_fmi3_error_naming_the_variable(twins):
    """The FMI 2 class' one-line error reaches the FMI 3 logger and the call fails."""
    messages = []
    with pytest.raises(Exception, match="fmi3ExitInitializationMode"):
        simulate_fmu(str(twins[1]["StrainSensor"]), stop_time=0.01, step_size=1e-3,
                     start_values={"strain_model": 7.0},
                     logger=lambda *a: messages.append(a[-1].decode() if isinstance(a[-1], bytes)
                                                        else str(a[-1])))
    assert any("strain_model must be one of 0..2" in m for m in messages), messages


SCRIPT = textwrap.dedent("""
    import importlib.machinery, json, sys

    class OnlyFromTheFmu:
        '''flexfmu, pythonfmu and pythonfmu3 only from inside an unpacked FMU's resources/.'''
        def find_spec(self, name, path=None, target=None):
            if name.split('.')[0] not in ('flexfmu', 'pythonfmu', 'pythonfmu3'):
                return None
            spec = importlib.machinery.PathFinder.find_spec(name, path)
            if spec is None or '/resources/' not in (spec.origin or ''):
                raise ModuleNotFoundError(f'host copy refused: {name}')
            return spec

    sys.meta_path.insert(0, OnlyFromTheFmu())
    from fmpy import simulate_fmu
    r = simulate_fmu(sys.argv[1], stop_time=0.5, output_interval=0.01,
                     output=['beta1', 'moment1'], start_values={'f1': 2.6, 'f2': 2.2})
    print(json.dumps({'files': [sys.modules[m].__file__ for m in ('flexfmu', 'pythonfmu', 'pythonfmu3')],
                      'beta1': r['beta1'].tolist()}))
""")


def test_fmi3_twin_is_self_contained(twins):
    """The FMI 3 FMU runs where neither flexfmu nor pythonfmu/pythonfmu3 can be imported from the
    host: it bundles all three, and its bundled copy computes what the in-process run computes."""
    path = twins[1]["FlexibleAirframe"]
    p = subprocess.run([sys.executable, "-c", SCRIPT, str(path)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads(p.stdout)
    assert all("/resources/" in f for f in got["files"]), got["files"]
    host = simulate_fmu(str(path), stop_time=0.5, output_interval=0.01, output=["beta1"],
                        start_values={"f1": 2.6, "f2": 2.2})
    np.testing.assert_array_equal(np.array(got["beta1"]), host["beta1"])
    assert np.ptp(host["beta1"]) > 0


def test_start_time_is_not_seen_before_the_first_step(twins):
    """pythonfmu3 0.3.4 drops fmi3EnterInitializationMode's start time (docs/fmi3.md): at a
    start time of 1 s the FMI 3 Trajectory's initial outputs are those of t = 0; from the first
    step on both twins agree. (If pythonfmu3 passes the start time one day, this test fails and
    the page must change.)"""
    kw = dict(start_time=1.0, stop_time=1.01, step_size=1e-3, output_interval=1e-3,
              start_values={"t_start": 0.0, "duration": 2.0, "x_end": 2.0})
    r2, r3 = (simulate_fmu(str(t["Trajectory"]), **kw) for t in twins)
    assert r2["x_ref"][0] > 1.4 and r3["x_ref"][0] == 1.0          # x_start: the pose at t = 0
    np.testing.assert_array_equal(r2["x_ref"][1:], r3["x_ref"][1:])
