"""The rotor replay (thesis 5.3): ``PlaybackCommand -> Rotors`` (baseline, Eq. 3.26) or
``PropellerRotors`` (the measured curve, Eq. 5.7 form); each row of a static thrust-stand
record is played at t = k s (:func:`rotor_grid`)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexfmu.diagnosis.replay import Grid, write_input, write_system
from flexfmu.flight import rotors
from flexfmu.sensing.measurement import Measurement


def rotor_grid(m: Measurement) -> Grid:
    g = np.arange(m.t.size, dtype=float)
    return Grid(g, 1.0, True, m.t)


@dataclass
class RotorConfig:
    """Rotor replay: the baseline quadratic (c_f) or the measured-curve variant (coefficients in Hz)."""

    fmu: str = "Rotors"
    parameters: dict | None = None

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
                       input_csv: str = "input.csv") -> Path:
    """Write the rotor replay system ``path`` (and its input CSV: the command |w| w per row)."""
    path = Path(path)
    write_input(path.parent / input_csv, grid.t, "u", rotors.speed_to_command(m.u))
    play = {"file": input_csv, "column": "u", "time_column": "time", "hold": True}
    return write_system(
        path, [title, f"Replay of {m.csv_path.name} (setup rotor): PlaybackCommand -> {cfg.fmu}; "
                      f"row k is played at t = k s."], grid,
        {"playback": ("PlaybackCommand", play), "rotors": (cfg.fmu, cfg.parameters or {})},
        {"rotors.u1": "playback.u1", "rotors.u2": "playback.u2"},
        {"u": "playback.u1", "thrust": "rotors.f1"})
