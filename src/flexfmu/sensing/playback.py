"""Playback of a recorded CSV column on a time grid (the ``Playback`` bench rig, thesis 5.2).

A recording is one column of a plain CSV file: one header row, comma
separated, one row per sample; a UTF-8 byte-order mark may start the file,
and empty cells or trailing commas in columns that are not used are
ignored (shared/spec/measured-data.md). :func:`read_column` reads the time
column and one value column and checks them; :func:`play` evaluates the
recording at any times:

* ``hold=False``: linear interpolation between the two rows around t;
* ``hold=True``: zero-order hold, the value of the last row with
  time <= t (a row whose time equals t to within 1e-12 relative counts as
  reached, so a grid point computed as t + h is not one row late);
* outside the recorded span the first / last value is held.

The thesis drove its bench from recorded or generated profiles (Sec. 5.2.2:
the linear actuator; Sec. 5.3: the motor speed that gives a 0-11 N thrust
sine through Eq. 5.7); this module plays such a profile back into a
co-simulation. Errors are one line naming the file, the row (file line
number, the header is line 1) and the column.
"""
from __future__ import annotations

import bisect
import csv
import hashlib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexfmu import _checks
from flexfmu.errors import FlexError

#: a row counts as reached at t if its time <= t * (1 + HOLD_RTOL) (hold=True)
HOLD_RTOL = 1e-12


@dataclass(frozen=True)
class Recording:
    """One checked column of a CSV: strictly increasing ``time`` [s] and ``values``."""

    path: str
    column: str
    time: np.ndarray
    values: np.ndarray

    def play(self, t, hold: bool = False, scale: float = 1.0):
        """``scale`` times the recording at ``t`` (see :func:`play`)."""
        return scale * play(t, self.time, self.values, hold)


#: parsed CSV tables kept by content (:func:`_table`): the last few files read
_TABLES: dict = {}
_TABLES_KEPT = 4


