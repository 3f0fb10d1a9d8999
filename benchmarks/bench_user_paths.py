"""Where users feel it: the wall and CPU time of each path a user runs, old code against this checkout.

    .venv/bin/python benchmarks/bench_user_paths.py --old 3839341 --old 433e757 --repeat 2
    .venv/bin/python benchmarks/bench_user_paths.py --only sweep --repeat 3       # old = 3839341
    .venv/bin/python benchmarks/bench_user_paths.py --phases [--old 433e757]      # what limits the sweep
    .venv/bin/python benchmarks/bench_user_paths.py --worker-cpu --repeat 3       # spawned vs forked worker
    .venv/bin/python benchmarks/bench_user_paths.py --observer --old c0dd44b --repeat 3   # observe(), same process

The paths, each in its own process of a side's code (``PYTHONPATH=<tree>/src``, the tree as
working folder, so each side imports its own flexfmu and builds its own FMUs):

* ``run``: ``flexfmu run traj3 --out DIR`` (8 FMUs with the arm sensors, 10 s): the process's
  wall and CPU time, and ``wall_time_s`` of its summary.json (the flown system's simulate);
* ``sweep``: ``flexfmu sweep traj3 --param airframe.K=<16 values from 40 to 120> --stop 2
  --workers W --out DIR`` (the points of ``benchmarks/bench_cosim.py`` part (d), with the
  stability map as a user gets it) on W = 1 and W = 2 workers; the table adds each side's
  2-worker speed-up (1-worker wall / 2-worker wall);
* ``diagnose``: ``flexfmu diagnose FLIGHT.csv --out DIR`` on the flight of the worked example
  (``orchestration/flight_diagnosis.py``: T3, rotor 2 at 85 % thrust, 10 s, seed 1), recorded once
  by this checkout before the rounds, so both sides read the same file;
* ``chapter6``: ``python orchestration/chapter6.py --out DIR`` (``--chapter6-quick``: its
  ``--quick``, 4 bisection steps instead of 12; each side with its default workers: since
  this change the usable cores); the table is followed by whether every run of every side wrote
  the same chapter6.json (every number but the flights' wall times).

Each ``--old`` is a commit of this repository (``git archive`` into a temporary folder, as
``bench_flight_speed.py`` does) or a folder holding a checkout; "new" is this checkout's working
tree. The sides alternate within each path (old, new, ...) ``--repeat`` times, so the two times
of a pair ran under the same load. An old commit that lacks a path (a command or an option it
does not have, a record kind it cannot read) prints ``n/a`` and the reason, not a traceback.
CPU is the user + system time of the process and its children (the sweep's workers included).
The table gives the best time of each side and the median of the per-round ratios new / old.
Progress goes to stderr; the load average is printed at the start and the end.

``--phases`` (this checkout, and each ``--old`` given, alternating ``--repeat`` times) measures what limits the sweep on 2 workers: it runs the same
sweep through :func:`flexfmu.sweep.runner.run_sweep` on 1 and on 2 workers in one process whose
workers time, per point, loading the FMUs (unpack, model description), instantiating them,
initialisation, the stepping, terminate/free and the evaluation, and the parent's collection
(from a point's end in the worker to its row in points.csv); per worker its start (process
creation to its first line of Python, then the imports) and the CPU share it got (CPU time /
wall time of its points); and the machine's other load over the sweep (``/proc/stat``: busy and
steal time of all cores less this sweep's CPU).

``--observer`` (one process) times :func:`flexfmu.sensing.thrust_observer.observe` over the
worked example's flight, this checkout's module against each ``--old`` commit's file (default
c0dd44b), alternating, and says whether the outputs are the same bit for bit.

``--worker-cpu`` (this checkout, one process) gives a worker's own CPU before its first point
and for its first two points, a spawned worker (the pool before) against one forked from the
sweep's fork server, alternating.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
SWEEP_POINTS = 16
SWEEP_STOP = 2.0
CLI = "import sys; from flexfmu.cli import main; sys.exit(main(sys.argv[1:]))"


def _say(msg: str) -> None:
    print(f"bench_user_paths: {msg}", file=sys.stderr, flush=True)


def _k_values(n: int = SWEEP_POINTS) -> str:
    lo, hi = 40.0, 120.0
    return ",".join(repr(lo + (hi - lo) * i / (n - 1)) for i in range(n))


# -- the sides ----------------------------------------------------------------------------

def _tree(spec: str, tmp: Path) -> Path:
    """A side's code in ``tmp`` (``bench_flight_speed._tree``: a commit's ``git archive`` or a
    folder's copy, with the package-dir mappings of its pyproject.toml linked into src/)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_flight_speed import _tree as tree
    return tree(spec, tmp)


