"""Parameter sweeps: run a system over a grid of parameter values, on local
cores or on a Dask cluster, resumable, with a stability map.

A sweep axis is ``INSTANCE.PARAMETER=SPEC`` (:func:`parse_axis`):

* ``START:STOP:N`` or ``START:STOP:N:lin`` -- N values evenly spaced from START to STOP;
* ``START:STOP:N:log``                    -- N values evenly spaced in log10 (START, STOP > 0);
* ``V1,V2,V3``                            -- an explicit list (one value is a list of one).

The grid is the Cartesian product of the axes, in the order given (the last
axis varies fastest). Each point is one co-simulation on the project's
master (:func:`flexfmu.cosim.master.simulate`) of the system with those
parameters set on top of the system file's; :func:`run_point` turns it into
one row:

``index, <one column per axis>, status, converged, final_error_m,
max_abs_beta_rad, wall_time_s, error``

* ``status`` (an ``error`` point, e.g. a missing FMU, runs again on resume):
  ``converged`` / ``not converged`` (a flight system:
  :func:`flexfmu.analysis.flight_metrics.converged`, the craft within 1 cm of the
  end of the trajectory over the last second), ``diverged`` (the run
  stopped with a :class:`~flexfmu.errors.SimulationError`: an FMU failed or
  an output was not finite; the message is in ``error``), ``ok`` (a system
  that is not a flight, e.g. the bench) or ``error`` (anything else);
* ``final_error_m``: distance of (x, z) to the reference (x_ref, z_ref) at
  the last communication point (flight systems);
* ``max_abs_beta_rad``: largest |value| of every recorded column whose name
  starts with ``beta`` (the hinge angles).

Rows are appended to ``DIR/points.csv`` (flushed) as points finish, in the
order they finish; a sweep run again into the same DIR skips the points
already there, so an interrupted sweep resumes (``DIR/sweep.json`` holds the
sweep's definition, and a different sweep into the same DIR is refused). At
the end ``DIR/sweep.csv`` holds every point sorted by index and
``DIR/stability_map.png`` the map of the first two axes (:func:`plot_map`).

Where the points run:

* ``workers = N >= 1``: a pool of N processes (one BLAS thread each); this
  process never loads an FMU. On Linux (and wherever ``forkserver`` exists)
  the workers are forked from one server process that imported the master
  and the FMUs' model modules (:data:`PRELOAD`: numpy, scipy, fmpy, the
  physics) once, so a worker's first point does not pay those imports again
  (about 1.3 s of CPU per worker otherwise); elsewhere they are ``spawn``-ed;
* ``workers = 0``: in this process (debugging);
* ``scheduler = "tcp://host:8786"`` (or a ``dask.distributed.Client``): the
  points are tasks on a Dask distributed cluster. Its workers need this
  package installed (``pip install -e '.[cluster]'``); a worker that cannot
  see ``DIR/fmus`` (no shared file system) builds its own FMUs into its
  FMU cache (keyed by the code's hash, written atomically).

The parent builds the FMUs (:func:`flexfmu.fmu.build.fmu_path`, default
the FMU cache) and copies them into ``DIR/fmus`` once; every point, and a
resumed sweep, runs those copies, so a rebuild of the FMUs during the
sweep (an edited source) neither races the workers nor mixes two model
versions in one sweep. Delete ``DIR/fmus`` to resume with rebuilt FMUs. Run workers with one thread each (``--nthreads 1``): the
  FMUs run Python code, so threads of one process share one GIL.
"""
from __future__ import annotations

import csv
import json
import math
import os
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from flexfmu.errors import FlexError, SimulationError
from flexfmu.sweep.axes import Axis, check_axes, grid, parse_axis, value_key
from flexfmu.sweep.stability_map import plot_map

RESULT_COLUMNS = ("status", "converged", "final_error_m", "max_abs_beta_rad", "wall_time_s",
                  "error")
STATUSES = ("converged", "not converged", "diverged", "ok", "error")



# -- axes ---------------------------------------------------------------------











def _point_key(values) -> tuple:
    return tuple(value_key(v) for v in values)


# -- one point ------------------------------------------------------------------

