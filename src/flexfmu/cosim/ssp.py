"""SSP 1.0 archives of flexfmu systems: write (:func:`export_ssp`) and read (:func:`load_ssp`).

An ``.ssp`` is a zip holding ``SystemStructure.ssd`` and the FMUs under
``resources/``. The SSD written here carries

* one ``ssd:Component`` per instance, ``source="resources/<Model>.fmu"``;
* its connectors: every output, the inputs that are connected, and the
  parameters that are bound, each typed ``ssc:Real unit=...`` (or
  ``ssc:Boolean``) with the unit of the FMU's modelDescription. Unconnected
  inputs are left out on purpose: ``fmpy.ssp.simulate_ssp`` writes 0.0 to
  every input connector it knows at every step, which would overwrite the
  FMU's own start value;
* the system's parameter values inline (``ssd:ParameterValues`` holding an
  ``ssv:ParameterSet``, parameter names relative to the component);
* the connections (``startElement.startConnector -> endElement.endConnector``);
* ``ssd:Units`` with SI base-unit exponents;
* ``ssd:DefaultExperiment startTime/stopTime`` with two annotations: the OSP
  one libcosim reads for the step (``osp:Algorithm/osp:FixedStepAlgorithm
  baseStepSize``; libcosim's SSP parser takes the step from nowhere else and
  crashes without one) and a flexfmu one holding the step, the algorithm and
  the recorded columns, so that :func:`load_ssp` gives back the same
  :class:`~flexfmu.cosim.system.System`.

The archive validates against the SSP 1.0 schemas shipped with fmpy.
"""
from __future__ import annotations

import math
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from flexfmu import unpack
from flexfmu._checks import parse_number
from flexfmu.cosim.system import Component, System, parameter_variables, validate
from flexfmu.errors import FlexError
from flexfmu.fmu.base import UNITS
from flexfmu.fmu.build import fmu_path

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "flexfmu": "https://github.com/flexfmu/flexfmu/ssp",
}
OSP_ANNOTATION = "com.opensimulationplatform"
FLEXFMU_ANNOTATION = "org.flexfmu.cosim.system"
for _p, _u in NS.items():
    ET.register_namespace(_p, _u)


def _q(tag: str) -> str:
    prefix, local = tag.split(":")
    return f"{{{NS[prefix]}}}{local}"


def _num(v: float) -> str:
    return repr(float(v))


def _model_descriptions(system: System, fmu_dir: Path | None):
    """instance -> (fmu path, ModelDescription); builds model names on demand."""
    from fmpy import read_model_description

    out, cache = {}, {}
    for name, comp in system.components.items():
        if comp.fmi != 2:
            raise FlexError(f"{system.label}: components.{name}.fmi = {comp.fmi}: an SSP export "
                            f"holds FMI 2.0 FMUs (libcosim, fmpy.ssp and Ecos run FMI 2 here); "
                            f"drop the fmi key to export it")
        if comp.step is not None:
            raise FlexError(f"{system.label}: components.{name}.step = {comp.step:g} s: an SSP "
                            f"export has one communication step; drop the component's step")
        path = fmu_path(comp.fmu, fmu_dir, system.base).resolve()
        if path not in cache:
            cache[path] = read_model_description(str(path), validate=False)
        out[name] = (path, cache[path])
    return out


