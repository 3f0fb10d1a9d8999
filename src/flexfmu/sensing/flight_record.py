"""Recorded flights (``setup = "flight"`` of ``shared/spec/measured-data.md``): read and write.

A flight record is ``NAME.csv`` + ``NAME.toml`` like a bench record. Its
input is the rotor commands ``u1``, ``u2`` [rad2/s2] (or the thrust commands
``f1_cmd``, ``f2_cmd`` [N]); its outputs are any of

=========  =======  ===========================================
``x, z``   [m]      motion capture: body centre position
``phi``    [rad]    motion capture: pitch angle (Eq. 3.33)
``acc_x``  [m/s2]   IMU: specific force along body x
``acc_z``  [m/s2]   IMU: specific force along body z (+g at hover)
``gyro``   [rad/s]  IMU: body rate
``v1, v2`` [V]      the arms' recorded bridge voltages
=========  =======  ===========================================

The rig file names the airframe preset (``airframe = "flexible"`` or
``"rigid"``), optional ``[airframe]`` parameter overrides (the airframe
FMUs' parameter names, e.g. ``m_b``, ``K``), the ``[columns]`` that hold
each signal, the ``[readout]`` of the arm voltages (``excitation``,
``gain``) and optionally ``[imu]`` ``r_x``, ``r_z`` [m] (the IMU's position
on the body). Errors are one line naming the file and the column, row or key,
as for bench records (:mod:`flexfmu.sensing.measurement`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexfmu._toml import inline_table, toml_value
from flexfmu.errors import FlexError
from flexfmu.sensing.measurement import column, columns_table, read_table, time_column

#: inputs: rotor commands or thrust commands
INPUTS = {"u": ("u1", "u2"), "f": ("f1_cmd", "f2_cmd")}
#: outputs a flight record may carry, with their units
OUTPUTS = {"x": "m", "z": "m", "phi": "rad", "acc_x": "m/s2", "acc_z": "m/s2", "gyro": "rad/s",
           "v1": "V", "v2": "V"}
AIRFRAMES = ("flexible", "rigid")
#: airframe parameters a rig may override (the FMUs' names)
AIRFRAME_PARAMS = ("m_b", "J_b", "m_a", "J_a", "l_h", "l_a", "K", "c", "g", "m", "J", "L")


@dataclass
class FlightRecord:
    """A recorded flight in SI units on its own time grid ``t`` [s]."""

    name: str
    csv_path: Path
    rig_path: Path
    t: np.ndarray
    input_kind: str                 # "u" (rotor commands) or "f" (thrust commands)
    inputs: dict                    # u1, u2 [rad2/s2] or f1_cmd, f2_cmd [N]
    outputs: dict                   # name -> array, the subset of OUTPUTS present
    airframe: str = "flexible"
    airframe_params: dict = field(default_factory=dict)
    excitation: float = 5.0         # [V] of the arm bridges
    gain: float = 1.0               # [-] amplifier gain of the arm voltages
    imu_position: tuple = (0.0, 0.0)  # (r_x, r_z) [m]
    rig: dict = field(default_factory=dict)
    setup: str = "flight"
    sensitivity_tolerance: float | None = None   # [-] [readout] sensitivity_tolerance: how far the arm
    #                                              calibration may be off (None: the diagnosis' default)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


def _number(rig_path, where, value, positive=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise FlexError(f"{rig_path}: {where} = {value!r} must be a finite number")
    if positive and value <= 0:
        raise FlexError(f"{rig_path}: {where} = {value!r} must be > 0")
    return float(value)


def read_flight(csv_path: Path, rig_path: Path, rig: dict) -> FlightRecord:
    """Read a flight record whose rig file ``rig`` (already parsed) says ``setup = "flight"``."""
    cols = columns_table(rig_path, rig)
    header, rows = read_table(csv_path)
    if len(rows) < 10:
        raise FlexError(f"{csv_path}: a flight record needs at least 10 data rows, has {len(rows)}")
    name_of = {s: cols.get(s, s) for s in ("time", *INPUTS["u"], *INPUTS["f"], *OUTPUTS)}
    kinds = [k for k, (a, b) in INPUTS.items() if name_of[a] in header and name_of[b] in header]
    if not kinds:
        raise FlexError(f"{csv_path}: no input columns: a flight record needs u1 and u2 "
                        f"(rotor commands [rad2/s2]) or f1_cmd and f2_cmd (thrust commands [N])")
    kind = kinds[0]
    t = time_column(csv_path, header, rows, name_of["time"])
    inputs = {s: column(csv_path, header, rows, name_of[s], s) for s in INPUTS[kind]}
    outputs = {s: column(csv_path, header, rows, name_of[s], f"{s} [{u}]")
               for s, u in OUTPUTS.items() if name_of[s] in header}
    if not outputs:
        raise FlexError(f"{csv_path}: no output columns: give any of {', '.join(OUTPUTS)}")
    for s in ("v1", "v2"):
        if (s in outputs) != (("v2" if s == "v1" else "v1") in outputs):
            raise FlexError(f"{csv_path}: {s} without its partner: give both arm voltages v1 and v2")
    airframe = rig.get("airframe", "flexible")
    if airframe not in AIRFRAMES:
        raise FlexError(f"{rig_path}: airframe = {airframe!r} unknown; use flexible or rigid")
    ap = rig.get("airframe_parameters", rig.get("airframe_params", {}))
    if "airframe" in rig and isinstance(rig["airframe"], dict):      # an [airframe] table
        raise FlexError(f"{rig_path}: airframe must be \"flexible\" or \"rigid\"; put overrides in "
                        f"[airframe_parameters]")
    if not isinstance(ap, dict):
        raise FlexError(f"{rig_path}: [airframe_parameters] must be a table")
    params = {}
    for k, v in ap.items():
        if k not in AIRFRAME_PARAMS:
            raise FlexError(f"{rig_path}: [airframe_parameters] {k} is not an airframe parameter; "
                            f"use {', '.join(AIRFRAME_PARAMS)}")
        params[k] = _number(rig_path, f"[airframe_parameters] {k}", v, positive=True)
    ro = rig.get("readout", {})
    if not isinstance(ro, dict):
        raise FlexError(f"{rig_path}: [readout] must be a table")
    imu = rig.get("imu", {})
    if not isinstance(imu, dict):
        raise FlexError(f"{rig_path}: [imu] must be a table")
    tol = None
    if "sensitivity_tolerance" in ro:
        tol = _number(rig_path, "[readout] sensitivity_tolerance", ro["sensitivity_tolerance"])
        if not 0.0 <= tol < 1.0:
            raise FlexError(f"{rig_path}: [readout] sensitivity_tolerance = {ro['sensitivity_tolerance']!r} "
                            f"must be a fraction in [0, 1) (0.02 = 2 %)")
    return FlightRecord(
        name=csv_path.stem, csv_path=csv_path, rig_path=rig_path, t=t, input_kind=kind,
        inputs=inputs, outputs=outputs, airframe=airframe, airframe_params=params,
        excitation=_number(rig_path, "[readout] excitation", ro.get("excitation", 5.0), positive=True),
        gain=_number(rig_path, "[readout] gain", ro.get("gain", 1.0), positive=True),
        imu_position=(_number(rig_path, "[imu] r_x", imu.get("r_x", 0.0)),
                      _number(rig_path, "[imu] r_z", imu.get("r_z", 0.0))),
        rig=rig, sensitivity_tolerance=tol)


def write_flight(out_dir, name: str, t, inputs: dict, outputs: dict, airframe: str = "flexible",
                 airframe_params: dict | None = None, excitation: float = 5.0, gain: float = 1.0,
                 simulation: dict | None = None) -> Path:
    """Write ``out_dir/name.csv`` + ``.toml`` in the format :func:`read_flight` reads; returns the CSV."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = ["time", *inputs, *outputs]
    data = np.column_stack([t, *inputs.values(), *outputs.values()])
    csv_path = out_dir / f"{name}.csv"
    np.savetxt(csv_path, data, delimiter=",", header=",".join(names), comments="", fmt="%.12g")
    lines = ['setup = "flight"', f"airframe = {toml_value(airframe)}", ""]
    if airframe_params:
        lines += [f"airframe_parameters = {inline_table(airframe_params)}", ""]
    lines += ["[readout]", f"excitation = {toml_value(float(excitation))}",
              f"gain = {toml_value(float(gain))}", ""]
    if simulation:
        lines += ["[simulation]", *(f"{k} = {toml_value(v)}" for k, v in simulation.items()), ""]
    csv_path.with_suffix(".toml").write_text("\n".join(lines))
    return csv_path
