"""The exported T3 flexible system in two other masters: libcosim and fmpy.ssp.

Both are fixed-step Jacobi masters, so they are compared with the project's
master on ``algorithm = "jacobi"`` at the same step.

Initial propagation. libcosim propagates initial values by running N rounds of
set-inputs / get-outputs while the FMUs are in *Initialization Mode*, then
leaves it and transfers once more. FMI 2.0 wants an FMU to return outputs
computed from its current inputs and parameters there (they are
``initial="calculated"`` InitialUnknowns); ``FlexSlave``
(``flexfmu.fmu.base``) builds its model on demand when an output is read in
Initialization Mode, so the chain controller -> rotors -> airframe is
consistent from t = 0 in libcosim as in the project's master (which evaluates
outputs after leaving Initialization Mode, in connection order), and the two
masters agree to ~1e-14 of range.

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

from flexfmu.cosim import loader, master, ssp
from flexfmu.cosim.libcosim import run_libcosim
from flexfmu.errors import FlexError
from flexfmu.fmu.build import build_all, default_out

pytest.importorskip("libcosimpy")
STOP = 2.0
COLS = ("x", "z", "beta1")


@pytest.fixture(scope="module")
def t3(tmp_path_factory):
    build_all(default_out())
    s = loader.load("traj3")
    s.set_fmu("airframe", "FlexibleAirframe")
    return ssp.export_ssp(s, tmp_path_factory.mktemp("cosim") / "t3.ssp")


def _project(path, stop=STOP):
    s = loader.load(path)
    s.stop, s.algorithm = stop, "jacobi"
    return master.simulate(s)


def _rel(a, b, ref):
    return float(np.max(np.abs(a - b)) / np.ptp(ref))


def test_libcosim_matches_project_jacobi(t3):
    ref = _project(t3)
    lc = run_libcosim(t3, stop=STOP, record={c: f"airframe.{c}" for c in COLS})
    np.testing.assert_allclose(lc["time"], ref["time"], atol=1e-12)
    for c in COLS:
        assert _rel(lc[c], ref[c], ref[c]) < 1e-6, c


def test_fmpy_ssp(t3):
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


def test_run_libcosim_takes_a_system_and_checks_before_loading(tmp_path):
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


def test_libcosim_bench_matches_project_jacobi(bench_ssp):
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