@dataclass
class Task:
    """What a worker needs for one point (picklable)."""

    index: int
    system: object                  # flexfmu.cosim.system.System, parameters not yet applied
    assignments: list               # [(instance, parameter, value)]
    fmu_paths: dict                 # instance -> FMU file the parent resolved (str)
    fmu_dir: str | None = None      # where a worker builds FMUs it cannot see
    extra: dict = field(default_factory=dict)


def _ensure_fmus(task: Task):
    """Point every component at the parent's FMU file if this machine has it,
    else build it here (file lock: one build per FMU and machine)."""
    s = task.system.copy()
    missing = []
    for inst, comp in s.components.items():
        p = task.fmu_paths.get(inst)
        if p and Path(p).exists():
            comp.fmu = str(p)
        elif not comp.fmu.endswith(".fmu"):
            missing.append(comp)
    if missing:
        import fcntl

        from flexfmu.fmu.build import build_one, default_out

        out = Path(task.fmu_dir) if task.fmu_dir else default_out()
        out.mkdir(parents=True, exist_ok=True)
        with open(out / ".flexfmu-build.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            for comp in missing:
                comp.fmu = str(build_one(comp.fmu, out))
    return s


#: environment of the pool's worker processes: one BLAS thread each (the models are
#: scalar Python; N processes x M BLAS threads would only oversubscribe the cores)
CHILD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
_QUIET_EXIT = []


def _install_quiet_exit():
    """In a worker process: end it with ``os._exit`` once Python's own atexit work
    is done. A process that ran several co-simulations sometimes aborts in the C
    library teardown after Python has finished ("corrupted double-linked list",
    from OpenBLAS' thread shutdown in ``_dl_fini``); the rows are already
    delivered by then, so skipping that teardown loses nothing."""
    if _QUIET_EXIT:
        return
    import atexit

    def _exit():
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(0)
    atexit.register(_exit)
    _QUIET_EXIT.append(_exit)


def evaluate(result) -> dict:
    """status, converged, final_error_m, max_abs_beta_rad of one finished run."""
    import numpy as np

    from flexfmu.analysis import flight_metrics as flight

    cols = result.columns
    row = {"status": "ok", "converged": "", "final_error_m": "", "max_abs_beta_rad": ""}
    betas = [np.max(np.abs(cols[c])) for c in cols if c.startswith("beta")]
    if betas:
        row["max_abs_beta_rad"] = float(max(betas))
    if all(k in cols for k in ("x", "z")):
        if "x_ref" in cols and "z_ref" in cols:
            row["final_error_m"] = float(math.hypot(cols["x"][-1] - cols["x_ref"][-1],
                                                    cols["z"][-1] - cols["z_ref"][-1]))
        if "trajectory" in result.system.components and "phi" in cols:
            ok = flight.converged(result)
            row["converged"] = "yes" if ok else "no"
            row["status"] = "converged" if ok else "not converged"
    return row


def run_point(task: Task) -> dict:
    """Simulate one point; returns its row (never raises for a failed run)."""
    from flexfmu.cosim import master

    t0 = time.perf_counter()
    if task.extra.get("quiet_exit"):
        _install_quiet_exit()
    row = {"index": task.index}
    for inst, name, v in task.assignments:
        row[f"{inst}.{name}"] = v
    try:
        s = _ensure_fmus(task)
        for inst, name, v in task.assignments:
            s.set_parameter(inst, name, v)
        res = master.simulate(s)
        row.update(evaluate(res))
        row["error"] = ""
    except SimulationError as exc:
        row.update(status="diverged", converged="no" if "trajectory" in task.system.components
                   else "", final_error_m="", max_abs_beta_rad="", error=str(exc))
    except Exception as exc:   # a worker must report, not die
        msg = f"{type(exc).__name__}: {exc}" if not isinstance(exc, FlexError) else str(exc)
        row.update(status="error", converged="", final_error_m="", max_abs_beta_rad="",
                   error=" ".join(msg.split()) or traceback.format_exc(limit=1))
    row["wall_time_s"] = time.perf_counter() - t0
    return row


# -- files ----------------------------------------------------------------------

def _columns(axes) -> list[str]:
    return ["index"] + [a.key for a in axes] + list(RESULT_COLUMNS)


def _cell(v) -> str:
    if isinstance(v, float):
        return value_key(v)
    return str(v)


def read_points(path: Path, axes: list[Axis]) -> dict:
    """Rows of an existing points.csv, keyed by point; a torn last line
    (a sweep killed while writing) and unknown rows are dropped."""
    if not path.exists():
        return {}
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    if not lines:
        return {}
    header = next(csv.reader([lines[0]]))
    want = _columns(axes)
    if header != want:
        raise FlexError(f"{path}: columns {','.join(header)} do not match this sweep "
                        f"({','.join(want)}); use another --out")
    rows = {}
    for line in lines[1:]:
        if not line.endswith("\n"):
            break                                    # torn last line
        rec = next(csv.reader([line]), None)
        if not rec or len(rec) != len(want):
            continue
        row = dict(zip(want, rec))
        if row["status"] not in STATUSES:
            continue
        try:
            key = _point_key(float(row[a.key]) for a in axes)
        except ValueError:
            continue
        rows[key] = row
    return rows


def _repair(path: Path) -> None:
    """Cut a torn last line so that appended rows start on a line of their own."""
    if path.exists() and path.stat().st_size:
        data = path.read_bytes()
        if not data.endswith(b"\n"):
            path.write_bytes(data[:data.rfind(b"\n") + 1])


# -- the sweep ------------------------------------------------------------------

@dataclass
class SweepResult:
    out: Path
    rows: list            # every point, sorted by index (dicts of strings/numbers)
    computed: int         # points run now
    skipped: int          # points found in points.csv
    wall_time: float
    csv: Path | None = None
    map: Path | None = None

    def counts(self) -> dict:
        c = {}
        for r in self.rows:
            c[r["status"]] = c.get(r["status"], 0) + 1
        return c


def _definition(s, axes, opts) -> dict:
    return {"system": s.label, "axes": {a.key: [value_key(v) for v in a.values] for a in axes},
            "stop": s.stop, "step": s.step, "algorithm": s.algorithm,
            "components": {n: c.fmu for n, c in s.components.items()},
            "parameters": {n: {k: (v if isinstance(v, (bool, str)) else float(v))
                               for k, v in c.parameters.items()}
                           for n, c in s.components.items()},
            "options": opts}


def run_sweep(system_ref, axes: list, out: Path, *, stop=None, step=None, algorithm=None,
              airframe=None, workers: int = 1, scheduler=None, fmu_dir: Path | None = None,
              progress: bool | None = None, plot: bool = True, on_row=None) -> SweepResult:
    """Run (or resume) a sweep into ``out``; returns a :class:`SweepResult`.

    ``system_ref``: scenario name, system file or :class:`~flexfmu.cosim.system.System`;
    ``axes``: :class:`Axis` objects or ``"inst.name=SPEC"`` strings; ``stop``,
    ``step``, ``algorithm``, ``airframe`` as for ``flexfmu run``. ``workers``
    local processes, or ``scheduler`` (a Dask address or Client). ``progress``:
    a tqdm bar on stderr (None: if stderr is a terminal). ``on_row(row)`` is
    called in this process for each finished point.
    """
    from flexfmu.cosim.scenario import Options, configure

    wall0 = time.perf_counter()
    axes = [a if isinstance(a, Axis) else parse_axis(a) for a in axes]
    s = configure(system_ref, Options(airframe=airframe, stop=stop, step=step,
                                      algorithm=algorithm))
    paths = check_axes(s, axes, fmu_dir)
    if not isinstance(workers, int) or workers < 0:
        raise FlexError(f"--workers {workers}: give a whole number >= 1 (0: in this process)")
    if scheduler is None and workers > 0:    # a valid sweep: the workers' imports start now,
        _start_pool_server()                 # while this process writes and copies its files
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    definition = _definition(s, axes, {"airframe": airframe})
    dpath = out / "sweep.json"
    if dpath.exists():
        try:
            old = json.loads(dpath.read_text())
        except json.JSONDecodeError:
            old = None
        if old is not None and old != json.loads(json.dumps(definition)):
            diff = sorted(k for k in definition if old.get(k) != json.loads(json.dumps(definition[k])))
            raise FlexError(f"{out} holds a different sweep (differs in {', '.join(diff)}); "
                            f"use another --out or delete {out}")
    dpath.write_text(json.dumps(definition, indent=1) + "\n")

    paths = _snapshot(paths, out / "fmus")
    points = grid(axes)
    pcsv = out / "points.csv"
    done = read_points(pcsv, axes)
    _repair(pcsv)
    tasks = []
    for i, vals in enumerate(points):
        prev = done.get(_point_key(vals))
        if prev is not None and prev["status"] != "error":      # "error" points run again
            continue
        tasks.append(Task(i, s, [(a.instance, a.name, v) for a, v in zip(axes, vals)],
                          {k: str(p) for k, p in paths.items()},
                          str(fmu_dir) if fmu_dir else None,
                          {"quiet_exit": workers > 0 or scheduler is not None}))
    skipped = len(points) - len(tasks)
    cols = _columns(axes)
    new_file = not pcsv.exists() or pcsv.stat().st_size == 0
    from tqdm import tqdm

    bar = tqdm(total=len(points), initial=skipped, desc=f"sweep {len(points)} points",
               unit="pt", file=sys.stderr, disable=(not sys.stderr.isatty()) if progress is None
               else not progress, dynamic_ncols=True)
    computed = 0
    with open(pcsv, "a", newline="") as fh:
        w = csv.writer(fh)
        if new_file:
            w.writerow(cols)
            fh.flush()

        def emit(row):
            nonlocal computed
            w.writerow([_cell(row.get(c, "")) for c in cols])
            fh.flush()
            os.fsync(fh.fileno())
            computed += 1
            done[_point_key(row[a.key] for a in axes)] = {c: _cell(row.get(c, "")) for c in cols}
            bar.update(1)
            bar.set_postfix_str(row["status"], refresh=False)
            if on_row:
                on_row(row)

        try:
            if tasks:
                for row in _execute(tasks, workers, scheduler):
                    emit(row)
        finally:
            bar.close()
    rows = sorted((done[_point_key(v)] for v in points if _point_key(v) in done),
                  key=lambda r: int(r["index"]))
    result = SweepResult(out, rows, computed, skipped, time.perf_counter() - wall0)
    result.csv = out / "sweep.csv"
    with open(result.csv, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([r[c] for c in cols])
    if plot:
        result.map = plot_map(rows, axes, out / "stability_map.png", title=_title(s))
    return result


def _snapshot(paths: dict, dest: Path) -> dict:
    """Copy the FMUs into ``DIR/fmus`` once; every point (and a resumed sweep)
    runs these files, so a rebuild of the FMUs meanwhile changes nothing."""
    import shutil

    dest.mkdir(exist_ok=True)
    out, by_name = {}, {}
    for inst, p in paths.items():
        p = Path(p)
        if by_name.setdefault(p.name, p) != p:
            raise FlexError(f"two different FMUs named {p.name} ({by_name[p.name]} and {p})")
        target = dest / p.name
        if not target.exists():
            part = target.with_name(target.name + f".{os.getpid()}.part")
            shutil.copyfile(p, part)
            part.replace(target)
        out[inst] = target.resolve()
    return out


def _title(s) -> str:
    name = s.path.stem if s.path else "system"
    fmu = s.components["airframe"].fmu if "airframe" in s.components else ""
    return f"{name} {Path(fmu).stem}, {s.stop:g} s at h = {s.step:g} s ({s.algorithm})"


def _execute(tasks, workers, scheduler):
    """Yield rows as points finish (any order)."""
    if scheduler is not None:
        yield from _execute_dask(tasks, scheduler)
    elif workers == 0:
        for t in tasks:
            yield run_point(t)
    else:
        yield from _execute_pool(tasks, workers)


def worker_init(parent: int) -> None:
    """Pool worker set-up: Ctrl-C is the parent's to handle; end this process if
    the sweep's process dies (a killed sweep leaves no orphans: a forked worker's
    own parent is the fork server, so the watch waits on multiprocessing's
    sentinel of the process that asked for the worker, not on ``getppid``); quiet
    exit (above)."""
    import multiprocessing as mp
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _install_quiet_exit()
    owner = mp.parent_process()

    def watch():
        if owner is not None:
            owner.join()                     # returns when the sweep's process has ended
        else:                                # pragma: no cover (no sentinel: poll the pid)
            while os.getppid() == parent:
                time.sleep(0.5)
        os._exit(3)
    threading.Thread(target=watch, name="flexfmu-parent-watch", daemon=True).start()


#: modules the fork server imports once for all workers: the master, the point's evaluation
#: and the modules the FMUs' wrappers import (``fmus/*.py``), with numpy, scipy and fmpy
#: below them. A name missing here costs only time (each worker imports it on its first point).
PRELOAD = ("flexfmu.sweep.runner", "flexfmu.cosim.master", "flexfmu.analysis.flight_metrics",
           "flexfmu.fmu.flight_slaves", "flexfmu.fmu.sensing_slaves",
           "flexfmu.fmu.multirotor_slaves", "flexfmu.fmu.multirotor_flexible")


def _pool_context():
    """``forkserver`` with :data:`PRELOAD` where it exists (the fork server is one process per
    sweep process, started on the first pool and reused by later ones), else ``spawn``.
    Forking from the server is safe: it has loaded no FMU and runs no thread."""
    import multiprocessing as mp

    if "forkserver" not in mp.get_all_start_methods():   # pragma: no cover (Windows)
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["__main__", *PRELOAD])
    return ctx


def _start_pool_server() -> None:
    """Start the fork server now (its imports then overlap this process's set-up of the
    sweep), with the workers' environment (:data:`CHILD_ENV`), which it keeps."""
    if _pool_context().get_start_method() != "forkserver":     # pragma: no cover
        return
    from multiprocessing import forkserver

    saved = {k: os.environ.get(k) for k in CHILD_ENV}
    for k, v in CHILD_ENV.items():
        os.environ.setdefault(k, v)
    try:
        forkserver.ensure_running()
    finally:
        _restore(saved)


def _restore(saved: dict) -> None:
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def make_pool(workers: int):
    """The worker pool (:func:`_pool_context`, :func:`worker_init`)."""
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context(),
                               initializer=worker_init, initargs=(os.getpid(),))


