"""The bench replay (thesis 5.2): ``Playback -> ClampedArm -> StrainSensor -> Readout``.

:func:`bench_grid` is the master's grid of a bench record (:mod:`flexfmu.diagnosis.replay`),
:func:`write_bench_system` the system file of a baseline or extended model.

Readout of a bench replay
-------------------------
The replay's Readout is the record's acquisition, not the Readout defaults
(the Keithley's +-0.1 V would clip a gain-50 oscilloscope record that peaks
near 0.5 V). :func:`bench_readout` takes each of ``adc_range``,
``adc_bits``, ``sample_rate``, ``noise_rms`` from the rig's ``[readout]``
where given and from the record otherwise, never narrower than the record
shows (a recorded sample lies inside its own ADC range):

* ``adc_range``: the rig's value, widened to the record's largest |voltage|
  if that exceeds it; absent: ``2**(bits-1)`` record steps if the rig gives
  the bits and the record shows its step, else ``RANGE_MARGIN`` x the largest
  |voltage|.
* ``adc_bits``: the rig's value; absent: the fewest bits whose step over
  the range is not coarser than the record's own quantisation step
  (:func:`record_step`), none if the record shows no step (or one finer
  than 32 bits resolve). The fit runs the chain without quantisation (it
  is not differentiable; its error counts as noise); the reported
  predictions and the FMU runs quantise.
* ``sample_rate``: the rig's value; absent: the record's own rate (median
  interval) on a uniform record, every grid point otherwise.
* ``noise_rms`` [V, recorded voltage]: the noise level of the selection
  (``diagnose``), at least the robust estimate from the residual; the
  replay itself adds no noise (it predicts the expected voltage).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexfmu.diagnosis.bench.candidates import Config
from flexfmu.diagnosis.replay import REPLAY_READOUT, Grid, piecewise_constant, write_input, write_system
from flexfmu.errors import FlexError
from flexfmu.fmu import codec
from flexfmu.sensing import beam, bridge
from flexfmu.sensing.measurement import Measurement

#: ADC range of a replay whose rig gives none, as a multiple of the record's largest |voltage|
RANGE_MARGIN = 1.25


@dataclass
class ReplayReadout:
    """The acquisition a bench replay uses (module docstring); ``source``: key -> "rig" | "record"."""

    acquisition: bridge.ReadoutParams  # adc_range, adc_bits, sample_rate of the replay (noise_db None)
    noise_rms: float | None          # [V] of the recorded voltage, from the rig; None: estimated
    record_max: float = 0.0          # largest |voltage| of the record [V]
    record_step: float | None = None  # the record's quantisation step [V] (None: none seen)
    source: dict | None = None

    #: the acquisition fields the replay takes from the one holder, ``bridge.ReadoutParams``
    FIELDS = ("adc_range", "adc_bits", "sample_rate")
    adc_range = property(lambda self: self.acquisition.adc_range)
    adc_bits = property(lambda self: self.acquisition.adc_bits)
    sample_rate = property(lambda self: self.acquisition.sample_rate)
    lsb = property(lambda self: self.acquisition.lsb)

    def chain_fields(self) -> dict:
        """Keyword arguments of :class:`flexfmu.diagnosis.bench.candidates.BenchChain`."""
        return {k: getattr(self.acquisition, k) for k in self.FIELDS}

    def fmu_parameters(self) -> dict:
        """Readout FMU parameters (0 = off for bits and rate; the replay adds no noise)."""
        return codec.encode(self.acquisition, self.FIELDS + ("noise_db",))

    def as_json(self) -> dict:
        return {**self.chain_fields(), "noise_rms": self.noise_rms, "lsb": self.lsb, "record_max_abs": self.record_max,
                "record_step": self.record_step, "source": dict(self.source or {})}


def record_step(y, tol: float = 0.02) -> float | None:
    """The quantisation step a recorded signal shows [same unit], or None if it shows none.

    The gaps between distinct values of a quantised record are whole
    multiples of its step: the step is estimated as the mean of the gaps
    within ``tol`` of the smallest one (which carries the CSV's text
    rounding), and accepted if 95 % of all gaps are within ``tol`` steps of
    a whole multiple of it. None for fewer than 3 distinct values.
    """
    v = np.unique(np.asarray(y, float))
    if v.size < 3:
        return None
    d = np.diff(v)
    q0 = float(d.min())
    if not q0 > 0:
        return None
    q = float(np.mean(d[d <= q0 * (1.0 + tol)]))
    k = d / q
    q = float(np.sum(d[k < 1000.5]) / np.sum(np.round(k[k < 1000.5])))     # refine on the small multiples
    k = d / q
    if np.mean(np.abs(k - np.round(k)) <= tol) < 0.95:
        return None
    return q


def bench_readout(m: Measurement, grid: "Grid | None" = None) -> ReplayReadout:
    """The replay's acquisition for the bench record ``m`` (module docstring)."""
    given = dict(m.acquisition)
    y_max = float(np.max(np.abs(m.y))) if m.y.size else 0.0
    step = record_step(m.y)
    src = {}
    bits = given.get("adc_bits")
    if "adc_range" in given:
        rng_ = max(float(given["adc_range"]), y_max)
        src["adc_range"] = "rig" if rng_ == float(given["adc_range"]) else "record (the rig's range is narrower)"
    elif bits is not None and step is not None and step * 2.0 ** (bits - 1) >= y_max:
        rng_, src["adc_range"] = step * 2.0 ** (bits - 1), "record (step x 2**(bits-1))"
    else:
        rng_, src["adc_range"] = RANGE_MARGIN * y_max if y_max > 0 else 0.1, "record (margin x max |voltage|)"
    if bits is not None:
        src["adc_bits"] = "rig"
        if step is not None and 2.0 * rng_ / 2.0 ** bits > step * (1 + 1e-6):
            # the rig's bits over a widened range would be coarser than the record: keep the record's step
            bits = min(32, int(math.ceil(math.log2(2.0 * rng_ / step) - 1e-9)))
            src["adc_bits"] = "record (the rig's bits are coarser than the record's step over the range)"
    elif step is not None and 2.0 * rng_ / step <= 2.0 ** 32:
        bits, src["adc_bits"] = max(1, int(math.ceil(math.log2(2.0 * rng_ / step) - 1e-9))), "record (its step)"
    else:
        bits, src["adc_bits"] = None, "record (no step seen: not quantised)"
    if "sample_rate" in given:
        rate, src["sample_rate"] = float(given["sample_rate"]), "rig"
    elif grid is None or grid.on_record:
        n = m.t.size - 1       # uniform: the mean interval (the span carries less text rounding)
        h_rec = float(m.t[-1] - m.t[0]) / n if grid is not None else float(np.median(np.diff(m.t)))
        rate, src["sample_rate"] = 1.0 / h_rec, "record (its interval)"
    else:
        rate, src["sample_rate"] = None, "record (non-uniform: every grid point)"
    noise = given.get("noise_rms")
    src["noise_rms"] = "rig (at least the estimate)" if noise is not None else "record (estimated)"
    acq = bridge.ReadoutParams(adc_range=float(rng_), adc_bits=bits, sample_rate=rate, noise_db=None)
    return ReplayReadout(acq, noise, y_max, step, src)


