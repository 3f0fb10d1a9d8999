"""Issue 11, class 3: degenerate records are refused with one line, never a wrong answer or a
traceback: a dead sensor, an input that never excites it, impossible magnitudes, time in ms."""
from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

from flexfmu.cli import main
from flexfmu.sensing import measurement

DATA = Path(__file__).parent / "data" / "thrust-stand"


def _bench(tmp_path, name, edit, rate=200.0, n=2000):
    t = np.arange(n) / rate
    force = 6.0 + 6.0 * np.sin(2 * np.pi * 0.2 * t)
    voltage = 2.1e-3 * force + 1e-6 * np.random.default_rng(0).standard_normal(n)
    t, force, voltage = edit(t.copy(), force.copy(), voltage.copy())
    return measurement.write_bench(tmp_path, name, t, force, voltage)


CASES = {
    "dead_sensor": (lambda t, f, v: (t, f, np.full_like(v, 0.0123)),
                    ["column 'voltage'", "0.0123 V in every row", "no variation", "dead sensor"]),
    "zero_force": (lambda t, f, v: (t, np.zeros_like(f), v),
                   ["column 'force'", "0 N in every row", "never excites the sensor"]),
    "huge_force": (lambda t, f, v: (t, f * 1e299, v),
                   ["row 1, column 'force'", "not physically possible"]),
    "huge_voltage": (lambda t, f, v: (t, f, v + 1e300),
                     ["row 1, column 'voltage'", "not physically possible"]),
    "time_in_ms": (lambda t, f, v: (t * 1e3, f, v),
                   ["column 'time'", "sampling rate 0.2 Hz", "time looks like milliseconds"]),
}


# a constant force is characterise's quiet record (its noise power), so that pair is not an error
PAIRS = [(c, cmd) for c in CASES for cmd in ("diagnose", "characterise")
         if not (cmd == "characterise" and c == "zero_force")]


@pytest.mark.parametrize("case, command", PAIRS)
def test_degenerate_bench_record_is_one_line(tmp_path, capsys, case, command):
    edit, needles = CASES[case]
    csv_path = _bench(tmp_path, case, edit)
    out = tmp_path / "out"
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    assert main([command, str(csv_path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert str(csv_path) in err
    for n in needles:
        assert n in err, (n, err)
    assert not out.exists()
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before   # untouched


def _rotor(tmp_path, column, value):
    shutil.copy(DATA / "a1_11.toml", tmp_path / "r.toml")
    rows = list(csv.reader(open(DATA / "a1_11.csv", encoding="utf-8-sig")))
    j = rows[0].index(column)
    for r in rows[1:]:
        r[j] = value(float(r[j]))
    with open(tmp_path / "r.csv", "w", newline="") as f:
        csv.writer(f).writerows(rows)
    return tmp_path / "r.csv"


@pytest.mark.parametrize("column, value, needle", [
    ("Thrust (gf)", lambda v: "0", "the thrust is 0 N in every row"),
    ("Motor Electrical Speed (RPM)", lambda v: "0", "never excites"),
    ("Time (s)", lambda v: repr(v * 1000), "time looks like milliseconds"),
    ("Thrust (gf)", lambda v: "1e300", "not physically possible"),
])
def test_degenerate_rotor_record_is_one_line(tmp_path, capsys, column, value, needle):
    p = _rotor(tmp_path, column, value)
    assert main(["diagnose", str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and f"column {column!r}" in err, err
    assert not (tmp_path / "out").exists()


def test_good_records_pass_the_checks():
    for name in ("a1_11", "c4_7", "f8_11"):
        measurement.check_signals(measurement.read(DATA / f"{name}.csv"))
