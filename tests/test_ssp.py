"""SSP export and import (flexfmu.cosim.ssp, ``flexfmu export-ssp``)."""
from __future__ import annotations

import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from flexfmu.cli import main
from flexfmu.cosim import loader, master, ssp
from flexfmu.errors import FlexError
from flexfmu.fmu.build import build_all, default_out

NS = ssp.NS


@pytest.fixture(scope="module")
def fmus():
    return build_all(default_out())


@pytest.fixture(scope="module")
def t3_ssp(fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("ssp") / "t3.ssp"
    assert main(["export-ssp", "traj3", "--airframe", "flexible", "--out", str(out)]) == 0
    return out


def _ssd(path):
    with zipfile.ZipFile(path) as zf:
        return ET.fromstring(zf.read("SystemStructure.ssd")), zf.namelist()


def test_archive_layout_and_schema(t3_ssp):
    from fmpy.ssp.ssd import read_ssd

    root, names = _ssd(t3_ssp)
    assert sorted(names) == ["SystemStructure.ssd", "resources/Controller.fmu",
                             "resources/FlexibleAirframe.fmu", "resources/Readout.fmu",
                             "resources/Rotors.fmu", "resources/StrainSensor.fmu",
                             "resources/Trajectory.fmu"]     # one FMU file per model, shared
    ssd = read_ssd(str(t3_ssp))            # validates against the SSP 1.0 schema
    assert [c.name for c in ssd.system.elements] == ["trajectory", "controller", "rotors",
                                                     "airframe", "sensor1", "readout1",
                                                     "sensor2", "readout2"]
    assert root.get("version") == "1.0"
    comps = {c.get("name"): c for c in root.iter(f"{{{NS['ssd']}}}Component")}
    assert comps["airframe"].get("source") == "resources/FlexibleAirframe.fmu"


def test_connectors_units_connections_parameters_step(t3_ssp):
    from fmpy import read_model_description

    root, _ = _ssd(t3_ssp)
    md = read_model_description(str(default_out() / "FlexibleAirframe.fmu"))
    units = {v.name: v.unit for v in md.modelVariables}
    air = next(c for c in root.iter(f"{{{NS['ssd']}}}Component") if c.get("name") == "airframe")
    conns = {c.get("name"): c for c in air.find("ssd:Connectors", NS)}
    assert conns["f1"].get("kind") == "input" and conns["x"].get("kind") == "output"
    assert conns["x0"].get("kind") == "parameter"
    for name, c in conns.items():
        assert c.find("ssc:Real", NS).get("unit") == units[name], name
    assert conns["beta1"].find("ssc:Real", NS).get("unit") == "rad"
    defined = {u.get("name") for u in root.find("ssd:Units", NS)}
    assert {"m", "rad", "N", "rad2/s2"} <= defined
    params = {p.get("name"): float(p.find("ssv:Real", NS).get("value"))
              for p in air.iter(f"{{{NS['ssv']}}}Parameter")}
    assert params == {"x0": 1.0, "z0": 1.0}
    edges = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in root.iter(f"{{{NS['ssd']}}}Connection")}
    assert ("rotors", "f1", "airframe", "f1") in edges
    assert ("airframe", "moment1", "sensor1", "moment") in edges
    assert len(edges) == 17 + 8          # flight loop + 4 per arm sensor chain
    de = root.find("ssd:DefaultExperiment", NS)
    assert float(de.get("stopTime")) == 10.0
    fs = de.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert float(fs.get("baseStepSize")) == 0.001


def test_round_trip_gives_the_same_system(t3_ssp):
    a, b = loader.load("traj3"), loader.load(t3_ssp)
    assert list(a.components) == list(b.components)
    for n in a.components:
        assert a.components[n].parameters == b.components[n].parameters
    assert b.components["airframe"].fmu.endswith("FlexibleAirframe.fmu")
    assert sorted(a.connections) == sorted(b.connections)
    assert a.record == b.record
    assert (a.start, a.stop, a.step, a.algorithm) == (b.start, b.stop, b.step, b.algorithm)


def test_project_master_runs_the_ssp_like_the_toml(t3_ssp):
    a, b = loader.load("traj3"), loader.load(t3_ssp)
    for s in (a, b):
        s.stop = 0.2
    ra, rb = master.simulate(a), master.simulate(b)
    for col in ("time", "x", "z", "beta1", "f1", "v1", "v2"):
        np.testing.assert_array_equal(ra[col], rb[col])


def test_rigid_swap(fmus, tmp_path):
    out = tmp_path / "rigid.ssp"
    assert main(["export-ssp", "traj3", "--airframe", "rigid", "--out", str(out)]) == 0
    root, names = _ssd(out)
    assert "resources/RigidAirframe.fmu" in names
    assert "resources/FlexibleAirframe.fmu" not in names
    s = loader.load(out)
    assert s.components["airframe"].fmu.endswith("RigidAirframe.fmu")


def test_errors(fmus, tmp_path, capsys):
    assert main(["export-ssp", "traj3", "--out", str(tmp_path / "x.zip")]) == 2
    assert "must end in .ssp" in capsys.readouterr().err
    with pytest.raises(FlexError, match="does not exist"):
        ssp.load_ssp(tmp_path / "missing.ssp")
    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    with pytest.raises(FlexError, match="not a zip"):
        ssp.load_ssp(bad)
    # an archive whose SSD names an FMU it does not carry
    src = tmp_path / "ok.ssp"
    ssp.export_ssp(loader.load("traj3"), src)
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(broken, "w") as zo:
        for n in zi.namelist():
            if n != "resources/Rotors.fmu":
                zo.writestr(n, zi.read(n))
    with pytest.raises(FlexError, match="Rotors.fmu is not in the archive"):
        ssp.load_ssp(broken)
    s = loader.load("traj3")
    s.set_parameter("airframe", "nope", 1.0)
    with pytest.raises(FlexError, match="no variable 'nope'"):
        ssp.export_ssp(s, tmp_path / "p.ssp")
