"""Sweep axes: ``INSTANCE.PARAMETER=SPEC`` parsed, checked against the system's
FMUs, and their Cartesian grid (the last axis varies fastest).

* ``START:STOP:N`` or ``START:STOP:N:lin`` -- N values evenly spaced from START to STOP;
* ``START:STOP:N:log``                    -- N values evenly spaced in log10 (START, STOP > 0);
* ``V1,V2,V3``                            -- an explicit list (one value is a list of one).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product
from pathlib import Path

import numpy as np

from flexfmu import _checks
from flexfmu.errors import FlexError

AXIS_HELP = ("INSTANCE.PARAMETER=START:STOP:N[:lin|log] or INSTANCE.PARAMETER=V1,V2,...")


@dataclass
class Axis:
    """One swept parameter: ``instance.name`` over ``values``."""

    instance: str
    name: str
    values: list
    log: bool = False
    spec: str = ""

    @property
    def key(self) -> str:
        return f"{self.instance}.{self.name}"


def parse_axis(text: str) -> Axis:
    """Parse ``INSTANCE.PARAMETER=SPEC`` (module docstring); errors are one-line FlexErrors."""

    where = f"--param {text}"
    key, eq, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not eq or not spec:
        raise FlexError(f"{where}: give {AXIS_HELP}")
    inst, dot, name = key.partition(".")
    if not dot or not inst or not name or "." in name:
        raise FlexError(f"{where}: {key!r} is not INSTANCE.PARAMETER (e.g. airframe.K)")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) not in (3, 4):
            raise FlexError(f"{where}: a range is START:STOP:N[:lin|log], got {spec!r}")
        start, stop = _checks.parse_number(parts[0], where), _checks.parse_number(parts[1], where)
        try:
            n = int(parts[2])
        except ValueError:
            raise FlexError(f"{where}: N = {parts[2]!r} is not a whole number") from None
        scale = parts[3].strip().lower() if len(parts) == 4 else "lin"
        if scale not in ("lin", "log"):
            raise FlexError(f"{where}: scale {parts[3]!r}: use lin or log")
        if n < 1:
            raise FlexError(f"{where}: N = {n} must be at least 1")
        if n > 1 and start == stop:
            raise FlexError(f"{where}: START = STOP = {start:g} with N = {n}")
        if scale == "log":
            if start <= 0 or stop <= 0:
                raise FlexError(f"{where}: a log range needs START and STOP > 0")
            vals = np.logspace(math.log10(start), math.log10(stop), n)
            vals[0], vals[-1] = start, stop          # exact end points
        else:
            vals = np.linspace(start, stop, n)
        values = [float(v) for v in vals]
        log = scale == "log"
    else:
        values = [_checks.parse_number(v.strip(), where) for v in spec.split(",") if v.strip()]
        if not values:
            raise FlexError(f"{where}: empty list")
        log = False
    if len(set(values)) != len(values):
        raise FlexError(f"{where}: repeated values")
    return Axis(inst, name, values, log, spec)


def check_axes(s, axes: list[Axis], fmu_dir: Path | None = None) -> dict:
    """Check every axis names a Real (or Integer) parameter of a component of
    ``s``; returns ``instance -> resolved FMU path`` (FMUs built on demand)."""
    from fmpy import read_model_description

    from flexfmu.fmu.build import fmu_path

    if not axes:
        raise FlexError("give at least one --param " + AXIS_HELP)
    seen = set()
    for a in axes:
        if a.key in seen:
            raise FlexError(f"--param {a.key}: given twice")
        seen.add(a.key)
        if a.instance not in s.components:
            raise FlexError(f"--param {a.key}: {s.label} has no component {a.instance!r} "
                            f"(have {', '.join(s.components)})")
    paths, mds = {}, {}
    for inst, comp in s.components.items():
        p = fmu_path(comp.fmu, fmu_dir, s.base).resolve()
        paths[inst] = p
        if p not in mds:
            mds[p] = {v.name: v for v in read_model_description(str(p), validate=False).modelVariables}
    for a in axes:
        p = paths[a.instance]
        v = mds[p].get(a.name)
        if v is None:
            params = sorted(n for n, x in mds[p].items() if x.causality == "parameter")
            raise FlexError(f"--param {a.key}: {p.name} has no variable {a.name!r} "
                            f"(parameters: {', '.join(params)})")
        if v.causality not in ("parameter", "input"):
            art = "an" if v.causality[0] in "aeiou" else "a"
            raise FlexError(f"--param {a.key}: {a.name!r} is {art} {v.causality}, not a parameter")
        if v.type not in ("Real", "Integer"):
            raise FlexError(f"--param {a.key}: {a.name!r} is a {v.type}; only numbers are swept")
    return paths


def grid(axes: list[Axis]) -> list[tuple]:
    """Every point of the sweep: a tuple of values, one per axis, last axis fastest."""
    return list(product(*(a.values for a in axes)))


def value_key(v: float) -> str:
    """A point value as text, exactly (``repr`` of the float): the key of a point in the files."""
    return repr(float(v))
