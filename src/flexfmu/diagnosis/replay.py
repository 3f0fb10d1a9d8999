"""Replay a measurement through the co-simulation: the input drives the FMUs, the output is compared.

Bench (thesis 5.2): ``Playback -> ClampedArm -> StrainSensor -> Readout``;
rotor (thesis 5.3): ``PlaybackCommand -> Rotors`` (baseline, Eq. 3.26) or
``PropellerRotors`` (the measured curve, Eq. 5.7 form).

:func:`write_bench_system` / :func:`write_rotor_system` write a system file
(``orchestration/README.md`` format) and the input CSV it plays, so the
baseline and the extended model of a diagnosis are ordinary system files a
user can run again on the project master (``flexfmu.cosim.master.simulate(flexfmu.cosim.loader.load(
"DIR/extended.toml"))``) or edit.

Grids
-----
Bench: the master's step is the record's median sample interval divided
into steps of at most 1 ms (the rig's 21.3 Hz mode needs it), on ``t0 + k h``
(the master's own formula). Playback plays the measured force (the input
CSV is the record's own time and force columns) by linear interpolation, or
holds it if the input is piecewise constant (a stair: a jump then happens
at the sample that first shows it, :func:`piecewise_constant`); the
vectorised chain uses the same :func:`flexfmu.sensing.playback.play`. If the record
is uniform, every n-th grid point is a record time and the outputs are
taken there; otherwise they are interpolated linearly at the record's
times. Rotor: each row of a static thrust-stand record is a
steady operating point, so the replay plays row k at t = k s (step 1 s,
Rotors is algebraic) and maps the results back to the rows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexfmu.cosim import loader, master, system
from flexfmu.diagnosis.candidates import Config
from flexfmu.errors import FlexError
from flexfmu.flight import rotors
from flexfmu.sensing import beam
from flexfmu.sensing.measurement import Measurement
from flexfmu.sensing.playback import play

#: Readout settings of a replay: sample every step, no ADC, no noise (FMI has no None)
REPLAY_READOUT = {"sample_rate": 0.0, "adc_bits": 0.0, "noise_db": -400.0}


#: largest master step of a bench replay [s]: the rig's 21.3 Hz mode needs a fine step
H_MAX = 1e-3


@dataclass
class Grid:
    """The master's grid of a replay and how it maps to the record."""

    t: np.ndarray          # grid times [s]
    h: float               # step [s]
    on_record: bool        # True: every ``every``-th grid point is a record time (to 1e-6 h)
    record_t: np.ndarray   # the record's times [s]
    every: int = 1         # grid points per record interval
    hold: bool = False     # how the input is played between samples (Playback ``hold``)

    def to_record(self, values) -> np.ndarray:
        v = np.asarray(values, float)
        return v[::self.every] if self.on_record else np.interp(self.record_t, self.t, v)

    def from_record(self, values) -> np.ndarray:
        """A recorded signal on the grid, played as Playback plays it."""
        return play(self.t, self.record_t, np.asarray(values, float), hold=self.hold)

    def train_mask(self, split_t: float) -> np.ndarray:
        return self.t <= split_t


def piecewise_constant(u) -> bool:
    """True if the input holds still between occasional jumps (a stair): most samples repeat exactly."""
    u = np.asarray(u, float)
    if u.size < 3:
        return False
    du = np.abs(np.diff(u))
    return bool(np.mean(du <= 1e-12 * max(float(np.ptp(u)), 1e-300)) > 0.5)


def bench_grid(m: Measurement, h_max: float = H_MAX) -> Grid:
    """The replay grid: the record's interval divided so the step is at most ``h_max``.

    A piecewise-constant input (a stair) is held between samples (a jump
    happens at the sample that first shows it), any other input is
    interpolated linearly (a sampled continuous signal).
    """
    t = m.t
    h_rec = float(np.median(np.diff(t)))
    every = max(1, int(math.ceil(h_rec / h_max - 1e-9)))
    h = h_rec / every
    n = int(round((t[-1] - t[0]) / h))
    g = t[0] + np.arange(n + 1) * h
    sub = g[::every]
    on = sub.size == t.size and bool(np.all(np.abs(sub - t) <= 1e-6 * h))
    return Grid(g, h, on, t, every if on else 1, piecewise_constant(m.u))


