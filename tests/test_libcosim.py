"""The exported T3 flexible system in two other masters: libcosim and fmpy.ssp.

Both are fixed-step Jacobi masters, so they are compared with the project's
master on ``algorithm = "jacobi"`` at the same step.

Initial propagation. libcosim propagates initial values by running N rounds of
set-inputs / get-outputs while the FMUs are in *Initialization Mode*, then
leaves it and transfers once more. FMI 2.0 wants an FMU to return outputs
computed from its current inputs and parameters there (they are
``initial="calculated"`` InitialUnknowns). flexfmu's FMUs (``FlexSlave``) build
their models only in ``exitInitializationMode`` and return the start values
before that, so in libcosim the chain controller -> rotors -> airframe is one
transfer short: the airframe's first step sees ``f1 = f2 = 0`` (the rotors'
output computed from the controller's start value u1 = 0), a 1 ms free fall
that kicks the hinge mode (beta1 off by 2.4x its range, z by 0.7 %).
The project's master evaluates outputs after leaving Initialization Mode, in
connection order, and is consistent from t = 0.

With FMUs that evaluate their outputs in Initialization Mode the two masters
agree to ~1e-14 of range. ``conformant_init`` below applies that behaviour to
``FlexSlave`` in this process (an FMU run in-process imports the host's
already-imported ``flexfmu`` rather than its bundled copy, so the patch
reaches the FMUs) unless ``flexfmu.fmu.base`` does it already; it is the change
proposed for ``flexfmu/fmi.py``.

fmpy.ssp never reads outputs after initialisation: every connector starts at
0.0, so its first step runs every FMU on zero inputs (the airframe falls for
two steps). It also labels each row with the time at the start of the step
and, accumulating ``time += step``, makes one step more than stop/step. It is
compared after relabelling; its start transient is measured, not hidden.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import flexfmu.fmu.base as fmi
from flexfmu.cosim import loader, master, ssp
from flexfmu.cosim.libcosim import run_libcosim
from flexfmu.errors import FlexError
from flexfmu.fmu.build import build_all, default_out

pytest.importorskip("libcosimpy")
STOP = 2.0
COLS = ("x", "z", "beta1")

FIXED_IN_FMI = "enter_initialization_mode" in fmi.FlexSlave.__dict__


@pytest.fixture(scope="module")
def t3(tmp_path_factory):
    build_all(default_out())
    s = loader.load("traj3")
    s.set_fmu("airframe", "FlexibleAirframe")
    return ssp.export_ssp(s, tmp_path_factory.mktemp("cosim") / "t3.ssp")


@pytest.fixture
def conformant_init(monkeypatch):
    """FlexSlave evaluating its outputs in Initialization Mode (FMI 2.0 InitialUnknowns)."""
    if FIXED_IN_FMI:
        return
    S = fmi.FlexSlave
    get_real, set_real, exit_init = S.get_real, S.set_real, S.exit_initialization_mode

    def enter(self):
        self._in_init, self._dirty = True, True

    def set_real_(self, vrs, values):
        set_real(self, vrs, values)
        self._dirty = True

    def set_boolean_(self, vrs, values):
        fmi.Fmi2Slave.set_boolean(self, vrs, values)
        self._dirty = True

    def get_real_(self, vrs):
        if getattr(self, "_in_init", False) and self._dirty:
            self._dirty = False
            self.guarded(self.initialise, what="initialisation", t=self.time)
        return get_real(self, vrs)

    def exit_(self):
        self._in_init = False
        exit_init(self)

    monkeypatch.setattr(S, "enter_initialization_mode", enter, raising=False)
    monkeypatch.setattr(S, "set_real", set_real_)
    monkeypatch.setattr(S, "set_boolean", set_boolean_, raising=False)
    monkeypatch.setattr(S, "get_real", get_real_)
    monkeypatch.setattr(S, "exit_initialization_mode", exit_)


def _project(path, stop=STOP):
    s = loader.load(path)
    s.stop, s.algorithm = stop, "jacobi"
    return master.simulate(s)


def _rel(a, b, ref):
    return float(np.max(np.abs(a - b)) / np.ptp(ref))


def test_libcosim_matches_project_jacobi(t3, conformant_init):
    ref = _project(t3)
    lc = run_libcosim(t3, stop=STOP, record={c: f"airframe.{c}" for c in COLS})
    np.testing.assert_allclose(lc["time"], ref["time"], atol=1e-12)
    for c in COLS:
        assert _rel(lc[c], ref[c], ref[c]) < 1e-6, c


@pytest.mark.skipif(FIXED_IN_FMI, reason="flexfmu.fmu.base evaluates outputs in Initialization Mode")
def test_libcosim_first_step_with_start_value_outputs(t3):
    """Documents the current FMUs: libcosim's airframe starts on zero thrust."""
    lc = run_libcosim(t3, stop=0.005, record=["rotors.f1", "airframe.z"])
    ref = _project(t3, stop=0.005)
    assert lc["rotors.f1"][0] == 0.0 and lc["rotors.f1"][1] > 2.0
    assert ref["f1"][0] > 2.0 and abs(ref["z"][1] - 1.0) < 1e-9     # hover from t = 0
    assert lc["airframe.z"][1] < 1.0 - 1e-6                          # fell for 1 ms


