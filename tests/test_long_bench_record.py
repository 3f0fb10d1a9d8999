"""Issue 18, long records: a bench record longer than LONG_FIT_SAMPLES is fitted on its first
LONG_FIT_SAMPLES samples (the stated subset), scored on all, with progress, and its verdict is the
one its first part gives as a record of its own; the CSV reader parses it in one pass and keeps
its one-line errors. Here the subset is shortened (monkeypatch) so that a 60 s record at 1 kHz
plays the 27-minute one (benchmarks/bench_long_record.py runs the 1.6 M-row case)."""
from __future__ import annotations

import numpy as np
import pytest

import independent_bench as ib
from flexfmu.diagnosis.bench import rule
from flexfmu.errors import FlexError
from flexfmu.sensing.measurement import read


def _long(tmp_path, repeats=3):
    """A 20 s, 1 kHz sine record with a gain error (tests/independent_bench.py), and the same
    record repeated ``repeats`` times in time (its noise repeated too)."""
    csv, truth = ib.make_record(tmp_path, "first", ["gain"], seed=3, fs=1000.0)
    a = np.loadtxt(csv, delimiter=",", skiprows=1)
    n = a.shape[0]
    rows = np.vstack([a] * repeats)
    rows[:, 0] = np.arange(rows.shape[0]) / 1000.0
    long = tmp_path / "long.csv"
    np.savetxt(long, rows, delimiter=",", header="time,force,voltage", comments="", fmt=("%.6f", "%.6f", "%.9g"))
    long.with_suffix(".toml").write_text(csv.with_suffix(".toml").read_text())
    return csv, long, n, truth


def test_long_record_is_fitted_on_a_subset_and_scored_on_all(tmp_path, monkeypatch):
    first, long, n, truth = _long(tmp_path)
    monkeypatch.setattr(rule, "LONG_FIT_SAMPLES", n)
    monkeypatch.setattr(rule, "LONG_RECORD_SAMPLES", 2 * n)
    stages = []
    d = rule.diagnose(read(long), progress=lambda s, f: stages.append(s))
    d1 = rule.diagnose(read(first))
    j, j1 = d.as_json(), d1.as_json()
    assert j["cause"] == j1["cause"] == "gain", (j["cause"], j1["cause"])
    assert j["parameters"] == pytest.approx(j1["parameters"], rel=1e-9)
    sub = j["subset"]
    assert sub["samples_in_record"] == 3 * n and sub["samples_fitted"] == n
    assert d.measurement.t.size == n                                   # the outputs are the subset's
    s = sub["score_on_all"]
    assert s["all"]["samples"] == 3 * n and s["after_subset"]["samples"] == 2 * n
    # the never-fitted 40 s: the gain error is removed there too (the record repeats)
    assert s["after_subset"]["gain"] > 0.5 and s["after_subset"]["gain"] == pytest.approx(j1["gain"], abs=0.05), s
    assert any(f"first {n} of {3 * n} samples" in x for x in stages) and any("scoring on all" in x for x in stages)


def test_short_record_has_no_subset(tmp_path):
    first, _, n, _ = _long(tmp_path, repeats=1)
    assert n <= rule.LONG_RECORD_SAMPLES
    assert "subset" not in rule.diagnose(read(first)).as_json()


@pytest.mark.parametrize("bad, words", [
    ("1.5,,3\n", ["row 3", "'force'", "empty cell"]),
    ("1.5,inf,3\n", ["row 3", "'force'", "is not finite"]),
    ("1.5,x,3\n", ["row 3", "'force'", "'x' is not a number"]),
    ("1.5\n", ["row 3", "'force'", "empty cell"]),
    ("1.0,2,3\n", ["row 3", "'time'", "does not increase"]),
])
def test_fast_reader_keeps_its_one_line_errors(tmp_path, bad, words):
    p = tmp_path / "b.csv"
    p.write_text("\ufefftime,force,voltage,\n0,1,2,\n\n1.0,1,2,\n" + bad)
    p.with_suffix(".toml").write_text('setup = "bench"\n')
    with pytest.raises(FlexError) as e:
        read(p)
    msg = str(e.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def test_fast_reader_reads_what_the_csv_module_reads(tmp_path):
    """BOM, blank lines, trailing commas, spaces around numbers, an unused text column: the same
    numbers as the row-by-row reader (quotes force that reader)."""
    body = "time, force ,voltage,note,\n0, 1.5 ,2e-3,a,\n\n1,2,3e-3,b,\n2,2.5 , 4e-3 ,,\n"
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("\ufeff" + body)
    b.write_text(body.replace("note", '"note"'))
    for p in (a, b):
        p.with_suffix(".toml").write_text('setup = "bench"\n')
    ma, mb = read(a), read(b)
    for k in ("t", "u", "y"):
        np.testing.assert_array_equal(getattr(ma, k), getattr(mb, k))
    np.testing.assert_array_equal(ma.u, [1.5, 2.0, 2.5])
