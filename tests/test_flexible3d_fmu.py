"""The FlexibleHexarotor FMU: valid, the rigid 3D airframe's ports (a one-line swap), the
library through fmpy, and the shipped systems flying it on the master (the full-pose
manoeuvre within 2 cm / 1 deg, the 10 deg tilted hover holding its position)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import FmuRunner
from fmpy import read_model_description
from fmu_checks import assert_valid_with_units

from flexfmu.analysis import flight3d
from flexfmu.cosim import loader, master
from flexfmu.flight import flexible3d as f3
from flexfmu.flight import multirotor as mr
from flexfmu.flight.rigid3d import output_names

EXT = ("fx_ext", "fy_ext", "fz_ext", "mx_ext", "my_ext", "mz_ext")


@pytest.mark.parametrize("name", ["FlexibleHexarotor", "FlexibleQuadrotor"])
def test_valid_with_units_and_descriptions(fmu_dir, name):
    assert_valid_with_units(fmu_dir / f"{name}.fmu", declared_type_for_unit=False)


@pytest.mark.parametrize("craft, n", [("Hexarotor", 6), ("Quadrotor", 4)])
def test_same_ports_as_the_rigid_airframe(fmu_dir, craft, n):
    flex = read_model_description(str(fmu_dir / f"Flexible{craft}.fmu"))
    rig = read_model_description(str(fmu_dir / f"Rigid{craft}.fmu"))
    for caus in ("input", "output"):
        a = [(v.name, v.unit) for v in flex.modelVariables if v.causality == caus]
        b = [(v.name, v.unit) for v in rig.modelVariables if v.causality == caus]
        assert a == b, caus
    assert tuple(v.name for v in flex.modelVariables if v.causality == "output") == output_names(n)
    rig_params = {v.name for v in rig.modelVariables if v.causality == "parameter"}
    flex_params = {v.name for v in flex.modelVariables if v.causality == "parameter"}
    assert rig_params <= flex_params            # a system's rigid parameters stay valid
    assert flex_params - rig_params == {"K_flap", "K_lag", "c_flap", "c_lag", "start_at_hover"}


def test_flexible_hexarotor_fmu_is_the_library(fmu_dir):
    r = FmuRunner(fmu_dir / "FlexibleHexarotor.fmu", {"z0": 1.0, "roll0": 0.1, "wz0": 0.2, "K_flap": 60.0,
                                                       "c_lag": 0.3})
    p = f3.from_multirotor(mr.FIBERTHEX, K_f=60.0, K_l=f3.lag_stiffness(83.9), c_f=0.606, c_l=0.3)
    lib = f3.Flexible3DAirframe(p, pos=(0, 0, 1), q=mr.euler_to_quat(0.1, 0, 0), w_body=(0, 0, 0.2))
    names = output_names(6)
    out = lib.outputs(mr.hover_thrusts(mr.FIBERTHEX))
    np.testing.assert_array_equal(r.get(*names), [out[n] for n in names])
    rng = np.random.default_rng(3)
    for k in range(60):
        f = mr.hover_thrusts(mr.FIBERTHEX) * (1 + 0.2 * rng.standard_normal(6))
        ext = (0.3, -0.2, 0.1, 0.01, 0.0, -0.02) if k > 30 else (0.0,) * 6
        r.set(**{f"f{i + 1}": f[i] for i in range(6)}, **dict(zip(EXT, ext)))
        lib.ext = ext
        r.step(0.005)
        lib.step(f, 0.005)
        out = lib.outputs(f)
        np.testing.assert_array_equal(r.get(*names), [out[n] for n in names])
    assert abs(out["gamma1"]) > 1e-4 and abs(out["x"]) > 1e-3      # it bent and moved
    assert r.get("substeps")[0] == lib.substeps == 1


def test_flexible_quadrotor_fmu_is_the_library(fmu_dir):
    r = FmuRunner(fmu_dir / "FlexibleQuadrotor.fmu", {"z0": 1.0, "pitch0": -0.05})
    lib = f3.Flexible3DAirframe(f3.from_multirotor(mr.QUADROTOR), pos=(0, 0, 1),
                                q=mr.euler_to_quat(0, -0.05, 0))
    names = output_names(4)
    f0 = mr.hover_thrusts(mr.QUADROTOR)
    for k in range(20):
        f = f0 * (1 + 0.1 * np.sin(k + np.arange(4)))
        r.set(**{f"f{i + 1}": f[i] for i in range(4)})
        r.step(0.005)
        lib.step(f, 0.005)
        out = lib.outputs(f)
        np.testing.assert_array_equal(r.get(*names), [out[n] for n in names])
    assert out["beta1"] > 0 and abs(out["gamma1"]) > 1e-4      # drag torque bends it in lead-lag


def test_full_pose_manoeuvre_with_flexible_arms(fmu_dir):
    s = loader.load("hexarotor")
    assert s.components["airframe"].fmu == "FlexibleHexarotor"
    res = master.simulate(s, fmu_dir=fmu_dir)
    summ = flight3d.summary(res)
    assert summ["final_position_error_m"] <= 0.02
    assert summ["final_attitude_error_rad"] <= math.radians(1.0)
    assert summ["max_position_error_m"] <= 0.02 and summ["max_attitude_error_rad"] <= math.radians(1.0)
    assert res["yaw"][-1] == pytest.approx(math.radians(45), abs=math.radians(1.0))   # it did turn
    # the arms flexed: flap follows the thrust, lead-lag the tilted rotors' sideways push
    beta = np.array([res[f"beta{i}"] for i in range(1, 7)])
    gamma = np.array([res[f"gamma{i}"] for i in range(1, 7)])
    assert beta.min() > 0 and np.ptp(beta) > 1e-3
    assert np.all(np.sign(gamma[:, 0]) == -np.sign(np.cos(np.pi * np.arange(6))))   # -, +, -, ...
    for i in range(1, 7):                                # the sensors read the hinge moment
        v = np.asarray(res[f"v_bridge{i}"])
        assert np.corrcoef(v, res[f"moment{i}"])[0, 1] > 0.999


def test_tilted_hover_with_flexible_arms_holds_position(fmu_dir):
    s = loader.load("hexarotor_hover_tilted")
    assert s.components["airframe"].fmu == "FlexibleHexarotor"
    res = master.simulate(s, fmu_dir=fmu_dir)
    e = flight3d.position_error(res)
    assert e.max() < 1e-3
    assert math.degrees(res["roll"][-1]) == pytest.approx(10.0, abs=0.01)
    # at the end the craft rests: the hinges sit at the static hover of the tilted attitude
    f, beta, gamma = f3.hover_equilibrium(f3.Flexible3DParams(), q=mr.euler_to_quat(math.radians(10), 0, 0))
    got_b = np.array([res[f"beta{i}"][-1] for i in range(1, 7)])
    got_g = np.array([res[f"gamma{i}"][-1] for i in range(1, 7)])
    np.testing.assert_allclose(got_b, beta, rtol=0, atol=2e-5)
    np.testing.assert_allclose(got_g, gamma, rtol=0, atol=2e-5)


@pytest.mark.slow
def test_flexible_hexarotor_runs_in_libcosim(fmu_dir, tmp_path):
    pytest.importorskip("libcosimpy")
    from flexfmu.cosim import ssp
    from flexfmu.cosim.libcosim import run_libcosim

    s = loader.load("hexarotor_hover_tilted")
    assert s.components["airframe"].fmu == "FlexibleHexarotor"
    record = {"roll": "airframe.roll", "moment1": "airframe.moment1", "gamma2": "airframe.gamma2",
              "v1": "readout1.v_bridge"}
    path = ssp.export_ssp(s, tmp_path / "hex_flex.ssp")
    stop = 1.5
    lc = run_libcosim(path, stop=stop, record=record)
    s.stop, s.algorithm = stop, "jacobi"
    s.record = {c: tuple(v.split(".")) for c, v in record.items()}
    ref = master.simulate(s, fmu_dir=fmu_dir)
    n = min(len(lc[c]) for c in record)
    assert n > 250
    for c in record:
        assert np.ptp(ref[c][:n]) > 1e-5, c               # the tilt moves this column
        np.testing.assert_allclose(lc[c][:n], ref[c][:n], rtol=0, atol=1e-9 * np.ptp(ref[c][:n]))
