"""The sweep's worker processes: forked from one server that imported the models once, and
none left running when the sweep's process is killed (flexfmu.sweep.runner).

Spawned workers (the code before) imported numpy, scipy, fmpy and the physics each on
their first point (about 1.3 s of CPU per worker, docs/benchmarks.md "Where users feel
it"); a worker forked from the server starts with them imported and has used next to no
CPU of its own.
"""
from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

from sweep_runs import sweep_after_first_point

from flexfmu.sweep import runner

#: what the traj3 FMUs' wrappers and a point's evaluation import (fmus/*.py, runner.evaluate)
NEEDED = {"flexfmu.cosim.master", "flexfmu.fmu.flight_slaves", "flexfmu.fmu.sensing_slaves",
          "flexfmu.analysis.flight_metrics", "scipy.optimize", "fmpy.fmi2", "numpy"}


def test_a_worker_starts_with_the_models_imported():
    ex = runner.make_pool(1)
    try:
        mods = ex.submit(eval, "set(__import__('sys').modules)").result(timeout=300)
        cpu = ex.submit(eval, "__import__('time').process_time()").result(timeout=60)
    finally:
        ex.shutdown(wait=True)
    assert NEEDED <= mods, sorted(NEEDED - mods)
    assert cpu < 0.2            # its own CPU before any point: it imported nothing itself


def _descendants(pid: int) -> set[int]:
    kids: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit():
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
                kids.setdefault(ppid, []).append(int(d.name))
        except (OSError, IndexError, ValueError):
            pass
    out, todo = set(), [pid]
    while todo:
        for k in kids.get(todo.pop(), []):
            if k not in out:
                out.add(k)
                todo.append(k)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_a_killed_sweep_leaves_no_worker_running(tmp_path, fmu_dir):
    """SIGKILL a 2-worker ``flexfmu sweep`` after its first point: its workers (the fork
    server's children, not its own) and the server end within 15 s."""
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "flexfmu.cli", "sweep", "traj3", "--param", "airframe.K=40,60,80,100,120,140",
           "--stop", "0.5", "--workers", "2", "--out", str(out), "--fmu-dir", str(fmu_dir),
           "--no-progress", "--no-plot"]
    proc = sweep_after_first_point(cmd, out, 240)
    tree = _descendants(proc.pid)
    assert len(tree) >= 3, tree            # fork server, 2 workers (and the resource tracker)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and any(_alive(k) for k in tree):
        time.sleep(0.1)
    assert not [k for k in tree if _alive(k)]
