"""TOML text for the files the project writes (system files, rig files).

``tomllib`` reads TOML; the standard library has no writer, and the project
writes only flat values and inline tables, so this is the one writer of them.
"""
from __future__ import annotations

import json


def toml_value(v) -> str:
    """A value as TOML text: booleans, strings, integers, floats (repr, so exact)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, int):
        return repr(v)
    return repr(float(v))


def inline_table(d: dict) -> str:
    """``{ a = 1.0, b = "x" }``."""
    return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in d.items()) + " }"
