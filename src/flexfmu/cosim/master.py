"""Fixed-step co-simulation master on fmpy (FMI 2.0 ``FMU2Slave``, FMI 3.0 ``FMU3Slave``).

:func:`simulate` runs a :class:`flexfmu.cosim.system.System` in the phases
FMPy's ``simulate_fmu`` has, each a function of this module:

1. :func:`load`: every component's FMU is read (one unzip per FMU file, shared
   by its instances), checked against the system and wired; nothing runs yet;
2. :func:`instantiate`: each FMU is instantiated, its experiment set up, it
   enters initialisation mode and gets its parameters (Real, Boolean, String);
3. :func:`initialise`: components leave initialisation in execution order,
   each after its inputs were set from its sources, and a second pass
   refreshes the inputs of every component so that a feedback loop starts
   from initialised values;
4. :func:`step` (:func:`step_multirate` if a component has its own step), once per
   macro step from t to t + h:
   * Gauss-Seidel (default): in execution order, set a component's inputs
     from the latest outputs of its sources, step it, read its outputs;
   * Jacobi: every input is set from the outputs at t, then all step;
   a component with its own communication step H = k h (``step = ...`` on
   the component in the system file) steps only at every k-th macro step,
   from t to t + H on the inputs of that time, and its outputs reach its
   connections and the record at t + H (held until then);
5. :class:`Recorder`: the recorded variables at every communication point;
6. :func:`terminate`, then every instantiated FMU is freed (:func:`free`),
   however the run ended (and at interpreter exit, each loaded pythonfmu
   library's teardown is run in the right order: :mod:`flexfmu.fmu.pythonfmu_exit`).

An FMU error (status error/fatal) or a non-finite output stops the run with
a :class:`flexfmu.errors.SimulationError` naming the instance, the variable
and the time (and the FMU's own log message).
"""
from __future__ import annotations

import contextlib
import math
import re
import time as _time
from ctypes import (
    CFUNCTYPE,
    POINTER,
    PYFUNCTYPE,
    byref,
    c_char,
    c_double,
    c_size_t,
    c_void_p,
    cast,
    memmove,
)
from dataclasses import dataclass
from functools import partial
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
from flexfmu.fmu import pythonfmu_exit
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