def _ssd(system: System, mds: dict, name: str) -> ET.Element:
    connected_in = {(d, dv) for d, dv, _, _ in system.connections}
    root = ET.Element(_q("ssd:SystemStructureDescription"), {"version": "1.0", "name": name})
    sysel = ET.SubElement(root, _q("ssd:System"), {
        "name": name, "description": f"flexfmu system {system.label}"})
    elements = ET.SubElement(sysel, _q("ssd:Elements"))
    units: set[str] = set()
    sources: dict[str, Path] = {}
    for inst, comp in system.components.items():
        path, md = mds[inst]
        src = f"resources/{path.name}"
        if sources.setdefault(src, path) != path:
            raise FlexError(f"{system.label}: two different FMUs named {path.name} "
                            f"({sources[src]} and {path})")
        variables = parameter_variables(system, inst, path.name,
                                        {v.name: v for v in md.modelVariables})
        el = ET.SubElement(elements, _q("ssd:Component"), {
            "name": inst, "type": "application/x-fmu-sharedlibrary", "source": src})
        conns = ET.SubElement(el, _q("ssd:Connectors"))
        for v in md.modelVariables:
            if v.causality == "output":
                kind = "output"
            elif v.causality == "input" and (inst, v.name) in connected_in:
                kind = "input"
            elif v.causality == "parameter" and v.name in comp.parameters:
                kind = "parameter"
            else:
                continue
            c = ET.SubElement(conns, _q("ssd:Connector"), {"name": v.name, "kind": kind})
            if v.type == "Real":
                attrs = {}
                if v.unit:
                    attrs["unit"] = v.unit
                    units.add(v.unit)
                ET.SubElement(c, _q("ssc:Real"), attrs)
            elif v.type in ("Integer", "Boolean", "String"):
                ET.SubElement(c, _q(f"ssc:{v.type}"))
            else:  # pragma: no cover - pythonfmu writes only the four basic types
                raise FlexError(f"{path.name}: variable {v.name} has unsupported type {v.type}")
        if not len(conns):
            el.remove(conns)
        if comp.parameters:
            pbs = ET.SubElement(el, _q("ssd:ParameterBindings"))
            pb = ET.SubElement(pbs, _q("ssd:ParameterBinding"))
            pv = ET.SubElement(pb, _q("ssd:ParameterValues"))
            ps = ET.SubElement(pv, _q("ssv:ParameterSet"), {"version": "1.0", "name": f"{inst}"})
            params = ET.SubElement(ps, _q("ssv:Parameters"))
            for k, val in comp.parameters.items():
                v = variables[k]
                p = ET.SubElement(params, _q("ssv:Parameter"), {"name": k})
                if v.type == "Boolean":
                    ET.SubElement(p, _q("ssv:Boolean"), {"value": "true" if val else "false"})
                elif v.type == "Integer":
                    ET.SubElement(p, _q("ssv:Integer"), {"value": str(int(val))})
                elif v.type == "String":   # e.g. a Playback file (absolute after system.load)
                    ET.SubElement(p, _q("ssv:String"), {"value": str(val)})
                else:
                    attrs = {"value": _num(val)}
                    if v.unit:
                        attrs["unit"] = v.unit
                    ET.SubElement(p, _q("ssv:Real"), attrs)
    if system.connections:
        cs = ET.SubElement(sysel, _q("ssd:Connections"))
        for dst, dv, src, sv in system.connections:
            for inst, var in ((dst, dv), (src, sv)):
                if var not in {v.name for v in mds[inst][1].modelVariables}:
                    raise FlexError(f"{system.label}: connection {src}.{sv} -> {dst}.{dv}: "
                                    f"{inst} has no variable {var!r}")
            ET.SubElement(cs, _q("ssd:Connection"), {
                "startElement": src, "startConnector": sv,
                "endElement": dst, "endConnector": dv})
    if units:
        us = ET.SubElement(root, _q("ssd:Units"))
        for u in sorted(units):
            ue = ET.SubElement(us, _q("ssc:Unit"), {"name": u})
            ET.SubElement(ue, _q("ssc:BaseUnit"), {k: str(v) for k, v in UNITS.get(u, {}).items()})
    de = ET.SubElement(root, _q("ssd:DefaultExperiment"), {
        "startTime": _num(system.start), "stopTime": _num(system.stop)})
    anns = ET.SubElement(de, _q("ssd:Annotations"))
    osp = ET.SubElement(anns, _q("ssc:Annotation"), {"type": OSP_ANNOTATION})
    alg = ET.SubElement(osp, _q("osp:Algorithm"))
    ET.SubElement(alg, _q("osp:FixedStepAlgorithm"), {"baseStepSize": _num(system.step)})
    ff = ET.SubElement(anns, _q("ssc:Annotation"), {"type": FLEXFMU_ANNOTATION})
    exp = ET.SubElement(ff, _q("flexfmu:Experiment"), {
        "step": _num(system.step), "algorithm": system.algorithm})
    if system.order:
        exp.set("order", " ".join(system.order))
    for col, (inst, var) in system.record.items():
        ET.SubElement(exp, _q("flexfmu:Record"), {"column": col, "variable": f"{inst}.{var}"})
    return root


