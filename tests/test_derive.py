"""The committed numeric EOM is what the sympy derivation produces."""
import pytest

from flexfmu.flight import derive


@pytest.mark.slow
def test_generated_code_up_to_date(tmp_path):
    fresh = derive.generate(tmp_path / "eom.py")
    assert fresh == derive.GENERATED.read_text(), "run: python -m flexfmu.flight.derive"
