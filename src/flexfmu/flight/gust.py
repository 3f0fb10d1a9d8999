"""Gusts: an external disturbance on the airframe, played back into its ``fx_ext``, ``fz_ext``,
``m_ext`` inputs (:class:`flexfmu.flight.airframe.Airframe`).

A discrete gust is the "1-cosine" shape of the airworthiness codes (e.g. EASA CS-25.341):
a quantity rising from 0 to its peak and back over ``duration``,

    d(t) = peak (1 - cos(2 pi (t - t0) / duration)) / 2     for t0 <= t <= t0 + duration,

0 otherwise. Here it is applied directly as a force on the body centre (world axes) and a
pitching moment, the load a gust puts on a small craft (for a 5 m/s gust on a 0.03 m2 frame,
0.5 rho C_d A v^2 is about 0.45 N). :func:`write_profile` writes the CSV that a ``Playback``
FMU per channel plays into the airframe (``orchestration/systems/hover_gust.toml``).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

CHANNELS = ("fx", "fz", "m")          # [N], [N], [N m]


@dataclass(frozen=True)
class Gust:
    """One discrete 1-cosine gust."""

    t0: float = 1.0            # start [s]
    duration: float = 0.2      # rise and fall [s]
    fx: float = 0.0            # peak force, world x [N]
    fz: float = 0.0            # peak force, world z [N]
    m: float = 0.0             # peak pitching moment [N m]


def one_minus_cosine(t, t0: float, duration: float, peak: float):
    """The 1-cosine shape (module docstring) on the times ``t`` [s]."""
    t = np.asarray(t, dtype=float)
    s = (t - t0) / duration
    return np.where((s >= 0) & (s <= 1), 0.5 * peak * (1.0 - np.cos(2 * np.pi * s)), 0.0)


def profile(t, gusts) -> dict:
    """Channel -> disturbance on ``t`` for a sequence of :class:`Gust` (they add)."""
    out = {c: np.zeros(np.shape(t)) for c in CHANNELS}
    for g in gusts:
        for c in CHANNELS:
            out[c] = out[c] + one_minus_cosine(t, g.t0, g.duration, getattr(g, c))
    return out


def write_profile(path, gusts, stop: float, step: float = 1e-3) -> Path:
    """Write ``path`` (columns time, fx, fz, m): every ``step`` over each gust, and the zero
    rows at 0 and ``stop`` [s] between which a linearly interpolating Playback plays 0."""
    spans = [np.arange(g.t0 - step, g.t0 + g.duration + 1.5 * step, step) for g in gusts]
    t = np.unique(np.round(np.concatenate([[0.0, stop], *spans]), 12))
    t = t[(t >= 0) & (t <= stop)]
    d = profile(t, gusts)
    path = Path(path)
    np.savetxt(path, np.column_stack([t] + [d[c] for c in CHANNELS]), delimiter=",",
               header="time," + ",".join(CHANNELS), comments="", fmt="%.9g")
    return path


#: the gusts of ``orchestration/systems/hover_gust.toml``: one early in the flight (the fit
#: part of a diagnosis), one late (the held-out part)
HOVER_GUSTS = (Gust(t0=1.5, duration=0.15, fx=0.4, fz=-0.3, m=0.03),
               Gust(t0=4.8, duration=0.15, fx=-0.3, fz=0.3, m=-0.03))