def rotor_grid(m: Measurement) -> Grid:
    g = np.arange(m.t.size, dtype=float)
    return Grid(g, 1.0, True, m.t)


def _write_input(path: Path, t, name: str, values) -> None:
    data = np.column_stack([t, values])
    np.savetxt(path, data, delimiter=",", header=f"time,{name}", comments="", fmt="%.17g")


def sensor_parameters(design: beam.SensorDesign) -> dict:
    if design.kind != "hinge":
        raise FlexError(f"sensor {design.name!r} is a cantilever (design 1); the bench replay models the "
                        f"design-2 hinge sensor (Ls, Lc, b, d, e, E, GF)")
    return {k: getattr(design, k) for k in ("Ls", "Lc", "b", "d", "e", "E", "GF")}


def _write_system(path: Path, comments: list, grid: Grid, components: dict, connections: dict,
                  record: dict) -> Path:
    """Write a replay system file: ``components`` {instance: (fmu, parameters)}, ``connections``
    {input: output}, ``record`` {column: output} (``orchestration/README.md`` format)."""
    sysm = system.System(
        path=None,
        components={n: system.Component(n, fmu, dict(params)) for n, (fmu, params) in components.items()},
        connections=[(*k.split(".", 1), *v.split(".", 1)) for k, v in connections.items()],
        record={k: tuple(v.split(".", 1)) for k, v in record.items()},
        start=float(grid.t[0]), stop=float(grid.t[-1]), step=float(grid.h))
    notes = list(comments) + ["Generated by flexfmu diagnose; run it again with "
                              "flexfmu.simulate(flexfmu.load_system(THIS_FILE))"]
    return system.write(sysm, path, notes)


def write_bench_system(path: Path, m: Measurement, grid: Grid, cfg: Config, title: str,
                       input_csv: str = "input.csv") -> Path:
    """Write the bench replay system ``path`` (and its input CSV beside it)."""
    path = Path(path)
    _write_input(path.parent / input_csv, m.t, "force", m.u)
    play = {"file": input_csv, "column": "force", "time_column": "time", "hold": grid.hold}
    arm = {"lever": beam.lever_arm(m.design), **cfg.arm}
    sensor = {**sensor_parameters(m.design), **cfg.sensor}
    readout = {"excitation": m.excitation, "gain": m.gain, **m.readout, **REPLAY_READOUT, **cfg.readout}
    return _write_system(
        path, [title, f"Replay of {m.csv_path.name} (setup bench): Playback -> ClampedArm -> StrainSensor "
                      f"-> Readout."], grid,
        {"playback": ("Playback", play), "arm": ("ClampedArm", arm), "sensor": (cfg.sensor_fmu, sensor),
         "readout": ("Readout", readout)},
        {"arm.force": "playback.force", "sensor.beta": "arm.beta", "sensor.moment": "arm.moment",
         "readout.dr_top": "sensor.dr_top", "readout.dr_bottom": "sensor.dr_bottom"},
        {"force": "playback.force", "moment": "arm.moment", "strain": "sensor.strain",
         "voltage": "readout.v_out"})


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
    _write_input(path.parent / input_csv, grid.t, "u", rotors.speed_to_command(m.u))
    play = {"file": input_csv, "column": "u", "time_column": "time", "hold": True}
    return _write_system(
        path, [title, f"Replay of {m.csv_path.name} (setup rotor): PlaybackCommand -> {cfg.fmu}; "
                      f"row k is played at t = k s."], grid,
        {"playback": ("PlaybackCommand", play), "rotors": (cfg.fmu, cfg.parameters or {})},
        {"rotors.u1": "playback.u1", "rotors.u2": "playback.u2"},
        {"u": "playback.u1", "thrust": "rotors.f1"})


def run(path: Path, grid: Grid, output: str, fmu_dir: Path | None = None) -> np.ndarray:
    """Run a replay system file on the fmpy master; the output on the record's times."""
    s = loader.load(path)
    r = master.simulate(s, fmu_dir=fmu_dir)
    v = np.asarray(r[output], float)
    if v.size != grid.t.size:
        raise FlexError(f"{path}: the replay returned {v.size} points, the grid has {grid.t.size}")
    return grid.to_record(v)
