"""The flight replay as a system file on the fmpy master (the FMU counterpart of
:mod:`flexfmu.diagnosis.flights.model`).

``PlaybackCommand`` (u1) and ``PlaybackCommand`` (u2) -> ``RotorsEffects`` -> ``RigidAirframe``
-> ``Imu`` and, per arm, ``StrainSensor`` -> ``Readout``, on the record's own time grid. With
the flexible preset (the hinge dynamics in the voltages) the airframe is ``FlexibleAirframe``
with the model's K and c (for ``arm_stiffness``: the fitted K), its hinges starting at rest under
the first sample's load (as the vectorised replay starts them) and kept across the restarts; a model with drag or a centre-of-mass offset, which
FlexibleAirframe has not, keeps ``RigidAirframe`` (quasi-static voltages).
The commands are played one sample late (the step [t_i, t_i+1] sees the command recorded
at t_i, as in the co-simulation that made the record), by the replays' one command timing,
:func:`flexfmu.diagnosis.replay.write_commands`. The airframe's ``restarts_file`` restarts the body at every window start with the refined
start state (multiple shooting); the Imu carries the fitted biases as its bias parameters
(no noise); the Readouts sample every step with no ADC and no noise, their gain being the
record's times the fitted sensor gain. The rotors read the simulated height (the library
replay reads the recorded one: the two agree to the state's noise). The files written are
ordinary system files: ``flexfmu.simulate(flexfmu.load_system(FILE))`` runs them again.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from flexfmu.cosim import loader, master, system
from flexfmu.diagnosis.flights.model import FlightModelParams, initial_hinge_angles
from flexfmu.diagnosis.replay import REPLAY_READOUT, write_commands


def _csv(path: Path, names, columns) -> None:
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=",".join(names), comments="",
               fmt="%.17g")


def flexible(p: FlightModelParams) -> bool:
    """Whether the replay system of ``p`` uses FlexibleAirframe (module docstring)."""
    return p.flex is not None and p.drag == 0.0 and p.cog == 0.0


def write_system(path: Path, record, p: FlightModelParams, starts, x0, biases: dict, title: str) -> Path:
    """Write ``path`` (and its ``<stem>_commands.csv``, ``<stem>_restarts.csv`` beside it)."""
    path = Path(path)
    cmd, rst = f"{path.stem}_commands.csv", f"{path.stem}_restarts.csv"
    t = record.t
    if record.input_kind == "u":
        u1, u2 = record.inputs["u1"], record.inputs["u2"]
    else:
        u1, u2 = record.inputs["f1_cmd"] / p.c_f, record.inputs["f2_cmd"] / p.c_f
    # the airframe integrates the thrust over each step: the commands are played one sample late,
    # so it steps [t_i, t_i+1] with the thrust of the command recorded at t_i (write_commands)
    write_commands(path.parent / cmd, t, {"u1": u1, "u2": u2}, float(np.median(np.diff(t))), integrated=True)
    later = np.asarray(starts)[1:]                 # the first window starts at the initial state
    _csv(path.parent / rst, ("time", "x", "z", "phi", "vx", "vz", "omega"),
         (t[later], *np.asarray(x0)[1:].T) if later.size else (t[:0], *np.zeros((6, 0))))
    b = p.body
    comps = {
        "cmd1": ("PlaybackCommand", {"file": cmd, "column": "u1", "hold": True}),
        "cmd2": ("PlaybackCommand", {"file": cmd, "column": "u2", "hold": True}),
        "rotors": ("RotorsEffects", {"c_f": p.c_f, "k1": p.k1, "k2": p.k2, "tau_m": p.tau_m, "R": p.R}),
        "airframe": ("RigidAirframe", {
            "m": b.m, "J": b.J, "L": b.L, "g": b.g, "m_a": p.m_a, "J_a": p.J_a, "l_a": p.l_a,
            "drag": p.drag, "cog": p.cog, "x0": x0[0][0], "z0": x0[0][1], "phi0": x0[0][2],
            "vx0": x0[0][3], "vz0": x0[0][4], "omega0": x0[0][5], "restarts_file": rst if later.size else ""})
        if not flexible(p) else
        ("FlexibleAirframe", {
            **{k: getattr(p.flex, k) for k in ("m_b", "J_b", "m_a", "J_a", "l_h", "l_a", "K", "c", "g")},
            "start_at_hover": False,
            **dict(zip(("beta1_0", "beta2_0"), initial_hinge_angles(record, p, x0[0]) if flexible(p) else (0, 0))),
            "x0": x0[0][0], "z0": x0[0][1], "phi0": x0[0][2],
            "vx0": x0[0][3], "vz0": x0[0][4], "omega0": x0[0][5], "restarts_file": rst if later.size else ""}),
        "imu": ("Imu", {"r_x": p.r_x, "r_z": p.r_z, "g": b.g, "acc_noise_density": 0.0,
                        "gyro_noise_density": 0.0, "acc_bias_x": biases.get("acc_x", 0.0),
                        "acc_bias_z": biases.get("acc_z", 0.0), "gyro_bias": biases.get("gyro", 0.0),
                        "sample_rate": 1.0 / float(np.median(np.diff(t)))}),
    }
    conns = [("rotors", "u1", "cmd1", "u1"), ("rotors", "u2", "cmd2", "u2"),
             ("rotors", "height", "airframe", "z"),
             ("airframe", "f1", "rotors", "f1"), ("airframe", "f2", "rotors", "f2")]
    conns += [("imu", v, "airframe", v) for v in ("phi", "omega", "ax", "az", "omega_dot")]
    record_cols = {k: ("airframe", k) for k in ("x", "z", "phi")}
    record_cols.update({k: ("imu", k) for k in ("acc_x", "acc_z", "gyro")})
    for i in (1, 2):
        comps[f"sensor{i}"] = ("StrainSensor", {})
        comps[f"readout{i}"] = ("Readout", {"excitation": p.excitation, "gain": p.gain * p.sensor_gain,
                                            **REPLAY_READOUT})
        conns += [(f"sensor{i}", "moment", "airframe", f"moment{i}"),
                  (f"sensor{i}", "beta", "airframe", f"beta{i}"),
                  (f"readout{i}", "dr_top", f"sensor{i}", "dr_top"),
                  (f"readout{i}", "dr_bottom", f"sensor{i}", "dr_bottom")]
        record_cols[f"v{i}"] = (f"readout{i}", "v_out")
    s = system.System(path=None,
                      components={n: system.Component(n, f, dict(pp)) for n, (f, pp) in comps.items()},
                      connections=conns,
                      record={k: v for k, v in record_cols.items() if k in record.outputs},
                      start=float(t[0]), stop=float(t[-1]), step=float(np.median(np.diff(t))))
    return system.write(s, path, [title, f"Replay of {record.csv_path.name} (setup flight): "
                                         f"multiple shooting, {len(starts)} windows"])


def run(path: Path, record, fmu_dir: Path | None = None) -> dict:
    """Run a replay system; every output column on the record's grid."""
    r = master.simulate(loader.load(path), fmu_dir=fmu_dir)
    return {k: np.asarray(r[k], float) for k in record.outputs}
