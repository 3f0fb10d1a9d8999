"""The three trajectories of thesis 6.1 with both airframes, and ``flexfmu run``."""
import json

import numpy as np
import pytest

from flexfmu.analysis.flight_metrics import converged, fit_thrust_map, score_thrust_map
from flexfmu.cli import main
from flexfmu.cosim.scenario import Options, run

ENDS = {"traj1": (1.0, 2.0), "traj2": (2.0, 1.0), "traj3": (2.0, 2.0)}


@pytest.fixture(scope="module")
def flights(fmu_dir):
    out = {}
    for name in ENDS:
        for af in ("rigid", "flexible"):
            # the arm sensors only on the flexible flights (they do not feed back; saves time)
            out[name, af] = run(name, Options(airframe=af, stop=8.0, sensors=af == "flexible"),
                                fmu_dir=fmu_dir)
    return out


@pytest.mark.parametrize("name", sorted(ENDS))
@pytest.mark.parametrize("airframe", ["rigid", "flexible"])
def test_scenario_converges(flights, name, airframe):
    r = flights[name, airframe]
    assert converged(r)
    xe, ze = ENDS[name]
    assert r["x"][-1] == pytest.approx(xe, abs=2e-3)
    assert r["z"][-1] == pytest.approx(ze, abs=2e-3)
    assert r["f1"][0] + r["f2"][0] == pytest.approx(4.5126, rel=1e-9)


def test_flexible_differs_little_from_rigid(flights):
    for name in ENDS:
        f, g = flights[name, "flexible"], flights[name, "rigid"]
        d = np.abs(f["x"] - g["x"]).max() + np.abs(f["z"] - g["z"]).max()
        assert 0 < d < 1e-3
        assert np.abs(f["beta1"]).max() > 1e-3       # the hinges carry the thrust
        assert np.all(g["beta1"] == 0)


def test_t1_is_symmetric(flights):
    f = flights["traj1", "flexible"]
    assert np.allclose(f["f1"], f["f2"], rtol=1e-9)
    assert np.allclose(f["beta1"], f["beta2"], rtol=1e-9)
    assert np.abs(f["x"] - 1.0).max() < 1e-9
    # the arm sensors: the same bridge voltage, independent (differently seeded) noise
    assert np.allclose(f["v_bridge1"], f["v_bridge2"], rtol=1e-9)
    assert np.ptp(f["v_bridge1"]) > 1e-5          # the climb loads the arms [V]
    assert not np.array_equal(f["v1"], f["v2"])


def test_thrust_map_from_joint_angles(flights):
    """Eqs. 6.2-6.6 fitted on T2, scored on T1 and T3."""
    m = fit_thrust_map(flights["traj2", "flexible"])
    assert m["a"] > 0 and m["c"] > 0
    for name in ("traj1", "traj3"):
        s = score_thrust_map(m, flights[name, "flexible"])
        assert s["max_error_percent"] < 5.0


def test_cli_run_writes_results(tmp_path, capsys, fmu_dir):
    out = tmp_path / "t1"
    assert main(["run", "traj1", "--stop", "1.0", "--out", str(out)]) == 0
    files = {p.name for p in out.iterdir()}
    assert {"results.csv", "summary.json", "reference.csv", "errors_to_trajectory.png",
            "flexible_vs_rigid.png", "thrust_difference.png", "thrust_vs_joint_angle.png",
            "bridge_voltages.png"} <= files
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    for col in ("time", "x", "z", "phi", "x_ref", "z_ref", "f1", "f2", "beta1", "beta2",
                "strain1", "strain2", "v_bridge1", "v_bridge2", "v1", "v2"):
        assert col in header
    summ = json.loads((out / "summary.json").read_text())
    assert summ["airframe"] == "FlexibleAirframe" and summ["reference_airframe"] == "RigidAirframe"
    data = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    assert data.shape == (1001, len(header))
    v1 = data[:, header.index("v1")]
    for arm in ("arm1", "arm2"):
        s = summ["sensors"][arm]
        assert 2.0e-3 < s["hover_v_out_V"] < 2.1e-3          # 2.104 mV/N x (f - m_a g), exact bridge
        assert s["min_v_out_V"] <= s["hover_v_out_V"] <= s["max_v_out_V"]
    assert summ["sensors"]["arm1"]["max_v_out_V"] == pytest.approx(v1.max(), rel=1e-9)
    assert json.loads(capsys.readouterr().out.splitlines()[0])["hover_v1_V"] > 0


def test_swap_drops_the_other_airframes_parameters(tmp_path, fmu_dir):
    """A rigid run with its flexible reference, and a K/c run with its rigid one."""
    from flexfmu.cosim.scenario import configure
    rigid = configure("traj3", Options(airframe="rigid"))
    assert {"J", "m", "L"} <= set(rigid.components["airframe"].parameters)
    flex = configure(rigid, Options(airframe="flexible"))
    assert not {"J", "m", "L"} & set(flex.components["airframe"].parameters)
    back = configure(configure("traj3", Options(K=50.0, c=0.1)), Options(airframe="rigid"))
    assert not {"K", "c"} & set(back.components["airframe"].parameters)
    assert main(["run", "traj1", "--airframe", "rigid", "--stop", "0.2", "--no-plots",
                 "--out", str(tmp_path / "r")]) == 0
    summ = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summ["airframe"] == "RigidAirframe" and summ["reference_airframe"] == "FlexibleAirframe"
    assert main(["run", "traj3", "--K", "50", "--stop", "0.2", "--no-plots", "--no-sensors",
                 "--out", str(tmp_path / "k")]) == 0
    summ = json.loads((tmp_path / "k" / "summary.json").read_text())
    assert summ["K"] == 50.0 and "sensors" not in summ
    header = (tmp_path / "k" / "results.csv").read_text().splitlines()[0].split(",")
    assert "v1" not in header and "x" in header
