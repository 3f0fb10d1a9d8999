"""What docs/chapter6.md says about soft hinges is what the code does, and a flight
that does not converge says why on stderr."""
from __future__ import annotations

import json

import pytest

from flexfmu.cli import main
from flexfmu.errors import FlexError
from flexfmu.flight.flexible import hover_equilibrium
from flexfmu.flight.params import FlexibleParams


def test_static_hover_limit_is_the_readme_number():
    f, b = hover_equilibrium(FlexibleParams(K=0.5))
    assert 2 * f == pytest.approx(4.874, abs=1e-3) and b == pytest.approx(0.387, abs=1e-3)
    hover_equilibrium(FlexibleParams(K=0.432))
    with pytest.raises(FlexError, match="no static hover equilibrium"):
        hover_equilibrium(FlexibleParams(K=0.431))


def test_soft_hinge_flight_says_why_it_did_not_converge(tmp_path, capsys, fmu_dir):
    out = tmp_path / "out"
    assert main(["run", "traj1", "--K", "0.5", "--no-reference", "--no-plots", "--no-sensors",
                 "--out", str(out)]) == 0
    cap = capsys.readouterr()
    summ = json.loads((out / "summary.json").read_text())
    assert summ["converged"] is False
    note = [ln for ln in cap.err.splitlines() if ln.startswith("flexfmu: note:")]
    assert len(note) == 1
    for needle in ("steady offset", "static hover needs f1 + f2 = 4.874 N", "arms at 0.387 rad",
                   "without integral action", "commands 4.513 N"):
        assert needle in note[0], note[0]
    assert "static hover needs" in summ["not_converged_reason"]
