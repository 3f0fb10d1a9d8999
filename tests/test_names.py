"""Names: every FMU is called the same in its wrapper class, its build (modelName and
modelIdentifier), the build table and the system files; one meaning per module name."""
from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

import pytest
from fmpy import read_model_description

from flexfmu.fmu.build import MODELS

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "flexfmu"


def _wrapper_class(script: str) -> str:
    tree = ast.parse((ROOT / "fmus" / script).read_text())
    classes = [n.name for n in tree.body if isinstance(n, ast.ClassDef)]
    assert len(classes) == 1, f"fmus/{script} defines {classes}: one FMU class per wrapper"
    return classes[0]


@pytest.mark.parametrize("name", sorted(MODELS))
def test_wrapper_class_is_the_model_name(name):
    assert _wrapper_class(MODELS[name]) == name


def test_every_wrapper_is_built():
    scripts = {p.name for p in (ROOT / "fmus").glob("*.py") if p.name != "__init__.py"}
    assert scripts == set(MODELS.values())


def test_built_fmus_carry_their_name(fmu_dir):
    wrong = {}
    for name in sorted(MODELS):
        md = read_model_description(str(fmu_dir / f"{name}.fmu"), validate=False)
        got = (md.modelName, md.coSimulation.modelIdentifier)
        if got != (name, name):
            wrong[name] = got
    assert not wrong, f"FMU file name -> (modelName, modelIdentifier) differ: {wrong}"


def _system_fmus():
    for p in sorted((ROOT / "orchestration" / "systems").glob("*.toml")):
        text = p.read_text()
        for inst, comp in tomllib.loads(text).get("components", {}).items():
            yield p.name, inst, comp["fmu"]
        for alt in re.findall(r'#\s*SWAP:\s*"([^"]+)"', text):     # the swap a comment offers
            yield p.name, "SWAP", alt


def test_system_files_name_built_models():
    seen = list(_system_fmus())
    assert len(seen) > 30                                # every shipped system was read
    unknown = [(f, i, m) for f, i, m in seen if not m.endswith(".fmu") and m not in MODELS]
    assert not unknown, f"system files name FMUs that are not built: {unknown}"


def test_one_meaning_per_module_name():
    """A module name is used by one module only. ``commands/`` is exempt: each of its modules
    is named after the ``flexfmu`` subcommand it implements, on purpose; so are the role modules
    of the diagnosis' record kinds (below)."""
    allowed = {
        # the diagnosis' record kinds (bench/, flights/, rotor/) each have a module per role, named
        # after the role: the same meaning (that kind's selection rule, that kind's replay) each time
        "rule": {"flexfmu.diagnosis.bench.rule", "flexfmu.diagnosis.flights.rule"},
        "replay": {"flexfmu.diagnosis.replay", "flexfmu.diagnosis.bench.replay",
                   "flexfmu.diagnosis.flights.replay", "flexfmu.diagnosis.rotor.replay"},
    }
    by_name: dict[str, set[str]] = {}
    for p in SRC.rglob("*.py"):
        if p.parent.name == "commands":
            continue
        if p.name == "__init__.py":
            rel = p.parent.relative_to(SRC.parent)
            stem = p.parent.name
        else:
            rel = p.relative_to(SRC.parent).with_suffix("")
            stem = p.stem
        by_name.setdefault(stem, set()).add(".".join(rel.parts))
    clashes = {k: v for k, v in by_name.items() if len(v) > 1 and v != allowed.get(k)}
    assert not clashes, f"one module name, several meanings: {clashes}"
