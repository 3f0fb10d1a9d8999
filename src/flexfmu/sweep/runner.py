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
  :func:`flexfmu.analysis.flight.converged`, the craft within 1 cm of the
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

* ``workers = N >= 1``: a pool of N processes (``spawn``, one BLAS thread
  each); this process never loads an FMU;
* ``workers = 0``: in this process (debugging);
* ``scheduler = "tcp://host:8786"`` (or a ``dask.distributed.Client``): the
  points are tasks on a Dask distributed cluster. Its workers need this
  package installed (``pip install -e '.[cluster]'``); a worker that cannot
  see ``DIR/fmus`` (no shared file system) builds its own FMUs into its
  ``build/fmus`` (under a file lock).

The parent builds the FMUs (:func:`flexfmu.fmu.build.fmu_path`, default
``build/fmus``) and copies them into ``DIR/fmus`` once; every point, and a
resumed sweep, runs those copies, so a rebuild of ``build/fmus`` during the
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
from itertools import product
from pathlib import Path

from flexfmu import _checks
from flexfmu.errors import FlexError, SimulationError

AXIS_HELP = ("INSTANCE.PARAMETER=START:STOP:N[:lin|log] or INSTANCE.PARAMETER=V1,V2,...")
RESULT_COLUMNS = ("status", "converged", "final_error_m", "max_abs_beta_rad", "wall_time_s",
                  "error")
STATUSES = ("converged", "not converged", "diverged", "ok", "error")

#: the thesis' two stability statements (6.2) and this project's limits (chapter 6, README)
THESIS_POINTS = {"thesis: converges at K = 0.4 (c = 0.606)": (0.4, 0.606),
                 "thesis: converges at c = 0.18 (K = 83.9)": (83.9, 0.18)}
PROJECT_LIMITS = {"flexfmu: lowest K = 1.71 (c = 0.606)": (1.71, 0.606),
                  "flexfmu: lowest c = 0.0017 (K = 83.9)": (83.9, 0.0017)}


# -- axes ---------------------------------------------------------------------

@dataclass
class Axis:
    """One swept parameter: ``instance.name`` over ``values``."""

    instance: str
    name: str
    values: list
    log: bool = False
    spec: str = ""

    @property
    def key(self) -> str:
        return f"{self.instance}.{self.name}"


def parse_axis(text: str) -> Axis:
    """Parse ``INSTANCE.PARAMETER=SPEC`` (module docstring); errors are one-line FlexErrors."""
    import numpy as np

    where = f"--param {text}"
    key, eq, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not eq or not spec:
        raise FlexError(f"{where}: give {AXIS_HELP}")
    inst, dot, name = key.partition(".")
    if not dot or not inst or not name or "." in name:
        raise FlexError(f"{where}: {key!r} is not INSTANCE.PARAMETER (e.g. airframe.K)")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) not in (3, 4):
            raise FlexError(f"{where}: a range is START:STOP:N[:lin|log], got {spec!r}")
        start, stop = _checks.parse_number(parts[0], where), _checks.parse_number(parts[1], where)
        try:
            n = int(parts[2])
        except ValueError:
            raise FlexError(f"{where}: N = {parts[2]!r} is not a whole number") from None
        scale = parts[3].strip().lower() if len(parts) == 4 else "lin"
        if scale not in ("lin", "log"):
            raise FlexError(f"{where}: scale {parts[3]!r}: use lin or log")
        if n < 1:
            raise FlexError(f"{where}: N = {n} must be at least 1")
        if n > 1 and start == stop:
            raise FlexError(f"{where}: START = STOP = {start:g} with N = {n}")
        if scale == "log":
            if start <= 0 or stop <= 0:
                raise FlexError(f"{where}: a log range needs START and STOP > 0")
            vals = np.logspace(math.log10(start), math.log10(stop), n)
            vals[0], vals[-1] = start, stop          # exact end points
        else:
            vals = np.linspace(start, stop, n)
        values = [float(v) for v in vals]
        log = scale == "log"
    else:
        values = [_checks.parse_number(v.strip(), where) for v in spec.split(",") if v.strip()]
        if not values:
            raise FlexError(f"{where}: empty list")
        log = False
    if len(set(values)) != len(values):
        raise FlexError(f"{where}: repeated values")
    return Axis(inst, name, values, log, spec)