def export_ssp(system: System, out: Path, fmu_dir: Path | None = None,
               name: str | None = None) -> Path:
    """Write ``system`` as an SSP 1.0 archive ``out`` (FMUs built on demand); returns ``out``."""
    out = Path(out)
    if out.suffix != ".ssp":
        raise FlexError(f"{out}: an SSP archive must end in .ssp")
    mds = _model_descriptions(system, fmu_dir)
    name = name or (system.path.stem if system.path else "system")
    root = _ssd(system, mds, name)
    ET.indent(root)
    xml = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", xml)
        for path in sorted({p for p, _ in mds.values()}):
            zf.write(path, f"resources/{path.name}")
    tmp.replace(out)
    return out


# -- reading -------------------------------------------------------------------

def _extract(path: Path) -> Path:
    """Unpack ``path`` once into the cache, keyed by its content (:mod:`flexfmu.unpack`)."""
    return unpack.unpacked(path, "ssp", required="SystemStructure.ssd")


def _float_attr(el: ET.Element, attr: str, default, where: str):
    text = el.get(attr)
    if text is None:
        return default
    return parse_number(text, f"{where} {attr}", shown=f"{where} {attr}={text!r}")


def _value(p: ET.Element, where: str):
    for typ in ("Real", "Integer", "Boolean", "String"):
        e = p.find(f"ssv:{typ}", NS)
        if e is None:
            continue
        text = e.get("value")
        if typ == "String":
            if text is None:
                raise FlexError(f"{where}: ssv:String has no value")
            return text
        try:
            if typ == "Boolean":
                if text not in ("true", "false", "1", "0"):
                    raise ValueError(text)
                return text in ("true", "1")
            val = float(text) if typ == "Real" else int(text)
        except (TypeError, ValueError):
            raise FlexError(f"{where}: value {text!r} is not a valid {typ}") from None
        if not math.isfinite(val):
            raise FlexError(f"{where}: value {text!r} is not finite")
        return val
    raise FlexError(f"{where}: only Real, Integer, Boolean and String parameters are supported")


