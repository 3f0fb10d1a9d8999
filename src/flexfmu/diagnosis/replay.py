"""Replay a measurement through the co-simulation: the input drives the FMUs, the output is compared.

The record kinds write their replay systems here (bench: :mod:`flexfmu.diagnosis.bench.replay`,
``Playback -> ClampedArm -> StrainSensor -> Readout``, thesis 5.2; rotor:
:mod:`flexfmu.diagnosis.rotor.replay`, ``PlaybackCommand -> Rotors`` or ``PropellerRotors``,
thesis 5.3) as ordinary system files (``orchestration/README.md`` format) with the input CSV
they play, so the baseline and the extended model of a diagnosis are files a user can run
again on the project master (``flexfmu.cosim.master.simulate(flexfmu.cosim.loader.load(
"DIR/extended.toml"))``) or edit. This module holds what they share: the :class:`Grid`
that maps the master's steps to the record, :func:`write_input`, :func:`write_commands` (the
one command timing of the flight and rotor replays), :func:`write_system` and :func:`run`.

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

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexfmu.cosim import builders, loader, master, system
from flexfmu.errors import FlexError
from flexfmu.fmu import codec
from flexfmu.sensing import bridge
from flexfmu.sensing.playback import play

#: Readout FMU settings of a replay (bench or flight): sample every step, no ADC, no noise, as
#: the codec encodes "none" for FMI (which has no None)
REPLAY_READOUT = codec.encode(bridge.ReadoutParams(sample_rate=None, adc_bits=None, noise_db=None),
                              ("sample_rate", "adc_bits", "noise_db"))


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


def write_input(path: Path, t, name: str, values) -> None:
    data = np.column_stack([t, values])
    np.savetxt(path, data, delimiter=",", header=f"time,{name}", comments="", fmt="%.17g")


def write_commands(path: Path, t, columns: dict, h: float, integrated: bool) -> None:
    """Write the command CSV a replay's ``PlaybackCommand`` plays (``hold``): the one timing of
    the flight and rotor replays, both on the Gauss-Seidel master.

    The record holds each command from its sample to the next. On Gauss-Seidel the playback
    steps first, so its consumer's input over [t, t + h] is the playback's output after its
    step, the row at t + h. With ``integrated`` (a component with state steps over the interval
    with the command: a motor lag, an airframe behind algebraic rotors) the rows are written one
    step late, at t + h, so the step [t_i, t_i + h] sees the command recorded at t_i (what the
    Jacobi master would pass, and what the vectorised models and the co-simulation that made a
    flight record do). Without it the rows keep their times: an algebraic consumer (Rotors) gives
    the output of t + h from the command of t + h. ``columns``: name -> values on ``t``."""
    times = np.asarray(t, float) + (h if integrated else 0.0)
    np.savetxt(path, np.column_stack([times, *columns.values()]), delimiter=",",
               header=",".join(("time", *columns)), comments="", fmt="%.17g")


def write_system(path: Path, comments: list, grid: Grid, components: dict, connections: dict,
                  record: dict, algorithm: str = "gauss-seidel") -> Path:
    """Write a replay system file: ``components`` {instance: (fmu, parameters)}, ``connections``
    {input: output}, ``record`` {column: output}, the master's ``algorithm``
    (``orchestration/README.md`` format)."""
    sysm = builders.from_parts(components, connections, record, grid.t[0], grid.t[-1], grid.h)
    sysm.algorithm = algorithm
    notes = list(comments) + ["Generated by flexfmu diagnose; run it again with "
                              "flexfmu.simulate(flexfmu.load_system(THIS_FILE))"]
    return system.write(sysm, path, notes)


def run(path: Path, grid: Grid, output: str, fmu_dir: Path | None = None, progress=None) -> np.ndarray:
    """Run a replay system file on the fmpy master; the output on the record's times.
    ``progress(fraction)`` is called now and then if given."""
    s = loader.load(path)
    r = master.simulate(s, fmu_dir=fmu_dir, progress=progress)
    v = np.asarray(r[output], float)
    if v.size != grid.t.size:
        raise FlexError(f"{path}: the replay returned {v.size} points, the grid has {grid.t.size}")
    return grid.to_record(v)