def _subreaper() -> None:
    """Make this process the reaper of its orphaned descendants (Linux), so that a sweep's
    fork server and its workers, which outlive the sweep's process by a moment, are waited
    for here and their CPU time counts in ``RUSAGE_CHILDREN``."""
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0)      # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):                                 # pragma: no cover
        pass


def _reap(timeout: float = 20.0) -> None:
    """Wait for the orphans handed to this process (a fork server ending after its sweep)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            time.sleep(0.05)


def _proc(tree: Path, args: list, timeout: float = 3600) -> dict:
    """Run ``python ARGS`` in ``tree``: wall, CPU (this child and all its descendants, the
    sweep's workers and fork server included: :func:`_subreaper`), exit status, the last line
    of stderr."""
    _subreaper()
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    env.pop("PYTHONSTARTUP", None)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    try:
        r = subprocess.run([sys.executable, *args], cwd=tree, env=env, capture_output=True,
                           text=True, timeout=timeout)
        rc, err = r.returncode, r.stderr
    except subprocess.TimeoutExpired:
        rc, err = None, f"timed out after {timeout:g} s"
    wall = time.perf_counter() - t0
    _reap()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    lines = [x for x in (err or "").strip().splitlines() if x.strip()]
    return {"wall": wall, "cpu": cpu, "rc": rc, "last": lines[-1].strip() if lines else ""}


def _na(p: dict) -> str | None:
    """None if the process succeeded, else why not (one line)."""
    if p["rc"] == 0:
        return None
    return f"exit {p['rc']}: {p['last'][:160]}" if p["rc"] is not None else p["last"]


# -- the paths (each returns {metric: seconds} or {"n/a": reason}) ------------------------------

def path_run(tree: Path, tmp: Path, ctx: dict) -> dict:
    out = tmp / "out_run"
    shutil.rmtree(out, ignore_errors=True)
    p = _proc(tree, ["-c", CLI, "run", "traj3", "--out", str(out)])
    if _na(p):
        return {"n/a": _na(p)}
    summ = json.loads((out / "summary.json").read_text())
    return {"run traj3: process wall": p["wall"], "run traj3: process CPU": p["cpu"],
            "run traj3: wall_time_s": float(summ["wall_time_s"])}


def _sweep(tree: Path, tmp: Path, workers: int) -> dict:
    out = tmp / f"out_sweep{workers}"
    shutil.rmtree(out, ignore_errors=True)
    p = _proc(tree, ["-c", CLI, "sweep", "traj3", "--param", f"airframe.K={_k_values()}",
                     "--stop", repr(SWEEP_STOP), "--workers", str(workers), "--out", str(out)])
    if _na(p):
        return {"n/a": _na(p)}
    return {f"sweep {workers}w: process wall": p["wall"], f"sweep {workers}w: process CPU": p["cpu"]}


def path_sweep(tree: Path, tmp: Path, ctx: dict) -> dict:
    r1 = _sweep(tree, tmp, 1)
    if "n/a" in r1:
        return r1
    r2 = _sweep(tree, tmp, 2)
    if "n/a" in r2:
        return r2
    return {**r1, **r2}


def path_diagnose(tree: Path, tmp: Path, ctx: dict) -> dict:
    out = tmp / "out_diagnose"
    shutil.rmtree(out, ignore_errors=True)
    p = _proc(tree, ["-c", CLI, "diagnose", str(ctx["flight"]), "--out", str(out)])
    if _na(p):
        return {"n/a": _na(p)}
    return {"diagnose flight: process wall": p["wall"], "diagnose flight: process CPU": p["cpu"]}


def path_chapter6(tree: Path, tmp: Path, ctx: dict) -> dict:
    script = tree / "orchestration" / "chapter6.py"
    if not script.exists():
        return {"n/a": "no orchestration/chapter6.py"}
    out = tmp / "out_chapter6"
    shutil.rmtree(out, ignore_errors=True)
    p = _proc(tree, [str(script), "--out", str(out)] + (["--quick"] if ctx["chapter6_quick"] else []))
    if _na(p):
        return {"n/a": _na(p)}
    ctx.setdefault("chapter6_json", {}).setdefault(str(tree), []).append(
        _without_wall_times(json.loads((out / "chapter6.json").read_text())))
    return {"chapter6: process wall": p["wall"], "chapter6: process CPU": p["cpu"]}


def _without_wall_times(x):
    """chapter6.json without the flights' wall times (the numbers that must not change)."""
    if isinstance(x, dict):
        return {k: _without_wall_times(v) for k, v in x.items() if k != "wall_time_s"}
    return [_without_wall_times(v) for v in x] if isinstance(x, list) else x


def chapter6_agreement(ctx: dict, trees: dict) -> str:
    """Whether every side's every round wrote the same chapter6.json (the wall times aside)."""
    got = ctx.get("chapter6_json", {})
    runs = [(s, j) for s, tree in trees.items() for j in got.get(str(tree), [])]
    if len(runs) < 2:
        return ""
    diff = [s for s, j in runs[1:] if j != runs[0][1]]
    return ("chapter6.json: every run of every side wrote the same numbers (the flights' wall times aside)"
            if not diff else f"chapter6.json DIFFERS between {runs[0][0]} and {', '.join(sorted(set(diff)))}")


PATHS = {"run": path_run, "sweep": path_sweep, "diagnose": path_diagnose, "chapter6": path_chapter6}


def warm(tree: Path) -> str | None:
    """Build (or find in the cache) the side's FMUs and import it once."""
    p = _proc(tree, ["-c", "from flexfmu.fmu.build import build_all, default_out; build_all(default_out())"])
    return _na(p)


def record(tree: Path, tmp: Path) -> Path:
    """The worked example's flight (orchestration/flight_diagnosis.py), recorded by ``tree``."""
    code = ("import sys; from pathlib import Path; from flexfmu.analysis.recorded_flight import record_flight; "
            "print(record_flight(Path(sys.argv[1]), 't3_weak_rotor2', 'traj3', effects={'k2': 0.85}, "
            "stop=10.0, seed=1))")
    p = _proc(tree, ["-c", code, str(tmp / "flight")])
    if _na(p):
        sys.exit(f"bench_user_paths: recording the flight failed: {_na(p)}")
    return tmp / "flight" / "t3_weak_rotor2.csv"


# -- the table ----------------------------------------------------------------------------------

def table(sides: list, rounds: list, paths: list) -> str:
    """Best of each side, median of the paired ratios new / old, and each side's sweep speed-up."""
    olds = [s for s in sides if s != "new"]
    keys: list = []
    for r in rounds:
        for s in reversed(sides):                          # "new" first: the paths' order
            for k in r[s]:
                if k not in keys and not k.startswith("n/a"):
                    keys.append(k)
    best = {s: {k: min((r[s][k] for r in rounds if k in r[s]), default=None) for k in keys} for s in sides}
    na = {s: {p: next((r[s].get(f"n/a {p}") for r in rounds if f"n/a {p}" in r[s]), None) for p in paths}
          for s in sides}
    w = max([len(k) for k in keys] + [28]) + 2
    head = f"{'path':<{w}}" + "".join(f"{s:>12}" for s in sides) + "".join(f"{'new/' + o:>14}" for o in olds)
    lines = [head, "-" * len(head)]
    for k in keys:
        row = f"{k:<{w}}"
        for s in sides:
            v = best[s][k]
            row += f"{v:>12.2f}" if v is not None else f"{'n/a':>12}"
        for o in olds:
            pr = [r["new"][k] / r[o][k] for r in rounds if k in r["new"] and k in r[o]]
            row += f"{statistics.median(pr):>14.3f}" if pr else f"{'n/a':>14}"
        lines.append(row)
    if "sweep" in paths:
        row = f"{'sweep speed-up 1w/2w (wall)':<{w}}"
        for s in sides:
            sp = [r[s]["sweep 1w: process wall"] / r[s]["sweep 2w: process wall"] for r in rounds
                  if "sweep 2w: process wall" in r[s]]
            row += f"{statistics.median(sp):>12.2f}" if sp else f"{'n/a':>12}"
        lines.append(row)
    for s in sides:
        for p, why in na[s].items():
            if why:
                lines.append(f"n/a: {s} {p}: {why}")
    return "\n".join(lines)


# -- what limits the sweep on 2 workers (--phases) -------------------------------------------------

PHASES_ENV = "FLEXFMU_BENCH_PHASES"


def _install_phase_timers() -> None:
    """In a sweep worker, or in the fork server the workers are forked from (this module is
    their ``__mp_main__``): time the phases of every point, wall and CPU, and hand them back in
    the row (keys starting with ``_``, which points.csv does not write)."""
    t0, c0 = time.perf_counter(), time.process_time()
    from flexfmu.cosim import master
    from flexfmu.sweep import runner
    imported = {"pid": os.getpid(), "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0}
    worker: dict = {}
    acc: dict = {}

    def timed(mod, name, key):
        fn = getattr(mod, name)

        def wrapper(*a, **k):
            w0, u0 = time.perf_counter(), time.process_time()
            try:
                return fn(*a, **k)
            finally:
                acc[key] = acc.get(key, 0.0) + time.perf_counter() - w0
                acc[key + "_cpu"] = acc.get(key + "_cpu", 0.0) + time.process_time() - u0
        setattr(mod, name, wrapper)

    for name in ("load", "instantiate", "initialise", "terminate", "free", "simulate"):
        timed(master, name, name)
    timed(runner, "evaluate", "evaluate")
    timed(runner, "_ensure_fmus", "ensure_fmus")
    run_point = runner.run_point

    def run_point_timed(task):
        if worker.get("pid") != os.getpid():             # this process's first point
            with open("/proc/self/stat") as f:
                ticks = int(f.read().rsplit(")", 1)[1].split()[19])
            since_created = time.clock_gettime(time.CLOCK_BOOTTIME) - ticks / os.sysconf("SC_CLK_TCK")
            worker.clear()
            worker.update(pid=os.getpid(), created_at=time.perf_counter() - since_created,
                          cpu_before_first=time.process_time(), first=True,
                          imports_here=imported["pid"] == os.getpid(), imports=imported)
        acc.clear()
        w0, u0 = time.perf_counter(), time.process_time()
        row = run_point(task)
        w1, u1 = time.perf_counter(), time.process_time()
        row["_phases"] = dict(acc)
        row["_wall"], row["_cpu"], row["_end"], row["_begin"] = w1 - w0, u1 - u0, w1, w0
        row["_worker"] = dict(worker)
        worker["first"] = False
        return row
    runner.run_point = run_point_timed


if os.environ.get(PHASES_ENV) and __name__ == "__mp_main__":      # a worker or the fork server
    _install_phase_timers()


def _proc_stat() -> tuple[float, float]:
    """(busy, steal) seconds of all cores since boot."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    hz = os.sysconf("SC_CLK_TCK")
    user, nice, system, idle, iowait, irq, softirq, steal = v[:8]
    return (user + nice + system + irq + softirq) / hz, steal / hz


def _forkserver_cpu() -> float:
    """CPU seconds of this process's fork server and of its children it has reaped (0 if none)."""
    from multiprocessing import forkserver

    pid = getattr(getattr(forkserver, "_forkserver", None), "_forkserver_pid", None)
    if not pid:
        return 0.0
    time.sleep(0.5)                                       # let it reap the workers that just ended
    try:
        with open(f"/proc/{pid}/stat") as f:
            v = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return sum(int(x) for x in v[11:15]) / os.sysconf("SC_CLK_TCK")     # utime stime cutime cstime


def child_phases(workers: int, out: Path) -> dict:
    """One sweep on ``workers`` through run_sweep, the phases collected from the rows."""
    from flexfmu.sweep.runner import run_sweep

    got = []

    def on_row(row):
        row["_received"] = time.perf_counter()
        got.append(row)

    busy0, steal0 = _proc_stat()
    self0 = resource.getrusage(resource.RUSAGE_SELF)
    kids0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = run_sweep("traj3", [f"airframe.K={_k_values()}"], out, stop=SWEEP_STOP, workers=workers,
                  progress=False, plot=True, on_row=on_row)
    wall = time.perf_counter() - t0
    busy1, steal1 = _proc_stat()
    self1 = resource.getrusage(resource.RUSAGE_SELF)
    kids1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    parent_cpu = (self1.ru_utime - self0.ru_utime) + (self1.ru_stime - self0.ru_stime)
    kids_cpu = (kids1.ru_utime - kids0.ru_utime) + (kids1.ru_stime - kids0.ru_stime)
    assert r.computed == SWEEP_POINTS, r
    first_begin = min(x["_begin"] for x in got)
    last_end = max(x["_end"] for x in got)
    pts = []
    for x in got:
        ph = x["_phases"]
        inner = ("load", "instantiate", "initialise", "terminate", "free")
        pt = {"first": x["_worker"]["first"], "pid": x["_worker"]["pid"], "wall": x["_wall"], "cpu": x["_cpu"],
              "collect": x["_received"] - x["_end"]}
        for suf in ("", "_cpu"):
            for k in ("ensure_fmus", "load", "instantiate", "initialise", "evaluate"):
                pt[k + suf] = ph.get(k + suf, 0.0)
            pt["terminate+free" + suf] = ph.get("terminate" + suf, 0.0) + ph.get("free" + suf, 0.0)
            pt["stepping" + suf] = ph.get("simulate" + suf, 0.0) - sum(ph.get(k + suf, 0.0) for k in inner)
        pts.append(pt)
    seen = {}
    for x in got:
        wk = x["_worker"]
        if wk["first"]:
            seen[wk["pid"]] = {"created_after_start": wk["created_at"] - t0,
                               "first_point_after_start": x["_begin"] - t0,
                               "cpu_before_first_point": wk["cpu_before_first"],
                               "imports_in_worker": wk["imports_here"], "imports": wk["imports"]}
    # a forked worker is the fork server's child, not this process's: RUSAGE_CHILDREN does not
    # see it; the server's own CPU (its imports) and its reaped children's are in its /proc stat
    kids_cpu += _forkserver_cpu()
    return {"workers": workers, "wall": wall, "parent_cpu": parent_cpu, "workers_cpu": kids_cpu,
            "machine_busy": busy1 - busy0, "machine_steal": steal1 - steal0,
            "before_first_point": first_begin - t0, "after_last_point": t0 + wall - last_end,
            "points_span": last_end - first_begin, "worker_processes": list(seen.values()),
            "points": pts, "load": os.getloadavg()[0]}


def _list(rows: list, key: str) -> str:
    return ", ".join(f"{x[key]:.2f}" for x in rows)


def phases_report(res: dict) -> str:
    """The per-point phases (wall and CPU, first point of each worker apart) and the sweep's
    serial parts, for each number of workers in ``res``."""
    ws = list(res)
    names = ["ensure_fmus", "load", "instantiate", "initialise", "stepping", "terminate+free", "evaluate"]
    lines = ["per point, mean over the points after each worker's first (the first point in brackets) [s]:",
             f"{'':<16}" + "".join(f"{w + ' w wall':>14}{w + ' w CPU':>12}{'(first CPU)':>12}" for w in ws)]
    for n in names + ["collect", "whole point"]:
        row = f"{n:<16}"
        for w in ws:
            pts = res[w]["points"]
            key, ckey = ("wall", "cpu") if n == "whole point" else (n, n + "_cpu")
            rest = [p for p in pts if not p["first"]] or pts
            first = [p for p in pts if p["first"]]
            row += f"{statistics.mean(p[key] for p in rest):>14.4f}"
            if ckey in pts[0]:
                row += f"{statistics.mean(p[ckey] for p in rest):>12.4f}{statistics.mean(p[ckey] for p in first):>12.3f}"
            else:
                row += f"{'':>12}{'':>12}"
        lines.append(row)
    n_cores = os.cpu_count() or 1
    for w in ws:
        r = res[w]
        pts = r["points"]
        share = sum(p["cpu"] for p in pts) / sum(p["wall"] for p in pts)
        others = max(0.0, r["machine_busy"] - r["parent_cpu"] - r["workers_cpu"])
        wp = r["worker_processes"]
        lines.append(
            f"{w} worker(s): sweep wall {r['wall']:.2f} s (load {r['load']:.1f}). Before the first point "
            f"{r['before_first_point']:.2f} s (workers created at "
            f"{_list(wp, 'created_after_start')} s, their first point at "
            f"{_list(wp, 'first_point_after_start')} s, CPU before it "
            f"{_list(wp, 'cpu_before_first_point')} s; the imports ("
            f"{wp[0]['imports']['cpu']:.2f} s CPU) ran {'in each worker' if wp[0]['imports_in_worker'] else 'once, in the fork server'}). "
            f"Points {r['points_span']:.2f} s. After the last point {r['after_last_point']:.2f} s "
            f"(sweep.csv, the map, the pool's shut-down). CPU: parent {r['parent_cpu']:.2f} s, workers "
            f"{r['workers_cpu']:.2f} s. A point got {share:.2f} of a core (its CPU / wall). Other processes "
            f"used {others:.2f} of the {n_cores} x {r['wall']:.2f} core-seconds ({others / r['wall']:.2f} cores "
            f"on average); steal {r['machine_steal']:.2f} s")
    if "1" in res and "2" in res:
        lines.append(f"speed-up 1w/2w: {res['1']['wall'] / res['2']['wall']:.2f}x (sweep wall); the points' span "
                     f"alone {res['1']['points_span'] / res['2']['points_span']:.2f}x")
    return "\n".join(lines)


def phases(json_out: Path | None, olds: list, repeat: int) -> int:
    """``--phases``: this checkout (and each ``--old``, alternating), 1 then 2 workers."""
    tmp = Path(tempfile.mkdtemp(prefix="flexfmu_userpaths_"))
    out = {}
    try:
        trees = {o: _tree(o, tmp) for o in olds}
        trees["new"] = HERE
        for s, tree in trees.items():
            if s != "new":
                _say(f"building the FMUs of {s}")
                why = warm(tree)
                if why:
                    sys.exit(f"bench_user_paths: the FMUs of {s} do not build: {why}")
        for i in range(repeat):
            for s, tree in trees.items():
                res = {}
                for w in (1, 2):
                    _say(f"--phases round {i + 1}/{repeat}: {s}, sweep of {SWEEP_POINTS} points on {w} worker(s) "
                         f"(load {os.getloadavg()[0]:.1f})")
                    env = dict(os.environ, **{PHASES_ENV: "1"}, PYTHONPATH=str(tree / "src"))
                    r = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child-phases", str(w),
                                        str(tmp / f"p{w}_{i}_{len(out)}")], env=env, cwd=tree,
                                       capture_output=True, text=True)
                    if r.returncode != 0:
                        sys.exit(f"bench_user_paths: --phases of {s} on {w} worker(s) failed: "
                                 f"{(r.stderr.strip().splitlines() or [''])[-1]}")
                    res[str(w)] = json.loads([x for x in r.stdout.splitlines() if x.startswith("PHASES ")][-1][7:])
                out[f"{s} round {i + 1}"] = res
                print(f"== {s}, round {i + 1}\n" + phases_report(res), flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if json_out:
        json_out.write_text(json.dumps(out, indent=1) + "\n")
    return 0


def worker_cpu(repeat: int) -> int:
    """``--worker-cpu``: a worker's own CPU before its first point and for its first two points
    (traj3, 0.5 s), a spawned worker (the pool before) against one forked from the server
    (``runner.make_pool``), alternating in this process ``--repeat`` times (at least 3)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from flexfmu.cosim.scenario import Options, configure
    from flexfmu.sweep import runner
    from flexfmu.sweep.axes import check_axes, parse_axis

    s = configure("traj3", Options(stop=0.5))
    paths = check_axes(s, [parse_axis("airframe.K=83.9")], None)
    task = runner.Task(0, s, [("airframe", "K", 83.9)], {k: str(p) for k, p in paths.items()})
    for k, v in runner.CHILD_ENV.items():
        os.environ.setdefault(k, v)
    cpu = "__import__('time').process_time()"
    rows = {"spawn": [], "fork server": []}
    for i in range(max(3, repeat)):
        for kind in rows:
            ex = (ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"), initializer=runner.worker_init,
                                      initargs=(os.getpid(),)) if kind == "spawn" else runner.make_pool(1))
            try:
                ex.submit(eval, "1").result()           # up (the fork server: its imports done)
                c0 = ex.submit(eval, cpu).result()
                ex.submit(runner.run_point, task).result()
                c1 = ex.submit(eval, cpu).result()
                ex.submit(runner.run_point, task).result()
                c2 = ex.submit(eval, cpu).result()
            finally:
                ex.shutdown()
            rows[kind].append((c0, c1 - c0, c2 - c1))
            _say(f"--worker-cpu {i + 1}: {kind}: {c0:.3f} / {c1 - c0:.3f} / {c2 - c1:.3f} s "
                 f"(load {os.getloadavg()[0]:.1f})")
    print(f"{'worker CPU [s], median':<24}{'before point 1':>16}{'point 1':>10}{'point 2':>10}{'start + extra of point 1':>26}")
    for kind, v in rows.items():
        med = [statistics.median(x[j] for x in v) for j in range(3)]
        print(f"{kind:<24}{med[0]:>16.3f}{med[1]:>10.3f}{med[2]:>10.3f}{med[0] + med[1] - med[2]:>26.3f}")
    return 0


def observer(olds: list, repeat: int, samples: int) -> int:
    """``--observer``: :func:`flexfmu.sensing.thrust_observer.observe` over the worked example's
    flight (its v1, v2, IMU; the first ``samples`` rows), this checkout's module against each old
    commit's ``thrust_observer.py`` (loaded beside this checkout's other modules: only that file
    differs), alternating in this process; CPU per step, the median ratio new / old, and whether
    the outputs are the same bit for bit."""
    import importlib.util

    import numpy as np

    from flexfmu.sensing import thrust_observer as new

    tmp = Path(tempfile.mkdtemp(prefix="flexfmu_observer_"))
    try:
        csv_path = record(HERE, tmp)
        d = np.genfromtxt(csv_path, delimiter=",", names=True)
        cols = [d[k][:samples] for k in ("v1", "v2", "acc_x", "acc_z", "gyro")]
        sides = {"new": new}
        for o in olds:
            src = subprocess.run(["git", "-C", str(HERE), "show", f"{o}:src/flexfmu/sensing/thrust_observer.py"],
                                 capture_output=True, text=True)
            if src.returncode != 0:
                sys.exit(f"bench_user_paths: --observer: no thrust_observer.py at {o}: {src.stderr.strip()}")
            f = tmp / f"thrust_observer_{o}.py"
            f.write_text(src.stdout)
            spec = importlib.util.spec_from_file_location(f"_observer_{o}", f)
            mod = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = mod
            spec.loader.exec_module(mod)
            sides[o] = mod
        cpu = {s: [] for s in sides}
        out = {}
        for i in range(repeat):
            for s, mod in reversed(list(sides.items())):
                c0 = time.process_time()
                out[s] = np.array(mod.observe(*cols, 1e-3, mod.ThrustObserverParams(), with_payload=True))
                cpu[s].append(time.process_time() - c0)
                _say(f"--observer round {i + 1}/{repeat}: {s} {cpu[s][-1]:.3f} s CPU (load {os.getloadavg()[0]:.1f})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n = samples - 1
    print(f"observe() over {samples} samples of the worked example's flight, CPU per step (best of {repeat}):")
    for s in sides:
        line = f"  {s:<12} {1e6 * min(cpu[s]) / n:8.1f} us"
        if s != "new":
            ratio = statistics.median(a / b for a, b in zip(cpu["new"], cpu[s]))
            same = np.array_equal(out["new"], out[s])
            line += (f"   new / {s} {ratio:.3f} (median of the rounds); outputs "
                     + ("the same bit for bit" if same else
                        f"differ by up to {float(np.max(np.abs(out['new'] - out[s]))):.3g}"))
        print(line)
    return 0


# -- main -----------------------------------------------------------------------------------------

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n", 2)[2],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--old", action="append", metavar="COMMIT_OR_FOLDER",
                    help="old code to compare with (repeatable; default 3839341)")
    ap.add_argument("--repeat", type=int, default=1, help="rounds (default 1)")
    ap.add_argument("--only", action="append", choices=list(PATHS),
                    help="measure only these paths (repeatable; default all)")
    ap.add_argument("--chapter6-quick", action="store_true", help="chapter6.py --quick (4 bisection steps)")
    ap.add_argument("--phases", action="store_true", help="what limits the sweep on 2 workers (this checkout and each --old)")
    ap.add_argument("--worker-cpu", action="store_true",
                    help="a spawned worker's own CPU against a forked one's (this checkout, this process)")
    ap.add_argument("--observer", action="store_true",
                    help="the thrust observer's observe() of this checkout against each --old (this process)")
    ap.add_argument("--samples", type=int, default=3000, help="--observer: rows of the flight (default 3000)")
    ap.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    ap.add_argument("--child-phases", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child_phases:
        print("PHASES " + json.dumps(child_phases(int(args.child_phases[0]), Path(args.child_phases[1]))))
        return 0
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    print(f"load average at start: {os.getloadavg()}", flush=True)
    if args.worker_cpu:
        rc = worker_cpu(args.repeat)
        print(f"load average at end: {os.getloadavg()}")
        return rc
    if args.observer:
        rc = observer(args.old or ["c0dd44b"], max(args.repeat, 1), args.samples)
        print(f"load average at end: {os.getloadavg()}")
        return rc
    if args.phases:
        rc = phases(args.json, args.old or [], args.repeat)
        print(f"load average at end: {os.getloadavg()}")
        return rc
    paths = args.only or list(PATHS)
    olds = args.old or ["3839341"]
    tmp = Path(tempfile.mkdtemp(prefix="flexfmu_userpaths_"))
    try:
        trees = {o: _tree(o, tmp) for o in olds}
        trees["new"] = _tree(str(HERE), tmp)
        sides = list(trees)
        broken = {}
        for s, tree in trees.items():
            _say(f"building the FMUs of {s}")
            why = warm(tree)
            if why:
                broken[s] = f"its FMUs do not build ({why})"
        ctx = {"chapter6_quick": args.chapter6_quick}
        if "diagnose" in paths:
            _say("recording the worked example's flight (this checkout)")
            ctx["flight"] = record(trees["new"], tmp)
        rounds = []
        for i in range(args.repeat):
            this = {s: {} for s in sides}
            for p in paths:
                for s in sides:
                    if s in broken:
                        this[s][f"n/a {p}"] = broken[s]
                        continue
                    _say(f"round {i + 1}/{args.repeat}: {p} on {s} (load {os.getloadavg()[0]:.1f})")
                    work = tmp / f"work_{sides.index(s)}"
                    work.mkdir(exist_ok=True)
                    got = PATHS[p](trees[s], work, ctx)
                    if "n/a" in got:
                        this[s][f"n/a {p}"] = got["n/a"]
                        _say(f"  {p} on {s}: n/a ({got['n/a']})")
                    else:
                        this[s].update(got)
                        _say("  " + ", ".join(f"{k} {v:.2f} s" for k, v in got.items()))
            rounds.append(this)
        agree = chapter6_agreement(ctx, trees)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(table(sides, rounds, paths))
    if agree:
        print(agree)
    print(f"load average at end: {os.getloadavg()}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"rounds": rounds, "sides": sides}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
