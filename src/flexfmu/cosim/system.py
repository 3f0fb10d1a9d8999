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
    if not isinstance(ref, str) or ref.count(".") < 1:
        raise FlexError(f"{path}: {where}: {ref!r} is not of the form instance.variable")
    inst, var = ref.split(".", 1)
    return inst, var


def parse(data: dict, path: Path | None = None) -> System:
    """Build a :class:`System` from the parsed TOML ``data``; errors name the file and key."""
    label = str(path) if path else "<system>"
    exp = data.get("experiment", {})
    comps = {}
    for name, c in (data.get("components") or {}).items():
        if not isinstance(c, dict) or "fmu" not in c:
            raise FlexError(f"{label}: [components.{name}] needs an 'fmu' entry")
        params = c.get("parameters", {}) or {}
        params = dict(params)
        for k, v in params.items():
            if isinstance(v, bool):
                continue
            if isinstance(v, str):
                if k == "file" and v and path is not None and not Path(v).is_absolute():
                    params[k] = str((Path(path).resolve().parent / v).resolve())   # relative to this file
                continue
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise FlexError(f"{label}: components.{name}.parameters.{k} = {v!r} "
                                f"is not a finite number")
        comps[name] = Component(name, str(c["fmu"]), dict(params))
    if not comps:
        raise FlexError(f"{label}: no [components.*] tables")
    conns = []
    for dst, src in (data.get("connections") or {}).items():
        di, dv = _split(dst, "connections", label)
        si, sv = _split(src, f"connections.{dst}", label)
        for inst, ref in ((di, dst), (si, src)):
            if inst not in comps:
                raise FlexError(f"{label}: connection {src} -> {dst}: unknown component {inst!r}")
        conns.append((di, dv, si, sv))
    record = {}
    for col, ref in (data.get("record") or {}).items():
        inst, var = _split(ref, f"record.{col}", label)
        if inst not in comps:
            raise FlexError(f"{label}: record.{col}: unknown component {inst!r}")
        record[col] = (inst, var)
    sysm = System(path=path, components=comps, connections=conns, record=record,
                  start=float(exp.get("start", 0.0)), stop=float(exp.get("stop", 10.0)),
                  step=float(exp.get("step", 1e-3)),
                  algorithm=str(exp.get("algorithm", "gauss-seidel")),
                  order=exp.get("order"))
    validate(sysm)
    return sysm


def validate(s: System) -> None:
    if s.algorithm not in ("gauss-seidel", "jacobi"):
        raise FlexError(f"{s.label}: experiment.algorithm = {s.algorithm!r}: use "
                        f"'gauss-seidel' or 'jacobi'")
    if not (math.isfinite(s.step) and s.step > 0):
        raise FlexError(f"{s.label}: experiment.step = {s.step} must be > 0")
    if not (math.isfinite(s.stop) and s.stop > s.start):
        raise FlexError(f"{s.label}: experiment.stop = {s.stop} must exceed start = {s.start}")
    if s.order:
        if sorted(s.order) != sorted(s.components):
            raise FlexError(f"{s.label}: experiment.order must list every component once")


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
