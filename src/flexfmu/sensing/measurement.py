"""Reader of measured data (``shared/spec/measured-data.md``): ``NAME.csv`` + ``NAME.toml``.

A measurement is two files side by side. The CSV has one header row and one
row per sample; a UTF-8 byte-order mark, empty cells and trailing commas
occur (the thrust-stand files have all three). The TOML names the setup, the
columns that hold each signal, the sensor geometry and the readout:

* ``setup = "bench"``: the clamped arm pushed at the motor position (thesis
  5.2). Signals ``time`` [s], ``force`` [N] (input), ``voltage`` [V] (output).
* ``setup = "rotor"``: a static thrust stand (thesis 5.3, Eq. 5.7). Signals
  ``time`` [s], ``speed`` (input) and ``thrust`` (output); a ``[units]``
  table gives their units: speed ``rpm``, ``hz`` (revolutions per second) or
  ``rad/s``; thrust ``N`` or ``gf`` (gram-force, 9.80665e-3 N). The reader
  converts to rad/s and N. Optional ``[columns]`` ``command`` (the ESC
  signal), ``voltage`` and ``current`` name auxiliary signals a thrust stand
  records; they are read as given (no unit conversion) into
  ``Measurement.aux`` for the data-quality checks
  (:mod:`flexfmu.diagnosis.rotor.quality`).

Every problem is a :class:`flexfmu.errors.FlexError` with one line that names
the file, the column or row (1-based data row, the header is row 0 of the
file) and what is wrong: missing file or column, empty cell or NaN in a used
column, non-numeric text, non-increasing time, unknown setup, unit or
sensor preset, a rig field out of range.
"""
from __future__ import annotations

import csv
import io
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexfmu._checks import parse_number
from flexfmu._toml import toml_value
from flexfmu.errors import FlexError
from flexfmu.sensing import beam

SETUPS = ("bench", "rotor")
#: signals per setup: (input, output)
SIGNALS = {"bench": ("force", "voltage"), "rotor": ("speed", "thrust")}
#: optional auxiliary signals of a rotor record (read as recorded, for the data-quality checks)
ROTOR_AUX = ("command", "voltage", "current")
#: unit -> factor to SI (rad/s for speeds, N for forces)
SPEED_UNITS = {"rpm": 2.0 * math.pi / 60.0, "hz": 2.0 * math.pi, "rad/s": 1.0}
FORCE_UNITS = {"n": 1.0, "gf": 9.80665e-3, "kgf": 9.80665}
_SENSOR_FIELDS = ("Ls", "Lc", "b", "d", "e", "E", "GF")
#: optional [readout] fields of a bench rig: the gauges' base resistances and the potentiometer [ohm]
READOUT_EXTRA = ("r_top", "r_bottom", "r_pot")
#: optional [readout] keys of the acquisition (spec): ADC range +- [V] at the ADC input, ADC bits,
#: sample rate [Hz], noise rms [V] of the recorded voltage. Absent keys are taken from the record
#: (:func:`flexfmu.diagnosis.bench.replay.bench_readout`), never narrower than what the record shows.
ACQUISITION = ("adc_range", "adc_bits", "sample_rate", "noise_rms")


@dataclass
class Measurement:
    """A measurement in SI units: ``t`` [s], ``u`` the input, ``y`` the output."""

    name: str
    setup: str                      # bench | rotor
    csv_path: Path
    rig_path: Path
    t: np.ndarray                   # [s], strictly increasing
    u: np.ndarray                   # bench: force [N]; rotor: speed [rad/s]
    y: np.ndarray                   # bench: voltage [V]; rotor: thrust [N]
    design: beam.SensorDesign | None = None   # bench: the sensor geometry
    excitation: float = 5.0         # bench: bridge excitation [V]
    gain: float = 1.0               # bench: amplifier gain [-]
    readout: dict = field(default_factory=dict)  # bench: optional bridge fields (r_top, r_bottom, r_pot [ohm])
    acquisition: dict = field(default_factory=dict)  # bench: the [readout] ACQUISITION keys the rig gives
    sensitivity_tolerance: float | None = None    # [-] [readout] sensitivity_tolerance: how far the calibrated
    #                                               sensitivity may be off (None: the diagnosis' default)
    units: dict = field(default_factory=dict)  # rotor: the units as read (speed, thrust)
    rig: dict = field(default_factory=dict)    # the TOML as read
    aux: dict = field(default_factory=dict)    # rotor: ROTOR_AUX signals the rig names, as recorded
    aux_columns: dict = field(default_factory=dict)  # rotor: their CSV column names
    columns: dict = field(default_factory=dict)  # signal (time, input, output) -> CSV header name

    @property
    def input_name(self) -> str:
        return SIGNALS[self.setup][0]

    @property
    def output_name(self) -> str:
        return SIGNALS[self.setup][1]

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