def _execute_pool(tasks, workers):
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    saved = {k: os.environ.get(k) for k in CHILD_ENV}
    for k, v in CHILD_ENV.items():          # read by numpy's BLAS as the server imports it
        os.environ.setdefault(k, v)
    ex = make_pool(min(workers, len(tasks)))
    pending = {}
    it = iter(tasks)
    finished_all = False
    try:
        # keep at most 2 tasks per worker queued, so that an interrupt loses little
        for t in it:
            pending[ex.submit(run_point, t)] = t
            if len(pending) >= 2 * workers:
                break
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                t = pending.pop(f)
                try:
                    row = f.result()
                except BrokenProcessPool:
                    raise SimulationError(f"a worker process died while running point {t.index} "
                                          f"({_describe(t)}); rerun to resume") from None
                yield row
                nxt = next(it, None)
                if nxt is not None:
                    pending[ex.submit(run_point, nxt)] = nxt
        finished_all = True
    finally:
        if finished_all:
            ex.shutdown(wait=True)
        else:        # interrupted (Ctrl-C, an error): stop the running points now
            procs = list((getattr(ex, "_processes", None) or {}).values())
            ex.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
            for proc in procs:
                proc.join(5)
        _restore(saved)


def _describe(t: Task) -> str:
    return ", ".join(f"{i}.{n} = {v:g}" for i, n, v in t.assignments)


def _execute_dask(tasks, scheduler):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise FlexError("--scheduler needs dask.distributed: pip install -e '.[cluster]'") \
            from None
    own = not isinstance(scheduler, Client)
    if own:
        try:
            client = Client(scheduler, timeout=15)
        except (OSError, TimeoutError, ValueError) as exc:
            raise FlexError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    else:
        client = scheduler
    try:
        futures = client.map(run_point, tasks, pure=False, key=[
            f"flexfmu-point-{t.index}-{os.getpid()}-{time.time_ns()}" for t in tasks])
        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            client.cancel(futures)
    finally:
        if own:
            client.close()


# -- the map --------------------------------------------------------------------







