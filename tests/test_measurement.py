"""The measurement reader (shared/spec/measured-data.md) and its one-line errors; diagnose's CLI errors."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.sensing.measurement import read, write_bench

DATA = Path(__file__).parent / "data" / "thrust-stand"
BENCH_TOML = 'setup = "bench"\nsensor = "design2"\n[columns]\ntime = "t"\nforce = "F"\nvoltage = "V"\n' \
             '[readout]\nexcitation = 5.0\ngain = 1.0\n'


def _bench(tmp_path, text, toml=BENCH_TOML, name="m"):
    (tmp_path / f"{name}.csv").write_text(text, encoding="utf-8")
    (tmp_path / f"{name}.toml").write_text(toml)
    return tmp_path / f"{name}.csv"


def test_thrust_stand_file_with_bom_empty_cells_and_units():
    m = read(DATA / "a1_11.csv")
    assert m.setup == "rotor" and m.t.size == 11
    raw = np.genfromtxt(DATA / "a1_11.csv", delimiter=",", skip_header=1, usecols=(0, 5, 8))
    np.testing.assert_allclose(m.t, raw[:, 0])
    np.testing.assert_allclose(m.y, raw[:, 1] * 9.80665e-3)          # gf -> N
    np.testing.assert_allclose(m.u, raw[:, 2] * 2 * math.pi / 60)    # rpm -> rad/s


@pytest.mark.parametrize("unit, factor", [("rpm", 2 * math.pi / 60), ("hz", 2 * math.pi), ("rad/s", 1.0),
                                          ("RPM", 2 * math.pi / 60)])
def test_speed_units(tmp_path, unit, factor):
    toml = (f'setup = "rotor"\n[columns]\ntime = "t"\nspeed = "w"\nthrust = "f"\n'
            f'[units]\nspeed = "{unit}"\nthrust = "N"\n')
    m = read(_bench(tmp_path, "t,w,f\n0,100,1\n1,200,2\n", toml))
    np.testing.assert_allclose(m.u, [100 * factor, 200 * factor])
    np.testing.assert_allclose(m.y, [1, 2])


def test_bench_round_trip(tmp_path):
    t = np.linspace(0, 1, 11)
    p = write_bench(tmp_path, "rec", t, 12 * t, 2e-3 * t, excitation=2.0, gain=50.0)
    m = read(p)
    np.testing.assert_allclose(m.u, 12 * t)
    assert (m.excitation, m.gain, m.design.name) == (2.0, 50.0, "design2")


def test_sensor_table_overrides(tmp_path):
    toml = BENCH_TOML.replace('sensor = "design2"\n', "") + '[sensor]\nb = 0.02\nGF = -3.0\n'
    m = read(_bench(tmp_path, "t,F,V\n0,1,0\n1,2,0\n", toml))
    assert m.design.b == 0.02 and m.design.GF == -3.0


@pytest.mark.parametrize("csv, toml, words", [
    ("t,F\n0,1\n1,2\n", BENCH_TOML, ["column 'V'", "not found"]),
    ("t,F,V\n0,1,0\n0,2,0\n", BENCH_TOML, ["row 2", "'t'", "does not increase"]),
    ("t,F,V\n0,1,0\n1,nan,0\n", BENCH_TOML, ["row 2", "'F'", "is not finite"]),
    ("t,F,V\n0,1,0\n1,,0\n", BENCH_TOML, ["row 2", "'F'", "empty cell"]),
    ("t,F,V\n0,1,0\n1,x,0\n", BENCH_TOML, ["row 2", "'F'", "not a number"]),
    ("t,F,V\n0,1,0\n1,2,0\n", BENCH_TOML.replace('"bench"', '"wind"'), ["setup", "'wind'", "unknown"]),
    ("t,F,V\n0,1,0\n1,2,0\n", BENCH_TOML.replace('"design2"', '"design9"'), ["sensor", "'design9'"]),
    ("t,w,f\n0,1,0\n1,2,0\n", 'setup = "rotor"\n[columns]\ntime = "t"\nspeed = "w"\nthrust = "f"\n'
                              '[units]\nspeed = "furlongs"\n', ["[units] speed", "'furlongs'", "convert"]),
    ("t,w,f\n0,1,0\n1,2,0\n", 'setup = "rotor"\n[columns]\ntime = "t"\nspeed = "w"\nthrust = "f"\n'
                              '[units]\nthrust = "lbf"\n', ["[units] thrust", "'lbf'"]),
])
def test_errors_name_file_row_column(tmp_path, csv, toml, words):
    p = _bench(tmp_path, csv, toml)
    with pytest.raises(FlexError) as e:
        read(p)
    msg = str(e.value)
    assert "\n" not in msg and ("m.csv" in msg or "m.toml" in msg), msg
    for w in words:
        assert w in msg, (w, msg)


def test_missing_rig_file(tmp_path):
    (tmp_path / "x.csv").write_text("t,F,V\n0,1,0\n")
    with pytest.raises(FlexError, match="x.toml: rig file not found"):
        read(tmp_path / "x.csv")


def test_cli_error_is_one_line_and_writes_nothing(tmp_path):
    p = _bench(tmp_path, "t,F,V\n0,1,0\n1,nan,0\n")
    out = tmp_path / "dg"
    r = subprocess.run([sys.executable, "-m", "flexfmu.cli", "diagnose", str(p), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "row 2" in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()
