"""System files: which FMUs, instances, parameters, connections, step and stop.

A system is a TOML file (format documented in ``orchestration/README.md``)::

    [experiment]
    start = 0.0            # [s]
    stop = 10.0            # [s]
    step = 0.001           # communication step [s]
    algorithm = "gauss-seidel"     # or "jacobi"

    [components.airframe]
    fmu = "FlexibleAirframe"       # a model name (built on demand) or a path to an .fmu
    parameters = { x0 = 1.0, z0 = 1.0 }

    [components.sensor1]
    fmu = "StrainSensor"
    fmi = 3                        # optional: the FMI 3.0 twin of a model name (default 2)
    step = 0.005                   # optional: its own communication step [s], a whole
                                   # multiple of experiment.step (default: that step)

    [connections]                  # input = source output, one source per input
    "rotors.u1" = "controller.u1"

    [record]                       # column = instance.variable
    x = "airframe.x"

Parameter values are numbers, booleans (Boolean variables) or strings (String
variables); a relative path given for a parameter named ``file`` is resolved
against the system file's directory.

Swapping a model is changing one ``fmu =`` line. Gauss-Seidel runs the
components in the order of the connection graph; a feedback loop is broken
at the component listed first in the file (or give ``order = [...]`` in
``[experiment]``).
"""
from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from flexfmu import resources
from flexfmu._toml import inline_table, toml_value
from flexfmu.errors import FlexError


@dataclass
class Component:
    name: str
    fmu: str
    parameters: dict = field(default_factory=dict)
    step: float | None = None     # own communication step [s]; None: the master's step
    fmi: int = 2                  # FMI version of a model name's FMU (2 or 3)


@dataclass
class System:
    path: Path | None
    components: dict          # name -> Component, in file order
    connections: list         # (dst_instance, dst_var, src_instance, src_var)
    record: dict              # column -> (instance, var)
    start: float = 0.0
    stop: float = 10.0
    step: float = 1e-3
    algorithm: str = "gauss-seidel"
    order: list | None = None

    @property
    def base(self) -> Path:
        return self.path.parent if self.path else Path.cwd()

    def copy(self) -> "System":
        return copy.deepcopy(self)

    def set_fmu(self, instance: str, fmu: str) -> None:
        self._component(instance).fmu = fmu

    def set_parameter(self, instance: str, name: str, value) -> None:
        self._component(instance).parameters[name] = value

    def _component(self, instance: str) -> Component:
        if instance not in self.components:
            raise FlexError(f"{self.label}: no component {instance!r} "
                            f"(have {', '.join(self.components)})")
        return self.components[instance]

    @property
    def label(self) -> str:
        return str(self.path) if self.path else "<system>"

    def component_every(self, name: str) -> int:
        """How many master steps one communication step of component ``name`` spans (1 if it
        has no step of its own); :func:`validate` checks that its step is a whole multiple."""
        own = self.components[name].step
        return 1 if own is None else max(1, round(own / self.step))

    def execution_order(self) -> list[str]:
        """Gauss-Seidel order: topological in the connection graph; a cycle is
        broken at the remaining component listed first in the file."""
        if self.order:
            return list(self.order)
        names = list(self.components)
        deps = {n: set() for n in names}
        for dst, _, src, _ in self.connections:
            if src != dst:
                deps[dst].add(src)
        done: list[str] = []
        left = list(names)
        while left:
            ready = [n for n in left if deps[n] <= set(done)]
            pick = ready[0] if ready else left[0]
            done.append(pick)
            left.remove(pick)
        return done


def parameter_variables(s: "System", instance: str, fmu_name: str, variables: dict) -> dict:
    """The model variables a component's ``parameters`` name, checked: each must
    exist and be a parameter (or input start value). Errors name file, key and FMU."""
    out = {}
    for k in s.components[instance].parameters:
        v = variables.get(k)
        where = f"{s.label}: components.{instance}.parameters.{k}"
        if v is None:
            raise FlexError(f"{where}: {fmu_name} has no variable {k!r}")
        if v.causality not in ("parameter", "input"):
            raise FlexError(f"{where}: {k!r} is a {v.causality}, not a parameter")
        value = s.components[instance].parameters[k]
        if (v.type == "String") != isinstance(value, str):
            raise FlexError(f"{where} = {value!r}: {fmu_name}'s {k} is a {v.type}, "
                            f"give {'a quoted string' if v.type == 'String' else 'no string'}")
        if v.type == "Boolean" and value not in (True, False):      # true/false or 1/0
            raise FlexError(f"{where} = {value!r}: {fmu_name}'s {k} is a Boolean, give true or false")
        out[k] = v
    return out


