"""Run a flexfmu system (or any SSP) in libcosim, DNV's Open Simulation Platform master.

libcosim (through ``libcosimpy``) is a fixed-step Jacobi master: all FMUs
step from t_n to t_n+1 in parallel worker threads, then every connected
output is copied to its input, so an input sees its source one step late.
:func:`run_libcosim` hands it an ``.ssp`` (a :class:`~flexfmu.cosim.system.System`
or a system file is exported to a temporary one first) and returns the
recorded variables on the communication grid.

What this module takes care of:

* times in libcosim are integer nanoseconds; the step must be a whole number
  of them;
* its log goes to stderr at INFO by default, so the level is set to WARNING;
* a component whose FMU file is missing aborts the whole process inside the
  C++ library instead of raising, so every FMU of the archive is checked
  (:func:`flexfmu.cosim.ssp.load_ssp`) before libcosim sees it;
* variable names come back as ``bytes``.
"""
from __future__ import annotations

import tempfile
import time as _time
from pathlib import Path

import numpy as np

from flexfmu.fmu import pythonfmu_exit
from flexfmu.cosim.system import System
from flexfmu.errors import FlexError, SimulationError

NS_PER_S = 1_000_000_000


def _ns(seconds: float, what: str) -> int:
    ns = round(seconds * NS_PER_S)
    if ns <= 0:
        raise FlexError(f"libcosim: {what} = {seconds} s must be positive")
    return ns


def record_refs(record, system: System) -> dict:
    """column -> (instance, variable) from a list of 'inst.var', a dict or None."""
    if record is None:
        return dict(system.record)
    if isinstance(record, dict):
        items = record.items()
    else:
        items = ((r, r) for r in record)
    out = {}
    for col, ref in items:
        if isinstance(ref, tuple):
            out[col] = ref
            continue
        inst, dot, var = str(ref).partition(".")
        if not dot:
            raise FlexError(f"libcosim: record {ref!r} is not of the form instance.variable")
        out[col] = (inst, var)
    return out


def run_libcosim(source, step: float | None = None, stop: float | None = None,
                 record=None, fmu_dir: Path | None = None) -> dict:
    """Co-simulate ``source`` in libcosim; returns ``{"time": ..., column: ...}`` arrays.

    ``source`` is an ``.ssp`` path, a :class:`System`, or a scenario name or
    system file (exported to a temporary ``.ssp``). ``step`` and ``stop``
    default to the system's; ``record`` is a list of ``"instance.variable"``
    (columns named alike) or a dict ``column -> "instance.variable"``, by
    default the system's record. Row 0 is the initial state at the start time
    (after libcosim's initialisation), row n the state at ``start + n * step``.
    The wall time of the run is in the key ``"_wall_time"`` (a float).
    """
    from flexfmu.cosim import ssp as _ssp
    from flexfmu.cosim.loader import load

    if isinstance(source, (str, Path)) and Path(source).suffix in (".ssp", ".ssd"):
        path = Path(source)
        system = _ssp.load_ssp(path)          # checks every FMU is in the archive
        return _run(path, system, step, stop, record)
    system = source if isinstance(source, System) else load(source)
    with tempfile.TemporaryDirectory(prefix="flexfmu_cosim_") as tmp:
        path = _ssp.export_ssp(system, Path(tmp) / "system.ssp", fmu_dir=fmu_dir)
        return _run(path, _ssp.load_ssp(path), step, stop, record)


def _run(path: Path, system: System, step, stop, record) -> dict:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    step = system.step if step is None else float(step)
    stop = system.stop if stop is None else float(stop)
    if system.start != 0.0:
        raise FlexError(f"{path}: libcosim runs here start at t = 0 (start = {system.start})")
    h_ns, stop_ns = _ns(step, "step"), _ns(stop, "stop")
    if abs(h_ns / NS_PER_S - step) > 1e-15 * max(1.0, step):
        raise FlexError(f"libcosim: step {step} s is not a whole number of nanoseconds")
    n_steps = round(stop_ns / h_ns)
    if n_steps * h_ns != stop_ns:
        raise FlexError(f"libcosim: stop {stop} s is not a whole number of steps of {step} s")
    refs = record_refs(record, system)
    for col, (inst, _) in refs.items():
        if inst not in system.components:
            raise FlexError(f"{path}: record {col}: unknown component {inst!r} "
                            f"(have {', '.join(system.components)})")

    log_output_level(CosimLogLevel.WARNING)
    pythonfmu_exit.install()                  # no abort at process exit (see there)
    wall0 = _time.perf_counter()
    try:
        execution = CosimExecution.from_ssp_file(ssp_path=str(path.resolve()), step_size=h_ns)
    except AssertionError:
        raise SimulationError(f"{path}: libcosim could not load the system (see its log above)") \
            from None
    # the default time-series buffer holds 10 000 samples and drops the oldest
    observer = CosimObserver.create_time_series(buffer_size=n_steps + 1)
    execution.add_observer(observer)
    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    wanted = []
    for col, (inst, var) in refs.items():
        if inst not in slaves:
            raise FlexError(f"{path}: libcosim has no instance {inst!r}")
        vars_ = {v.name.decode(): v for v in execution.slave_variables(slaves[inst])}
        v = vars_.get(var)
        if v is None:
            raise FlexError(f"{path}: record {col}: {inst} has no variable {var!r}")
        if CosimVariableType(v.type) != CosimVariableType.REAL:
            raise FlexError(f"{path}: record {col}: {inst}.{var} is not a Real")
        observer.start_time_series(slaves[inst], v.reference, CosimVariableType.REAL)
        wanted.append((col, slaves[inst], v.reference))
    if not execution.simulate_until(target_time=stop_ns):
        raise SimulationError(f"{path}: libcosim stopped before t = {stop} s (see its log above)")
    wall = _time.perf_counter() - wall0
    cols: dict = {}
    for col, si, vr in wanted:
        # libcosimpy trims its sample buffers by counting zero step numbers, which
        # also drops step 0; so read step 0 on its own, then steps 1..n.
        t0, s0, v0 = observer.time_series_real_samples(si, vr, from_step=0, sample_count=2)
        t1, s1, v1 = observer.time_series_real_samples(si, vr, from_step=1, sample_count=n_steps)
        times = np.array(list(t0[:1]) + list(t1), dtype=np.int64)
        steps = np.array(list(s0[:1]) + list(s1), dtype=np.int64)
        if len(steps) != n_steps + 1 or not np.array_equal(steps, np.arange(n_steps + 1)):
            raise SimulationError(f"{path}: libcosim returned steps {steps[:1]}..{steps[-1:]} "
                                  f"({len(steps)} samples) of {col}, expected 0..{n_steps}")
        if "time" not in cols:
            cols["time"] = times / NS_PER_S
        cols[col] = np.array(list(v0[:1]) + list(v1))
    execution.stop()
    del observer, execution
    cols["_wall_time"] = wall
    return cols
