"""Flight records made by the co-simulation, with an effect hidden in the craft: the test
data and worked examples of the flight diagnosis (:mod:`flexfmu.diagnosis.flights.rule`).

The controller flies a shipped scenario (T1-T3, or the hover with gusts ``hover_gust``) in closed loop; the rotors are the
``RotorsEffects`` FMU (thrust factors, lag, ground effect), an ``Imu`` sits at the body
centre, and the arm sensors record v1, v2. The record keeps what a real flight log has:
the controller's rotor commands u1, u2 as the input, motion capture x, z, phi with white
noise (0.2 mm, 1 mrad rms: a motion-capture system's order), the IMU's readings and the
arm voltages. ``noise_scale`` scales every noise (3: three times the thesis' readout
noise, the IMU datasheet's density and the motion-capture figure).
"""
from __future__ import annotations

import numpy as np

from flexfmu.cosim import builders, master
from flexfmu.cosim.builders import EFFECTS  # noqa: F401 (its home)
from flexfmu.sensing.flight_record import write_flight

MOCAP_NOISE = {"x": 2e-4, "z": 2e-4, "phi": 1e-3}    # [m, m, rad] rms
def flight_system(scenario: str = "traj3", effects: dict | None = None, noise_scale: float = 1.0,
                  seed: int = 0, stop: float | None = None, airframe: str = "flexible",
                  heights: tuple | None = None):
    """:func:`flexfmu.cosim.builders.recorded_flight`."""
    return builders.recorded_flight(scenario, effects, noise_scale, seed, stop, airframe, heights)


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


def multisine(t, f_lo: float, f_hi: float, rms: float, seed: int = 0, n: int = 24):
    """A multisine of ``n`` tones log-spaced in [f_lo, f_hi] [Hz] with random phases, scaled to
    ``rms``: the excitation a system-identification flight adds to the rotor commands."""
    rng = np.random.default_rng(seed)
    f = np.geomspace(f_lo, f_hi, n)
    s = np.sum(np.sin(2 * np.pi * f[:, None] * np.asarray(t)[None, :] + rng.uniform(0, 2 * np.pi, (n, 1))), axis=0)
    return rms * s / np.sqrt(np.mean(s * s))


def record_open_loop(out_dir, name: str, t, u1, u2, K: float | None = None, noise_scale: float = 1.0,
                     seed: int = 0, voltages: bool = True, rotors: dict | None = None):
    """Fly recorded rotor commands open loop (PlaybackCommand x2 -> RotorsEffects ->
    FlexibleAirframe with hinge stiffness ``K`` -> Imu, StrainSensor -> Readout, the system of
    :func:`flexfmu.diagnosis.flights.replay.write_system` without restarts), add the noise of
    :func:`record_flight` (motion capture, the IMU datasheet's densities, the thesis' readout
    noise -104.8 dB of the 0.1 V range), and write ``out_dir/name.csv`` + ``.toml``. For
    commands a closed-loop flight gave, plus an excitation (:func:`multisine`): a
    system-identification flight whose hinge modes show in the arm voltages. ``rotors`` sets
    RotorsEffects parameters (``k1``, ``k2``, ``tau_m``, ``R``) as hidden effects."""
    from pathlib import Path
    from types import SimpleNamespace

    from flexfmu.diagnosis.flights.model import FlightModelParams
    from flexfmu.diagnosis.flights.replay import write_system
    from flexfmu.flight.params import FlexibleParams, equivalent_rigid
    from flexfmu.sensing.bridge import ReadoutParams
    from flexfmu.sensing.imu import ImuParams

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = np.asarray(t, float)
    fp = FlexibleParams() if K is None else FlexibleParams(K=K)
    names = ("x", "z", "phi", "acc_x", "acc_z", "gyro") + (("v1", "v2") if voltages else ())
    rec = SimpleNamespace(t=t, input_kind="u", inputs={"u1": u1, "u2": u2}, outputs=dict.fromkeys(names),
                          csv_path=Path(f"{name}.csv"))
    p = FlightModelParams(body=equivalent_rigid(fp), flex=fp, **(rotors or {}))
    sysfile = write_system(out_dir / f"{name}_sim.toml", rec, p, [0], [[1.0, 1.0, 0.0, 0.0, 0.0, 0.0]], {},
                           f"Open-loop flight {name}")
    from flexfmu.cosim import loader
    r = master.simulate(loader.load(sysfile))
    rng = np.random.default_rng(seed)
    h = float(np.median(np.diff(t)))
    imu = ImuParams(sample_rate=1.0 / h).noise_std
    v = ReadoutParams().noise_rms          # the thesis' -104.8 dB
    sig = {**MOCAP_NOISE, "acc_x": imu[0], "acc_z": imu[1], "gyro": imu[2], "v1": v, "v2": v}
    outputs = {k: np.asarray(r[k]) + rng.normal(0.0, noise_scale * sig[k], t.shape) for k in names}
    return write_flight(out_dir, name, t, {"u1": u1, "u2": u2}, outputs, airframe="flexible",
                        simulation={"open_loop": True, "K": fp.K, **(rotors or {}), "noise_scale": float(noise_scale), "seed": int(seed)})