def _split(ref: str, where: str, path) -> tuple[str, str]:
    if not isinstance(ref, str) or ref.count(".") < 1 or ref.startswith(".") or ref.endswith("."):
        raise FlexError(f"{path}: {where}: {ref!r} is not of the form instance.variable")
    inst, var = ref.split(".", 1)
    return inst, var


#: the type names of a real number in FMI 2.0 and FMI 3.0 model descriptions
REAL_TYPES = ("Real", "Float64")

#: the schema of a system file: top-level tables and the keys of [experiment]
_TOP = ("experiment", "components", "connections", "record")
_EXPERIMENT = {"start": "a number [s]", "stop": "a number [s]", "step": "a number [s]",
               "algorithm": "'gauss-seidel' or 'jacobi'", "order": "a list of component names"}
_COMPONENT = ("fmu", "parameters", "step", "fmi")


def _table(label: str, where: str, value) -> dict:
    if not isinstance(value, dict):
        raise FlexError(f"{label}: {where} = {value!r} must be a table ([{where}] or {{...}})")
    return value


def _exp_number(label: str, exp: dict, key: str, default: float) -> float:
    v = exp.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise FlexError(f"{label}: experiment.{key} = {v!r} must be a finite number ({_EXPERIMENT[key]})")
    return float(v)


def parse(data: dict, path: Path | None = None) -> System:
    """Build a :class:`System` from the parsed TOML ``data``; errors name the file and key.

    The file is checked against its schema (tables, keys, value types) here; against
    the FMUs' model descriptions by :func:`check_variables` before anything runs."""
    label = str(path) if path else "<system>"
    for k in data:
        if k not in _TOP:
            raise FlexError(f"{label}: unknown top-level key {k!r}; a system file has "
                            f"{', '.join(f'[{t}]' for t in _TOP)}")
    exp = _table(label, "experiment", data.get("experiment", {}))
    for k in exp:
        if k not in _EXPERIMENT:
            raise FlexError(f"{label}: experiment.{k}: unknown key; use {', '.join(_EXPERIMENT)}")
    comps = {}
    for name, c in _table(label, "components", data.get("components", {})).items():
        if not isinstance(c, dict) or "fmu" not in c:
            raise FlexError(f"{label}: [components.{name}] needs an 'fmu' entry")
        for k in c:
            if k not in _COMPONENT:
                raise FlexError(f"{label}: components.{name}.{k}: unknown key; use "
                                f"{', '.join(_COMPONENT)}")
        if not isinstance(c["fmu"], str) or not c["fmu"].strip():
            raise FlexError(f"{label}: components.{name}.fmu = {c['fmu']!r} must be a model name "
                            f"or an .fmu path (text)")
        params = dict(_table(label, f"components.{name}.parameters", c.get("parameters", {}) or {}))
        for k, v in params.items():
            if isinstance(v, bool):
                continue
            if isinstance(v, str):
                if (k == "file" or k.endswith("_file")) and v and path is not None and not Path(v).is_absolute():
                    params[k] = str((Path(path).resolve().parent / v).resolve())   # relative to this file
                continue
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise FlexError(f"{label}: components.{name}.parameters.{k} = {v!r} "
                                f"is not a finite number")
        own = c.get("step")
        if own is not None and (isinstance(own, bool) or not isinstance(own, (int, float))
                                or not math.isfinite(own) or own <= 0):
            raise FlexError(f"{label}: components.{name}.step = {own!r} must be a number > 0 [s]")
        fmi = c.get("fmi", 2)
        if fmi not in (2, 3) or isinstance(fmi, bool):
            raise FlexError(f"{label}: components.{name}.fmi = {fmi!r}: use 2 or 3")
        comps[name] = Component(name, c["fmu"], params, None if own is None else float(own), fmi)
    if not comps:
        raise FlexError(f"{label}: no [components.*] tables")
    conns = []
    for dst, src in _table(label, "connections", data.get("connections", {})).items():
        di, dv = _split(dst, "connections", label)
        si, sv = _split(src, f"connections.{dst}", label)
        for inst, ref in ((di, dst), (si, src)):
            if inst not in comps:
                raise FlexError(f"{label}: connection {src} -> {dst}: unknown component {inst!r}")
        conns.append((di, dv, si, sv))
    record = {}
    for col, ref in _table(label, "record", data.get("record", {})).items():
        inst, var = _split(ref, f"record.{col}", label)
        if inst not in comps:
            raise FlexError(f"{label}: record.{col}: unknown component {inst!r}")
        record[col] = (inst, var)
    algorithm = exp.get("algorithm", "gauss-seidel")
    if not isinstance(algorithm, str):
        raise FlexError(f"{label}: experiment.algorithm = {algorithm!r}: use 'gauss-seidel' or 'jacobi'")
    order = exp.get("order")
    if order is not None and (not isinstance(order, list) or not all(isinstance(n, str) for n in order)):
        raise FlexError(f"{label}: experiment.order = {order!r} must be a list of component names")
    sysm = System(path=path, components=comps, connections=conns, record=record,
                  start=_exp_number(label, exp, "start", 0.0), stop=_exp_number(label, exp, "stop", 10.0),
                  step=_exp_number(label, exp, "step", 1e-3), algorithm=algorithm, order=order)
    validate(sysm)
    return sysm


