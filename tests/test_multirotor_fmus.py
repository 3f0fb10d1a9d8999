"""The 3D multirotor FMUs through fmpy against the library, the shipped systems on the
project's master, ``flexfmu run hexarotor``, SSP export and libcosim."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import FmuRunner
from fmpy import read_model_description
from fmu_checks import assert_valid_with_units

from flexfmu.cli import main
from flexfmu.cosim import loader, master, ssp
from flexfmu.flight import multirotor as mr
from flexfmu.flight import trajectory3d as t3
from flexfmu.flight.controller3d import PoseController, PoseControllerParams
from flexfmu.flight.rigid3d import STATE, RigidMultirotor, output_names
from flexfmu.flight.rotors import thrust_quadratic

NEW = ("RigidHexarotor", "RigidQuadrotor", "HexarotorController", "QuadrotorController",
       "HexarotorRotors", "QuadrotorRotors", "PoseTrajectory")


@pytest.mark.parametrize("name", NEW)
def test_valid_with_units_and_descriptions(fmu_dir, name):
    assert_valid_with_units(fmu_dir / f"{name}.fmu", declared_type_for_unit=True)


def test_airframe_port_contract(fmu_dir):
    md = read_model_description(str(fmu_dir / "RigidHexarotor.fmu"))
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert tuple(outs) == output_names(6)
    ins = {v.name for v in md.modelVariables if v.causality == "input"}
    assert ins == {f"f{i}" for i in range(1, 7)} | {"fx_ext", "fy_ext", "fz_ext", "mx_ext",
                                                     "my_ext", "mz_ext"}


def test_rigid_hexarotor_fmu_is_the_library(fmu_dir):
    p = mr.FIBERTHEX
    r = FmuRunner(fmu_dir / "RigidHexarotor.fmu", {"z0": 1.0, "roll0": 0.1, "wz0": 0.2})
    lib = RigidMultirotor(p, position=(0, 0, 1), q=mr.euler_to_quat(0.1, 0, 0), omega=(0, 0, 0.2))
    names = output_names(6)
    rng = np.random.default_rng(3)
    for k in range(100):
        f = mr.hover_thrusts(p) * (1 + 0.2 * rng.standard_normal(6))
        ext = (0.3, -0.2, 0.1, 0.01, 0.0, -0.02) if k > 50 else (0.0,) * 6
        r.set(**{f"f{i + 1}": f[i] for i in range(6)},
              **dict(zip(("fx_ext", "fy_ext", "fz_ext", "mx_ext", "my_ext", "mz_ext"), ext)))
        lib.ext = ext
        r.step(0.005)
        lib.step(f, 0.005)
        out = lib.outputs(f)
        np.testing.assert_array_equal(r.get(*names), [out[n] for n in names])
    assert abs(lib.state[0]) > 1e-3                      # the wrench moved it


def test_controller_trajectory_and_rotors_fmus_are_the_library(fmu_dir):
    kw = t3.SCENARIOS["manoeuvre"]
    tr = t3.PoseTrajectory(**kw)
    traj = FmuRunner(fmu_dir / "PoseTrajectory.fmu", kw)
    for _ in range(500):
        traj.step(0.01)
        np.testing.assert_array_equal(traj.get(*t3.OUTPUTS), tr.evaluate(traj.t))
    ctl_f = FmuRunner(fmu_dir / "HexarotorController.fmu")
    rot_f = FmuRunner(fmu_dir / "HexarotorRotors.fmu")
    ctl = PoseController(PoseControllerParams())
    rng = np.random.default_rng(5)
    for t in (0.5, 2.0, 3.3, 4.1):
        ref = tr.evaluate(t)
        st = np.array([0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0]) + 0.1 * rng.standard_normal(13)
        st[6:10] /= np.linalg.norm(st[6:10])
        ctl_f.set(**dict(zip(t3.OUTPUTS, ref)), **dict(zip(STATE, st)))
        u, f = ctl.control((ref[0:3], ref[3:6], ref[6:9], ref[9:13], ref[13:16], ref[16:19]),
                           (st[0:3], st[3:6], st[6:10], st[10:13]))
        np.testing.assert_allclose(ctl_f.get(*[f"u{i}" for i in range(1, 7)]), u, rtol=1e-15)
        np.testing.assert_allclose(ctl_f.get(*[f"f{i}_cmd" for i in range(1, 7)]), f, rtol=1e-15)
        rot_f.set(**{f"u{i + 1}": u[i] for i in range(6)})
        np.testing.assert_array_equal(rot_f.get(*[f"f{i}" for i in range(1, 7)]),
                                      thrust_quadratic(u, mr.FIBERTHEX.c_f))


def _rigid(name):
    """A shipped hexarotor system with the rigid airframe (whatever its SWAP line says)."""
    s = loader.load(name)
    s.set_fmu("airframe", "RigidHexarotor")
    return s


def test_tilted_hover_system_on_the_master(fmu_dir):
    r = master.simulate(_rigid("hexarotor_hover_tilted"), fmu_dir=fmu_dir)
    e = np.sqrt(np.asarray(r["x"]) ** 2 + np.asarray(r["y"]) ** 2 + (np.asarray(r["z"]) - 1) ** 2)
    assert e.max() < 1e-3
    assert math.degrees(r["roll"][-1]) == pytest.approx(10.0, abs=0.01)
    v = np.array([r[f"v_bridge{i}"][-1] for i in range(1, 7)])
    v0 = np.array([r[f"v_bridge{i}"][0] for i in range(1, 7)])
    np.testing.assert_allclose(v0, v0[0], rtol=1e-12)     # level hover: six equal arms
    assert np.ptp(v) > 0.5 * v0[0]                        # tilted: the arms read very differently
    # the 3D IMU at the centre reads g rotated into the rolled body, plus its 20 mg biases
    from flexfmu.sensing.imu3d import Imu3DParams
    d, last = Imu3DParams(), np.asarray(r.time) >= 4.0
    acc = [np.mean(np.asarray(r[f"acc_{k}"])[last]) for k in "xyz"]
    th = math.radians(10.0)
    np.testing.assert_allclose(acc, [d.acc_bias_x, d.g * math.sin(th) + d.acc_bias_y,
                                     d.g * math.cos(th) + d.acc_bias_z], atol=3e-3)


def test_run_hexarotor_command(tmp_path):
    """``flexfmu run`` on hexarotor.toml with the rigid airframe (the file as shipped may fly
    the flexible one)."""
    from flexfmu import resources

    src = (resources.systems_dir() / "hexarotor.toml").read_text()
    line = next(x for x in src.splitlines() if x.startswith('fmu = "') and "SWAP" in x)
    (tmp_path / "hexarotor.toml").write_text(src.replace(line, 'fmu = "RigidHexarotor"'))
    out = tmp_path / "hex"
    assert main(["run", str(tmp_path / "hexarotor.toml"), "--out", str(out)]) == 0
    summ = json.loads((out / "summary.json").read_text())
    assert summ["converged"] is True
    assert summ["final_position_error_m"] <= 0.02
    assert summ["final_attitude_error_rad"] <= math.radians(1.0)
    assert summ["wall_time_s"] > 0
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert {f"v{i}" for i in range(1, 7)} <= set(header)
    for png in ("path_3d.png", "errors.png", "thrusts.png", "arm_voltages.png"):
        assert (out / png).stat().st_size > 10_000


@pytest.mark.parametrize("name, stop, record", [
    ("hexarotor", 2.5, {"x": "airframe.x", "yaw": "airframe.yaw", "moment1": "airframe.moment1",
                        "v1": "readout1.v_bridge"}),
    ("quadrotor", 2.5, {"x": "airframe.x", "yaw": "airframe.yaw", "moment1": "airframe.moment1"}),
    ("hexarotor_hover_tilted", 2.0, {"roll": "airframe.roll", "acc_y": "imu.acc_y"}),
])
def test_ssp_export_and_libcosim(fmu_dir, tmp_path, name, stop, record):
    pytest.importorskip("libcosimpy")
    from flexfmu.cosim.libcosim import run_libcosim

    s = loader.load(name)
    if name.startswith("hexarotor"):
        s.set_fmu("airframe", "RigidHexarotor")
    path = ssp.export_ssp(s, tmp_path / f"{name}.ssp")
    back = loader.load(path)
    assert set(back.components) == set(s.components) and len(back.connections) == len(s.connections)
    lc = run_libcosim(path, stop=stop, record=record)
    s.stop, s.algorithm = stop, "jacobi"
    s.record = {c: tuple(v.split(".")) for c, v in record.items()}
    ref = master.simulate(s, fmu_dir=fmu_dir)
    n = min(len(lc[c]) for c in record)
    for c in record:
        assert np.ptp(ref[c][:n]) > 1e-3, c               # the flight moves this column
        np.testing.assert_allclose(lc[c][:n], ref[c][:n], rtol=0, atol=1e-9 * np.ptp(ref[c][:n]))


def test_rigid_reference_of_a_flexible_airframe(fmu_dir):
    from flexfmu.analysis import flight3d
    from flexfmu.cosim.master import Result

    md = read_model_description(str(fmu_dir / "RigidHexarotor.fmu"))
    assert {v.name for v in md.modelVariables if v.causality == "parameter"} == set(
        flight3d.RIGID_PARAMETERS)

    s = loader.load("hexarotor")
    s.set_fmu("airframe", "RigidHexarotor")
    assert flight3d.rigid_counterpart(s) is None
    s.set_fmu("airframe", "FlexibleHexarotor")
    s.set_parameter("airframe", "K_f", 80.0)
    s.set_parameter("airframe", "alpha", 0.3)
    r = flight3d.rigid_counterpart(s)
    assert r.components["airframe"].fmu == "RigidHexarotor"
    assert r.components["airframe"].parameters == {"z0": 1.0, "alpha": 0.3}
    assert s.components["airframe"].fmu == "FlexibleHexarotor"          # the original is kept
    assert flight3d.with_airframe(r, "flexible").components["airframe"].fmu == "FlexibleHexarotor"
    s.set_fmu("airframe", "SomethingElse")
    assert flight3d.with_airframe(s, "rigid") is None
    t = np.linspace(0, 1, 11)
    base = {"time": t, "x": t, "y": 0 * t, "z": 1 + 0 * t, "qw": 1 + 0 * t, "qx": 0 * t,
            "qy": 0 * t, "qz": 0 * t, "x_ref": t, "y_ref": 0 * t, "z_ref": 1 + 0 * t,
            "qw_ref": 1 + 0 * t, "qx_ref": 0 * t, "qy_ref": 0 * t, "qz_ref": 0 * t}
    q = mr.euler_to_quat(0.0, 0.0, 0.2)
    moved = {**base, "y": 0.03 * t, "qw": q[0] + 0 * t, "qz": q[3] + 0 * t}
    c = flight3d.comparison(Result(moved, s), Result(base, r))
    assert c["max_position_diff_m"] == pytest.approx(0.03)
    assert c["max_attitude_diff_rad"] == pytest.approx(0.2)
    assert c["reference_final_position_error_m"] == 0.0


def test_converged_needs_the_move_to_have_ended():
    from flexfmu.analysis import flight3d
    from flexfmu.cosim.master import Result

    s = loader.load("hexarotor_rigid")            # move from 1 s to 6 s
    for stop, ok in ((6.5, False), (7.0, True)):
        t = np.arange(0.0, stop + 1e-9, 0.5)
        z, one = 0 * t, 1 + 0 * t
        cols = {"time": t, **{k: z for k in ("x", "y", "qx", "qy", "qz", "x_ref", "y_ref", "qx_ref",
                                             "qy_ref", "qz_ref")},
                "z": one, "z_ref": one, "qw": one, "qw_ref": one,
                **{f"f{i}": one for i in range(1, 7)}}
        summ = flight3d.summary(Result(cols, s))
        assert summ["converged"] is ok
        assert ("not_converged_reason" in summ) is (not ok)
    cols["x"] = 0.021 + z                          # 2.1 cm off at the end
    summ = flight3d.summary(Result(cols, s))
    assert summ["converged"] is False and "0.021 m" in summ["not_converged_reason"]