def check_axes(s, axes: list[Axis], fmu_dir: Path | None = None) -> dict:
    """Check every axis names a Real (or Integer) parameter of a component of
    ``s``; returns ``instance -> resolved FMU path`` (FMUs built on demand)."""
    from fmpy import read_model_description

    from flexfmu.fmu.build import fmu_path

    if not axes:
        raise FlexError("give at least one --param " + AXIS_HELP)
    seen = set()
    for a in axes:
        if a.key in seen:
            raise FlexError(f"--param {a.key}: given twice")
        seen.add(a.key)
        if a.instance not in s.components:
            raise FlexError(f"--param {a.key}: {s.label} has no component {a.instance!r} "
                            f"(have {', '.join(s.components)})")
    paths, mds = {}, {}
    for inst, comp in s.components.items():
        p = fmu_path(comp.fmu, fmu_dir, s.base).resolve()
        paths[inst] = p
        if p not in mds:
            mds[p] = {v.name: v for v in read_model_description(str(p), validate=False).modelVariables}
    for a in axes:
        p = paths[a.instance]
        v = mds[p].get(a.name)
        if v is None:
            params = sorted(n for n, x in mds[p].items() if x.causality == "parameter")
            raise FlexError(f"--param {a.key}: {p.name} has no variable {a.name!r} "
                            f"(parameters: {', '.join(params)})")
        if v.causality not in ("parameter", "input"):
            art = "an" if v.causality[0] in "aeiou" else "a"
            raise FlexError(f"--param {a.key}: {a.name!r} is {art} {v.causality}, not a parameter")
        if v.type not in ("Real", "Integer"):
            raise FlexError(f"--param {a.key}: {a.name!r} is a {v.type}; only numbers are swept")
    return paths


def grid(axes: list[Axis]) -> list[tuple]:
    """Every point of the sweep: a tuple of values, one per axis, last axis fastest."""
    return list(product(*(a.values for a in axes)))


def _fmt(v: float) -> str:
    return repr(float(v))


