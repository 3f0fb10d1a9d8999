"""The rigid 6-DOF multirotor against RotorPy (rotorpy 3.0.0, an independent rigid multirotor
simulator written elsewhere): same mass, inertia, rotor positions, thrust and drag
coefficients, fed the same piecewise-constant rotor speeds for 2 s with RotorPy's
aerodynamic extras off; the library model and the RigidQuadrotor FMU follow RotorPy's state
to the integrators' tolerance.

Mapping (docs/multirotor-3d.md): RotorPy's quaternion is scalar-last (i, j, k, w), the same
body-to-world rotation; its yaw moment is +dir_i k_m w_i^2 z_B where ours is
-s_i kappa f_i n_i, so dir_i = -s_i and k_m = kappa c_f; k_eta = c_f; rotor speeds are its
state (first-order motor lag), so each step starts with the rotor state set to the command
(no lag inside a step, the zero-order hold of our thrust inputs)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.flight import multirotor as mr
from flexfmu.flight.rigid3d import RigidMultirotor

rotorpy_mr = pytest.importorskip("rotorpy.vehicles.multirotor")

HOLD = 0.01       # [s] rotor speeds held constant
T_END = 2.0       # [s]
CRAFT = mr.quadrotor_x(kappa=0.02)


def rotorpy_params(p: mr.MultirotorParams) -> dict:
    r = mr.rotor_positions(p)
    return {
        "mass": p.m, "Ixx": p.Jxx, "Iyy": p.Jyy, "Izz": p.Jzz, "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0,
        "num_rotors": p.n, "rotor_radius": 0.165,
        "rotor_pos": {f"r{i + 1}": r[i] for i in range(p.n)},
        "rotor_directions": -mr.spins(p),
        "rI": np.zeros(3), "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
        "k_eta": p.c_f, "k_m": p.kappa * p.c_f, "k_d": 0.0, "k_z": 0.0, "k_h": 0.0, "k_flap": 0.0,
        "tau_m": 0.05, "rotor_speed_min": 0.0, "rotor_speed_max": 1.0e4, "motor_noise_std": 0.0,
    }


def rotor_speeds(p: mr.MultirotorParams, n_hold: int) -> np.ndarray:
    """Hover speeds with a different slow wobble on each rotor (roll, pitch, yaw and climb)."""
    w_h = np.sqrt(mr.hover_thrusts(p) / p.c_f)
    t = np.arange(n_hold) * HOLD
    k = np.arange(p.n)
    return w_h * (1 + 0.01 * np.sin(2 * math.pi * (0.7 + 0.3 * k) * t[:, None] + k) + 0.002 * k)


@pytest.fixture(scope="module")
def reference():
    n_hold = int(round(T_END / HOLD))
    w = rotor_speeds(CRAFT, n_hold)
    veh = rotorpy_mr.Multirotor(
        rotorpy_params(CRAFT), control_abstraction="cmd_motor_speeds", aero=False,
        integrator_kwargs={"method": "DOP853", "rtol": 1e-11, "atol": 1e-12},
        initial_state={"x": np.array([0.0, 0.0, 1.0]), "v": np.zeros(3),
                       "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
                       "wind": np.zeros(3), "rotor_speeds": w[0].copy()})
    state = {k: np.array(v, dtype=float) for k, v in veh.initial_state.items()}
    states = []
    for i in range(n_hold):
        state["rotor_speeds"] = w[i].copy()          # no motor lag inside the hold
        state = veh.step(state, {"cmd_motor_speeds": w[i]}, HOLD)
        states.append(np.concatenate([state["x"], state["v"], state["q"][[3, 0, 1, 2]], state["w"]]))
    return w, np.array(states)


def _compare(ours, theirs):
    # seen: 2.6e-13 m, 2.6e-13 m/s, 1.6e-15, 1.2e-15 rad/s (library); a wrong spin sign: 1e-3 m
    np.testing.assert_allclose(ours[:, 0:3], theirs[:, 0:3], rtol=0, atol=1e-10)    # m
    np.testing.assert_allclose(ours[:, 3:6], theirs[:, 3:6], rtol=0, atol=1e-10)    # m/s
    np.testing.assert_allclose(ours[:, 6:10], theirs[:, 6:10], rtol=0, atol=1e-12)  # 1
    np.testing.assert_allclose(ours[:, 10:13], theirs[:, 10:13], rtol=0, atol=1e-11)  # rad/s


def test_the_reference_flight_is_not_trivial(reference):
    _, s = reference
    assert np.abs(s[-1, 10:13]).min() > 0.01           # turning about all three axes
    assert 0.05 < np.linalg.norm(s[-1, 0:3] - [0, 0, 1]) < 10.0    # moving
    assert math.degrees(2 * math.acos(min(1.0, abs(s[-1, 6])))) > 5.0


def test_library_model_follows_rotorpy(reference):
    w, theirs = reference
    a = RigidMultirotor(CRAFT, position=(0.0, 0.0, 1.0))
    a.substeps = 10
    ours = []
    for wi in w:
        a.step(CRAFT.c_f * wi**2, HOLD)
        ours.append(list(a.state))
    _compare(np.array(ours), theirs)


def test_fmu_follows_rotorpy(reference, fmu_dir):
    from conftest import FmuRunner

    w, theirs = reference
    names = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz")
    r = FmuRunner(fmu_dir / "RigidQuadrotor.fmu", {"kappa": CRAFT.kappa, "z0": 1.0})
    sub = 10
    ours = []
    for wi in w:
        r.set(**{f"f{k + 1}": CRAFT.c_f * wi[k] ** 2 for k in range(CRAFT.n)})
        for _ in range(sub):
            r.step(HOLD / sub)
        ours.append(r.get(*names))
    _compare(np.array(ours), theirs)
