"""Thin layer over pythonfmu for the FMU wrappers in ``fmus/``.

pythonfmu 0.7 writes neither units nor unit definitions. :class:`FlexSlave`
adds both: every port is declared with :meth:`FlexSlave.port` (name,
causality, unit, description, start), the ``<Real unit=...>`` attribute is
written, and ``<UnitDefinitions>`` (with SI base-unit exponents) is inserted
where FMI 2.0 wants it. A wrapper declares ports, builds its library model in
``exit_initialization_mode`` from the parameter values, and delegates
``do_step`` to it. Errors raised by the model are logged through the FMI
logger with the instance name, variable and time, and the step returns
fmi2Error (pythonfmu turns the exception into the status).
"""
from __future__ import annotations

import copy
import math
import operator
import sys
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Status

# SI base-unit exponents of the units the project uses (FMI 2.0 BaseUnit)
UNITS = {
    "s": dict(s=1), "m": dict(m=1), "rad": dict(rad=1), "kg": dict(kg=1),
    "m/s": dict(m=1, s=-1), "m/s2": dict(m=1, s=-2), "rad/s": dict(rad=1, s=-1),
    "rad/s2": dict(rad=1, s=-2), "rad2/s2": dict(rad=2, s=-2), "N": dict(kg=1, m=1, s=-2),
    "N.m": dict(kg=1, m=2, s=-2), "N.s": dict(kg=1, m=1, s=-1), "N.s/m": dict(kg=1, s=-1), "N.s2": dict(kg=1, m=1), "N.m/rad": dict(kg=1, m=2, s=-2, rad=-1),
    "N.m.s/rad": dict(kg=1, m=2, s=-1, rad=-1), "kg.m2": dict(kg=1, m=2),
    "N.s2/rad2": dict(kg=1, m=1, rad=-2), "1/s": dict(s=-1), "1/s2": dict(s=-2),
    "V": dict(kg=1, m=2, s=-3, A=-1), "V/s": dict(kg=1, m=2, s=-4, A=-1), "Ohm": dict(kg=1, m=2, s=-3, A=-2), "Hz": dict(s=-1),
    "V/N": dict(m=1, s=-1, A=-1), "N2/s": dict(kg=2, m=2, s=-5), "N2/s3": dict(kg=2, m=2, s=-7),
    "N2.m2/s": dict(kg=2, m=4, s=-5),
    "N/s": dict(kg=1, m=1, s=-3), "rad2/s3": dict(rad=2, s=-3),
    "1": dict(), "dB": dict(), "Pa": dict(kg=1, m=-1, s=-2),
    # noise densities: s^-1.5 has no integer FMI BaseUnit exponents, so none is written
    "m/s2/Hz0.5": dict(), "rad/s/Hz0.5": dict(),
}

def insert_unit_definitions(root: Element, units) -> None:
    """Insert ``<UnitDefinitions>`` of ``units`` (SI base-unit exponents from :data:`UNITS`)
    after ``<CoSimulation>``, where FMI 2.0 and FMI 3.0 both want it."""
    ud = Element("UnitDefinitions")
    for u in sorted(units):
        un = SubElement(ud, "Unit", name=u)
        if UNITS[u]:
            SubElement(un, "BaseUnit", {k: str(v) for k, v in UNITS[u].items()})
    root.insert(list(root).index(root.find("CoSimulation")) + 1, ud)


_CAUS = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
         "parameter": Fmi2Causality.parameter, "local": Fmi2Causality.local}


class ReportedError(RuntimeError):
    """An error already logged through the FMI logger (see FlexSlave.fail)."""


class UnitReal(Real):
    """A Real that writes its ``unit`` attribute."""

    def __init__(self, name, unit: str, **kw):
        super().__init__(name, **kw)
        self.unit = unit

    def to_xml(self) -> Element:
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node


def values_getter(names: tuple):
    """obj -> [float(obj.<name>) for name in names], the loop in C (operator.attrgetter)."""
    if not names:
        return lambda obj: []
    if len(names) == 1:
        one = operator.attrgetter(names[0])
        return lambda obj: [float(one(obj))]
    many = operator.attrgetter(*names)
    return lambda obj: list(map(float, many(obj)))


#: port names -> their compiled accessors (:func:`port_accessors`), for the life of the process
_ACCESSORS: dict = {}


