"""The committed numeric EOM is what the sympy derivation produces."""
import pytest

from flexfmu.flight import derive


@pytest.mark.slow
def test_generated_code_up_to_date(tmp_path):
    fresh = derive.generate(tmp_path / "eom.py")
    assert fresh == derive.GENERATED.read_text(), "run: python -m flexfmu.flight.derive"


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
