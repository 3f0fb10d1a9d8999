"""A ``flexfmu sweep`` process started for a test that kills it: the command runs until its
first point is in ``points.csv`` (the kill tests of ``test_sweep.py`` and
``test_sweep_workers.py``)."""
from __future__ import annotations

import subprocess
import time
from pathlib import Path


def sweep_after_first_point(cmd: list, out: Path, timeout: float) -> subprocess.Popen:
    """Start ``cmd`` and return it once ``out/points.csv`` holds a header and one point; the
    process must still run then (else the test fails with its output)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    pcsv = out / "points.csv"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if pcsv.exists() and len(pcsv.read_text().splitlines()) >= 2:     # header + 1 point
            break
        time.sleep(0.02)
    assert proc.poll() is None, proc.communicate()
    return proc
