"""Issue 11, class 7: a long, fast record is decimated to the rig's bandwidth (and says so),
and diagnose reports its progress on stderr even when stderr is not a terminal."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from flexfmu.diagnosis.bench import rule as D
from flexfmu.sensing.measurement import read, write_bench


def test_long_fast_record_is_decimated_with_progress(tmp_path, fmu_dir):
    # 220 001 samples, above DECIMATE_SAMPLES: what makes the record long is its sample count, so
    # a 4.4 s record at 50 kHz (decimated 50-fold to 4 401 samples) proves what 22 s at 10 kHz
    # did, at a fifth of the fitting and co-simulation cost
    rate, length = 50_000.0, 4.4
    t = np.arange(int(rate * length) + 1) / rate
    f = 6.0 + 6.0 * np.sin(2 * np.pi * 1.0 * t)
    y = 2.07e-3 * f + 5.75e-6 * np.random.default_rng(1).standard_normal(t.size)
    csv = write_bench(tmp_path, "long", t, f, y)
    m, info = D.decimate(read(csv))
    assert info["factor"] == 50 and info["samples_used"] == m.t.size == 4_401
    assert np.array_equal(m.t, t[::50])
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "flexfmu.cli", "diagnose", str(csv), "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    result = json.loads((out / "diagnosis.json").read_text())
    assert result["decimation"]["factor"] == 50 and "bandwidth" in result["decimation"]["reason"]
    assert "Decimated" in (out / "report.md").read_text()
    stages = [ln for ln in p.stderr.splitlines() if ln.startswith("flexfmu: diagnose long: ")]
    assert any("fitting" in s for s in stages) and any("co-simulating the baseline 100%" in s for s in stages)
    assert (out / "baseline.csv").read_text().count("\n") == 4_402        # header + the used samples


def test_short_records_are_not_decimated(tmp_path):
    t = np.arange(60_001) / 1000.0
    f = 6.0 + 6.0 * np.sin(2 * np.pi * 0.2 * t)
    m = read(write_bench(tmp_path, "r", t, f, 2e-3 * f + 1e-6 * np.cos(t)))
    assert D.decimate(m) == (m, None)
