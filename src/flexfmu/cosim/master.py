"""Fixed-step co-simulation master on fmpy's ``FMU2Slave``.

:func:`simulate` runs a :class:`flexfmu.cosim.system.System`:

1. every component is instantiated from its FMU (one unzip per FMU file,
   shared by its instances), parameters (Real, Boolean, String) are set in
   initialisation mode;
2. outputs are propagated before the first step: components leave
   initialisation in execution order, each after its inputs were set from
   its sources, and a second pass refreshes the inputs of every component so
   that a feedback loop starts from initialised values;
3. each macro step from t to t + h:
   * Gauss-Seidel (default): in execution order, set a component's inputs
     from the latest outputs of its sources, step it, read its outputs;
   * Jacobi: every input is set from the outputs at t, then all step;
4. the recorded variables are sampled at every communication point.

An FMU error (status error/fatal) or a non-finite output stops the run with
a :class:`flexfmu.errors.SimulationError` naming the instance, the variable
and the time (and the FMU's own log message).
"""
from __future__ import annotations

import math
import re
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)

from flexfmu import interrupt, unpack
from flexfmu.cosim.system import System, check_variables, parameter_variables, validate
from flexfmu.errors import FlexError, SimulationError
from flexfmu.fmu.build import fmu_path

#: logger callbacks handed to FMUs stay referenced for the life of the process
_KEEP_ALIVE: list = []


@dataclass
class Result:
    """Recorded columns on the communication grid (``time`` first)."""

    columns: dict
    system: System
    wall_time: float = 0.0

    def __getitem__(self, k):
        return self.columns[k]

    @property
    def time(self):
        return self.columns["time"]

    def write_csv(self, path: Path) -> None:
        names = list(self.columns)
        data = np.column_stack([self.columns[n] for n in names])
        np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")


class _Instance:
    """One FMU instance with cached value references and ctypes buffers."""

    def __init__(self, name, path: Path, md, unzip_dir, log):
        self.name, self.path, self.md = name, path, md
        self.vars = {v.name: v for v in md.modelVariables}
        self.log = log
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip_dir,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.out_names = [v.name for v in md.modelVariables if v.causality == "output"]
        self.in_names: list[str] = []
        self.in_src: list[tuple[int, int]] = []   # (source instance index, position)
        self.values: list[float] = []

    def vr(self, var: str, what: str) -> int:
        v = self.vars.get(var)
        if v is None:
            raise FlexError(f"{what}: {self.name} ({self.path.name}) has no variable {var!r}")
        return v.valueReference

    def prepare_io(self):
        self.out_vr = (fmi2ValueReference * len(self.out_names))(
            *[self.vars[n].valueReference for n in self.out_names])
        self.out_buf = (fmi2Real * len(self.out_names))()
        self.in_vr = (fmi2ValueReference * len(self.in_names))(
            *[self.vars[n].valueReference for n in self.in_names])
        self.in_buf = (fmi2Real * len(self.in_names))()
        # the binary's ctypes functions as fmpy loaded them (argtypes set), called without
        # fmpy's per-call wrapper (its logging hook and status check, done here instead):
        # the step loop makes ~11 such calls per macro step
        raw = getattr(self.slave, "_functions", {})
        self._c = self.slave.component          # set again once instantiated
        self._do = raw.get("fmi2DoStep")
        self._get = raw.get("fmi2GetReal")
        self._set = raw.get("fmi2SetReal")
        self._n_out, self._n_in = len(self.out_names), len(self.in_names)

    def do_step(self, t: float, h: float):
        if self._do is None:                                    # pragma: no cover - other fmpy
            self.slave.fmi2DoStep(self._c, t, h, 1)
        elif (res := self._do(self._c, t, h, 1)) > 1:
            raise FMICallException(function="fmi2DoStep", status=res)

    def read(self):
        if self._n_out:
            if self._get is None:                               # pragma: no cover - other fmpy
                self.slave.fmi2GetReal(self._c, self.out_vr, self._n_out, self.out_buf)
            elif (res := self._get(self._c, self.out_vr, self._n_out, self.out_buf)) > 1:
                raise FMICallException(function="fmi2GetReal", status=res)
            self.values = self.out_buf[:]
        return self.values

    def write(self, vals):
        if self._n_in:
            self.in_buf[:] = vals
            if self._set is None:                               # pragma: no cover - other fmpy
                self.slave.fmi2SetReal(self._c, self.in_vr, self._n_in, self.in_buf)
            elif (res := self._set(self._c, self.in_vr, self._n_in, self.in_buf)) > 1:
                raise FMICallException(function="fmi2SetReal", status=res)


