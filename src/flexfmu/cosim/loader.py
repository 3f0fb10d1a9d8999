"""Load a system from any of its forms: a shipped scenario name, a TOML system
file (:mod:`flexfmu.cosim.system`) or an SSP archive (:mod:`flexfmu.cosim.ssp`).

The one entry point that knows both formats, so the two format modules do not
import each other.
"""
from __future__ import annotations

from pathlib import Path

from flexfmu.cosim import ssp, system
from flexfmu.cosim.system import System


def load(ref: str | Path | System) -> System:
    """A :class:`System` from ``ref`` (a copy if ``ref`` already is one)."""
    if isinstance(ref, System):
        return ref.copy()
    if Path(ref).suffix in (".ssp", ".ssd"):
        return ssp.load_ssp(ref)
    return system.load_toml(ref)
