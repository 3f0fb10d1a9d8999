"""The fmpy master: system files, execution order, algorithms, errors."""

import numpy as np
import pytest

from flexfmu import resources
from flexfmu.cli import main
from flexfmu.cosim import loader, master, system
from flexfmu.cosim.scenario import Options, configure
from flexfmu.errors import FlexError, SimulationError


def test_swap_is_one_line():
    text = (resources.systems_dir() / "traj3.toml").read_text()
    lines = [ln for ln in text.splitlines() if "FlexibleAirframe" in ln and not ln.startswith("#")]
    assert len(lines) == 1
    rigid = system.parse(__import__("tomllib").loads(text.replace('"FlexibleAirframe"', '"RigidAirframe"')))
    assert rigid.components["airframe"].fmu == "RigidAirframe"


def test_execution_order_breaks_loop_at_first_listed():
    s = loader.load("traj1")
    # the loop is broken at the controller; each arm's sensor and readout follow the airframe
    assert s.execution_order() == ["trajectory", "controller", "rotors", "airframe",
                                   "sensor1", "readout1", "sensor2", "readout2"]


@pytest.mark.parametrize("text,msg", [
    ("[experiment]\nstep = 0.0\n[components.a]\nfmu = 'Rotors'\n", "step"),
    ("[components.a]\nfmu = 'Rotors'\n[connections]\n'a.u1' = 'b.f1'\n", "unknown component 'b'"),
    ("[components.a]\nparameters = {}\n", "needs an 'fmu'"),
    ("[experiment]\nalgorithm = 'euler'\n[components.a]\nfmu = 'Rotors'\n", "algorithm"),
    ("[components.a]\nfmu = 'Rotors'\n[record]\nx = 'nodot'\n", "instance.variable"),
])
def test_bad_system_files(tmp_path, text, msg):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(FlexError, match=msg) as e:
        loader.load(p)
    assert str(p) in str(e.value)


def _hover_system(fmu_dir, **exp):
    s = configure("traj1", Options(airframe="rigid", stop=0.2, **exp))
    s.components["trajectory"].parameters.update(z_end=1.0)
    return s


def test_unknown_variable_named(fmu_dir):
    s = _hover_system(fmu_dir)
    s.set_parameter("rotors", "nonsense", 1.0)
    with pytest.raises(FlexError, match="rotors.*nonsense"):
        master.simulate(s, fmu_dir=fmu_dir)


def test_fmu_error_names_instance_and_time(fmu_dir):
    s = _hover_system(fmu_dir)
    s.set_parameter("trajectory", "duration", -1.0)
    with pytest.raises(SimulationError, match=r"trajectory \(Trajectory.fmu\): initialisation failed "
                                              r"at t = 0 s: .*duration must be > 0, got -1"):
        master.simulate(s, fmu_dir=fmu_dir)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")   # the overflow is the test
def test_non_finite_output_names_variable_and_time(fmu_dir):
    s = _hover_system(fmu_dir)
    s.set_parameter("rotors", "c_f", 1e308)          # c_f u overflows to inf
    with pytest.raises(SimulationError) as e:
        master.simulate(s, fmu_dir=fmu_dir)
    msg = str(e.value)
    assert msg.startswith("rotors (Rotors.fmu): ")
    assert "output f1 = inf is not finite at t = 0 s" in msg
    assert "\n" not in msg


def test_gauss_seidel_and_jacobi_agree_on_hover(fmu_dir):
    gs = master.simulate(_hover_system(fmu_dir), fmu_dir=fmu_dir)
    ja = master.simulate(_hover_system(fmu_dir, algorithm="jacobi"), fmu_dir=fmu_dir)
    # a hover is a fixed point of both: nothing moves
    for r in (gs, ja):
        assert np.allclose(r["z"], 1.0, atol=1e-12)
        assert r["f1"][0] + r["f2"][0] == pytest.approx(4.5126)
    assert len(gs.time) == 201 and gs.time[-1] == pytest.approx(0.2)


def test_jacobi_lags_one_step(fmu_dir):
    s = configure("traj1", Options(airframe="rigid", stop=3.0))
    s.components["trajectory"].parameters.update(t_start=0.0, duration=2.0)
    gs = master.simulate(s, fmu_dir=fmu_dir)
    s.algorithm = "jacobi"
    ja = master.simulate(s, fmu_dir=fmu_dir)
    d = np.abs(gs["z"] - ja["z"]).max()
    assert 0 < d < 1e-2           # same flight, slightly different coupling


def test_cli_errors_are_one_line_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", "nosuch", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown scenario 'nosuch'" in err[0]
    assert not out.exists()
    bad = tmp_path / "bad.toml"
    bad.write_text("[components.a\n")
    assert main(["run", str(bad), "--out", str(out)]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert not out.exists()


def test_cli_diverging_run_fails_cleanly(tmp_path, capsys):
    out = tmp_path / "o"
    rc = main(["run", "traj3", "--K", "0.4", "--stop", "0.5", "--no-reference", "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "airframe" in err[0] and "no static hover equilibrium" in err[0]
    assert not out.exists()
