"""The committed numeric EOM of the flexible 3D multirotor is what the sympy derivation
produces (generate() also checks the compact per-arm form against the Lagrangian's)."""
import pytest
from test_derive import check_up_to_date

from flexfmu.flight import derive3d


@pytest.mark.slow
def test_generated_code_up_to_date(tmp_path):
    """Regenerated and compared unless ci/generated_stamps.json covers the files as they are
    (tests/test_derive.py's docstring; the compact form's check is the test below)."""
    print(check_up_to_date("flexible3d", derive3d, tmp_path))


def test_compact_form_is_the_lagrangians_and_a_wrong_one_is_caught(monkeypatch):
    assert derive3d.check_compact(n=3) < 1e-13
    real = derive3d.compact_arm

    def wrong():                       # drop the Coriolis term of the motor: must be caught
        d = real()
        d["h"][0] += d["A"][0, 0] * 0.01
        return d

    monkeypatch.setattr(derive3d, "compact_arm", wrong)
    with pytest.raises(AssertionError, match="differ from the Lagrangian"):
        derive3d.check_compact(n=2)