def read_ssd(ssd: Path, base: Path, label: str) -> System:
    """Parse ``ssd`` (FMU sources relative to ``base``) into a :class:`System`."""
    try:
        root = ET.parse(ssd).getroot()
    except ET.ParseError as exc:
        raise FlexError(f"{label}: SystemStructure.ssd is not valid XML: {exc}") from None
    if root.tag != _q("ssd:SystemStructureDescription"):
        raise FlexError(f"{label}: not an SSP 1.0 SystemStructureDescription")
    sysel = root.find("ssd:System", NS)
    if sysel is None:
        raise FlexError(f"{label}: SystemStructure.ssd has no ssd:System")
    comps: dict[str, Component] = {}
    outputs: list[tuple[str, str]] = []
    for el in sysel.findall("ssd:Elements/ssd:Component", NS):
        inst, src = el.get("name"), el.get("source")
        if not inst or not src:
            raise FlexError(f"{label}: a component lacks its name or source")
        fmu = (base / src).resolve()
        if not fmu.exists():
            raise FlexError(f"{label}: component {inst}: FMU {src} is not in the archive")
        params = {}
        for ps in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            if ps.get("source"):
                raise FlexError(f"{label}: component {inst}: parameter files (.ssv) are not "
                                f"supported, only inline ParameterValues")
            prefix = ps.get("prefix", "")
            for p in ps.findall("ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/"
                                "ssv:Parameter", NS):
                pname = p.get("name", "")
                if prefix and pname.startswith(prefix):
                    pname = pname[len(prefix):]
                params[pname] = _value(p, f"{label}: component {inst}: parameter {pname}")
        for c in el.findall("ssd:Connectors/ssd:Connector", NS):
            if c.get("kind") == "output":
                outputs.append((inst, c.get("name")))
        comps[inst] = Component(inst, str(fmu), params)
    if not comps:
        raise FlexError(f"{label}: the system has no components")
    conns = []
    for c in sysel.findall("ssd:Connections/ssd:Connection", NS):
        src, sv, dst, dv = (c.get(k) for k in ("startElement", "startConnector",
                                               "endElement", "endConnector"))
        if src is None or dst is None:
            raise FlexError(f"{label}: connections to the system boundary are not supported "
                            f"({src}.{sv} -> {dst}.{dv})")
        for inst in (src, dst):
            if inst not in comps:
                raise FlexError(f"{label}: connection {src}.{sv} -> {dst}.{dv}: "
                                f"unknown component {inst!r}")
        conns.append((dst, dv, src, sv))
    start, stop, step, algorithm, order, record = 0.0, 10.0, None, "jacobi", None, {}
    de = root.find("ssd:DefaultExperiment", NS)
    if de is not None:
        where = f"{label}: SystemStructure.ssd: ssd:DefaultExperiment"
        start = _float_attr(de, "startTime", 0.0, where)
        stop = _float_attr(de, "stopTime", 10.0, where)
        for ann in de.findall("ssd:Annotations/ssc:Annotation", NS):
            if ann.get("type") == OSP_ANNOTATION:
                fs = ann.find("osp:Algorithm/osp:FixedStepAlgorithm", NS)
                if fs is not None and step is None:
                    step = _float_attr(fs, "baseStepSize", None, f"{where} osp:FixedStepAlgorithm")
            elif ann.get("type") == FLEXFMU_ANNOTATION:
                exp = ann.find("flexfmu:Experiment", NS)
                if exp is not None:
                    step = _float_attr(exp, "step", None, f"{where} flexfmu:Experiment") or step
                    algorithm = exp.get("algorithm", algorithm)
                    order = exp.get("order", "").split() or None
                    for r in exp.findall("flexfmu:Record", NS):
                        inst, _, var = (r.get("variable") or "").partition(".")
                        col = r.get("column")
                        if not col or not inst or not var:
                            raise FlexError(f"{where} flexfmu:Record needs column and "
                                            f"variable=\"instance.variable\"")
                        record[col] = (inst, var)
    if step is None:
        raise FlexError(f"{label}: no step size (DefaultExperiment annotation "
                        f"osp:FixedStepAlgorithm baseStepSize)")
    if not record:  # a foreign SSP: record every output connector
        record = {f"{i}.{v}": (i, v) for i, v in outputs}
    for col, (inst, var) in record.items():
        if inst not in comps:
            raise FlexError(f"{label}: recorded column {col}: unknown component {inst!r}")
    s = System(path=None, components=comps, connections=conns, record=record, start=start,
               stop=stop, step=step, algorithm=algorithm, order=order)
    validate(s, keys={"start": "ssd:DefaultExperiment startTime", "stop": "ssd:DefaultExperiment stopTime",
                      "step": "the step (baseStepSize)", "algorithm": "the flexfmu algorithm"})
    return s


def load_ssp(path: str | Path) -> System:
    """Read an ``.ssp`` archive (or an ``.ssd`` beside its resources) into a
    :class:`System` the project's master runs; FMUs are unpacked to a cache."""
    path = Path(path)
    if not path.exists():
        raise FlexError(f"SSP file {path} does not exist")
    if path.suffix == ".ssd":
        s = read_ssd(path, path.parent, str(path))
    else:
        d = _extract(path)
        s = read_ssd(d / "SystemStructure.ssd", d, str(path))
    s.path = path
    return s


def ssp_parameter_set(system: System):
    """The system's parameter values as an ``fmpy.ssp.ssd.ParameterSet`` (names
    ``instance.variable``), which ``fmpy.ssp.simulate_ssp`` needs explicitly:
    it ignores the bindings inside the SSD. Booleans stay Python bools:
    ``simulate_ssp`` sets a Boolean to ``value != 0.0``, which is right for a
    bool and always true for the strings an .ssv would give."""
    from fmpy.ssp.ssd import Parameter, ParameterSet

    params = []
    for inst, comp in system.components.items():
        for k, v in comp.parameters.items():
            if isinstance(v, str):
                raise FlexError(f"{system.label}: components.{inst}.parameters.{k} = {v!r}: "
                                f"fmpy.ssp.simulate_ssp cannot set String parameters "
                                f"(run the .ssp in the project's master or libcosim)")
            if isinstance(v, bool):
                params.append(Parameter(name=f"{inst}.{k}", type="Boolean", value=v))
            else:
                params.append(Parameter(name=f"{inst}.{k}", type="Real", value=float(v)))
    return ParameterSet(name="flexfmu", parameters=params)
