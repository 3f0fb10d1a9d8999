"""The committed numeric EOM is what the sympy derivation produces.

The derivation (``flexfmu.flight.derive.generate``: about 32 CPU s, nearly all in
``sympy.simplify``) runs only when ``ci/generated_stamps.json`` does not cover the files as they
are (``ci/generated_stamps.py``): a stamp says that a regeneration produced exactly this
generated module from exactly this derivation source with this sympy version. A changed
derivation, a changed generated module or another sympy version is not covered, so it is
regenerated and compared, and a stale module fails as before."""
import importlib.util
import json
from pathlib import Path

import pytest

from flexfmu.flight import derive

_spec = importlib.util.spec_from_file_location(
    "generated_stamps", Path(__file__).resolve().parents[1] / "ci" / "generated_stamps.py")
stamps = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(stamps)


def check_up_to_date(name, module, tmp_path):
    if stamps.covered(name):
        return "covered by its stamp"
    fresh = module.generate(tmp_path / "eom.py")
    assert fresh == module.GENERATED.read_text(), f"run: python -m {module.__name__}"
    return "regenerated"


@pytest.mark.slow
def test_generated_code_up_to_date(tmp_path):
    print(check_up_to_date("flexible", derive, tmp_path))


def test_a_stamp_covers_only_the_files_it_was_made_of(tmp_path, monkeypatch):
    """The stamp check fails on a changed generated module, a changed derivation source and
    another sympy version (so those are regenerated), and holds on the fingerprint itself."""
    f = tmp_path / "stamps.json"
    f.write_text(json.dumps({"flexible": stamps.fingerprint("flexible")}))
    assert stamps.covered("flexible", f)
    for key in ("derivation_sha256", "generated_sha256", "sympy"):
        changed = stamps.fingerprint("flexible") | {key: "something else"}
        f.write_text(json.dumps({"flexible": changed}))
        assert not stamps.covered("flexible", f), key
    gen = tmp_path / "_flexible_eom.py"                          # a hand edit of the generated file
    gen.write_text(derive.GENERATED.read_text() + "\n# edited\n")
    f.write_text(json.dumps({"flexible": stamps.fingerprint("flexible")}))
    monkeypatch.setattr(derive, "GENERATED", gen)
    assert not stamps.covered("flexible", f)
    f.write_text("not json")
    assert not stamps.covered("flexible", f)


def test_fewer_operations_is_exact_and_drops_the_minus_signs():
    """The rewrites of the stage closures' expressions (derive._FewerOperations) give the same
    floats to the bit on random arguments of mixed signs and scales, with fewer unary minus
    operations; x**2 becomes x*x (derive._Squares: round-off only, checked to 1 ulp)."""
    import ast
    import math
    import random

    cases = ["-a*b + c", "-a*b - c*d + e", "a*(-b + c)", "-(-a)*b", "-a*b*c - d*e + f*g",
             "a - -b", "-a - b*c", "e*(-a*c + b*d) + -c*-d", "-_c1*f2 + _c3*f1 + _k1*(-_c10*_c5 + _c6*_c9)"]
    rng = random.Random(4)
    names = ["a", "b", "c", "d", "e", "f", "g", "f1", "f2", "_c1", "_c3", "_k1", "_c10", "_c5", "_c6", "_c9"]

    def minus(src):
        return sum(isinstance(n, ast.UnaryOp) and isinstance(n.op, ast.USub)
                   for n in ast.walk(ast.parse(src, mode="eval")))
    dropped = 0
    for src in cases:
        new = derive._fewer_operations(src)
        assert minus(new) <= minus(src), (src, new)
        dropped += minus(src) - minus(new)
        f_new, f_src = (eval(f"lambda {', '.join(names)}: {e}") for e in (new, src))
        for _ in range(2000):
            env = [rng.choice([-1, 1]) * rng.random() * 10 ** rng.randint(-8, 8) for n in names]
            assert f_new(*env) == f_src(*env), (src, new, env)
    assert dropped >= 10
    assert derive._fewer_operations("W1**2 + s01**2") == "W1 * W1 + s01 * s01"
    for _ in range(2000):
        x = rng.uniform(-10, 10)
        assert abs(x * x - x ** 2) <= math.ulp(x ** 2)
    src = derive.GENERATED.read_text()
    closures = src[src.index("def stage_functions"):src.index("def energy")]
    body = closures[closures.index("    def accelerations("):]
    assert "**" not in body and "(-" not in body and "* -" not in body and "+ -" not in body
