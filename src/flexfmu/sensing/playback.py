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

import csv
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


def read_column(path, column: str = "force", time_column: str = "time") -> Recording:
    """Read ``time_column`` and ``column`` of the CSV ``path`` (checked, see module docstring).

    Raises :class:`FlexError` for a missing file, a missing column, an empty,
    non-numeric or non-finite cell in either column, fewer than one data row,
    or a time that does not increase.
    """
    p = Path(path)
    if not str(path):
        raise FlexError("playback: no file given")
    if not p.is_file():
        raise FlexError(f"{p}: playback file does not exist")
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError as exc:
        raise FlexError(f"{p}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    if not rows:
        raise FlexError(f"{p}: empty file, expected a header row")
    header = [h.strip() for h in rows[0]]
    idx = {}
    for role, name in (("time column", time_column), ("column", column)):
        if name not in header:
            have = ", ".join(h for h in header if h) or "none"
            raise FlexError(f"{p}: no {role} {name!r} in the header (have {have})")
        idx[name] = header.index(name)
    it, iv = idx[time_column], idx[column]
    t, v = [], []
    for line, row in enumerate(rows[1:], start=2):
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
    default parameters still initialises, as FMI hosts expect).
    """

    def __init__(self, path: str, column: str = "force", time_column: str = "time",
                 scale: float = 1.0, hold: bool = False):
        self.scale = _checks.scalar("scale", scale)
        self.hold = bool(hold)
        self.recording = read_column(path, column, time_column) if path else None

    def reset(self) -> None:
        pass

    def __call__(self, t: float) -> float:
        r = self.recording
        if r is None:
            return 0.0
        return float(self.scale * _play(t, r.time, r.values, self.hold))