#: option names for the experiment fields when they come from the command line
FILE_KEYS = {"start": "experiment.start", "stop": "experiment.stop", "step": "experiment.step",
             "algorithm": "experiment.algorithm"}


def n_steps(start: float, stop: float, step: float) -> int | None:
    """The number of communication steps from ``start`` to ``stop``, or None if the span
    is not a whole number of steps (to a relative 1e-9)."""
    n = (stop - start) / step
    k = round(n)
    return int(k) if k >= 1 and abs(n - k) <= 1e-9 * max(1.0, n) else None


def validate(s: System, keys: dict | None = None) -> None:
    """The experiment in itself: algorithm, a positive step, a stop that is a whole number of
    steps after start. ``keys`` names the fields in errors (default: the file's keys)."""
    k = {**FILE_KEYS, **(keys or {})}
    if s.algorithm not in ("gauss-seidel", "jacobi"):
        raise FlexError(f"{s.label}: {k['algorithm']} = {s.algorithm!r}: use "
                        f"'gauss-seidel' or 'jacobi'")
    if not (math.isfinite(s.step) and s.step > 0):
        raise FlexError(f"{s.label}: {k['step']} = {s.step:g} must be > 0")
    if not (math.isfinite(s.start) and math.isfinite(s.stop) and s.stop > s.start):
        raise FlexError(f"{s.label}: {k['stop']} = {s.stop:g} must exceed start = {s.start:g}")
    span = s.stop - s.start
    if s.step > span * (1 + 1e-9):
        raise FlexError(f"{s.label}: {k['step']} = {s.step:g} s is longer than the run "
                        f"(stop - start = {span:g} s); give a step of at most {span:g} s")
    if n_steps(s.start, s.stop, s.step) is None:
        lo = s.start + math.floor(span / s.step) * s.step
        hi = s.start + math.ceil(span / s.step) * s.step
        raise FlexError(f"{s.label}: {k['stop']} = {s.stop:g} s is not a whole number of steps "
                        f"of {s.step:g} s after start = {s.start:g} s ({span / s.step:.4g} steps); "
                        f"use stop = {lo:.10g} or {hi:.10g}")
    if s.order:
        if sorted(s.order) != sorted(s.components):
            raise FlexError(f"{s.label}: experiment.order must list every component once")
    for name, c in s.components.items():
        if c.step is None:
            continue
        ratio = c.step / s.step
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            lo, hi = max(1, math.floor(ratio)) * s.step, max(1, math.ceil(ratio)) * s.step
            raise FlexError(f"{s.label}: components.{name}.step = {c.step:g} s is not a whole "
                            f"multiple of {k['step']} = {s.step:g} s; use {lo:.10g} or {hi:.10g}")


