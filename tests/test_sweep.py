"""flexfmu sweep: axes, local pool vs serial, resume after a kill, Dask cluster, map.

A 2 x 2 K x c grid of T3 (flexible airframe) cut to 0.1 s: K = 0.3 has no
hover equilibrium (diverged at t = 0), K = 83.9 flies (not yet converged at
0.1 s, the move starts at 1 s). The result columns that do not depend on the
machine (everything but wall_time_s) must be equal wherever the points ran.
"""
from __future__ import annotations

import csv
import os
import signal
import sys
import time
from pathlib import Path

import pytest
from sweep_runs import sweep_after_first_point

from flexfmu.cli import main
from flexfmu.errors import FlexError
from flexfmu.sweep.axes import Axis, grid, parse_axis
from flexfmu.sweep.runner import run_sweep

AXES = ["airframe.K=0.3,83.9", "airframe.c=0.1:0.606:2"]
STOP = 0.1
SAME = ("index", "airframe.K", "airframe.c", "status", "converged", "final_error_m",
        "max_abs_beta_rad", "error")


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
        except (OSError, IndexError, ValueError):
            pass
    return out


def _rows(path: Path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _key(rows):
    return [tuple(r[c] for c in SAME) for r in rows]


@pytest.fixture(scope="module")
def serial(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "serial"
    return run_sweep("traj3", AXES, out, stop=STOP, workers=0, fmu_dir=fmu_dir)   # in this process


# -- axes -----------------------------------------------------------------------

def test_parse_axis_forms():
    a = parse_axis("airframe.K=0.5:100:20:log")
    assert (a.instance, a.name, a.log, len(a.values)) == ("airframe", "K", True, 20)
    assert a.values[0] == 0.5 and a.values[-1] == 100.0
    assert a.values[1] / a.values[0] == pytest.approx(a.values[-1] / a.values[-2])
    assert parse_axis("controller.kp=1:3:3").values == [1.0, 2.0, 3.0]
    assert parse_axis("controller.kp=1:3:3:lin").values == [1.0, 2.0, 3.0]
    assert parse_axis("airframe.c=1,2,5").values == [1.0, 2.0, 5.0]
    assert parse_axis("airframe.c=0.0218").values == [0.0218]
    assert grid([Axis("a", "x", [1, 2]), Axis("b", "y", [3, 4, 5])])[:4] == \
        [(1, 3), (1, 4), (1, 5), (2, 3)]


@pytest.mark.parametrize("spec, msg", [
    ("airframe.K", "give INSTANCE.PARAMETER"),
    ("K=1,2", "is not INSTANCE.PARAMETER"),
    ("airframe.K=1:2", "START:STOP:N"),
    ("airframe.K=1:2:0", "at least 1"),
    ("airframe.K=1:2:x", "not a whole number"),
    ("airframe.K=0:2:3:log", "log range needs START and STOP > 0"),
    ("airframe.K=1:2:3:cubic", "use lin or log"),
    ("airframe.K=1,x", "is not a number"),
    ("airframe.K=1,nan", "not finite"),
    ("airframe.K=1,1", "repeated"),
])
def test_bad_axis_is_one_line_error(spec, msg):
    with pytest.raises(FlexError, match=msg):
        parse_axis(spec)


@pytest.mark.parametrize("spec, msg", [
    ("nope.K=1,2", "no component 'nope'"),
    ("airframe.KK=1,2", "FlexibleAirframe.fmu has no variable 'KK'"),
    ("airframe.x=1,2", "is an output, not a parameter"),
    ("airframe.K=1:2", "START:STOP:N"),
])
def test_cli_bad_param_exits_2(spec, msg, tmp_path, capsys, fmu_dir):
    rc = main(["sweep", "traj3", "--param", spec, "--out", str(tmp_path / "s"),
               "--fmu-dir", str(fmu_dir), "--workers", "0"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and msg in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "s").exists()


def test_cli_help_explains():
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])


# -- results ----------------------------------------------------------------------

def test_serial_sweep_results_and_files(serial):
    rows = serial.rows
    assert serial.computed == 4 and serial.skipped == 0
    assert [r["index"] for r in rows] == ["0", "1", "2", "3"]
    by = {(float(r["airframe.K"]), float(r["airframe.c"])): r for r in rows}
    assert set(by) == {(0.3, 0.1), (0.3, 0.606), (83.9, 0.1), (83.9, 0.606)}
    for c in (0.1, 0.606):
        soft, stiff = by[(0.3, c)], by[(83.9, c)]
        assert soft["status"] == "diverged" and "no static hover equilibrium" in soft["error"]
        assert stiff["status"] == "not converged" and stiff["error"] == ""   # 0.1 s: still hovering
        assert float(stiff["final_error_m"]) < 1e-4
        assert 0 < float(stiff["max_abs_beta_rad"]) < 0.01
        assert float(stiff["wall_time_s"]) > 0
    assert _key(_rows(serial.csv)) == _key(rows)
    assert len(_rows(serial.out / "points.csv")) == 4
    png = serial.out / "stability_map.png"
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    names = {p.name for p in (serial.out / "fmus").iterdir()}       # the sweep's own FMU copies
    assert {"Trajectory.fmu", "Controller.fmu", "Rotors.fmu", "FlexibleAirframe.fmu"} <= names


def test_two_worker_processes_same_results(serial, tmp_path, fmu_dir):
    res = run_sweep("traj3", AXES, tmp_path / "pool", stop=STOP, workers=2, fmu_dir=fmu_dir)
    assert res.computed == 4
    assert _key(res.rows) == _key(serial.rows)


def test_dask_local_cluster_same_results(serial, tmp_path, fmu_dir):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        res = run_sweep("traj3", AXES, tmp_path / "dask", stop=STOP, scheduler=cluster.scheduler_address,
                        fmu_dir=fmu_dir)
        assert len(cluster.scheduler.workers) == 2
    assert res.computed == 4
    assert _key(res.rows) == _key(serial.rows)


def test_resume_computes_only_missing(serial, tmp_path, fmu_dir):
    out = tmp_path / "resume"
    # a points.csv as a sweep killed while writing its third row leaves it
    lines = (serial.out / "points.csv").read_text().splitlines(keepends=True)
    out.mkdir()
    (out / "points.csv").write_text("".join(lines[:3]) + lines[3][:15])
    seen = []
    res = run_sweep("traj3", AXES, out, stop=STOP, workers=0, fmu_dir=fmu_dir,
                    on_row=lambda r: seen.append(r["index"]))
    done_before = {r["index"] for r in _rows(serial.out / "points.csv")[:2]}
    assert res.skipped == 2 and res.computed == 2 and len(seen) == 2
    assert not done_before & set(map(str, seen))
    assert _key(res.rows) == _key(serial.rows)
    assert len(_rows(out / "points.csv")) == 4          # torn line cut, no duplicates
    again = run_sweep("traj3", AXES, out, stop=STOP, workers=0, fmu_dir=fmu_dir)
    assert again.computed == 0 and again.skipped == 4
    with pytest.raises(FlexError, match="holds a different sweep"):
        run_sweep("traj3", AXES, out, stop=0.2, workers=0, fmu_dir=fmu_dir)


def test_cli_killed_sweep_resumes(serial, tmp_path, fmu_dir):
    """Kill (SIGKILL) a running ``flexfmu sweep`` after its first point; the rerun
    runs only the rest."""
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "flexfmu.cli", "sweep", "traj3", "--param", AXES[0],
           "--param", AXES[1], "--stop", str(STOP), "--workers", "1", "--out", str(out),
           "--fmu-dir", str(fmu_dir), "--no-progress"]
    proc = sweep_after_first_point(cmd, out, 60)
    pcsv = out / "points.csv"
    kids = _children(proc.pid)
    assert kids                                    # the worker process (and a resource tracker)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 15               # orphaned workers notice and end themselves
    while time.monotonic() < deadline and any(Path(f"/proc/{k}").exists() for k in kids):
        time.sleep(0.1)
    assert not [k for k in kids if Path(f"/proc/{k}").exists()]
    n_before = len(_rows(pcsv))
    assert 1 <= n_before < 4
    res = run_sweep("traj3", AXES, out, stop=STOP, workers=0, fmu_dir=fmu_dir)
    assert (res.skipped, res.computed) == (n_before, 4 - n_before)
    assert [x["index"] for x in _rows(out / "sweep.csv")] == ["0", "1", "2", "3"]
    assert len(_rows(pcsv)) == 4
    assert _key(res.rows) == _key(serial.rows)