class Instance:
    """One FMU instance (FMI 2.0 or 3.0) with cached value references and ctypes buffers.

    Its published outputs (what its connections and the record see) live in the run's one
    flat list of outputs (``flat[lo:hi]``, :func:`load`; ``values`` is a copy of them); its
    inputs are gathered from that list in one ``operator.itemgetter`` call. A component with
    its own communication step (``every`` macro steps) reads into ``held`` when it steps and
    publishes them at the end of its step (:meth:`publish`)."""

    def __init__(self, name, path: Path, md, unzip_dir, log, every: int = 1):
        self.name, self.path, self.md, self.unzip_dir = name, path, md, unzip_dir
        self.vars = {v.name: v for v in md.modelVariables}
        self.log = log
        self.every = every
        self.fmi = 3 if md.fmiVersion.startswith("3") else 2
        kw = dict(guid=md.guid, unzipDirectory=unzip_dir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        if self.fmi == 3:
            from fmpy.fmi3 import FMU3Slave
            self.slave = FMU3Slave(**kw)
        else:
            self.slave = FMU2Slave(**kw)
        self.out_names = [v.name for v in md.modelVariables if v.causality == "output"]
        self.in_names: list[str] = []
        self.in_src: list[tuple[int, int]] = []   # (source instance index, position)
        self.flat: list[float] = []               # the run's outputs (shared by its instances)
        self.lo = self.hi = 0                     # this instance's outputs: flat[lo:hi]
        self.n_connected = None                   # outputs a connection reads: out_names[:n] (load)
        self.has_values = False                   # read at least once (initialisation)
        self.held: tuple = ()
        # doStep's time and step: one pair of c_double per run, shared by its instances (load)
        self._t, self._h = c_double(), c_double()

    @property
    def values(self) -> list[float]:
        """The published outputs (a copy of ``flat[lo:hi]``)."""
        return self.flat[self.lo:self.hi]

    def vr(self, var: str, what: str) -> int:
        v = self.vars.get(var)
        if v is None:
            raise FlexError(f"{what}: {self.name} ({self.path.name}) has no variable {var!r}")
        return v.valueReference

    def prepare_io(self, flat: list, lo: int, positions: list[int]):
        """The ctypes buffers and value references, and the instance's place in the run's flat
        list of outputs: its outputs at ``flat[lo:lo + len(out_names)]``, its inputs at the
        ``positions`` of that list (in ``in_names`` order)."""
        import operator
        import struct
        self.flat, self.lo, self.hi = flat, lo, lo + len(self.out_names)
        self.out_vr = (fmi2ValueReference * len(self.out_names))(
            *[self.vars[n].valueReference for n in self.out_names])
        self.out_buf = (fmi2Real * len(self.out_names))()
        self.in_vr = (fmi2ValueReference * len(self.in_names))(
            *[self.vars[n].valueReference for n in self.in_names])
        self.in_buf = (fmi2Real * len(self.in_names))()
        self._n_out, self._n_in = len(self.out_names), len(self.in_names)
        # the outputs a connection reads come first (load): between two recorded points of a
        # run that records every k-th point, getReal reads only those (step's ``record``)
        self._n_conn = self._n_out if self.n_connected is None else self.n_connected
        # the inputs as one tuple from the flat list (itemgetter of one index gives the value)
        if self._n_in == 1:
            one = operator.itemgetter(positions[0])
            self._gather = lambda f: (one(f),)
        elif self._n_in:
            self._gather = operator.itemgetter(*positions)
        else:
            self._gather = lambda f: ()
        # packed C doubles in (handed to setReal as its values pointer), Python floats out
        self._pack = struct.Struct(f"{self._n_in}d").pack
        self._unpack = struct.Struct(f"{self._n_out}d").unpack
        self._unpack_conn = struct.Struct(f"{self._n_conn}d").unpack_from
        # the binary's ctypes functions as fmpy loaded them (argtypes set), called without
        # fmpy's per-call wrapper (its logging hook and status check, done here instead)
        raw = getattr(self.slave, "_functions", {})
        self._c = self.slave.component          # set again once instantiated
        if self.fmi == 3:
            self._do, self._get, self._set = (raw.get("fmi3DoStep"), raw.get("fmi3GetFloat64"),
                                              raw.get("fmi3SetFloat64"))
        else:
            self._do, self._get, self._set = (raw.get("fmi2DoStep"), raw.get("fmi2GetReal"),
                                              raw.get("fmi2SetReal"))
        self._fn = ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64") if self.fmi == 3 else (
            "fmi2SetReal", "fmi2DoStep", "fmi2GetReal")

    def bind(self):
        """After instantiation: the instance's C handle and its three step-loop calls bound to
        their constant arguments, each returning the FMI status: ``_set_c(packed)`` (the
        inputs as packed C doubles), ``_do_c()`` (from ``_t`` over ``_h``), ``_get_c()`` (into
        ``out_buf``).

        FMI 2.0: the binary's functions called through ctypes prototypes without ``argtypes``,
        on arguments that ctypes passes without ``from_param``: the instance handle as a
        ``POINTER(c_char)``, the value references and setReal's values as bytes objects
        (passed as their buffers' pointers), the sizes as ``c_size_t``, getReal's buffer as
        its array, the time and step as ``c_double``, doStep's fmi2Boolean as the int 1. A pythonfmu FMU's calls
        keep the GIL (a ``PYFUNCTYPE`` prototype): its C++ layer takes the GIL at every call
        (``PyGILState_Ensure``), so releasing it around the call only hands it back and forth."""
        self._c = self.slave.component
        if None in (self._do, self._get, self._set):     # pragma: no cover - other fmpy
            self._bind_fmpy()
        elif self.fmi == 2:
            # the arguments in the forms ctypes converts cheapest (each ctypes object costs a
            # PyCArgObject per call, a simple type also a format lookup): the instance handle
            # as a pointer object (no format lookup), the value references as bytes (their
            # packed fmi2ValueReference array, passed as a pointer to them: no object at all),
            # doStep's fmi2Boolean as a Python int (a C int); the sizes stay c_size_t
            cc = cast(c_void_p(self._c), POINTER(c_char))
            self._vr_bytes = (bytes(self.out_vr), bytes(self.in_vr))    # kept alive with the instance
            proto = PYFUNCTYPE if _is_pythonfmu(self.md) else CFUNCTYPE
            fast = lambda f: proto(f.restype)(cast(f, c_void_p).value)  # noqa: E731
            self._do_c = partial(fast(self._do), cc, self._t, self._h, 1)
            self._get_c = partial(fast(self._get), cc, self._vr_bytes[0], c_size_t(self._n_out),
                                  self.out_buf)
            self._set_c = partial(fast(self._set), cc, self._vr_bytes[1], c_size_t(self._n_in))
            self._get_conn_c = partial(fast(self._get), cc, self._vr_bytes[0],
                                       c_size_t(self._n_conn), self.out_buf)
        else:                    # FMI 3.0: fmpy's functions (argtypes), the buffers given
            from fmpy.fmi3 import fmi3Boolean, fmi3Float64
            flags = [byref(fmi3Boolean()) for _ in range(3)] + [byref(fmi3Float64())]
            c, n_in, n_out, buf = self._c, self._n_in, self._n_out, self.in_buf
            do, get, set_ = self._do, self._get, self._set

            def set_c(packed):
                memmove(buf, packed, 8 * n_in)
                return set_(c, self.in_vr, n_in, buf, n_in)
            self._set_c = set_c
            self._do_c = lambda: do(c, self._t.value, self._h.value, True, *flags)
            self._get_c = lambda: get(c, self.out_vr, n_out, self.out_buf, n_out)
            n_conn = self._n_conn
            self._get_conn_c = lambda: get(c, self.out_vr, n_conn, self.out_buf, n_conn)

    def _bind_fmpy(self):  # pragma: no cover - an fmpy without the raw functions
        s, n_in, n_out = self.slave, self._n_in, self._n_out

        def set_c(packed):
            memmove(self.in_buf, packed, 8 * n_in)
            s.fmi2SetReal(self._c, self.in_vr, n_in, self.in_buf)
            return 0

        def do_c():
            s.fmi2DoStep(self._c, self._t.value, self._h.value, 1)
            return 0

        def get_c():
            s.fmi2GetReal(self._c, self.out_vr, n_out, self.out_buf)
            return 0

        def get_conn_c():
            s.fmi2GetReal(self._c, self.out_vr, self._n_conn, self.out_buf)
            return 0
        self._set_c, self._do_c, self._get_c, self._get_conn_c = set_c, do_c, get_c, get_conn_c

    def do_step(self, t: float, h: float):
        self._t.value = t
        self._h.value = h
        if (res := self._do_c()) > 1:
            raise FMICallException(function=self._fn[1], status=res)

    def fetch(self) -> tuple:
        """getReal of the outputs, as a tuple (not published)."""
        if not self._n_out:
            return ()
        if (res := self._get_c()) > 1:
            raise FMICallException(function=self._fn[2], status=res)
        return self._unpack(self.out_buf)

    def read(self):
        """getReal of the outputs, published (``flat[lo:hi]``); returns them."""
        vals = self.fetch()
        self.flat[self.lo:self.hi] = vals
        self.has_values = True
        return vals

    def write(self, vals):
        """setReal of the inputs ``vals`` (in ``in_names`` order)."""
        if self._n_in and (res := self._set_c(self._pack(*vals))) > 1:
            raise FMICallException(function=self._fn[0], status=res)

    def inputs(self) -> tuple:
        """The values of the inputs: the published outputs of their sources."""
        return self._gather(self.flat)

    def step_held(self, t: float, h: float):
        """A slow component's step (``h`` = its own step): its outputs are held, not published."""
        self.do_step(t, h)
        self.held = self.fetch()

    def publish(self):
        if len(self.held) == self.hi - self.lo:
            self.flat[self.lo:self.hi] = self.held