def check_variables(s: System, variables: dict, fmu_names: dict) -> None:
    """The system against its FMUs' model descriptions, before anything runs: every connection
    goes from a Real output to a Real input (causality, variability, type), every recorded
    column is a Real output, every parameter exists and has the right type.
    ``variables``: instance -> {name: fmpy ScalarVariable}; ``fmu_names``: instance -> FMU file
    name. Errors name the file, the key and the FMU."""
    seen: dict[tuple, str] = {}
    for dst, dv, src, sv in s.connections:
        what = f"{s.label}: connections.\"{dst}.{dv}\" = \"{src}.{sv}\""
        for inst, var, role in ((src, sv, "source"), (dst, dv, "input")):
            if var not in variables[inst]:
                raise FlexError(f"{what}: {inst} ({fmu_names[inst]}) has no variable {var!r}")
        a, b = variables[src][sv], variables[dst][dv]
        if a.causality != "output":
            raise FlexError(f"{what}: {src}.{sv} is a {a.variability} {a.causality}, not an output; "
                            f"only outputs can feed an input")
        if b.causality != "input":
            raise FlexError(f"{what}: {dst}.{dv} is a {b.causality}, not an input; "
                            f"a connection must end at an input")
        for inst, var, v in ((src, sv, a), (dst, dv, b)):
            if v.type not in REAL_TYPES:
                raise FlexError(f"{what}: {inst}.{var} is a {v.type}; the master connects Real "
                                f"(FMI 3: Float64) variables only")
        if (dst, dv) in seen:
            raise FlexError(f"{what}: {dst}.{dv} is already fed by {seen[(dst, dv)]}")
        seen[(dst, dv)] = f"{src}.{sv}"
    for col, (inst, var) in s.record.items():
        v = variables[inst].get(var)
        if v is None:
            raise FlexError(f"{s.label}: record.{col} = \"{inst}.{var}\": {inst} "
                            f"({fmu_names[inst]}) has no variable {var!r}")
        if v.causality != "output" or v.type not in REAL_TYPES:
            raise FlexError(f"{s.label}: record.{col} = \"{inst}.{var}\": {inst}.{var} is a "
                            f"{v.type} {v.causality}, not a Real output")
    for inst in s.components:
        parameter_variables(s, inst, fmu_names[inst], variables[inst])


def scenarios() -> list[str]:
    """Names of the shipped system files (``traj1``, ..., ``bench``)."""
    return sorted(f.stem for f in resources.systems_dir().glob("*.toml"))


def find(ref: str | Path) -> Path:
    """A system file's path: ``ref`` itself, or a shipped scenario name such as ``traj3``."""
    p = Path(ref)
    if not p.suffix and not p.exists():
        p = resources.systems_dir() / f"{ref}.toml"
        if not p.exists():
            raise FlexError(f"unknown scenario {str(ref)!r}; known: {', '.join(scenarios())} "
                            f"(or give a system file path)")
    if not p.exists():
        raise FlexError(f"system file {p} does not exist")
    return p


def load_toml(ref: str | Path) -> System:
    """Load a TOML system file (or a shipped scenario name)."""
    p = find(ref)
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise FlexError(f"{p}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FlexError(f"{p}: cannot read the system file ({exc})") from None
    return parse(data, p)


def to_toml(s: System, comments=()) -> str:
    """The system as a system file (``orchestration/README.md`` format); ``parse`` of it
    gives back ``s``. The one writer of system files."""
    lines = [f"# {c}" for c in comments]
    if lines:
        lines.append("")
    lines += ["[experiment]", f"start = {toml_value(float(s.start))}",
              f"stop = {toml_value(float(s.stop))}", f"step = {toml_value(float(s.step))}",
              f"algorithm = {toml_value(s.algorithm)}"]
    if s.order:
        lines.append("order = [" + ", ".join(toml_value(n) for n in s.order) + "]")
    lines.append("")
    for name, c in s.components.items():
        lines += [f"[components.{name}]", f"fmu = {toml_value(c.fmu)}"]
        if c.fmi != 2:
            lines.append(f"fmi = {c.fmi}")
        if c.step is not None:
            lines.append(f"step = {toml_value(float(c.step))}")
        if c.parameters:
            lines.append(f"parameters = {inline_table(c.parameters)}")
        lines.append("")
    lines += ["[connections]", *(f'"{di}.{dv}" = "{si}.{sv}"' for di, dv, si, sv in s.connections), ""]
    lines += ["[record]", *(f'{k} = "{i}.{v}"' for k, (i, v) in s.record.items()), ""]
    return "\n".join(lines)


def write(s: System, path: str | Path, comments=()) -> Path:
    """Write ``s`` as a system file at ``path``."""
    path = Path(path)
    path.write_text(to_toml(s, comments))
    return path
