"""Small argument checks shared by the sensor-chain modules.

Every check raises :class:`flexfmu.errors.FlexError` with a one-line message
that names the parameter and says what is wrong, so no NaN or nonsense value
travels silently through the physics.
"""
from __future__ import annotations

import math

import numpy as np

from flexfmu.errors import FlexError


def scalar(name: str, value, *, positive: bool = False, nonneg: bool = False,
           lo: float | None = None, hi: float | None = None, nonzero: bool = False) -> float:
    """Return ``value`` as a float after checking it is finite and in range."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FlexError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise FlexError(f"{name} must be finite, got {v}")
    if positive and v <= 0:
        raise FlexError(f"{name} must be > 0, got {v:g}")
    if nonneg and v < 0:
        raise FlexError(f"{name} must be >= 0, got {v:g}")
    if nonzero and v == 0:
        raise FlexError(f"{name} must be non-zero")
    if lo is not None and v < lo:
        raise FlexError(f"{name} must be >= {lo:g}, got {v:g}")
    if hi is not None and v > hi:
        raise FlexError(f"{name} must be <= {hi:g}, got {v:g}")
    return v


def parse_number(text: str, where: str, *, shown: str | None = None, empty: str | None = None) -> float:
    """A finite float from text (a CSV cell, a command-line value, an XML attribute), or a
    one-line error: the one "text -> finite number" of the project.

    ``where`` names the value; ``shown`` is how the value appears in the error (default
    ``where = 'text'``) and ``empty`` the error for an empty text (default ``where is empty``).
    """
    s = text.strip()
    if not s:
        raise FlexError(empty or f"{where} is empty")
    label = shown or f"{where} = {s!r}"
    try:
        v = float(s)
    except ValueError:
        raise FlexError(f"{label} is not a number") from None
    if not math.isfinite(v):
        raise FlexError(f"{label} is not finite")
    return v


def array(name: str, value, *, ndim1: bool = False, nonneg: bool = False) -> np.ndarray:
    """Return ``value`` as a float array after checking it holds no NaN/inf."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise FlexError(f"{name} must be numeric") from None
    if ndim1:
        if a.ndim != 1:
            raise FlexError(f"{name} must be a 1-D array, got shape {a.shape}")
        if a.size == 0:
            raise FlexError(f"{name} must not be empty")
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a.ravel()))[0])
        raise FlexError(f"{name} holds a non-finite value at index {bad}")
    if nonneg and np.any(a < 0):
        raise FlexError(f"{name} must be >= 0 everywhere")
    return a


def time_grid(name: str, t) -> np.ndarray:
    """A 1-D, finite, non-decreasing time array [s]."""
    a = array(name, t, ndim1=True)
    if a.size > 1 and np.any(np.diff(a) < 0):
        i = int(np.flatnonzero(np.diff(a) < 0)[0])
        raise FlexError(f"{name} must be non-decreasing, decreases after index {i}")
    return a


def same_length(t: np.ndarray, **arrays: np.ndarray) -> None:
    for k, v in arrays.items():
        if v.shape != t.shape:
            raise FlexError(f"{k} has shape {v.shape}, time has {t.shape}")


def option(*, positive: bool = False, nonneg: bool = False, nonzero: bool = False,
           lo: float | None = None, hi: float | None = None, integer: bool = False):
    """An argparse ``type=`` for a numeric command-line option, range-checked at parsing: every
    command's numbers go through it, so ``--sample-rate -50`` is refused before anything runs
    with one line (``flexfmu bench: error: argument --sample-rate: must be > 0, got -50``)."""
    import argparse

    def convert(text: str):
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not a {'whole number' if integer else 'number'}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
        if positive and v <= 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        if nonneg and v < 0:
            raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
        if nonzero and v == 0:
            raise argparse.ArgumentTypeError("must be non-zero")
        if lo is not None and v < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo:g}, got {text}")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi:g}, got {text}")
        return v

    convert.__name__ = "whole number" if integer else "number"
    return convert


