"""The suite's CPU accounting (tests/conftest.py with ``FLEXFMU_TEST_CPU``, summed by
``ci/suite_cpu.py``): each test phase is written as it ends, and the sums per test, file and
xdist group and the loadgroup wall bound are what the lines say."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUM = ROOT / "ci" / "suite_cpu.py"


def _summarise(d, *args):
    return subprocess.run([sys.executable, str(SUM), str(d), *args], capture_output=True, text=True)


def test_sums_per_test_file_and_group_and_the_wall_bound(tmp_path):
    lines = [("a.py::t1", "a.py::fx", "setup", 30.0), ("a.py::t1", "a.py::fx", "call", 1.0),
             ("a.py::t2", "a.py::fx", "call", 9.0), ("b.py::t3", None, "call", 4.0),
             ("b.py::t4", None, "setup", 0.5), ("b.py::t4", None, "call", 5.5)]
    for pid, part in ((1, lines[:3]), (2, lines[3:])):
        (tmp_path / f"cpu-{pid}.jsonl").write_text("".join(
            json.dumps({"nodeid": n, "group": g, "phase": p, "cpu_s": s}) + "\n" for n, g, p, s in part))
    r = _summarise(tmp_path, "--workers", "2")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert out.startswith("4 tests, 50.0 CPU s in 2 processes")
    assert "    31.0  a.py::t1" in out and "    40.0  a.py" in out and "    10.0  b.py" in out
    assert "    40.0  a.py::fx" in out                      # the group: its fixture and both tests
    # 40 s in one group > 50 s / 2 workers: the group is the critical path
    assert "wall >= 40 s (total / 2 = 25 s; longest group 40 s, a.py::fx: 80 % of the total)" in out


def test_a_bad_line_is_one_line_error_and_no_summary(tmp_path):
    (tmp_path / "cpu-1.jsonl").write_text('{"nodeid": "a.py::t", "group": null, "phase": "call"}\n')
    r = _summarise(tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip().count("\n") == 0 and "cpu-1.jsonl:1: not a CPU line" in r.stderr
    r = _summarise(tmp_path / "empty")
    assert r.returncode == 2 and "no cpu-*.jsonl files" in r.stderr


def test_conftest_writes_each_phase_with_its_group(tmp_path):
    """A real pytest run of two tests of tests/test_residuals.py that share its module fixture."""
    env = {**os.environ, "FLEXFMU_TEST_CPU": str(tmp_path / "cpu")}
    nodes = ["tests/test_residuals.py::test_all_sections_present_and_json",
             "tests/test_residuals.py::test_whiteness"]
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:xdist", "-p", "no:cacheprovider", *nodes],
                       cwd=ROOT, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:]
    rows = [json.loads(x) for f in (tmp_path / "cpu").glob("cpu-*.jsonl") for x in f.read_text().splitlines()]
    assert sorted((x["nodeid"], x["phase"]) for x in rows) == sorted(
        (n, p) for n in nodes for p in ("setup", "call", "teardown"))
    groups = {x["nodeid"]: x["group"] for x in rows}
    assert groups[nodes[0]] == "tests/test_residuals.py::cos_records"     # it shares cos_records
    assert groups[nodes[1]] is None                                        # a test on its own
    assert all(x["cpu_s"] >= 0 for x in rows)
    setup = {x["nodeid"]: x["cpu_s"] for x in rows if x["phase"] == "setup"}
    assert setup[nodes[0]] > 0.05             # the module fixtures are built in its setup: counted
