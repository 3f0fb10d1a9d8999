"""Propeller bench (thesis 5.3): PropellerRotors (Eq. 5.7, 16 Hz idle) through fmpy, the committed
speed profile, and orchestration/systems/propeller_bench.toml on the project master."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from flexfmu import resources
from flexfmu.cosim import loader, master
from flexfmu.flight.rotors import speed_to_command, thrust_polynomial
from flexfmu.sensing import beam, playback
from flexfmu.sensing import rig as bench

ORCHESTRATION = Path(__file__).resolve().parents[1] / "orchestration"
DATA = resources.systems_dir() / "data"


def _generator():
    spec = importlib.util.spec_from_file_location("propeller_sine", ORCHESTRATION / "propeller_sine.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_committed_profile_is_the_inverse_of_eq57():
    t, speed, u = _generator().table()
    csv = DATA / "propeller_sine.csv"
    rec = {c: playback.read_column(csv, c) for c in ("speed_hz", "u")}
    np.testing.assert_allclose(rec["u"].time, t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec["speed_hz"].values, speed, rtol=1e-11)
    np.testing.assert_allclose(rec["u"].values, u, rtol=1e-11)
    # the speed is the one for a clean 0-11 N sine, clipped at the idle
    f = bench.thrust_eq57(rec["speed_hz"].values)
    ideal = bench.sine(t, 0.2, 0.0, 11.0)
    above = ideal > bench.thrust_eq57(16.0)
    np.testing.assert_allclose(f[above], ideal[above], atol=1e-9)
    assert rec["speed_hz"].values.min() == 16.0


def test_propeller_rotors_fmu_equals_library(runner):
    r = runner("PropellerRotors")
    w_hz = np.array([0.0, 10.0, 16.0, 30.0, 60.0, 90.0, -40.0])
    u = speed_to_command(2 * np.pi * w_hz)
    got = []
    for k, uk in enumerate(u):
        r.set(u1=uk, u2=u[::-1][k])
        r.step(1e-3)
        got.append(r.get("f1", "f2"))
    got = np.array(got)
    want = thrust_polynomial(np.abs(w_hz))
    want[w_hz < 0] = thrust_polynomial(16.0)               # a reversed command runs at idle
    np.testing.assert_allclose(got[:, 0], want, rtol=1e-13)
    np.testing.assert_allclose(got[:, 1], want[::-1], rtol=1e-13)
    assert got[0, 0] == pytest.approx(0.3216, abs=1e-12)     # idle clip, "0.33 N" in 5.3
    assert got[5, 0] == pytest.approx(11.355, abs=1e-9)      # F(90 Hz)


def test_idle_speed_parameter(runner):
    r = runner("PropellerRotors", {"idle_speed": 20.0})
    r.set(u1=0.0, u2=float(speed_to_command(2 * np.pi * 25.0)))
    r.step(1e-3)
    f1, f2 = r.get("f1", "f2")
    assert f1 == pytest.approx(float(thrust_polynomial(20.0)), rel=1e-13)
    assert f2 == pytest.approx(float(thrust_polynomial(25.0)), rel=1e-13)


@pytest.fixture(scope="module")
def prop_run(fmu_dir):
    s = loader.load("propeller_bench")
    assert s.components["command"].parameters["file"] == str((DATA / "propeller_sine.csv").resolve())
    s.stop = 5.0                                            # one period of the 0.2 Hz sine
    return master.simulate(s, fmu_dir=fmu_dir)


def test_thrust_sine_0_to_11N_clipped_at_idle(prop_run):
    r = prop_run
    t, f = r.time, r["thrust"]
    ideal = bench.sine(t, 0.2, 0.0, 11.0)
    idle = float(bench.thrust_eq57(16.0))
    assert f.max() == pytest.approx(11.0, abs=1e-3)
    assert f.min() == pytest.approx(idle, abs=1e-12)
    above = ideal > idle + 0.02
    # linear interpolation of the 10 ms command costs < 2 mN on the clean part
    np.testing.assert_allclose(f[above], ideal[above], atol=2e-3)
    below = ideal < idle - 0.02
    assert below.sum() > 300                                # the cut-off bottom (about 0.4 s)
    np.testing.assert_array_equal(f[below], idle)


def test_sensor_chain_reads_the_thrust(prop_run):
    r = prop_run
    # balanced Table 4.5 bridge: Eq. 5.2 sensitivity times 4 Rt Rb / (Rt + Rb)^2
    s = beam.sensitivity(beam.PRESETS["design2"], 5.0) * 4 * 108.5 * 84.5 / 193.0**2
    slope, offset = np.polyfit(r["thrust"], r["v_bridge"], 1)
    assert slope == pytest.approx(s, rel=0.005)
    resid = r["v_bridge"] - (slope * r["thrust"] + offset)
    assert np.max(np.abs(resid)) < 0.01 * np.ptp(r["v_bridge"])   # ringing at the clip's kinks
    assert np.max(np.abs(r["voltage"])) == pytest.approx(s * 11.0, rel=0.01)