def port_accessors(names: tuple):
    """(set, get, plain, finite, publish) for the attributes ``names``, as small functions
    compiled once per tuple of names (about a fifth of the instructions of a dict update over
    a zip, or of ``list(map(float, attrgetter))``, for a few ports):

    * ``set(obj, values)``: ``obj.<name> = value`` for each (``values`` of the same length);
    * ``get(obj)``: ``[float(obj.<name>), ...]``;
    * ``plain(obj)``: ``[obj.<name>, ...]`` (what getReal returns: pythonfmu converts them);
    * ``finite(obj)``: whether the sum of the attributes is finite (sum of no attribute: True);
    * ``publish(obj, values)``: each value converted by ``float`` and set, and whether their
      sum is finite.

    None if a name is not a Python identifier (callers then take the generic path)."""
    hit = _ACCESSORS.get(names)
    if hit is None:
        import keyword
        if not all(n.isidentifier() and not keyword.iskeyword(n) for n in names):
            return None
        attrs = [f"obj.{n}" for n in names]
        loc = [f"a{i}" for i in range(len(names))]
        tgt = ", ".join(attrs) + ("," if len(names) == 1 else "")
        unpack = ", ".join(loc) + ("," if len(names) == 1 else "")
        total = " + ".join(attrs) or "0.0"
        src = [
            "def set_(obj, values):",
            f"    {tgt} = values" if names else "    pass",
            "def get(obj):",
            f"    return [{', '.join(f'float({a})' for a in attrs)}]",
            "def plain(obj):",
            f"    return [{', '.join(attrs)}]",
            "def finite(obj):",
            f"    return isfinite({total})",
            "def publish(obj, values):",
        ]
        if names:
            src += [f"    {unpack} = values"]
            src += [f"    {v} = float({v})" for v in loc]
            src += [f"    {tgt} = {unpack}", f"    return isfinite({' + '.join(loc)})"]
        else:
            src += ["    return True"]
        ns: dict = {"isfinite": math.isfinite}
        exec("\n".join(src), ns)               # noqa: S102 - names checked as identifiers
        hit = _ACCESSORS[names] = (ns["set_"], ns["get"], ns["plain"], ns["finite"], ns["publish"])
    return hit


#: references to the wrapper modules' globals, one per class statement (see FlexSlave)
_WRAPPER_GLOBALS: list = []
#: the slave methods pythonfmu's C++ calls at every macro step (fmi2DoStep, fmi2GetReal, fmi2SetReal)
_PER_STEP_METHODS = ("do_step", "get_real", "set_real")