def test_fmpy_ssp(t3, conformant_init):
    from fmpy.ssp.simulation import simulate_ssp

    s = loader.load(t3)
    ref = _project(t3)
    res = simulate_ssp(str(t3), stop_time=STOP, step_size=s.step,
                       parameter_set=ssp.ssp_parameter_set(s))
    n = len(ref["time"]) - 1
    assert len(res) in (n, n + 1)                    # float-accumulated time: maybe one extra
    np.testing.assert_allclose(res["time"][:n], ref["time"][:-1], atol=1e-9)  # start-of-step labels
    got = {c: res[f"airframe.{c}"][:n] for c in COLS}   # row k holds the state at t_k+1
    # its first step on zero inputs: the airframe falls (project: hovers)
    assert abs(ref["z"][1] - 1.0) < 1e-9 and got["z"][0] < 1.0 - 1e-6
    assert res["rotors.f1"][0] == 0.0
    # x is not disturbed by a vertical kick; z and beta1 carry the start transient
    assert _rel(got["x"], ref["x"][1:], ref["x"]) < 1e-4
    # bounded by the kick: 2 ms at zero thrust is a 2 g h = 0.02 m/s velocity error
    assert np.max(np.abs(got["z"] - ref["z"][1:])) < 5e-3                       # [m]
    assert np.max(np.abs(got["beta1"] - ref["beta1"][1:])) < 5e-4               # [rad]


def test_run_libcosim_takes_a_system_and_checks_before_loading(tmp_path, conformant_init):
    s = loader.load("traj3")
    s.set_fmu("airframe", "RigidAirframe")
    r = run_libcosim(s, stop=0.05, record=["airframe.z", "trajectory.z_ref"])
    assert len(r["time"]) == 51 and r["time"][-1] == pytest.approx(0.05)
    assert r["airframe.z"][-1] == pytest.approx(1.0, abs=1e-4)     # hovering
    with pytest.raises(FlexError, match="unknown component 'nope'"):
        run_libcosim(s, stop=0.01, record=["nope.z"])
    with pytest.raises(FlexError, match="no variable 'zz'"):
        run_libcosim(s, stop=0.01, record=["airframe.zz"])
    with pytest.raises(FlexError, match="whole number of steps"):
        run_libcosim(s, stop=0.0105, record=["airframe.z"])
    with pytest.raises(FlexError, match="does not exist"):
        run_libcosim(tmp_path / "missing.ssp")
    assert math.isfinite(r["_wall_time"])


BENCH_COLS = {"force": "profile.force", "beta": "arm.beta", "v_bridge": "readout.v_bridge",
              "voltage": "readout.v_out"}


@pytest.fixture(scope="module")
def bench_ssp(tmp_path_factory, fmu_dir):
    return ssp.export_ssp(loader.load("bench"), tmp_path_factory.mktemp("cosim") / "bench.ssp",
                          fmu_dir=fmu_dir)


def test_libcosim_bench_matches_project_jacobi(bench_ssp, conformant_init):
    """The bench (ForceProfile -> ClampedArm -> StrainSensor -> Readout) in libcosim.

    force, beta and the noiseless bridge voltage agree to 1e-6 of their range;
    the readout's v_out (Keithley 50 Hz sample-and-hold, ADC, noise from the
    same seed) is the same sequence in both masters."""
    ref = _project(bench_ssp)
    lc = run_libcosim(bench_ssp, stop=STOP, record=BENCH_COLS)
    np.testing.assert_allclose(lc["time"], ref["time"], atol=1e-12)
    for c in ("force", "beta", "v_bridge"):
        assert np.ptp(ref[c]) > 0, c
        assert _rel(lc[c], ref[c], ref[c]) < 1e-6, c
    assert np.max(np.abs(ref["voltage"] - ref["v_bridge"])) > 0       # noise and ADC are on
    assert _rel(lc["voltage"], ref["voltage"], ref["voltage"]) < 1e-6
    # Gauss-Seidel differs by a step's delay (~2e-3 of range): the comparison can tell them apart
    gs = loader.load(bench_ssp)
    gs.stop, gs.algorithm = STOP, "gauss-seidel"
    assert _rel(master.simulate(gs)["beta"], ref["beta"], ref["beta"]) > 1e-4