def _is_pythonfmu(md) -> bool:
    """Whether the FMU was generated by PythonFMU (its C layer calls Python at every FMI call)."""
    return "pythonfmu" in (getattr(md, "generationTool", None) or "").lower()


def _fail(inst: Instance, what: str, t: float, exc: Exception | None = None,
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
    samples every n-th communication point, and between two such points getReal reads only
    the outputs a connection reads (so a non-finite output that only the record reads is
    named at the next recorded point; flexfmu's FMUs check their own outputs at every step).
    On the multirate step (a component with its own ``step``) every output is read.
    """
    wall0 = _time.perf_counter()
    validate(system)                         # a step that divides the run, a stop after start
    logs: dict[str, list[str]] = {}
    seq = load(system, fmu_dir, logs)
    t0, h = system.start, system.step
    n_steps = int(round((system.stop - system.start) / h))
    recorder = Recorder(system, seq, n_steps // record_every + 1)
    interrupt.check()
    started: list[Instance] = []
    with _running(started):                  # from here on a Ctrl-C never reaches an FMU's Python
        instantiate(system, seq, _callbacks(logs), started)
        initialise(seq, t0)
        recorder.record(t0)
        pending = interrupt.pending
        if pending():
            raise KeyboardInterrupt
        jacobi = system.algorithm == "jacobi"
        multirate = any(ins.every > 1 for ins in seq)
        sparse = record_every > 1 and any(ins._n_conn < ins._n_out for ins in seq)
        calls = None if multirate else step_calls(seq)
        every = max(1, n_steps // 100)
        flat, isfinite = recorder.flat, math.isfinite
        times, rows, row = recorder.times.append, recorder.rows.append, recorder.row
        for n in range(n_steps):
            if multirate:
                step_multirate(seq, n, n_steps, t0 + n * h, h, jacobi)
            elif sparse:                         # a recorded point every k-th step only
                step(seq, t0 + n * h, h, jacobi, (n + 1) % record_every == 0, calls)
            else:
                step(seq, t0 + n * h, h, jacobi, True, calls)
            t_next = t0 + (n + 1) * h
            if pending():
                raise KeyboardInterrupt
            if not isfinite(sum(flat)):          # one sum of every published output
                _check_finite(seq, t_next)
            if (n + 1) % record_every == 0:      # Recorder.record, inlined
                times(t_next)
                rows(row(flat))
            if progress and (n + 1) % every == 0:
                progress((n + 1) / n_steps)
        terminate(seq, system.stop)
    return Result(recorder.columns(), system, _time.perf_counter() - wall0)


def load(system: System, fmu_dir: Path | None, logs: dict) -> list[Instance]:
    """Phase 1: the system's instances in execution order, each FMU read and checked,
    inputs wired to their sources; no FMU is instantiated yet."""
    order = system.execution_order()
    unzipped: dict[Path, tuple] = {}
    insts: dict[str, Instance] = {}
    for name, comp in system.components.items():
        try:
            path = _component_fmu(comp, fmu_dir, system.base).resolve()
            if path not in unzipped:
                unzipped[path] = _unzipped(path)
        except FlexError as exc:
            raise FlexError(f"{system.label}: components.{name}.fmu = {comp.fmu!r}: "
                            f"{exc}") from None
        md, d = unzipped[path]
        insts[name] = Instance(name, path, md, d, logs.setdefault(name, []),
                                every=system.component_every(name))
    # the whole system against the model descriptions, before any FMU is instantiated
    check_variables(system, {n: i.vars for n, i in insts.items()},
                    {n: i.path.name for n, i in insts.items()})
    # read only the outputs a connection or the record uses (a getReal of fewer values)
    connected = {(src, sv) for _, _, src, sv in system.connections}
    used = connected | set(system.record.values())
    for n, ins in insts.items():
        # those a connection reads first, then those only the record reads (step's ``record``)
        names = [v for v in ins.out_names if (n, v) in used]
        ins.out_names = ([v for v in names if (n, v) in connected]
                         + [v for v in names if (n, v) not in connected])
        ins.n_connected = sum((n, v) in connected for v in names)
    idx = {n: i for i, n in enumerate(order)}
    for dst, dv, src, sv in system.connections:
        di, si = insts[dst], insts[src]
        di.in_names.append(dv)
        di.in_src.append((idx[src], si.out_names.index(sv)))
    seq = [insts[n] for n in order]
    # one flat list of every instance's outputs, in execution order; one time and step
    flat: list[float] = []
    lo = {}
    for ins in seq:
        lo[ins.name] = len(flat)
        flat.extend([0.0] * len(ins.out_names))
    t_c, h_c = c_double(), c_double()
    for ins in seq:
        ins.in_from = [(seq[i], j) for i, j in ins.in_src]     # (source instance, position)
        ins._t, ins._h = t_c, h_c
        ins.prepare_io(flat, lo[ins.name], [lo[src.name] + j for src, j in ins.in_from])
    return seq


def _component_fmu(comp, fmu_dir: Path | None, base: Path) -> Path:
    """A component's FMU file: its ``.fmu`` path, or its model name built for its FMI version
    (``fmi = 3``: the FMI 3.0 twin, into ``fmu_dir/fmi3`` or the cache's ``fmi3/``)."""
    if comp.fmi == 3 and not comp.fmu.endswith(".fmu"):
        from flexfmu.fmu.build import build_one
        return build_one(comp.fmu, None if fmu_dir is None else Path(fmu_dir) / "fmi3", fmi=3)
    return fmu_path(comp.fmu, fmu_dir, base)


def _callbacks(logs: dict):
    """The FMI 2.0 callbacks: a logger that keeps each instance's error messages in ``logs``."""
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
    return callbacks


def _log_message(log: list):
    """An FMI 3.0 logMessage callback keeping the instance's error messages in ``log``."""
    def log_message(env, status, category, message):
        if status >= 3:  # error, fatal
            log.append(message.decode("utf-8", "replace") if message else "")
    return log_message


@contextlib.contextmanager
def _running(started: list):
    """While the FMUs run: a Ctrl-C is deferred to the master's next safe point, and every
    instantiated FMU is freed at the end, however the run ends. A Ctrl-C that came
    meanwhile wins over any other outcome (the user asked to stop)."""
    try:
        with interrupt.deferred():
            try:
                yield
            finally:
                free(started)
    finally:
        interrupt.check()


def instantiate(system: System, seq: list[Instance], callbacks, started: list) -> None:
    """Phase 2: instantiate each FMU, set up its experiment, enter initialisation mode and
    set the system's parameter values; ``started`` collects the instances to free."""
    t0 = system.start
    for ins in seq:
        pythonfmu_exit.install()              # no abort at process exit (see pythonfmu_exit)
        try:
            if ins.fmi == 3:
                ins.slave.instantiate(loggingOn=True, logMessage=_log_message(ins.log))
                ins.bind()
                started.append(ins)
                ins.slave.enterInitializationMode(startTime=t0, stopTime=system.stop)
            else:
                ins.slave.instantiate(callbacks=callbacks, loggingOn=True)
                ins.bind()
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
                elif ins.fmi == 3:
                    ins.slave.setFloat64([var.valueReference], [float(v)])
                else:
                    ins.slave.setReal([var.valueReference], [float(v)])
            except FMICallException as exc:
                _fail(ins, f"setting parameter {k} = {v}", t0, exc, variable=k)


def _inputs(seq: list[Instance], ins: Instance) -> tuple:
    """The values of ``ins``' inputs: the published outputs of their sources."""
    return ins.inputs()


def _call(exc: FMICallException) -> str:
    """The failed FMI call's name without its version prefix: ``fmi2SetReal`` -> ``setReal``."""
    name = getattr(exc, "function", "") or "FMI call"
    if re.match(r"fmi[23][A-Z]", name):
        name = name[4].lower() + name[5:]
    return name


def initialise(seq: list[Instance], t0: float) -> None:
    """Phase 3: leave initialisation in execution order (each component's inputs set from
    the sources initialised before it), then propagate the initialised outputs once more,
    so that a feedback loop starts from initialised values."""
    for ins in seq:                      # pass 1: leave initialisation in order
        try:
            if all(seq[i].has_values for i, _ in ins.in_src):
                ins.write(_inputs(seq, ins))
            ins.slave.exitInitializationMode()
            ins.read()
        except FMICallException as exc:
            _fail(ins, "initialisation", t0, exc)
    for ins in seq:                      # pass 2: propagate initialised outputs
        try:
            ins.write(_inputs(seq, ins))
            ins.read()
        except FMICallException as exc:
            _fail(ins, "output evaluation", t0, exc)
    _check_finite(seq, t0)


def step_calls(seq: list[Instance]) -> list[tuple]:
    """The bound calls :func:`step` makes, one tuple per instance in execution order:
    ``(instance, gather, pack, setReal, doStep, getReal, unpack, getReal's buffer, the
    instance's slice of the flat list, whether getReal reads only connected outputs)``;
    ``gather`` is None for an instance without inputs, ``getReal`` None for one without
    outputs. Taken once the instances are bound (:func:`simulate`: after initialisation):
    the step loop then calls local names, not attributes of the instance (a call of an
    instance attribute is a dictionary lookup each time)."""
    return [(ins, ins._gather if ins._n_in else None, ins._pack, ins._set_c, ins._do_c,
             ins._get_c if ins._n_out else None, ins._unpack, ins.out_buf,
             slice(ins.lo, ins.hi), ins._n_conn == ins._n_out) for ins in seq]


def step(seq: list[Instance], t: float, h: float, jacobi: bool, record: bool = True,
         calls: list | None = None) -> None:
    """Phase 4: one macro step from ``t`` to ``t + h``, every component at the master's step.

    ``record`` False (a step whose end is not recorded): getReal reads only the outputs a
    connection reads (``out_names[:n_connected]``, the others keep their last values).
    ``calls``: :func:`step_calls` of ``seq`` (taken here if not given).

    A failed setReal, doStep or getReal (status error or fatal) stops the run with a one-line
    SimulationError naming the instance, the call and ``t`` (:func:`_fail`)."""
    if not seq:
        return
    if calls is None:
        calls = step_calls(seq)
    flat = seq[0].flat
    seq[0]._t.value = t
    seq[0]._h.value = h
    if jacobi:
        # every input from the outputs at t, then all step, then all are read (Instance.write,
        # do_step and read, inlined as below)
        packed = [pack(*gather(flat)) if gather is not None else None
                  for _, gather, pack, *_ in calls]
        ins = seq[0]
        try:
            for (ins, _, _, set_c, *_), p in zip(calls, packed):
                if p is not None and (res := set_c(p)) > 1:
                    raise FMICallException(function=ins._fn[0], status=res)
            for ins, _, _, _, do_c, *_ in calls:
                if (res := do_c()) > 1:
                    raise FMICallException(function=ins._fn[1], status=res)
            for ins, _, _, _, _, get_c, unpk, buf, out, whole in calls:
                if get_c is not None:
                    if record or whole:
                        if (res := get_c()) > 1:
                            raise FMICallException(function=ins._fn[2], status=res)
                        flat[out] = unpk(buf)
                    elif ins._n_conn:
                        _get_connected(ins, flat)
        except FMICallException as exc:
            _fail(ins, _call(exc), t, exc)
    else:
        # Instance.write, do_step and read, inlined (this runs at every macro step): the
        # inputs gathered from the flat list of outputs and packed, the outputs unpacked
        # into it; doStep's time and step are one c_double pair for the whole run
        for ins, gather, pack, set_c, do_c, get_c, unpk, buf, out, whole in calls:
            try:
                if gather is not None and (res := set_c(pack(*gather(flat)))) > 1:
                    raise FMICallException(function=ins._fn[0], status=res)
                if (res := do_c()) > 1:
                    raise FMICallException(function=ins._fn[1], status=res)
                if get_c is not None:
                    if record or whole:
                        if (res := get_c()) > 1:
                            raise FMICallException(function=ins._fn[2], status=res)
                        flat[out] = unpk(buf)
                    elif ins._n_conn:
                        _get_connected(ins, flat)
            except FMICallException as exc:
                _fail(ins, _call(exc), t, exc)


def _get_connected(ins: Instance, flat: list) -> None:
    """getReal of the outputs a connection reads only (the first ``_n_conn``), published."""
    if (res := ins._get_conn_c()) > 1:
        raise FMICallException(function=ins._fn[2], status=res)
    flat[ins.lo:ins.lo + ins._n_conn] = ins._unpack_conn(ins.out_buf)


def _step_own_rate(ins: Instance, n: int, n_steps: int, t: float, h: float) -> None:
    """One component's step at macro step ``n``: the master's step, or its own ``every`` steps
    (less at the end of the run) with its outputs held until :meth:`Instance.publish`."""
    if ins.every == 1:
        ins.do_step(t, h)
    else:
        ins.step_held(t, min(ins.every, n_steps - n) * h)


def step_multirate(seq: list[Instance], n: int, n_steps: int, t: float, h: float,
                   jacobi: bool) -> None:
    """Phase 4 with components at their own step: macro step ``n`` (of ``n_steps``).

    A component with ``every`` = k > 1 steps at n = 0, k, 2k, ... from t over k h (less at
    the end of the run) on the inputs of that time, and publishes its outputs at the end of
    that step; in between its outputs hold. The others step as in :func:`step` (failures
    named the same way)."""
    stepping = [ins for ins in seq if n % ins.every == 0]
    if jacobi:
        inputs = [_inputs(seq, ins) for ins in stepping]
        ins = seq[0]
        try:
            for ins, vals in zip(stepping, inputs):
                ins.write(vals)
            for ins in stepping:
                _step_own_rate(ins, n, n_steps, t, h)
            for ins in stepping:
                if ins.every == 1:
                    ins.read()
        except FMICallException as exc:
            _fail(ins, _call(exc), t, exc)
    else:
        for ins in stepping:
            try:
                ins.write(_inputs(seq, ins))
                _step_own_rate(ins, n, n_steps, t, h)
                if ins.every == 1:
                    ins.read()
            except FMICallException as exc:
                _fail(ins, _call(exc), t, exc)
    for ins in seq:
        if ins.every > 1 and ((n + 1) % ins.every == 0 or n + 1 == n_steps):
            ins.publish()


class Recorder:
    """Phase 5: the recorded columns, sampled from the published outputs."""

    def __init__(self, system: System, seq: list[Instance], n_rows: int = 0):
        # n_rows: the rows expected (kept for callers; the rows are a list until columns())
        import operator
        idx = {ins.name: i for i, ins in enumerate(seq)}
        self.seq = seq
        self.names = list(system.record)
        self.cols = [(idx[inst], seq[idx[inst]].out_names.index(var))
                     for inst, var in system.record.values()]
        self.pairs = [(seq[i], j) for i, j in self.cols]
        self.times: list[float] = []
        self.rows: list[tuple] = []             # one row per record, the array built once
        self.flat = seq[0].flat if seq else []
        at = [ins.lo + j for ins, j in self.pairs]
        if len(at) == 1:
            one = operator.itemgetter(at[0])
            self.row = lambda f: (one(f),)
        else:
            self.row = operator.itemgetter(*at) if at else (lambda f: ())

    def record(self, t: float) -> None:
        self.times.append(t)
        self.rows.append(self.row(self.flat))

    def columns(self) -> dict:
        n = len(self.rows)
        rec = np.empty((n, len(self.cols) + 1))
        rec[:, 0] = self.times
        if self.cols:
            rec[:, 1:] = np.array(self.rows, dtype=float).reshape(n, len(self.cols))
        cols = {"time": rec[:, 0]}
        for k, col in enumerate(self.names):
            cols[col] = rec[:, k + 1]
        return cols


def terminate(seq: list[Instance], t_stop: float) -> None:
    """Phase 6: terminate every instance (the run reached its stop time)."""
    for ins in seq:
        try:
            ins.slave.terminate()
        except FMICallException as exc:
            _fail(ins, "terminate", t_stop, exc)


def free(started: list[Instance]) -> None:
    """Free every instantiated FMU (not those that failed: FMI allows no call after an
    error or fatal status but freeInstance)."""
    for ins in started:
        if getattr(ins, "failed", False):
            continue
        try:
            ins.slave.freeInstance()
        except Exception:  # pragma: no cover
            pass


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
