"""Flight records made by the co-simulation, with an effect hidden in the craft: the test
data and worked examples of the flight diagnosis (:mod:`flexfmu.diagnosis.flight`).

The controller flies a shipped scenario (T1-T3) in closed loop; the rotors are the
``RotorsEffects`` FMU (thrust factors, lag, ground effect), an ``Imu`` sits at the body
centre, and the arm sensors record v1, v2. The record keeps what a real flight log has:
the controller's rotor commands u1, u2 as the input, motion capture x, z, phi with white
noise (0.2 mm, 1 mrad rms: a motion-capture system's order), the IMU's readings and the
arm voltages. ``noise_scale`` scales every noise (3: three times the thesis' readout
noise, the IMU datasheet's density and the motion-capture figure).
"""
from __future__ import annotations

import math

import numpy as np

from flexfmu.cosim import master
from flexfmu.cosim.scenario import Options, configure
from flexfmu.cosim.system import Component
from flexfmu.sensing.flight_record import write_flight

MOCAP_NOISE = {"x": 2e-4, "z": 2e-4, "phi": 1e-3}    # [m, m, rad] rms
#: hidden effect -> how it enters the co-simulation (component, parameter)
EFFECTS = {"k1": ("rotors", "k1"), "k2": ("rotors", "k2"), "tau_m": ("rotors", "tau_m"),
           "R": ("rotors", "R"), "m_b": ("airframe", "m_b"), "K": ("airframe", "K"),
           "readout_gain": ("readout", "gain")}


def flight_system(scenario: str = "traj3", effects: dict | None = None, noise_scale: float = 1.0,
                  seed: int = 0, stop: float | None = None, airframe: str = "flexible",
                  heights: tuple | None = None):
    """The flight system with RotorsEffects, an Imu and the effects set; ``heights``
    (z_start, z_end) [m] moves the trajectory's start and end heights (e.g. a take-off
    from near the ground, where the ground effect shows)."""
    s = configure(scenario, Options(airframe=airframe, stop=stop))
    if heights is not None:
        s.set_parameter("trajectory", "z_start", float(heights[0]))
        s.set_parameter("trajectory", "z_end", float(heights[1]))
        s.set_parameter("airframe", "z0", float(heights[0]))
    s.set_fmu("rotors", "RotorsEffects")
    s.components["imu"] = Component("imu", "Imu", {"seed": float(seed + 11)})
    for v in ("phi", "omega", "ax", "az", "omega_dot"):
        s.connections.append(("imu", v, "airframe", v))
    for k in ("acc_x", "acc_z", "gyro"):
        s.record[k] = ("imu", k)
    dens = (s.components["imu"].parameters)
    from flexfmu.sensing.imu import ImuParams
    d = ImuParams()
    dens["acc_noise_density"] = d.acc_noise_density * noise_scale
    dens["gyro_noise_density"] = d.gyro_noise_density * noise_scale
    for r in ("readout1", "readout2"):
        if r in s.components:
            p = s.components[r].parameters
            p["noise_db"] = float(p.get("noise_db", -104.8)) + 20 * math.log10(noise_scale)
            p["seed"] = float(p.get("seed", 0)) + 100 * seed
    for k, v in (effects or {}).items():
        inst, name = EFFECTS[k]
        if inst == "readout":
            for r in ("readout1", "readout2"):
                s.set_parameter(r, name, v)
        else:
            s.set_parameter(inst, name, v)
    return s


def record_flight(out_dir, name: str, scenario: str = "traj3", effects: dict | None = None,
                  noise_scale: float = 1.0, seed: int = 0, stop: float | None = None,
                  voltages: bool = True, airframe: str = "flexible", heights: tuple | None = None):
    """Fly, add motion-capture noise, write ``out_dir/name.csv`` + ``.toml``; returns the CSV path."""
    s = flight_system(scenario, effects, noise_scale, seed, stop, airframe, heights)
    r = master.simulate(s)
    rng = np.random.default_rng(seed)
    outputs = {k: r[k] + rng.normal(0.0, noise_scale * MOCAP_NOISE[k], r[k].shape) for k in MOCAP_NOISE}
    outputs.update({k: r[k] for k in ("acc_x", "acc_z", "gyro")})
    if voltages:
        outputs.update({"v1": r["v1"], "v2": r["v2"]})
    sim = {"scenario": scenario, "noise_scale": float(noise_scale), "seed": int(seed),
           **{f"effect_{k}": float(v) for k, v in (effects or {}).items()}}
    return write_flight(out_dir, name, r.time, {"u1": r["u1"], "u2": r["u2"]}, outputs,
                        airframe=airframe, simulation=sim)