def param(default=None, unit: str = "1", doc: str = "", *, factory=None, positive: bool = False,
          nonneg: bool = False, lo: float | None = None, hi: float | None = None,
          integer: bool = False, none: float | None = None, none_below: float | None = None,
          off=None, choices: tuple | None = None, as_text: bool = False):
    """A parameter's one home: a dataclass field with its unit, description and range.

    ``unit`` is an FMI unit name (``flexfmu.fmu.base.UNITS``), ``doc`` the description the
    FMU port, the system-file check and the docs show. The range (``positive``, ``nonneg``,
    ``lo``, ``hi``, as for :func:`scalar`; ``integer``: a whole number) is what
    :func:`check_params` enforces and the docs print. A field whose Python value ``off``
    (default ``None``) means "none" declares its FMI stand-in: ``none`` is the value written
    for it, and a port value ``<= none`` (or ``< none_below`` if given) reads back as ``off``.
    A text field with ``choices`` is the index of its value in them over FMI, or with
    ``as_text`` its text, a String port (:mod:`flexfmu.fmu.codec` encodes and decodes)."""
    import dataclasses

    md = {"unit": unit, "doc": doc, "positive": positive, "nonneg": nonneg, "lo": lo, "hi": hi,
          "integer": integer, "none": none, "none_below": none_below, "off": off, "choices": choices,
          "as_text": as_text}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=md)
    return dataclasses.field(default=default, metadata=md)


def check_params(obj, names=None) -> None:
    """Check the numeric ``param`` fields of the dataclass ``obj`` (``names``: default all)
    against the range on each field; a one-line error names the first one out of range.
    Values meaning "none" (the field's ``off``), and fields holding a bool, a text or a tuple
    by default, are not checked here."""
    plan = _PLANS.get(type(obj))
    if plan is None:
        plan = _PLANS[type(obj)] = _plan(type(obj))
    for name, off, integer, positive, nonneg, lo, hi in plan:
        if names is not None and name not in names:
            continue
        v = getattr(obj, name)
        if v is off:
            continue
        if integer:
            try:
                ok = int(v) == v and (lo is None or v >= lo) and (hi is None or v <= hi)
            except (TypeError, ValueError, OverflowError):
                ok = False
            if not ok:
                kind = ("a non-negative integer" if lo == 0 and hi is None else
                        f"an integer in {lo:g}..{hi:g}" if lo is not None and hi is not None else
                        "an integer")
                raise FlexError(f"{name} must be {kind}, got {v}")
            continue
        try:
            x = float(v)
            ok = (math.isfinite(x) and (not positive or x > 0) and (not nonneg or x >= 0)
                  and (lo is None or x >= lo) and (hi is None or x <= hi))
        except (TypeError, ValueError):
            ok = False
        if not ok:                          # scalar() words the error
            scalar(name, v, positive=positive, nonneg=nonneg, lo=lo, hi=hi)


def _plan(cls) -> tuple:
    """The checked fields of a dataclass and their ranges (once per class; see check_params)."""
    import dataclasses

    out = []
    for f in dataclasses.fields(cls):
        md = f.metadata
        default = f.default_factory() if f.default is dataclasses.MISSING else f.default
        if "unit" not in md or md["choices"] is not None or isinstance(default, (bool, str, tuple)):
            continue
        out.append((f.name, md["off"], md["integer"], md["positive"], md["nonneg"], md["lo"], md["hi"]))
    return tuple(out)


#: dataclass -> its checked fields (see check_params)
_PLANS: dict = {}


def describe_range(md) -> str:
    """The range of a ``param`` field's metadata in words ('> 0', '0 .. 1', 'integer >= 0'; '' if none)."""
    lo, hi = md.get("lo"), md.get("hi")
    if md.get("positive"):
        lo_s = "> 0"
    elif md.get("nonneg") or lo == 0:
        lo_s = ">= 0"
    elif lo is not None:
        lo_s = f">= {lo:g}"
    else:
        lo_s = ""
    text = (f"{lo_s.split()[-1]} .. {hi:g}" if lo_s.startswith(">=") and hi is not None else
            lo_s if hi is None else f"<= {hi:g}" if not lo_s else f"{lo_s}, <= {hi:g}")
    return f"integer {text}".strip() if md.get("integer") else text
