import json

import pytest

from flexfmu.cli import main


def test_design_json(capsys):
    assert main(["design", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stiffness"] == pytest.approx(288.48, abs=0.5)
    assert out["hinge_location"] == pytest.approx(9.31e-3, abs=1e-5)
    assert out["sensitivity"] == pytest.approx(2.104e-3, rel=0.005)


def test_design_excitation_and_override(capsys):
    assert main(["design", "--json", "--excitation", "2", "--b", "0.026"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stiffness"] == pytest.approx(2 * 288.48, rel=2e-3)  # K ~ b
    assert out["parameters"]["b"] == 0.026
    assert main(["design", "--json", "--excitation", "2"]) == 0
    assert json.loads(capsys.readouterr().out)["sensitivity"] == pytest.approx(2.104e-3 * 2 / 5, rel=0.005)


def test_design_table_and_presets(capsys):
    for name in ("design1-tall", "design1-square", "design1-tall-mini", "design1-square-mini", "design2"):
        assert main(["design", "--sensor", name]) == 0
    text = capsys.readouterr().out
    assert "rotational stiffness" in text and "288.48" in text


def test_design_bad_value(capsys):
    assert main(["design", "--E", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "E must be > 0" in err
