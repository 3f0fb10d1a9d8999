"""Smoke test of benchmarks/bench_cosim.py at its --quick size: it runs and
prints finite, positive ratios (the figures themselves are not judged here)."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_cosim_quick(tmp_path, fmu_dir):
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_cosim.py"), "--quick",
                        "--fmu-dir", str(fmu_dir), "--json", str(out)],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-3000:]
    for label in ("ratio co-simulation / loop", "ratio libcosim / project",
                  "ratio fmpy.ssp / project", "speedup 2 / 1 workers", "fmi2DoStep"):
        assert label in r.stdout, r.stdout
    line = next(x for x in r.stdout.splitlines() if x.startswith("RATIOS "))
    ratios = json.loads(line[len("RATIOS "):])
    assert set(ratios) == {"cosim_over_loop", "cosim_over_loop_per_step", "libcosim_over_project",
                           "fmpy_ssp_over_project", "ecos_over_project", "sweep_speedup_2_workers"}
    for k, v in ratios.items():
        assert v is not None and math.isfinite(v) and v > 0, (k, v)
    data = json.loads(out.read_text())
    assert data["a"]["max_abs_xz_diff_m"] < 1e-9          # the loop is the same flight
    assert data["c"]["doStep_us"] > 0 and data["machine"]["nproc"] >= 1