def read_rig_toml(path: Path) -> dict:
    if not path.is_file():
        raise FlexError(f"{path}: rig file not found (give --rig or put NAME.toml beside the CSV)")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except tomllib.TOMLDecodeError as exc:
        raise FlexError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise FlexError(f"{path}: not UTF-8 text") from None


class _Rows(Sequence):
    """The data rows of a CSV without quotes, kept as text: the numeric columns are parsed at once
    in C (``np.loadtxt``, every named column in one pass), so a 1.6 M-row record is read in
    seconds; the rows are split (csv rules, blank ones dropped) only if that parse fails, where
    :func:`column` then looks for the row to name."""

    def __init__(self, body: str, header: list[str]):
        self._body, self._header = body, header
        self._lines = None
        self._parsed = None                 # (column index -> array) once the fast parse ran

    @property
    def lines(self) -> list[str]:
        if self._lines is None:
            self._lines = [ln for ln in self._body.splitlines() if ln.replace(",", "").strip()]
        return self._lines

    def numeric(self, j: int) -> np.ndarray | None:
        """Column ``j`` parsed, or None (an empty, non-numeric or non-finite cell, a short row)."""
        if self._parsed is None:
            self._parsed = {}
            cols = tuple(i for i, h in enumerate(self._header) if h)
            try:
                a = np.loadtxt(io.StringIO(self._body), delimiter=",", usecols=cols, dtype=float,
                               comments=None, ndmin=2)
                self._parsed = {c: a[:, k] for k, c in enumerate(cols)}
            except (ValueError, IndexError):
                pass
        if j not in self._parsed:
            try:
                self._parsed[j] = np.loadtxt(io.StringIO(self._body), delimiter=",", usecols=(j,),
                                             dtype=float, comments=None, ndmin=1)
            except (ValueError, IndexError):
                self._parsed[j] = None
        out = self._parsed[j]
        return out if out is not None and out.shape == (len(self),) and np.all(np.isfinite(out)) else None

    def __len__(self) -> int:
        if self._lines is None:             # the parse counts the rows without splitting them
            if self._parsed is None:
                self.numeric(next((i for i, h in enumerate(self._header) if h), 0))
            for v in self._parsed.values():
                if v is not None:
                    return v.shape[0]
        return len(self.lines)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [next(csv.reader([ln])) for ln in self.lines[i]]
        return next(csv.reader([self.lines[i]]))

    def __iter__(self):
        return iter(csv.reader(self.lines))


def read_table(path: Path) -> tuple[list[str], Sequence]:
    """Header and rows of a CSV (BOM stripped, blank lines skipped, trailing commas kept as '').
    Without quotes in the file the rows are :class:`_Rows` (the same rows, parsed by column)."""
    path = Path(path)
    if not path.is_file():
        raise FlexError(f"{path}: file not found")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise FlexError(f"{path}: not UTF-8 text") from None
    if '"' not in text:                      # one line is one row: the header is the first non-blank
        pos = 0
        while pos < len(text):
            end = text.find("\n", pos)
            end = len(text) if end < 0 else end + 1
            line = text[pos:end].rstrip("\r\n")
            if "\r" in line:                # old Mac line ends: the csv module splits them
                break
            if line.replace(",", "").strip():
                header = [h.strip() for h in next(csv.reader([line]))]
                return header, _Rows(text[end:], header)
            pos = end
        else:
            raise FlexError(f"{path}: empty file (no header row)")
    rows = [r for r in csv.reader(io.StringIO(text))]
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise FlexError(f"{path}: empty file (no header row)")
    header = [h.strip() for h in rows[0]]
    return header, rows[1:]


