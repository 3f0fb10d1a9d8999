"""Stamps of the generated equations of motion: which (derivation source, generated module,
sympy version) triples were checked by regenerating the module and comparing it byte for byte.

The sympy derivations (``flexfmu.flight.derive``: 32 CPU s, ``flexfmu.flight.derive3d``: 10)
are most of their tests' cost, spent on ``sympy.simplify``. ``tests/test_derive.py`` and
``tests/test_flexible3d_derive.py`` regenerate only when the stamp does not cover the files as
they are: a changed derivation, a changed (or hand-edited) generated module or another sympy
version is not covered, so it is regenerated and compared, and a stale module still fails.
``ci/generated_stamps.json`` holds the stamps; after a change to a derivation (and
``python -m flexfmu.flight.derive`` or ``derive3d``):

    python ci/generated_stamps.py          # regenerate, compare, write the stamps (exit 1 if stale)
    python ci/generated_stamps.py --check  # only say whether the stamps cover the files
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STAMPS = ROOT / "ci" / "generated_stamps.json"
#: stamp name -> the derivation module (in flexfmu.flight) whose ``generate`` writes ``GENERATED``
MODULES = {"flexible": "derive", "flexible3d": "derive3d"}


def _sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _module(name: str):
    import importlib
    return importlib.import_module(f"flexfmu.flight.{MODULES[name]}")


def fingerprint(name: str) -> dict:
    """What the generated module of ``name`` is a function of, and the module itself: the
    derivation's source, the generated file's bytes (both as sha256) and sympy's version."""
    import sympy
    mod = _module(name)
    return {"derivation_sha256": _sha(mod.__file__), "generated_sha256": _sha(mod.GENERATED),
            "sympy": sympy.__version__}


def covered(name: str, stamps_file: Path = STAMPS) -> bool:
    """True when a regeneration checked exactly these files with this sympy version."""
    try:
        stamps = json.loads(Path(stamps_file).read_text())
    except (OSError, ValueError):
        return False
    return stamps.get(name) == fingerprint(name)


def regenerate_matches(name: str) -> bool:
    """Regenerate ``name`` into a temporary file and compare it with the committed module."""
    mod = _module(name)
    with tempfile.TemporaryDirectory() as d:
        fresh = mod.generate(Path(d) / "eom.py")
    return fresh == Path(mod.GENERATED).read_text()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only report whether the stamps cover the files")
    a = ap.parse_args(argv)
    if a.check:
        bad = [n for n in MODULES if not covered(n)]
        for n in MODULES:
            print(f"{n}: {'covered' if n not in bad else 'not covered (its test regenerates)'}")
        return 1 if bad else 0
    try:
        stamps = json.loads(STAMPS.read_text())
    except (OSError, ValueError):
        stamps = {}
    for n in MODULES:
        if not regenerate_matches(n):
            print(f"generated_stamps: {_module(n).GENERATED.name} is stale: run python -m "
                  f"flexfmu.flight.{MODULES[n]}, then this again", file=sys.stderr)
            return 1
        stamps[n] = fingerprint(n)
        print(f"{n}: regenerated, equal, stamped")
    STAMPS.write_text(json.dumps(stamps, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