def _point_key(values) -> tuple:
    return tuple(_fmt(v) for v in values)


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

        from flexfmu.fmu.build import default_out, build_one

        out = Path(task.fmu_dir) if task.fmu_dir else default_out()
        out.mkdir(parents=True, exist_ok=True)
        with open(out / ".flexfmu-build.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            for comp in missing:
                comp.fmu = str(build_one(comp.fmu, out))
    return s


#: environment of the pool's worker processes: one BLAS thread each (the models are
#: scalar Python; N processes x M BLAS threads would only oversubscribe the cores)
_CHILD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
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

    from flexfmu.analysis import flight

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
        return _fmt(v)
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
    return {"system": s.label, "axes": {a.key: [_fmt(v) for v in a.values] for a in axes},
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
    runs these files, so a rebuild of ``build/fmus`` meanwhile changes nothing."""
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


def _worker_init(parent: int) -> None:
    """Pool worker set-up: Ctrl-C is the parent's to handle; end this process if
    the parent dies (a killed sweep leaves no orphans); quiet exit (above)."""
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _install_quiet_exit()

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(3)
            time.sleep(0.5)
    threading.Thread(target=watch, name="flexfmu-parent-watch", daemon=True).start()


def _execute_pool(tasks, workers):
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context("spawn")
    saved = {k: os.environ.get(k) for k in _CHILD_ENV}
    for k, v in _CHILD_ENV.items():          # read by numpy's BLAS as the children import it
        os.environ.setdefault(k, v)
    ex = ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=ctx,
                             initializer=_worker_init, initargs=(os.getpid(),))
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
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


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

_COLOURS = {"converged": "#2ca02c", "ok": "#2ca02c", "not converged": "#ff7f0e",
            "diverged": "#d62728", "error": "#7f7f7f"}


def _edges(values, log):
    import numpy as np

    v = np.asarray(sorted(values), dtype=float)
    if len(v) == 1:
        return (np.array([v[0] / 1.5, v[0] * 1.5]) if log and v[0] > 0
                else np.array([v[0] - 0.5, v[0] + 0.5]))
    if log and v[0] > 0:
        lv = np.log10(v)
        mid = (lv[1:] + lv[:-1]) / 2
        return 10 ** np.concatenate([[lv[0] - (mid[0] - lv[0])], mid, [lv[-1] + (lv[-1] - mid[-1])]])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _widen(ax, which: str, v: float, log: bool) -> None:
    """Widen a log axis to show a mark up to a decade outside the swept range."""
    lo, hi = ax.get_xlim() if which == "x" else ax.get_ylim()
    if not log or lo <= v <= hi or v <= 0 or not (lo / 10 <= v <= hi * 10):
        return
    lo, hi = min(lo, v / 1.3), max(hi, v * 1.3)
    (ax.set_xlim if which == "x" else ax.set_ylim)(lo, hi)


def plot_map(rows, axes, path: Path, title: str = "") -> Path:
    """Heatmap of the first two axes (the first on x): green converged (or ran,
    for a non-flight system), orange flew but did not converge, red diverged,
    grey error, white not run. With more axes each cell shows the fraction of
    converged points over the others. For K x c of the flexible airframe the
    thesis' two points and the project's limits are marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import ListedColormap

    ax_x = axes[0]
    ax_y = axes[1] if len(axes) > 1 else None
    xs = sorted(ax_x.values)
    ys = sorted(ax_y.values) if ax_y else [0.0]
    xi = {_fmt(v): i for i, v in enumerate(xs)}
    yi = {_fmt(v): i for i, v in enumerate(ys)}
    cats = list(_COLOURS)
    good = np.zeros((len(ys), len(xs)))
    total = np.zeros((len(ys), len(xs)))
    cat = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        i = xi[_fmt(float(r[ax_x.key]))]
        j = yi[_fmt(float(r[ax_y.key]))] if ax_y else 0
        total[j, i] += 1
        good[j, i] += r["status"] in ("converged", "ok")
        cat[j, i] = cats.index(r["status"])
    fig, ax = plt.subplots(figsize=(7.5, 5.6) if ax_y else (7.5, 2.6), constrained_layout=True)
    ex, ey = _edges(xs, ax_x.log), _edges(ys, ax_y.log if ax_y else False)
    if len(axes) > 2:
        frac = np.where(total > 0, good / np.maximum(total, 1), np.nan)
        m = ax.pcolormesh(ex, ey, frac, cmap="RdYlGn", vmin=0, vmax=1, shading="flat")
        fig.colorbar(m, ax=ax, label=f"fraction converged over {', '.join(a.key for a in axes[2:])}")
    else:
        cmap = ListedColormap([_COLOURS[c] for c in cats])
        ax.pcolormesh(ex, ey, np.ma.masked_invalid(cat), cmap=cmap, vmin=-0.5,
                      vmax=len(cats) - 0.5, shading="flat", edgecolors="white", linewidth=0.3)
        from matplotlib.patches import Patch

        present = sorted({r["status"] for r in rows}, key=cats.index)
        handles = [Patch(color=_COLOURS[c], label=c) for c in present]
    if ax_x.log:
        ax.set_xscale("log")
    if ax_y and ax_y.log:
        ax.set_yscale("log")
    ax.set_xlim(ex[0], ex[-1])
    ax.set_ylim(ey[0], ey[-1])
    ax.set_xlabel(ax_x.key)
    if ax_y:
        ax.set_ylabel(ax_y.key)
    else:
        ax.set_yticks([])
    keys = [a.key for a in axes[:2]]
    if keys in (["airframe.K", "airframe.c"], ["airframe.c", "airframe.K"]):
        flip = keys[0] == "airframe.c"
        for labels, style in ((THESIS_POINTS, dict(marker="*", s=200, c="k")),
                              (PROJECT_LIMITS, dict(marker="o", s=70, facecolors="none",
                                                    edgecolors="k", linewidths=1.6))):
            for k, (K, c) in labels.items():
                x, y = (c, K) if flip else (K, c)
                _widen(ax, "x", x, ax_x.log)
                _widen(ax, "y", y, ax_y.log)
                ax.scatter([x], [y], zorder=5, **style)
                short = k.split(": ")[1].split(" (")[0].replace("converges at ", "")
                who = "thesis" if labels is THESIS_POINTS else "flexfmu"
                ax.annotate(f"{who}: {short}", (x, y), textcoords="offset points",
                            xytext=(7, 6 if labels is THESIS_POINTS else -11), fontsize=7.5,
                            zorder=6, annotation_clip=True)
        from matplotlib.lines import Line2D

        extra = [Line2D([], [], marker="*", color="k", ls="", ms=11,
                        label="thesis: converges (6.2)"),
                 Line2D([], [], marker="o", color="k", mfc="none", ls="",
                        label="flexfmu: lowest converging\n(chapter 6 bisection)")]
    else:
        extra = []
    if len(axes) <= 2:
        ax.legend(handles=handles + extra, loc="upper left", bbox_to_anchor=(1.01, 1),
                  fontsize=8, frameon=False)
    elif extra:
        ax.legend(handles=extra, loc="lower right", fontsize=8)
    n_run = int(total.sum())
    ax.set_title(f"{title}\n{n_run} of {len(xs) * len(ys) if len(axes) <= 2 else len(rows)} "
                 f"points", fontsize=9)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