def _table(p: Path) -> tuple[list[str], list, dict]:
    """(header, data rows, converted columns) of the CSV ``p``, parsed once per content: the
    rows of a file whose bytes were parsed before are that parse's (a replay's airframe reads six
    columns of its restart file, the two command playbacks one file), and so are the columns
    converted from them (:func:`_fast_column`). Keyed by the file's bytes (BLAKE2b), so an
    edited file is parsed again whatever its time stamps say."""
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise FlexError(f"{p}: cannot be read ({exc.strerror})") from None
    key = hashlib.blake2b(data, digest_size=20).digest()
    got = _TABLES.get(key)
    if got is not None:
        return got
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FlexError(f"{p}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    rows = list(csv.reader(io.StringIO(text, newline="")))     # as open(newline="") reads it
    if not rows:
        raise FlexError(f"{p}: empty file, expected a header row")
    got = ([h.strip() for h in rows[0]], rows[1:], {})
    if len(_TABLES) >= _TABLES_KEPT:
        _TABLES.pop(next(iter(_TABLES)))
    _TABLES[key] = got
    return got


def _fast_column(rows: list, j: int, done: dict):
    """Column ``j`` of the non-blank rows parsed at once (Python's ``float``, as
    :func:`flexfmu._checks.parse_number` parses a cell), or None if a cell is empty, not a
    number or not finite, or a row is short (then the row-by-row reader names the row); kept in
    ``done``."""
    if j not in done:
        if "body" not in done:
            done["body"] = [r for r in rows if any(c.strip() for c in r)]
        try:
            v = np.array([float(r[j]) for r in done["body"]], dtype=float)
        except (ValueError, IndexError):
            v = None
        done[j] = v if v is not None and v.size and np.all(np.isfinite(v)) else None
    return done[j]


def read_column(path, column: str = "force", time_column: str = "time") -> Recording:
    """Read ``time_column`` and ``column`` of the CSV ``path`` (checked, see module docstring).

    Raises :class:`FlexError` for a missing file, a missing column, an empty,
    non-numeric or non-finite cell in either column, fewer than one data row,
    or a time that does not increase. A file is parsed once per content (:func:`_table`); the
    columns are converted at once, and row by row only to name a bad cell.
    """
    p = Path(path)
    if not str(path):
        raise FlexError("playback: no file given")
    if not p.is_file():
        raise FlexError(f"{p}: playback file does not exist")
    header, rows, done = _table(p)
    idx = {}
    for role, name in (("time column", time_column), ("column", column)):
        if name not in header:
            have = ", ".join(h for h in header if h) or "none"
            raise FlexError(f"{p}: no {role} {name!r} in the header (have {have})")
        idx[name] = header.index(name)
    it, iv = idx[time_column], idx[column]
    ft, fv = _fast_column(rows, it, done), _fast_column(rows, iv, done)
    if ft is not None and fv is not None and not np.any(np.diff(ft) <= 0):
        return Recording(str(p), column, ft.copy(), fv.copy())
    t, v = [], []
    for line, row in enumerate(rows, start=2):
        if not any(c.strip() for c in row):
            continue                    # a blank line (e.g. at the end of the file)
        cells = [row[i] if i < len(row) else "" for i in (it, iv)]
        t.append(_checks.parse_number(cells[0], f"{p} row {line}: column {time_column!r}"))
        v.append(_checks.parse_number(cells[1], f"{p} row {line}: column {column!r}"))
        if len(t) > 1 and not t[-1] > t[-2]:
            raise FlexError(f"{p} row {line}: column {time_column!r} = {t[-1]:g} does not "
                            f"increase (previous row {t[-2]:g})")
    if not t:
        raise FlexError(f"{p}: no data rows after the header")
    return Recording(str(p), column, np.array(t), np.array(v))


def play(t, time, values, hold: bool = False):
    """Recorded ``values`` at the times ``t`` (vectorised; scalar in, array of shape () out).

    ``time`` strictly increasing [s]. Linear interpolation, or with ``hold``
    the value of the last row with time <= t; the first / last value
    outside the recorded span.
    """
    t = _checks.array("t", t)
    time = _checks.array("time", time, ndim1=True)
    values = _checks.array("values", values, ndim1=True)
    _checks.same_length(time, values=values)
    if time.size > 1 and np.any(np.diff(time) <= 0):
        i = int(np.flatnonzero(np.diff(time) <= 0)[0])
        raise FlexError(f"time must increase, does not after index {i}")
    return _play(t, time, values, hold)


def _play(t, time: np.ndarray, values: np.ndarray, hold: bool):
    """:func:`play` on arrays already checked (the FMU's per-step call)."""
    if not hold:
        return np.interp(t, time, values)
    reach = t + HOLD_RTOL * np.maximum(np.abs(t), 1.0)
    k = np.searchsorted(time, reach, side="right") - 1
    return values[np.clip(k, 0, values.size - 1)]


@dataclass(frozen=True)
class PlaybackParams:
    """The parameters of a played-back recording (the Playback and PlaybackCommand FMUs, thesis 5.2):
    which file and columns, the scale and the interpolation (module docstring)."""

    file: str = _checks.param("", "1", "CSV file (header row, comma separated); relative paths: to the "
                              "host's working directory, or in a system file to that file; empty = outputs 0")
    column: str = _checks.param("force", "1", "CSV column to play")
    time_column: str = _checks.param("time", "1", "CSV column holding the time [s], strictly increasing")
    scale: float = _checks.param(1.0, "1", "factor applied to the played value")
    hold: bool = _checks.param(False, "1", "true: zero-order hold (last row with time <= t); false: linear "
                               "interpolation. Outside the recording the first/last value is held")

    def player(self) -> "Player":
        """The stepper of these parameters."""
        return Player(self.file, self.column, self.time_column, self.scale, self.hold)


class Player:
    """A recording as a stepper for the FMU wrappers: ``player(t) -> scale * value``.

    ``path`` empty means no recording: the output is 0 (so an FMU with its
    default parameters still initialises, as FMI hosts expect). A call works on Python floats
    (:func:`_play_float`, the same value as :func:`play`, bit for bit).
    """

    def __init__(self, path: str, column: str = "force", time_column: str = "time",
                 scale: float = 1.0, hold: bool = False):
        self.scale = _checks.scalar("scale", scale)
        self.hold = bool(hold)
        self.recording = read_column(path, column, time_column) if path else None
        r = self.recording
        self._time = r.time.tolist() if r is not None else []
        self._values = r.values.tolist() if r is not None else []

    def reset(self) -> None:
        pass

    def __call__(self, t: float) -> float:
        if self.recording is None:
            return 0.0
        return float(self.scale * _play_float(float(t), self._time, self._values, self.hold))


def _play_float(t: float, time: list, values: list, hold: bool) -> float:
    """:func:`_play` at one time on Python floats (``time``, ``values``: lists of floats), bit
    for bit: the hold rule's bisection on the same doubles, and numpy's ``interp`` formula,
    ``slope * (t - t_j) + v_j`` with ``slope = (v_j+1 - v_j) / (t_j+1 - t_j)``, a sample's own
    value where t is a sample time, the end values outside the span."""
    n = len(time)
    if hold:
        k = bisect.bisect_right(time, t + HOLD_RTOL * max(abs(t), 1.0)) - 1
        return values[min(max(k, 0), n - 1)]
    if not t >= time[0]:                        # below the span (or NaN: numpy gives NaN too)
        return values[0] if t < time[0] else math.nan
    if t >= time[-1]:
        return values[-1]
    j = bisect.bisect_right(time, t) - 1         # time[j] <= t < time[j + 1]
    if time[j] == t:
        return values[j]
    slope = (values[j + 1] - values[j]) / (time[j + 1] - time[j])
    out = slope * (t - time[j]) + values[j]
    if math.isnan(out):                          # numpy's second try (an infinite slope)
        out = slope * (t - time[j + 1]) + values[j + 1]
        if math.isnan(out) and values[j] == values[j + 1]:
            out = values[j]
    return out