#: largest master step of a bench replay [s]: the rig's 21.3 Hz mode needs a fine step
H_MAX = 1e-3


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


def sensor_parameters(design: beam.SensorDesign) -> dict:
    if design.kind != "hinge":
        raise FlexError(f"sensor {design.name!r} is a cantilever (design 1); the bench replay models the "
                        f"design-2 hinge sensor (Ls, Lc, b, d, e, E, GF)")
    return {k: getattr(design, k) for k in ("Ls", "Lc", "b", "d", "e", "E", "GF")}


def write_bench_system(path: Path, m: Measurement, grid: Grid, cfg: Config, title: str,
                       input_csv: str = "input.csv", readout: ReplayReadout | None = None) -> Path:
    """Write the bench replay system ``path`` (and its input CSV beside it).

    ``readout``: the replay's acquisition (default :func:`bench_readout` of ``m``).
    """
    path = Path(path)
    readout_ = readout or bench_readout(m, grid)
    write_input(path.parent / input_csv, m.t, "force", m.u)
    play = {"file": input_csv, "column": "force", "time_column": "time", "hold": grid.hold}
    arm = {"lever": beam.lever_arm(m.design), **cfg.arm}
    sensor = {**sensor_parameters(m.design), **cfg.sensor}
    readout = {"excitation": m.excitation, "gain": m.gain, **m.readout, **REPLAY_READOUT,
               **readout_.fmu_parameters(), **cfg.readout}
    return write_system(
        path, [title, f"Replay of {m.csv_path.name} (setup bench): Playback -> ClampedArm -> StrainSensor "
                      f"-> Readout."], grid,
        {"playback": ("Playback", play), "arm": ("ClampedArm", arm), "sensor": (cfg.sensor_fmu, sensor),
         "readout": ("Readout", readout)},
        {"arm.force": "playback.force", "sensor.beta": "arm.beta", "sensor.moment": "arm.moment",
         "readout.dr_top": "sensor.dr_top", "readout.dr_bottom": "sensor.dr_bottom"},
        {"force": "playback.force", "moment": "arm.moment", "strain": "sensor.strain",
         "voltage": "readout.v_out"})