def _fast_column(rows, j: int) -> np.ndarray | None:
    """Column ``j`` of every row parsed at once, or None if a cell is empty, not a number or not
    finite, or a row is too short (then the row-by-row reader says which and why)."""
    if isinstance(rows, _Rows):
        return rows.numeric(j)
    try:
        out = np.array([r[j] if j < len(r) else "" for r in rows], dtype=float)
    except ValueError:
        return None
    return out if np.all(np.isfinite(out)) else None


def column(path: Path, header: list[str], rows, name: str, what: str) -> np.ndarray:
    """One numeric column by header name; errors name the file, column and row."""
    if name not in header:
        shown = ", ".join(repr(h) for h in header if h)
        raise FlexError(f"{path}: column {name!r} ({what}) not found; the header has {shown}")
    j = header.index(name)
    out = _fast_column(rows, j)          # fast path: numpy parses the whole column
    if out is not None:
        return out
    out = np.empty(len(rows))            # the slow path finds the row and says what is wrong
    for i, r in enumerate(rows):
        at, cell = f"{path}: row {i + 1}, column {name!r}", (r[j].strip() if j < len(r) else "")
        out[i] = parse_number(cell, at, shown=f"{at}: {cell!r}", empty=f"{at}: empty cell")
    return out


def _unit(rig_path: Path, units: dict, signal: str, table: dict, default: str) -> tuple[str, float]:
    u = units.get(signal, default)
    if not isinstance(u, str) or u.strip().lower() not in table:
        raise FlexError(f"{rig_path}: [units] {signal} = {u!r} is not a unit it can convert; "
                        f"use one of {', '.join(sorted(table))}")
    return u, table[u.strip().lower()]


