"""FMU builds: one per code version in the content-hash cache, copies into an explicit folder."""
from __future__ import annotations

from flexfmu import resources
from flexfmu.fmu.build import build_one, default_out


def test_cache_is_keyed_by_the_code_hash():
    p = build_one("Rotors")
    assert p.parent == default_out() == resources.cache_root() / "fmus" / resources.code_hash()
    assert len(resources.code_hash()) == 16


def test_copy_into_a_folder_is_made_once_and_remade_when_it_differs(tmp_path):
    a = build_one("Rotors", tmp_path)
    assert a.read_bytes() == build_one("Rotors").read_bytes()
    ino = a.stat().st_ino
    assert build_one("Rotors", tmp_path).stat().st_ino == ino        # up to date: not copied again
    a.write_bytes(b"broken")                                          # a damaged copy
    b = build_one("Rotors", tmp_path)
    assert b.read_bytes() == build_one("Rotors").read_bytes()
    assert not list(tmp_path.glob(".*.part"))


def test_fmi3_builds_are_cached_apart_by_fmi_version(tmp_path):
    """FMI 3 twins live in the same code-hash folder's ``fmi3/``; ``--fmi 3 --out DIR`` copies them."""
    from fmpy import read_model_description

    from flexfmu.cli import main

    p3 = build_one("Rotors", fmi=3)
    assert p3.parent == default_out(3) == default_out() / "fmi3"
    assert read_model_description(str(p3)).fmiVersion == "3.0"
    assert read_model_description(str(build_one("Rotors"))).fmiVersion == "2.0"
    stamp = p3.stat().st_mtime_ns
    assert build_one("Rotors", fmi=3).stat().st_mtime_ns == stamp      # built once per code version
    assert main(["build", "--fmi", "3", "--only", "Rotors", "ClampedArm", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == ["ClampedArm.fmu", "Rotors.fmu"]
    assert (tmp_path / "Rotors.fmu").read_bytes() == p3.read_bytes()


def test_unknown_fmi_version_is_a_one_line_error():
    import pytest

    from flexfmu.errors import FlexError
    from flexfmu.fmu.build import build_all

    with pytest.raises(FlexError, match=r"--fmi 4: unknown FMI version; known: 2, 3"):
        build_all(fmi=4)


def test_every_wrapper_is_uniformly_thin():
    """Each ``fmus/`` wrapper imports its slave from the FMU layer and declares one class whose
    body only names things (description, variant, effects): no ports, no methods, no physics."""
    import ast

    from flexfmu.fmu.build import MODELS

    for script in sorted(resources.wrappers_dir().glob("*.py")):
        if script.name == "__init__.py":
            continue
        tree = ast.parse(script.read_text())
        imports = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
        classes = [n for n in tree.body if isinstance(n, ast.ClassDef)]
        assert len(classes) == 1 and len(tree.body) - len(imports) - len(classes) <= 1, script.name
        assert all(isinstance(n, ast.ImportFrom) and n.module.startswith("flexfmu.") for n in imports)
        body = [n for n in classes[0].body if not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant))]
        assert all(isinstance(n, ast.Assign) for n in body), f"{script.name}: {[type(n).__name__ for n in body]}"
        assert script.name in MODELS.values()