class FlexSlave(Fmi2Slave):
    """Base of every flexfmu FMU: declared ports with units, clear errors."""

    def __init_subclass__(cls, **kw):
        # pythonfmu 0.7's C++ findClass re-executes the wrapper module on every
        # fmi2Instantiate and then Py_DECREFs the module dict it only borrowed
        # (PyModule_GetDict). Each instantiation thus drops one reference to the
        # wrapper module's globals; a wrapper without functions of its own loses
        # them at the first instantiation (the next instance in the process fails
        # with "module has no attribute ..." or crashes). The re-execution runs
        # the class statement, so holding one reference per class statement
        # balances the extra decref exactly.
        super().__init_subclass__(**kw)
        mod = sys.modules.get(cls.__module__)
        if mod is not None:
            _WRAPPER_GLOBALS.append(vars(mod))
        # pythonfmu's C++ looks up the method of every FMI call by name on the instance
        # (PyObject_CallMethod with a new string each time, so the type's method cache never
        # hits and the whole MRO is searched): each class holds its own reference to the
        # methods called at every step, so that search ends at the class itself
        for name in _PER_STEP_METHODS:
            if name not in cls.__dict__:
                setattr(cls, name, getattr(cls, name))

    author = "flexfmu"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        from flexfmu.fmu import pythonfmu_exit
        pythonfmu_exit.install_in_python_host()      # no heap corruption at the host's exit
        self._units: set[str] = set()
        self._outputs: list[str] = []
        self._reals: dict[int, str] = {}    # value reference -> attribute of every Real port
        self.time = 0.0

    def port(self, name: str, causality: str, unit: str, description: str, start: float = 0.0):
        """Declare a Real port backed by the attribute ``name`` (start value ``start``)."""
        if unit not in UNITS:
            raise ValueError(f"{type(self).__name__}.{name}: unknown unit {unit!r}")
        setattr(self, name, float(start))
        kw = {}
        if causality == "parameter":
            kw["variability"] = Fmi2Variability.fixed
        elif causality == "output":
            self._outputs.append(name)
        self._units.add(unit)
        self._outputs_sum = None            # check_outputs' getter, rebuilt with the next check
        var = UnitReal(name, unit, causality=_CAUS[causality], description=description, **kw)
        self.register_variable(var)
        self._reals[var.value_reference] = name

    def flag(self, name: str, description: str, start: bool):
        """Declare a Boolean parameter backed by the attribute ``name``."""
        setattr(self, name, bool(start))
        self.register_variable(Boolean(name, causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description=description))

    def text(self, name: str, description: str, start: str):
        """Declare a String parameter backed by the attribute ``name`` (a file path, a column name)."""
        setattr(self, name, str(start))
        self.register_variable(String(name, causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed,
                                      description=description))

    def set_string(self, vrs, values):
        super().set_string(vrs, values)
        self._dirty = True

    # -- direct feedthrough -----------------------------------------------------
    #: algebraic FMUs set this and implement compute(): outputs then follow the
    #: inputs at every get, also before the first step (initial propagation)
    feedthrough = False
    _dirty = True

    def compute(self) -> None:  # pragma: no cover - overridden by algebraic FMUs
        pass

    def set_real(self, vrs, values):
        # the ports are plain attributes: set them directly (pythonfmu's per-variable
        # getter/setter lambdas and type checks cost more than the models' own steps). A host
        # sends the same value references at every step (its connections), so their names are
        # looked up once per list (:meth:`_port_names`) and set by one compiled setter
        # (:func:`port_accessors`)
        if vrs != self._set_vrs:
            names = self._port_names(vrs)
            acc = None if names is None else port_accessors(names)
            if acc is None:
                super().set_real(vrs, values)   # not a Real port: pythonfmu's own error
                self._dirty = True
                return
            self._setter, self._set_vrs = acc[0], list(vrs)
        self._setter(self, values)
        self._dirty = True

    #: the value references of the last set_real / get_real and what they resolved to
    _set_vrs = _get_vrs = None

    def _port_names(self, vrs):
        """The attributes of the Real ports ``vrs`` (a tuple), None if one is not a Real port."""
        names = self._reals
        try:
            return tuple(names[vr] for vr in vrs)
        except (KeyError, TypeError):
            return None

    _in_init = False

    def enter_initialization_mode(self):
        self._in_init = True
        self._dirty = True

    def set_boolean(self, vrs, values):
        super().set_boolean(vrs, values)
        self._dirty = True

    def get_real(self, vrs):
        # FMI 2.0: outputs are computable in Initialization Mode (libcosim reads
        # them there to propagate initial values): build the model on demand
        if self._dirty:
            if self._in_init:
                self._dirty = False
                self.guarded(self.initialise, what="initialisation", t=self.time)
            elif self.feedthrough and self._initialised:
                self._dirty = False
                self.guarded(self.compute, what="output evaluation", t=self.time)
        if vrs != self._get_vrs:
            names = self._port_names(vrs)
            acc = None if names is None else port_accessors(names)
            if acc is None:
                return super().get_real(vrs)    # not a Real port: pythonfmu's own error
            # the attributes as they are (pythonfmu's C++ converts each with PyFloat_AsDouble,
            # as float() would: the ports hold floats, or numbers the checks passed)
            self._getter, self._get_vrs = acc[2], list(vrs)
        return self._getter(self)

    _initialised = False

    def exit_initialization_mode(self):
        self._in_init = False
        self.guarded(self.initialise, what="initialisation", t=self.time)
        self._initialised = True
        self._dirty = True

    def initialise(self) -> None:  # pragma: no cover - overridden
        """Build the library model from the parameters (called once)."""

    def do_step(self, current_time, step_size):
        """Algebraic FMUs (``feedthrough``): the outputs at the end of the step are
        ``compute()`` of the inputs held over it. FMUs with state override this."""
        self.time = current_time + step_size
        self.compute()
        self._dirty = False
        return True

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.time = float(start_time)

    # -- FMU state (canGetAndSetFMUstate): the declared variables plus the model
    _STATE_KEYS = ("model", "time", "_dirty", "_initialised", "_in_init")

    def _get_fmu_state(self):
        return {"vars": super()._get_fmu_state(),
                "py": copy.deepcopy({k: self.__dict__[k] for k in self._STATE_KEYS
                                     if k in self.__dict__})}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state["vars"])
        self.__dict__.update(copy.deepcopy(state["py"]))

    def to_xml(self, model_options=dict()) -> Element:
        root = super().to_xml(model_options)
        # FMI 2.0: every output with initial="calculated" is an InitialUnknown
        structure = root.find("ModelStructure")
        outs = structure.find("Outputs")
        if outs is not None:
            init = SubElement(structure, "InitialUnknowns")
            for u in outs:
                SubElement(init, "Unknown", index=u.get("index"))
        insert_unit_definitions(root, self._units)
        return root

    # -- errors -----------------------------------------------------------------
    def fail(self, message: str) -> None:
        """Log ``message`` (prefixed with the instance) as an FMI error and raise."""
        text = f"{self.instance_name}: {message}"
        self.log(text, status=Fmi2Status.error, category="logStatusError")
        raise ReportedError(text)

    #: check_outputs' test of every output port (their sum is finite), None until the first check
    _outputs_sum = None

    def check_outputs(self, t: float) -> None:
        """Fail with the variable name and time if an output is not finite."""
        finite = self._outputs_sum
        if finite is None:                  # once (again after a port is declared)
            acc = port_accessors(tuple(self._outputs))
            finite = self._outputs_sum = (acc[3] if acc is not None else
                                          (lambda obj: math.isfinite(sum(values_getter(tuple(obj._outputs))(obj)))))
        if finite(self):
            return                          # the common case: one check (a sum of finite values)
        for n in self._outputs:             # a NaN/inf somewhere (or the sum overflowed): name it
            v = getattr(self, n)
            if not math.isfinite(v):
                self.fail(f"output {n} = {v} is not finite at t = {t:g} s")

    def guarded(self, fn, *args, what: str = "step", t: float = float("nan")):
        """Call ``fn``; turn any exception into a logged FMI error naming ``what`` and ``t``."""
        try:
            return fn(*args)
        except ReportedError:
            raise
        except Exception as exc:  # noqa: BLE001 - every failure becomes an FMI error
            self.fail(f"{what} failed at t = {t:g} s: {exc}")