def _number(rig_path: Path, where: str, value, positive: bool = False, nonzero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise FlexError(f"{rig_path}: {where} = {value!r} must be a finite number")
    if positive and value <= 0:
        raise FlexError(f"{rig_path}: {where} = {value!r} must be > 0")
    if nonzero and value == 0:
        raise FlexError(f"{rig_path}: {where} must be non-zero")
    return float(value)


def columns_table(rig_path: Path, rig: dict) -> dict:
    """The rig's ``[columns]`` table (signal -> CSV header), checked: a table of names."""
    cols = rig.get("columns", {})
    if not isinstance(cols, dict):
        raise FlexError(f"{rig_path}: [columns] must be a table")
    for k, v in cols.items():
        if not isinstance(v, str):
            raise FlexError(f"{rig_path}: [columns] {k} must be a column name (text), got {v!r}")
    return cols


def time_column(path: Path, header, rows, name: str) -> np.ndarray:
    """The time column [s], checked to increase strictly; the error names the row."""
    t = column(path, header, rows, name, "time [s]")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        raise FlexError(f"{path}: row {i + 2}, column {name!r}: time {t[i + 1]:g} s does not "
                        f"increase (previous row {t[i]:g} s)")
    return t


def read(csv_path, rig_path=None) -> Measurement:
    """Read a bench or rotor record ``csv_path`` with its rig file (default: the .toml beside
    it); :func:`flexfmu.sensing.records.read` reads every setup, flights included."""
    csv_path = Path(csv_path)
    rig_path = Path(rig_path) if rig_path is not None else csv_path.with_suffix(".toml")
    if not csv_path.is_file():
        raise FlexError(f"{csv_path}: file not found")
    rig = read_rig_toml(rig_path)
    setup = rig.get("setup")
    if setup == "flight":                 # a recorded flight: flexfmu.sensing.records.read
        raise FlexError(f"{rig_path}: setup = 'flight' is a flight record: read it with "
                        f"flexfmu.sensing.records.read (flexfmu.read_measurement)")
    if setup not in SETUPS:
        raise FlexError(f"{rig_path}: setup = {setup!r} unknown; use one of {', '.join(SETUPS + ('flight',))}")
    cols = columns_table(rig_path, rig)
    inp, out = SIGNALS[setup]
    names = {s: cols.get(s, s) for s in ("time", inp, out)}
    header, rows = read_table(csv_path)
    if len(rows) < 2:
        raise FlexError(f"{csv_path}: needs at least two data rows, has {len(rows)}")
    t = time_column(csv_path, header, rows, names["time"])
    u = column(csv_path, header, rows, names[inp], inp)
    y = column(csv_path, header, rows, names[out], out)
    m = Measurement(name=csv_path.stem, setup=setup, csv_path=csv_path, rig_path=rig_path, t=t, u=u, y=y,
                    rig=rig, columns=names)
    if setup == "rotor":
        units = rig.get("units", {})
        if not isinstance(units, dict):
            raise FlexError(f"{rig_path}: [units] must be a table")
        su, sf = _unit(rig_path, units, "speed", SPEED_UNITS, "rad/s")
        tu, tf = _unit(rig_path, units, "thrust", FORCE_UNITS, "N")
        m.u, m.y, m.units = u * sf, y * tf, {"speed": su, "thrust": tu}
        for s in ROTOR_AUX:
            if s in cols:
                if not isinstance(cols[s], str):
                    raise FlexError(f"{rig_path}: [columns] {s} must be a column name (text), got {cols[s]!r}")
                m.aux[s] = column(csv_path, header, rows, cols[s], s)
                m.aux_columns[s] = cols[s]
        return m
    # bench: the sensor geometry and the readout
    preset = rig.get("sensor", "design2")
    if isinstance(preset, dict):       # a [sensor] table alone: design 2 with overrides
        overrides, preset = preset, preset.get("preset", "design2")
    else:
        overrides = rig.get("sensor_overrides", {})
    if not isinstance(preset, str) or preset not in beam.PRESETS:
        raise FlexError(f"{rig_path}: sensor = {preset!r} unknown; use one of {', '.join(beam.PRESETS)}")
    kw = {}
    for k, v in overrides.items():
        if k == "preset":
            continue
        if k not in _SENSOR_FIELDS:
            raise FlexError(f"{rig_path}: [sensor] {k} is not a sensor field; use {', '.join(_SENSOR_FIELDS)}")
        kw[k] = _number(rig_path, f"[sensor] {k}", v, positive=k != "GF", nonzero=k == "GF")
    try:
        m.design = beam.design(preset, **kw)
    except FlexError as exc:
        raise FlexError(f"{rig_path}: [sensor] {exc}") from None
    ro = rig.get("readout", {})
    if not isinstance(ro, dict):
        raise FlexError(f"{rig_path}: [readout] must be a table")
    m.excitation = _number(rig_path, "[readout] excitation", ro.get("excitation", 5.0), positive=True)
    m.gain = _number(rig_path, "[readout] gain", ro.get("gain", 1.0), positive=True)
    for k in READOUT_EXTRA:
        if k in ro:
            m.readout[k] = _number(rig_path, f"[readout] {k}", ro[k], positive=True)
    for k in ACQUISITION:
        if k not in ro:
            continue
        v = _number(rig_path, f"[readout] {k}", ro[k], positive=k != "noise_rms")
        if k == "noise_rms" and v < 0:
            raise FlexError(f"{rig_path}: [readout] noise_rms = {v!r} must be >= 0")
        if k == "adc_bits" and (v != int(v) or not 1 <= v <= 32):
            raise FlexError(f"{rig_path}: [readout] adc_bits = {ro[k]!r} must be a whole number in 1..32")
        m.acquisition[k] = int(v) if k == "adc_bits" else v
    if "sensitivity_tolerance" in ro:
        v = _number(rig_path, "[readout] sensitivity_tolerance", ro["sensitivity_tolerance"], positive=False)
        if not 0.0 <= v < 1.0:
            raise FlexError(f"{rig_path}: [readout] sensitivity_tolerance = {ro['sensitivity_tolerance']!r} "
                            f"must be a fraction in [0, 1) (0.02 = 2 %)")
        m.sensitivity_tolerance = v
    return m


#: sampling rates [Hz] a rig can have: the bench's readout (Keithley 50 Hz, 1 kHz impulses) and a
#: thrust stand's steady points (seconds apart); far outside means a unit mistake in the time column
RATE_RANGE = {"bench": (5.0, 1e6), "rotor": (1e-3, 1e6)}
#: magnitudes no record of these rigs can hold (SI, after unit conversion): beyond any motor,
#: sensor or readout by orders of magnitude
LIMITS = {"force": (1e4, "N"), "voltage": (1e3, "V"), "speed": (1e5, "rad/s"), "thrust": (1e4, "N"),
          "time": (1e8, "s")}


def check_signals(m: Measurement, excitation: bool = True) -> None:
    """A record the computations can use: physically possible magnitudes, a sampling rate the
    rig can have (saying the likely unit mistake), an output that varies (not a dead sensor)
    and (``excitation``) an input that excites the sensor. One FlexError line naming the file and column."""
    col = {"time": m.columns.get("time", "time"), "u": m.columns.get(m.input_name, m.input_name),
           "y": m.columns.get(m.output_name, m.output_name)}
    for key, sig, a in (("time", "time", m.t), ("u", m.input_name, m.u), ("y", m.output_name, m.y)):
        lim, unit = LIMITS[sig]
        bad = np.flatnonzero(~(np.abs(a) <= lim))
        if bad.size:
            i = int(bad[0])
            raise FlexError(f"{m.csv_path}: row {i + 1}, column {col[key]!r}: {sig} {a[i]:.4g} {unit} "
                            f"is not physically possible for this rig (|{sig}| <= {lim:g} {unit}); "
                            f"check the column and its unit")
    dt = float(np.median(np.diff(m.t)))
    rate, (lo, hi) = 1.0 / dt, RATE_RANGE[m.setup]
    if not lo <= rate <= hi:
        if lo <= rate * 1e3 <= hi:
            hint = "time looks like milliseconds: give it in seconds"
        elif lo <= rate * 1e6 <= hi:
            hint = "time looks like microseconds: give it in seconds"
        elif lo <= rate / 1e3 <= hi:
            hint = "time looks like kiloseconds: give it in seconds"
        else:
            hint = "check the time column and its unit (seconds)"
        raise FlexError(f"{m.csv_path}: column {col['time']!r}: the sampling rate {rate:.4g} Hz "
                        f"(median step {dt:.4g}) is outside what a {m.setup} rig can have "
                        f"({lo:g} Hz to {hi:g} Hz); {hint}")
    units = {s: LIMITS[s][1] for s in LIMITS}
    if np.ptp(m.y) <= 1e-12 * max(float(np.max(np.abs(m.y))), 1e-300):
        raise FlexError(f"{m.csv_path}: column {col['y']!r}: the {m.output_name} is "
                        f"{m.y[0]:.6g} {units[m.output_name]} in every row: no variation in the "
                        f"signal (a dead sensor or a disconnected channel); nothing to compare with")
    if excitation and np.ptp(m.u) <= 1e-12 * max(float(np.max(np.abs(m.u))), 1e-300):
        raise FlexError(f"{m.csv_path}: column {col['u']!r}: the {m.input_name} is "
                        f"{m.u[0]:.6g} {units[m.input_name]} in every row: the input never excites "
                        f"the sensor, so there is nothing to diagnose")


def write_bench(out_dir, name: str, t, force, voltage, excitation: float = 5.0, gain: float = 1.0,
                sensor: str = "design2", simulation: dict | None = None, readout: dict | None = None) -> Path:
    """Write a bench measurement ``out_dir/name.csv`` + ``.toml`` (the format :func:`read` reads).

    ``simulation``: an optional ``[simulation]`` table saying how the record
    was made; ``readout``: more ``[readout]`` fields (e.g. the gauges' base
    resistances ``r_top``, ``r_bottom`` [ohm]). Returns the CSV path.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = out_dir / f"{name}.csv"
    data = np.column_stack([np.asarray(t, float), np.asarray(force, float), np.asarray(voltage, float)])
    np.savetxt(csv_path, data, delimiter=",", header="time,force,voltage", comments="", fmt="%.10g")
    lines = ['setup = "bench"', f'sensor = "{sensor}"', "",
             "[columns]", 'time = "time"', 'force = "force"', 'voltage = "voltage"', "",
             "[readout]", f"excitation = {float(excitation)!r}", f"gain = {float(gain)!r}"]
    lines += [f"{k} = {float(v)!r}" for k, v in (readout or {}).items()]
    if simulation:
        lines += ["", "[simulation]                # how this measurement was made"]
        lines += [f"{k} = {toml_value(v)}" for k, v in simulation.items()]
    (out_dir / f"{name}.toml").write_text("\n".join(lines) + "\n")
    return csv_path
