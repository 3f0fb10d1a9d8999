"""External disturbance inputs of the airframes (``fx_ext``, ``fz_ext``, ``m_ext``) and the
1-cosine gusts that drive them (issue 13's hover with a gust), checked through fmpy against
Newton's second law written here, and the gust profile against its closed-form area."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from flexfmu.flight.gust import (
    HOVER_GUSTS,
    Gust,
    one_minus_cosine,
    profile,
    write_profile,
)
from flexfmu.fmu.build import build_all, default_out

M, J, F_HOVER = 0.46, 0.026784, 0.46 * 9.81 / 2


@pytest.fixture(scope="module")
def airframes():
    return {p.stem: p for p in build_all(default_out(), names=["RigidAirframe", "FlexibleAirframe"])}


def _fly(path, inputs, steps=100, h=1e-3):
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), instanceName="a",
                  modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.setReal([vr[k] for k in inputs], list(inputs.values()))
    for i in range(steps):
        s.doStep(currentCommunicationPoint=i * h, communicationStepSize=h)
    out = dict(zip(("vx", "vz", "omega"), s.getReal([vr[k] for k in ("vx", "vz", "omega")])))
    s.terminate()
    s.freeInstance()
    return out


def test_disturbance_inputs_push_the_airframes(airframes):
    T = 0.1
    hover = {"f1": F_HOVER, "f2": F_HOVER}
    for name, Jn in (("RigidAirframe", J), ("FlexibleAirframe", None)):
        still = _fly(airframes[name], hover)
        zero = _fly(airframes[name], {**hover, "fx_ext": 0.0, "fz_ext": 0.0, "m_ext": 0.0})
        assert zero == still                                     # 0 (the default): undisturbed
        got = _fly(airframes[name], {**hover, "fx_ext": 0.23, "fz_ext": -0.46})
        # momentum: the total mass gains F T (the flexible body centre up to its arms' flap)
        assert got["vx"] - still["vx"] == pytest.approx(0.23 * T / M, rel=1e-5 if Jn else 2e-2)
        assert got["vz"] - still["vz"] == pytest.approx(-0.46 * T / M, rel=1e-5 if Jn else 2e-2)
        spun = _fly(airframes[name], {**hover, "m_ext": 0.01})
        if Jn:
            assert spun["omega"] - still["omega"] == pytest.approx(0.01 * T / Jn, rel=1e-3)
        else:
            assert spun["omega"] - still["omega"] > 0.5 * 0.01 * T / J


def test_one_minus_cosine_shape_and_area(tmp_path):
    t = np.linspace(0.0, 3.0, 30001)
    d = one_minus_cosine(t, 1.0, 0.2, 0.4)
    assert d.max() == pytest.approx(0.4, rel=1e-6) and t[np.argmax(d)] == pytest.approx(1.1, abs=1e-4)
    assert np.all(d[(t < 1.0) | (t > 1.2)] == 0.0)
    assert np.trapezoid(d, t) == pytest.approx(0.4 * 0.2 / 2, rel=1e-6)     # mean of (1 - cos) / 2 is 1/2
    both = profile(t, [Gust(1.0, 0.2, fx=0.4), Gust(2.0, 0.1, m=-0.03)])
    assert both["fx"].max() == pytest.approx(0.4, rel=1e-6) and both["m"].min() == pytest.approx(-0.03, rel=1e-6)
    # the sparse CSV a linearly interpolating Playback plays back gives the same profile
    p = write_profile(tmp_path / "g.csv", HOVER_GUSTS, stop=6.0)
    a = np.loadtxt(p, delimiter=",", skiprows=1)
    ref = profile(t, HOVER_GUSTS)["fz"]
    np.testing.assert_allclose(np.interp(t, a[:, 0], a[:, 2]), ref, atol=2e-3 * 0.3)