def _fail(inst: _Instance, what: str, t: float, exc: Exception | None = None,
          variable: str | None = None):
    """Raise a one-line SimulationError naming the instance, what failed and when,
    preferring the FMU's own message (flexfmu FMUs log "<instance>: <what> at t = ...")."""
    inst.failed = True
    if interrupt.caused(inst.log):       # Ctrl-C inside the FMU's Python: not a model failure
        raise KeyboardInterrupt
    own = [m for m in inst.log if m.startswith(f"{inst.name}: ")]
    if own:
        text = f"{inst.name} ({inst.path.name}): {own[0][len(inst.name) + 2:]}"
    else:
        msgs = [m for m in inst.log if m]
        detail = f": {msgs[-1]}" if msgs else (f": {exc}" if exc else "")
        text = f"{inst.name} ({inst.path.name}) {what} failed at t = {t:g} s{detail}"
    text = " ".join(text.split())
    if variable is None and (m := re.search(r"\b(?:output|input|parameter) (\w+) = ", text)):
        variable = m.group(1)
    raise SimulationError(text, instance=inst.name, variable=variable, time=t)


def simulate(system: System, fmu_dir: Path | None = None, progress=None,
             record_every: int = 1) -> Result:
    """Co-simulate ``system``; returns the recorded :class:`Result`.

    ``progress(fraction)`` is called now and then if given; ``record_every``
    samples every n-th communication point.
    """
    import time as _time

    wall0 = _time.perf_counter()
    validate(system)                         # a step that divides the run, a stop after start
    order = system.execution_order()
    logs: dict[str, list[str]] = {}

    def logger(component, instanceName, status, category, message):
        name = instanceName.decode("utf-8", "replace") if instanceName else "?"
        if status >= 3:  # error, fatal
            logs.setdefault(name, []).append(message.decode("utf-8", "replace"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    _KEEP_ALIVE.append((callbacks, logger))   # the FMUs hold a pointer to it
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(byref(callbacks))
    except Exception:  # pragma: no cover
        pass

    unzipped: dict[Path, tuple] = {}
    guard, guarded = interrupt.deferred(), False
    insts: dict[str, _Instance] = {}
    started: list[_Instance] = []
    try:
        for name, comp in system.components.items():
            try:
                path = fmu_path(comp.fmu, fmu_dir, system.base).resolve()
                if path not in unzipped:
                    unzipped[path] = _unzipped(path)
            except FlexError as exc:
                raise FlexError(f"{system.label}: components.{name}.fmu = {comp.fmu!r}: "
                                f"{exc}") from None
            md, d = unzipped[path]
            insts[name] = _Instance(name, path, md, d, logs.setdefault(name, []))
        # the whole system against the model descriptions, before any FMU is instantiated
        check_variables(system, {n: i.vars for n, i in insts.items()},
                        {n: i.path.name for n, i in insts.items()})
        idx = {n: i for i, n in enumerate(order)}
        # wire inputs
        for dst, dv, src, sv in system.connections:
            di, si = insts[dst], insts[src]
            di.in_names.append(dv)
            di.in_src.append((idx[src], si.out_names.index(sv)))
        rec_cols = []
        for col, (inst, var) in system.record.items():
            ins = insts[inst]
            rec_cols.append((col, idx[inst], ins.out_names.index(var)))
        seq = [insts[n] for n in order]
        for ins in seq:
            ins.prepare_io()

        t0, h = system.start, system.step
        n_steps = int(round((system.stop - system.start) / h))
        interrupt.check()
        guard.__enter__()                    # from here on a Ctrl-C never reaches an FMU's Python
        guarded = True
        # instantiate and initialise
        for ins in seq:
            try:
                ins.slave.instantiate(callbacks=callbacks, loggingOn=True)
                ins._c = ins.slave.component
                started.append(ins)
                ins.slave.setupExperiment(startTime=t0, stopTime=system.stop)
                ins.slave.enterInitializationMode()
            except (FMICallException, Exception) as exc:
                _fail(ins, "instantiation", t0, exc)
            comp = system.components[ins.name]
            pvars = parameter_variables(system, ins.name, ins.path.name, ins.vars)
            for k, v in comp.parameters.items():
                var = pvars[k]
                try:
                    if var.type == "Boolean":
                        ins.slave.setBoolean([var.valueReference], [bool(v)])
                    elif var.type == "String":
                        ins.slave.setString([var.valueReference], [str(v)])
                    else:
                        ins.slave.setReal([var.valueReference], [float(v)])
                except FMICallException as exc:
                    _fail(ins, f"setting parameter {k} = {v}", t0, exc, variable=k)

        def gather(ins):
            return [seq[i].values[j] for i, j in ins.in_src]

        for ins in seq:                      # pass 1: leave initialisation in order
            ins.write(gather(ins)) if all(seq[i].values for i, _ in ins.in_src) else None
            try:
                ins.slave.exitInitializationMode()
                ins.read()
            except FMICallException as exc:
                _fail(ins, "initialisation", t0, exc)
        for ins in seq:                      # pass 2: propagate initialised outputs
            ins.write(gather(ins))
            try:
                ins.read()
            except FMICallException as exc:
                _fail(ins, "output evaluation", t0, exc)
        _check_finite(seq, t0)

        n_rec = n_steps // record_every + 1
        rec = np.empty((n_rec, len(rec_cols) + 1))
        r = 0

        def record(t):
            nonlocal r
            row = rec[r]
            row[0] = t
            for k, (_, i, j) in enumerate(rec_cols):
                row[k + 1] = seq[i].values[j]
            r += 1

        record(t0)
        pending = interrupt.pending
        if pending():
            raise KeyboardInterrupt
        jacobi = system.algorithm == "jacobi"
        every = max(1, n_steps // 100)
        for n in range(n_steps):
            t = t0 + n * h
            if jacobi:
                inputs = [gather(ins) for ins in seq]
                for ins, vals in zip(seq, inputs):
                    ins.write(vals)
                for ins in seq:
                    try:
                        ins.do_step(t, h)
                    except FMICallException as exc:
                        _fail(ins, "doStep", t, exc)
                for ins in seq:
                    ins.read()
            else:
                for ins in seq:
                    ins.write(gather(ins))
                    try:
                        ins.do_step(t, h)
                    except FMICallException as exc:
                        _fail(ins, "doStep", t, exc)
                    ins.read()
            t_next = t0 + (n + 1) * h
            if pending():
                raise KeyboardInterrupt
            _check_finite(seq, t_next)
            if (n + 1) % record_every == 0:
                record(t_next)
            if progress and (n + 1) % every == 0:
                progress((n + 1) / n_steps)
        for ins in seq:
            try:
                ins.slave.terminate()
            except FMICallException as exc:
                _fail(ins, "terminate", system.stop, exc)
        cols = {"time": rec[:r, 0]}
        for k, (col, _, _) in enumerate(rec_cols):
            cols[col] = rec[:r, k + 1]
        return Result(cols, system, _time.perf_counter() - wall0)
    finally:
        for ins in started:
            if getattr(ins, "failed", False):
                continue       # FMI: no calls after an error/fatal status but freeInstance...
            try:
                ins.slave.freeInstance()
            except Exception:  # pragma: no cover
                pass
        if guarded:
            guard.__exit__(None, None, None)     # raises KeyboardInterrupt if one came meanwhile


#: FMU content (SHA-256) -> (model description, unzip folder), for the life of the process
_UNZIPPED: dict[str, tuple] = {}


def _unzipped(path: Path) -> tuple:
    """The FMU's model description and an unzipped copy (:mod:`flexfmu.unpack`: one folder in
    the cache per FMU content, shared by runs and processes, nothing left in /tmp).

    The FMU's shared library stays loaded after a run (fmpy does not unload
    it), so one folder per content also means one loaded copy of the library
    per process; a rebuilt FMU (new content) gets a new folder."""
    key = unpack.digest(path) if path.is_file() else None
    hit = _UNZIPPED.get(key)
    if hit is None:
        d = unpack.unpacked(path, "fmu", required="modelDescription.xml")
        try:
            md = read_model_description(str(d / "modelDescription.xml"))
        except Exception as exc:
            raise FlexError(f"{path}: modelDescription.xml cannot be read "
                            f"({' '.join(str(exc).split())})") from None
        if md.coSimulation is None:
            raise FlexError(f"{path}: not a co-simulation FMU")
        hit = _UNZIPPED[key] = (md, str(d))
    return hit


def _check_finite(seq, t):
    for ins in seq:
        if math.isfinite(sum(ins.values)):
            continue
        for name, v in zip(ins.out_names, ins.values):
            if not math.isfinite(v):
                raise SimulationError(f"{ins.name} ({ins.path.name}): output {name} = {v} "
                                      f"is not finite at t = {t:g} s",
                                      instance=ins.name, variable=name, time=t)
