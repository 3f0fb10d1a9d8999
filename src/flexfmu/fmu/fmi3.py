"""FMI 3.0 twins of the FMUs: each FMI 2 wrapper class of ``fmus/`` behind one pythonfmu3 slave.

An FMI 3.0 FMU built by ``flexfmu build --fmi 3`` holds an entry script
``<wrapper>_fmi3.py`` of a few lines::

    from flexfmu.fmu.fmi3 import twin
    from pythonfmu3 import Fmi3Slave
    _Twin = twin("rotors", "Rotors")
    class Rotors(_Twin, Fmi3Slave): pass

:func:`twin` makes an :class:`Fmi3Twin` subclass that instantiates the FMI 2
wrapper class (``flexfmu.fmu.wrappers.rotors.Rotors``) and forwards every FMI
call to it: the ports, units, descriptions, start values, the model and its
timing are the FMI 2 class' own, so there is no second copy of any model or
port list, and the twins agree on the same inputs (``tests/test_fmi3.py``).

Mapping (FMI 2 -> FMI 3): Real -> Float64, Boolean -> Boolean, String ->
String; value references, causality, variability and units unchanged, plus
the independent variable ``time`` [s] FMI 3.0 requires (the last value reference);
``fmi3GetFloat64``/``fmi3SetFloat64`` -> ``get_real``/``set_real`` of the FMI 2
class; ``fmi3DoStep`` -> ``do_step``; the FMU state is the FMI 2 class' state
(model included). pythonfmu3 0.3.4 does not pass the start time of
``fmi3EnterInitializationMode`` to Python: the twin starts at t = 0 until its
first ``fmi3DoStep`` sets the time (docs/fmi3.md).

The FMU bundles pythonfmu3 (its builder does), the flexfmu package with the
wrappers, and pythonfmu's Python files (the FMI 2 base class the wrappers
derive from), so the host Python needs only numpy and scipy.
"""
from __future__ import annotations

# pythonfmu3 and pythonfmu before numpy/scipy (see tests/test_architecture.py)
import importlib

from pythonfmu3 import Boolean, Float64, Fmi3Slave, String
from pythonfmu3.enums import Fmi3Causality, Fmi3Initial, Fmi3Variability

from flexfmu.fmu import base

#: name of the FMI 3 independent variable (no FMI 2 wrapper declares a port of that name)
TIME = "time"

#: FMI 2 variable class name -> FMI 3 variable class
_TYPES = {"UnitReal": Float64, "Real": Float64, "Boolean": Boolean, "String": String}


def _enum3(enum3, value):
    return None if value is None else enum3[value.name]


class Fmi3Twin(Fmi3Slave):
    """An FMI 3.0 co-simulation slave forwarding to one instance of ``model_class`` (a FlexSlave)."""

    #: the FMI 2 wrapper class (set by :func:`twin`)
    model_class: type = base.FlexSlave

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        m = self.model_class(instance_name=kwargs["instance_name"],
                             resources=kwargs.get("resources"), visible=kwargs.get("visible", False))
        m.log = self.log                    # its FMI errors reach the FMI 3 logger
        self.model = m
        for attr in ("author", "license", "version", "copyright", "description"):
            value = getattr(type(m), attr, None)
            if value is None:
                value = getattr(m, attr, None)
            setattr(self, attr, value)
        self.modelName = type(m).__name__
        for vr, v in m.vars.items():
            self._mirror(vr, v)
        # FMI 3.0 wants exactly one independent variable: the model's time, after the
        # FMI 2 variables (their value references stay those of the FMI 2 twin)
        self.register_variable(Float64(TIME, causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, unit="s",
                                       description="simulation time",
                                       getter=lambda: self.model.time), nested=False)
        self._time_vr = len(m.vars)

    def _mirror(self, vr: int, v) -> None:
        cls = _TYPES[type(v).__name__]
        kw = dict(causality=_enum3(Fmi3Causality, v.causality),
                  variability=_enum3(Fmi3Variability, v.variability),
                  initial=_enum3(Fmi3Initial, v.initial), description=v.description,
                  getter=lambda n=v.name: getattr(self.model, n),
                  setter=lambda x, n=v.name: setattr(self.model, n, x))
        if cls is Float64:
            kw["unit"] = v.unit
        var = cls(v.name, **kw)
        self.register_variable(var, nested=False)
        if var.value_reference != vr:       # pragma: no cover - both number the variables 0, 1, ...
            raise RuntimeError(f"{self.modelName}.{v.name}: value reference {var.value_reference} != {vr}")

    # -- the FMI 3 calls, forwarded ------------------------------------------------
    def setup_experiment(self, start_time):
        self.model.setup_experiment(start_time, None, None)

    def enter_initialization_mode(self):
        self.model.enter_initialization_mode()

    def exit_initialization_mode(self):
        self.model.exit_initialization_mode()

    def do_step(self, current_time, step_size):
        return self.model.do_step(current_time, step_size)

    def terminate(self):
        self.model.terminate()

    def get_float64(self, vrs):
        if self._time_vr in vrs:
            return [self.model.time if vr == self._time_vr else self.model.get_real([vr])[0]
                    for vr in vrs]
        return self.model.get_real(vrs)

    def set_float64(self, vrs, values):
        self.model.set_real(vrs, values)

    def get_boolean(self, vrs):
        return self.model.get_boolean(vrs)

    def set_boolean(self, vrs, values):
        self.model.set_boolean(vrs, values)

    def get_string(self, vrs):
        return self.model.get_string(vrs)

    def set_string(self, vrs, values):
        self.model.set_string(vrs, values)

    def _get_fmu_state(self):
        return self.model._get_fmu_state()

    def _set_fmu_state(self, state):
        self.model._set_fmu_state(state)

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        base.insert_unit_definitions(root, self.model._units | {"s"})
        return root


def wrapper_class(module: str) -> type:
    """The FlexSlave class the wrapper ``flexfmu.fmu.wrappers.<module>`` declares (its FMI 2 FMU)."""
    mod = importlib.import_module(f"flexfmu.fmu.wrappers.{module}")
    found = [c for c in vars(mod).values() if isinstance(c, type) and issubclass(c, base.FlexSlave)
             and c.__module__ == mod.__name__]
    if len(found) != 1:
        raise TypeError(f"fmus/{module}.py declares {len(found)} FlexSlave classes, not one")
    return found[0]


def twin(module: str, name: str) -> type:
    """The :class:`Fmi3Twin` of the FMU ``name`` (wrapper ``flexfmu.fmu.wrappers.<module>``)."""
    return type(f"{name}Fmi3", (Fmi3Twin,), {"model_class": wrapper_class(module),
                                             "__module__": __name__})
