"""The tests' one check that a built FMU is valid and documents its ports (imported by the
FMU test files, as ``closed_forms`` is)."""
from __future__ import annotations

from pathlib import Path

from fmpy import read_model_description
from fmpy.validation import validate_fmu


def assert_valid_with_units(path: Path, declared_type_for_unit: bool = False):
    """``path`` passes ``fmpy.validation.validate_fmu``, every variable has a description and
    every Real a unit (``declared_type_for_unit``: or a declared type standing in for it).
    Returns the model description."""
    assert validate_fmu(str(path)) == [], path.name
    md = read_model_description(str(path))
    for v in md.modelVariables:
        assert v.description, f"{path.name}: {v.name} has no description"
        if v.type == "Real":
            ok = v.unit is not None or (declared_type_for_unit and v.declaredType is not None)
            assert ok, f"{path.name}: {v.name} has no unit"
    return md
