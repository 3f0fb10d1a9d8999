"""The rotor replay (thesis 5.3): ``PlaybackCommand -> Rotors`` (baseline, Eq. 3.26),
``PropellerRotors`` (the measured curve, Eq. 5.7 form) or ``RotorsLag`` (a step-response
record, :mod:`flexfmu.diagnosis.rotor.series`); each row of a static thrust-stand record is
played at t = k s (:func:`rotor_grid`).

Timing. The recorded command is held from its sample to the next (zero-order hold), and in
FMI 2 an input set before ``doStep(t, h)`` holds over [t, t + h]. The replay runs on the
Gauss-Seidel master, where the playback steps first: the rotors' input over [t, t + h] is the
playback's output after its step, the row at t + h. An algebraic rotor (Rotors,
PropellerRotors, RotorsLag at tau_m = 0) then gives the thrust of t + h from the command of
t + h, as it should; a rotor with state (a motor lag, :meth:`RotorConfig.has_state`) would
integrate the command of the next interval, one sample ahead of the record. Its command CSV is
therefore written one step late (:func:`flexfmu.diagnosis.replay.write_commands`, the flight
replay's timing too), so the lag steps [t, t + h] with the command of t, as
:func:`flexfmu.flight.rotor_effects.simulate` does."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexfmu.diagnosis.replay import Grid, write_commands, write_system
from flexfmu.flight import rotors
from flexfmu.flight.rotor_effects import TAU_M_THESIS
from flexfmu.sensing.measurement import Measurement


def rotor_grid(m: Measurement) -> Grid:
    g = np.arange(m.t.size, dtype=float)
    return Grid(g, 1.0, True, m.t)


@dataclass
class RotorConfig:
    """Rotor replay: the baseline quadratic (c_f) or the measured-curve variant (coefficients in Hz)."""

    fmu: str = "Rotors"
    parameters: dict | None = None

    def has_state(self) -> bool:
        """A rotor model whose thrust at t + h depends on the command over [t, t + h] (a motor
        lag: RotorsLag, RotorsEffects with tau_m > 0), not on the command at t + h."""
        p = self.parameters or {}
        default = {"RotorsLag": TAU_M_THESIS, "RotorsEffects": 0.0}.get(self.fmu)
        return default is not None and float(p.get("tau_m", default)) > 0.0

    def system_parameters(self) -> dict:
        return {f"rotors.{k}": float(v) for k, v in (self.parameters or {}).items()}


def rotor_thrust(speed, cfg: RotorConfig) -> np.ndarray:
    """Vectorised thrust [N] of the rotor replay for speeds [rad/s] (library rotors)."""
    p = cfg.parameters or {}
    if cfg.fmu == "Rotors":
        return rotors.thrust_quadratic(rotors.speed_to_command(speed), p.get("c_f", rotors.C_F))
    hz = np.asarray(speed, float) / (2.0 * math.pi)
    return rotors.thrust_polynomial(hz, (p["p2"], p["p1"], p["p0"]), p.get("idle_speed", 0.0))


def write_rotor_system(path: Path, m: Measurement, grid: Grid, cfg: RotorConfig, title: str,
                       input_csv: str | None = None) -> Path:
    """Write the rotor replay system ``path`` (and its input CSV: the command |w| w per row;
    default ``input.csv``, or ``input_one_step_late.csv`` for a rotor with state, whose rows are
    one step late, so the baseline and the extended system of one diagnosis keep their own)."""
    path = Path(path)
    input_csv = input_csv or ("input_one_step_late.csv" if cfg.has_state() else "input.csv")
    write_commands(path.parent / input_csv, grid.t, {"u": rotors.speed_to_command(m.u)}, grid.h,
                   integrated=cfg.has_state())
    play = {"file": input_csv, "column": "u", "time_column": "time", "hold": True}
    when = ("the rows are played at their own times from t = 0, each held until the next"
            if grid.hold else "row k is played at t = k s")
    notes = [title, f"Replay of {m.csv_path.name} (setup rotor): PlaybackCommand -> {cfg.fmu}; {when}."]
    if cfg.has_state():
        notes.append(f"The command CSV is one step ({grid.h:g} s) late: on Gauss-Seidel the rotors step "
                     "[t, t + h] with the command of t (the record's zero-order hold); the recorded u "
                     "is the command over the step ending at its time.")
    return write_system(
        path, notes, grid,
        {"playback": ("PlaybackCommand", play), "rotors": (cfg.fmu, cfg.parameters or {})},
        {"rotors.u1": "playback.u1", "rotors.u2": "playback.u2"},
        {"u": "playback.u1", "thrust": "rotors.f1"})
