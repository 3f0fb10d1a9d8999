"""The one codec between the parameter dataclasses and FMI parameter ports.

A parameter's name, unit, default and description live once, on its dataclass
field (:func:`flexfmu._checks.param`); the FMU wrappers declare their parameter
ports from there (:func:`declare`) and build the dataclass back from the port
values (:func:`decode`). FMI has no "none", so a field whose Python value means
"none" names its FMI stand-in on the field, and this module alone turns one
into the other (FMI value -> Python value):

* ``Readout.sample_rate`` ``<= 0`` -> ``None`` (every step is a sample);
* ``Readout.adc_bits`` ``<= 0`` -> ``None`` (no quantisation);
* ``Readout.noise_db`` ``<= -300`` -> ``None`` (no noise);
* ``Readout.pot_setting`` ``< 0`` -> ``None`` (balanced potentiometer);
* ``RotorsEffects.w_max`` ``<= 0`` -> ``inf`` (no speed saturation);

a field with ``choices`` travels as the index of its value (``strain_model``), or with
``as_text`` as its text in a String port (``FlexibleAirframe.integrator``),
an ``integer`` field as a whole float (``adc_bits``, ``seed``), a bool as an FMI
Boolean, a text (``Playback.file``) as an FMI String. :func:`encode` is the way back (a dataclass -> FMU parameter values,
what a system file or a replay sets).

:func:`strain_sensor_params` is the one "StrainSensor FMU ports ->
:class:`~flexfmu.sensing.strain_sensor.StrainSensorParams`": the StrainSensor
FMUs call it, and so can the diagnosis' bench chain. This module imports no
pythonfmu, so the master and the diagnosis can use it without an FMU loaded.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from flexfmu import _checks
from flexfmu.errors import FlexError
from flexfmu.sensing import beam, strain_sensor
from flexfmu.sensing.strain_sensor import StrainSensorParams

#: FMU port -> dataclass field holding a one-term tuple (the port sets the one term)
ALIASES = {"creep_amplitude": "creep_amplitudes", "creep_tau": "creep_taus"}


def parameters(cls) -> dict[str, dataclasses.Field]:
    """The parameter fields of a dataclass (those declared with ``_checks.param``), in order."""
    return {f.name: f for f in dataclasses.fields(cls) if "unit" in f.metadata}


def _field(cls, name: str) -> dataclasses.Field:
    ps = parameters(cls)
    f = ps.get(ALIASES.get(name, name))
    if f is None:
        raise FlexError(f"{cls.__name__} has no parameter {name!r}; known: {', '.join(ps)}")
    return f


def _default(f: dataclasses.Field):
    return f.default_factory() if f.default is dataclasses.MISSING else f.default


def info(cls, name: str) -> dict:
    """Unit, description, default (FMI encoded) and range of the parameter ``name`` of ``cls``."""
    f = _field(cls, name)
    md = f.metadata
    return {"name": name, "unit": md["unit"], "description": md["doc"], "lo": md["lo"], "hi": md["hi"],
            "start": encode_value(f, _default(f))}


def encode_value(f: dataclasses.Field, value):
    """The FMI value of ``value`` of field ``f`` (a float, a bool for a Boolean port, a str for a
    String port)."""
    md = f.metadata
    if md["none"] is not None and (value is md["off"] or value == md["off"]):
        return float(md["none"])
    if md["choices"] is not None:
        return value if md.get("as_text") else float(md["choices"].index(value))
    if isinstance(value, (bool, str)):
        return value
    if isinstance(value, tuple):
        return float(value[0])
    return float(value)


def decode_value(f: dataclasses.Field, value, name: str | None = None):
    """The Python value of the FMI value ``value`` of field ``f`` (``name``: the port, for errors)."""
    md = f.metadata
    name = name or f.name
    if md["none"] is not None:
        below = md["none_below"]
        if (value < below) if below is not None else (value <= md["none"]):
            return md["off"]
    if md["choices"] is not None:
        ch = md["choices"]
        if isinstance(value, str):
            if value not in ch:
                raise FlexError(f"{name} must be one of {', '.join(ch)}, got {value!r}")
            return value
        if value != round(value) or not 0 <= value < len(ch):
            raise FlexError(f"{name} must be one of 0..{len(ch) - 1} ({', '.join(ch)}), got {value}")
        return ch[int(round(value))]
    if isinstance(_default(f), bool):
        return bool(value)
    if isinstance(_default(f), str):
        return str(value)
    if md["integer"]:
        if value != round(value):
            raise FlexError(f"{name} must be an integer, got {value}")
        return int(round(value))
    if isinstance(_default(f), tuple):
        return (float(value),)
    return value


def encode(params, names=None) -> dict:
    """Port name -> FMI value of the dataclass instance ``params`` (``names``: default all)."""
    cls = type(params)
    return {n: encode_value(_field(cls, n), getattr(params, ALIASES.get(n, n)))
            for n in (names or parameters(cls))}


def decode(cls, values: Mapping, **fixed):
    """``cls`` from FMI port values (port name -> value) and ``fixed`` Python keyword values."""
    kw = {ALIASES.get(n, n): decode_value(_field(cls, n), v, n) for n, v in values.items()}
    kw.update(fixed)
    return cls(**kw)


def declare(slave, params, names=None, note: str = "") -> None:
    """Declare on the FMU ``slave`` one parameter port per field of ``params`` (``names``: which
    and in which order, default all): unit and description from the field (``note`` appended,
    e.g. whose model the value is), start = the instance's value encoded. Bool fields become
    Boolean ports, text fields (and choices sent as text) String ports."""
    cls = type(params)
    for n, v in encode(params, names).items():
        md = _field(cls, n).metadata
        doc = md["doc"] + note
        if isinstance(v, bool):
            slave.flag(n, doc, v)
        elif isinstance(v, str):
            slave.text(n, doc, v)
        else:
            slave.port(n, "parameter", md["unit"], doc, v)


def read(slave, cls, names=None, base=None, **fixed):
    """``cls`` from the current values of the FMU ``slave``'s ports ``names`` (default all fields)
    and ``fixed`` Python keyword values; ``base``: an instance whose other fields are kept (the
    dataclass' defaults if None)."""
    values = {n: getattr(slave, n) for n in (names or parameters(cls))}
    if base is None:
        return decode(cls, values, **fixed)
    kw = {ALIASES.get(n, n): decode_value(_field(cls, n), v, n) for n, v in values.items()}
    return dataclasses.replace(base, **kw, **fixed)


# ------------------------------------------------------------------ the strain sensor

#: StrainSensor ports of the beam design (SensorDesign fields), in port order
DESIGN_PORTS = ("Ls", "Lc", "b", "d", "e", "E", "GF")


def strain_sensor_ports(variant: str) -> tuple:
    """The StrainSensor FMU's sensor ports of ``variant`` (after :data:`DESIGN_PORTS`), in port order."""
    names = ("force_ref", "strain_model", "nonlinearity2", "nonlinearity3")
    if "hysteresis" in variant:
        names += ("hysteresis_fraction", "hysteresis_span", "hysteresis_thresholds", "hysteresis_shape")
    if "creep" in variant:
        names += ("creep_amplitude", "creep_tau")
    return names


def strain_sensor_params(variant: str, values: Mapping, design: beam.SensorDesign | None = None
                         ) -> StrainSensorParams:
    """StrainSensor FMU port values -> :class:`StrainSensorParams` of ``variant``.

    ``values`` holds any of the FMU's ports: the design's ``Ls .. GF`` (they replace the
    fields of ``design``, default the thesis' design 2), ``strain_model`` (index, or its
    name), ``creep_amplitude``/``creep_tau`` (the first Prony term; ``creep_amplitude<i>``/
    ``creep_tau<i>``, the creep FMUs' later ports, add the terms that are not 0), and the other
    StrainSensorParams fields; the ones not given keep their defaults."""
    v = dict(values)
    geo = {k: v.pop(k) for k in DESIGN_PORTS if k in v}
    d = beam.PRESETS["design2"] if design is None else design
    fixed = {}
    if any(n in v for n in strain_sensor.extra_creep_ports()):    # the creep FMUs' terms 2..
        fixed["creep_amplitudes"], fixed["creep_taus"] = strain_sensor.creep_terms(v)
    return decode(StrainSensorParams, v, variant=variant, design=d.replace(**geo) if geo else d, **fixed)


# ------------------------------------------------------------------ the docs

def documented() -> tuple:
    """The parameter dataclasses behind the FMUs' parameter ports (docs/parameters.md), in page order."""
    from flexfmu.flight.controller3d import PoseControllerParams, PoseGains
    from flexfmu.flight.flexible3d import Hinges3D
    from flexfmu.flight.multirotor import MultirotorParams
    from flexfmu.flight.params import (
        AirframeStart,
        ControllerGains,
        ControllerParams,
        FlexibleOptions,
        FlexibleParams,
        HingeStart,
        Pose3DStart,
        RigidParams,
    )
    from flexfmu.flight.rigid import RigidExtras
    from flexfmu.flight.rotor_effects import RotorEffectsParams
    from flexfmu.flight.thrust_feedback import ThrustFeedbackGains
    from flexfmu.flight.trajectory import Trajectory
    from flexfmu.flight.trajectory3d import PoseTrajectory
    from flexfmu.sensing.bridge import ReadoutParams
    from flexfmu.sensing.hysteresis import CompensatorParams, OutputMapParams
    from flexfmu.sensing.imu import ImuParams
    from flexfmu.sensing.imu3d import Imu3DParams
    from flexfmu.sensing.playback import PlaybackParams
    from flexfmu.sensing.rig import (
        ClampedArmParams,
        ForceProfileParams,
        PropellerParams,
    )
    from flexfmu.sensing.thrust_observer import ThrustObserverParams

    return (AirframeStart, FlexibleParams, HingeStart, FlexibleOptions, RigidParams, RigidExtras, Trajectory,
            ControllerParams, ControllerGains, ThrustFeedbackGains, RotorEffectsParams, PropellerParams,
            beam.SensorDesign, StrainSensorParams, strain_sensor.ExtraCreepTerms, ReadoutParams, CompensatorParams,
            OutputMapParams, ClampedArmParams, ForceProfileParams,
            PlaybackParams, ImuParams, ThrustObserverParams,
            MultirotorParams, Pose3DStart, Hinges3D, PoseGains, PoseControllerParams, PoseTrajectory, Imu3DParams)


def _cell(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v).lower() if isinstance(v, bool) else str(v)


def markdown() -> str:
    """docs/parameters.md: one table per parameter dataclass, read from its fields."""
    out = ["# Parameters", "",
           "This page answers: what each FMU parameter means, its unit, default and allowed range.", "",
           "Every parameter port of the FMUs, with its unit, default, range and description, as its",
           "dataclass field declares it (`flexfmu._checks.param`); the FMU ports, their checks and this",
           "page all read the field. Defaults are the FMI start values of the dataclass' defaults (an",
           "FMU may start from another instance, e.g. RigidAirframe from `EQUIVALENT_RIGID`); \"none\"",
           "is the FMI value that stands for the Python `None` (or `inf`). Written by",
           "`python -m flexfmu.fmu.codec > docs/parameters.md`; `tests/test_codec.py` checks it is current.",
           ""]
    for cls in documented():
        out += [f"## `{cls.__name__}` ({cls.__module__})", "",
                "| name | unit | default | range | none | description |", "|---|---|---|---|---|---|"]
        for n, f in parameters(cls).items():
            md = f.metadata
            name = {v: k for k, v in ALIASES.items()}.get(n, n)
            none = "" if md["none"] is None else (f"< {md['none_below']:g}" if md["none_below"] is not None
                                                  else f"<= {md['none']:g}")
            choices = ("" if not md["choices"] else f"one of {', '.join(md['choices'])} (a String)"
                       if md.get("as_text") else f" ({', '.join(f'{i} = {c}' for i, c in enumerate(md['choices']))})")
            doc = md["doc"].replace("|", "\\|")
            out.append(f"| `{name}` | {md['unit']} | {_cell(encode_value(f, _default(f)))} | "
                       f"{_checks.describe_range(md)}{choices} | {none} | {doc} |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(markdown(), end="")
