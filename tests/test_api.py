"""The public API (``import flexfmu``) and the README's master script, run as written."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexfmu

ROOT = Path(__file__).resolve().parents[1]


def _readme_script() -> str:
    text = (ROOT / "README.md").read_text()
    sec = text[text.index("## A master script in Python"):]
    return re.search(r"```python\n(.*?)```", sec, re.S).group(1)


def test_readme_script_is_the_shipped_one_and_ten_lines():
    code = _readme_script()
    assert code == (ROOT / "orchestration" / "swap_sensor.py").read_text()
    assert len([ln for ln in code.splitlines() if ln.strip()]) <= 10


def test_readme_script_runs_and_swaps_the_sensor(tmp_path, fmu_dir, monkeypatch):
    p = subprocess.run([sys.executable, "-c", _readme_script()], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300,
                       env={**__import__("os").environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 0, p.stderr[-2000:]
    png = tmp_path / "beta1.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    m = re.search(r"max beta1 ([-\d.e]+) rad, v1 peak ([-\d.e]+) mV", p.stdout)
    beta_max, v1 = float(m.group(1)), float(m.group(2))
    # the same flight with the linear sensor: same airframe, a different arm-1 reading
    lin = flexfmu.simulate(flexfmu.load_system("traj3"))
    assert beta_max == pytest.approx(lin["beta1"].max(), abs=1e-6)     # the flight is unchanged
    # hysteresis reads the peak otherwise: 2.1166 mV against the linear sensor's 2.1245 mV
    assert abs(v1 - lin["v1"].max() * 1e3) > 3e-3


def test_api_names_and_swap(fmu_dir):
    s = flexfmu.load_system("traj1")
    assert isinstance(s, flexfmu.System)
    s.stop = 0.2
    s.set_fmu("airframe", "RigidAirframe")
    r = flexfmu.simulate(s, fmu_dir=fmu_dir)
    assert isinstance(r, flexfmu.Result)
    assert r.time[-1] == pytest.approx(0.2) and np.all(r["beta1"] == 0.0)   # rigid: no hinge angle
    with pytest.raises(AttributeError):
        flexfmu.no_such_name  # noqa: B018
    assert set(flexfmu.__all__) >= {"load_system", "simulate", "read_measurement", "diagnose",
                                    "build_fmus", "SimulationError", "FlexError"}


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")   # the overflow is the test
def test_simulation_error_carries_instance_variable_time(fmu_dir):
    s = flexfmu.load_system("traj1")
    s.stop = 0.05
    s.set_parameter("rotors", "c_f", 1e307)        # c_f u overflows to inf on the first step
    with pytest.raises(flexfmu.SimulationError) as e:
        flexfmu.simulate(s, fmu_dir=fmu_dir)
    assert e.value.instance == "rotors"
    assert e.value.variable in ("f1", "f2")
    assert e.value.time == pytest.approx(0.0, abs=2e-3)
    assert "rotors" in str(e.value) and "\n" not in str(e.value)


def test_read_measurement_and_diagnose_without_output(tmp_path):
    from flexfmu.sensing import measurement
    t = np.arange(0, 20, 0.02)
    force = 6 + 6 * np.sin(2 * np.pi * 0.2 * t)
    rng = np.random.default_rng(3)
    volts = 2.104e-3 * 1.2 * force + rng.normal(0, 5e-6, t.size)   # a 20 % gain error
    measurement.write_bench(tmp_path, "rec", t, force, volts)
    m = flexfmu.read_measurement(tmp_path / "rec.csv")
    d = flexfmu.diagnose(m)
    # an effect the baseline lacks is found and explains most of the held-out error
    assert d["cause"] != "none" and d["gain"] > 0.5
    assert d["setup"] == "bench" and d["baseline"]["rmse"] > d["extended"]["rmse"]
    assert not (tmp_path / "diagnosis.json").exists()
