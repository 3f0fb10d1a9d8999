"""Playback / PlaybackCommand (issue 3): the CSV reader and play() of flexfmu.sensing.playback, both FMUs
through fmpy against the library, String/Boolean parameters in system files, the master and SSP."""
from __future__ import annotations

import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from flexfmu.cosim import loader, master, ssp
from flexfmu.errors import FlexError, SimulationError
from flexfmu.sensing import playback

H = 1e-3
N = 300


def _csv(path, text, bom=False):
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode())
    return path


@pytest.fixture
def rec(tmp_path):
    # BOM, a trailing comma, an empty cell in a column that is not played, a blank last line
    return _csv(tmp_path / "rec.csv", "time,force,other,\n0.0,1.0,,\n0.1,3.0,5,\n0.25,-1.5,6,\n\n",
                bom=True)


def test_read_column_bom_trailing_commas_unused_empty_cells(rec):
    r = playback.read_column(rec)
    np.testing.assert_array_equal(r.time, [0.0, 0.1, 0.25])
    np.testing.assert_array_equal(r.values, [1.0, 3.0, -1.5])
    assert r.column == "force"


def test_play_linear_hold_and_outside_the_span(rec):
    r = playback.read_column(rec)
    t = np.array([-1.0, 0.0, 0.05, 0.1, 0.175, 0.25, 9.0])
    np.testing.assert_allclose(r.play(t), [1.0, 1.0, 2.0, 3.0, 0.75, -1.5, -1.5], rtol=1e-14)
    np.testing.assert_array_equal(r.play(t, hold=True), [1.0, 1.0, 1.0, 3.0, 3.0, -1.5, -1.5])
    np.testing.assert_allclose(r.play(t, scale=-2.0), -2.0 * r.play(t), rtol=1e-15)
    # a grid point computed as t + h (one ulp short of the row) counts as reached
    assert r.play(0.1 - 1e-17 - 1e-16, hold=True) == 3.0
    assert r.play(0.0999, hold=True) == 1.0


@pytest.mark.parametrize("text,column,msg", [
    ("time,force\n0,1\n0.1,2\n", "thrust", r"no column 'thrust' in the header \(have time, force\)"),
    ("t,force\n0,1\n", "force", "no time column 'time'"),
    ("time,force\n0,1\n0.1,\n", "force", r"row 3: column 'force' is empty"),
    ("time,force\n0,1\n0.1,nan\n", "force", r"row 3: column 'force' = 'nan' is not finite"),
    ("time,force\n0,1\n0.1,abc\n", "force", r"row 3: column 'force' = 'abc' is not a number"),
    ("time,force\n0,1\n0.2,2\n0.2,3\n", "force", r"row 4: column 'time' = 0.2 does not increase"),
    ("time,force\n", "force", "no data rows"),
])
def test_read_errors_name_file_row_column(tmp_path, text, column, msg):
    p = _csv(tmp_path / "bad.csv", text)
    with pytest.raises(FlexError, match=msg) as e:
        playback.read_column(p, column)
    assert str(e.value).startswith(str(p)) and "\n" not in str(e.value)


def test_missing_file(tmp_path):
    with pytest.raises(FlexError, match="nope.csv: playback file does not exist"):
        playback.read_column(tmp_path / "nope.csv")


# ---------------------------------------------------------------- the FMUs through fmpy

def _run(path, tmp_path, strings=None, reals=None, bools=None, n=N):
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=str(tmp_path / "u")),
                  instanceName="play", modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for k, v in (strings or {}).items():
        s.setString([vr[k]], [v])
    for k, v in (reals or {}).items():
        s.setReal([vr[k]], [v])
    for k, v in (bools or {}).items():
        s.setBoolean([vr[k]], [v])
    s.exitInitializationMode()
    rows = [s.getReal([vr[o] for o in outs])]
    for k in range(n):
        s.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        rows.append(s.getReal([vr[o] for o in outs]))
    s.terminate()
    s.freeInstance()
    return dict(zip(outs, np.array(rows).T)), md


@pytest.mark.parametrize("hold", [False, True])
def test_playback_fmu_equals_library(fmu_dir, tmp_path, rec, hold):
    got, md = _run(fmu_dir / "Playback.fmu", tmp_path, {"file": str(rec)}, {"scale": 2.5},
                   {"hold": hold})
    te = np.concatenate(([0.0], np.arange(N) * H + H))     # doStep(t, h) publishes at t + h
    want = playback.read_column(rec).play(te, hold=hold, scale=2.5)
    np.testing.assert_array_equal(got["force"], want)
    assert np.ptp(got["force"]) > 5                       # it really played the recording
    units = {v.name: v.unit for v in md.modelVariables}
    types = {v.name: v.type for v in md.modelVariables}
    assert units["force"] == "N" and types["file"] == types["column"] == "String"
    assert all(v.description for v in md.modelVariables)


def test_fmu_fails_on_an_empty_cell_instead_of_a_nan(fmu_dir, tmp_path, rec):
    from fmpy.fmi1 import FMICallException
    # column "other" is empty in row 2: initialisation fails (a master reports the FMU's log line)
    with pytest.raises(FMICallException):
        _run(fmu_dir / "PlaybackCommand.fmu", tmp_path, {"file": str(rec), "column": "other"}, n=1)


def test_playback_command_fmu(fmu_dir, tmp_path):
    p = _csv(tmp_path / "u.csv", "time,u\n0,1000\n0.2,3000\n")
    got, md = _run(fmu_dir / "PlaybackCommand.fmu", tmp_path, {"file": str(p), "column": "u"},
                   {"scale": 2.0})
    te = np.concatenate(([0.0], np.arange(N) * H + H))
    want = 2.0 * np.interp(te, [0, 0.2], [1000, 3000])
    np.testing.assert_allclose(got["u1"], want, rtol=1e-13)
    np.testing.assert_array_equal(got["u1"], got["u2"])
    assert {v.name: v.unit for v in md.modelVariables}["u1"] == "rad2/s2"


def test_default_playback_plays_nothing(fmu_dir, tmp_path):
    got, _ = _run(fmu_dir / "Playback.fmu", tmp_path, n=5)
    np.testing.assert_array_equal(got["force"], 0.0)


# ---------------------------------------------------------------- system files and master

def _system(tmp_path, params: str, stop=0.3):
    (tmp_path / "data").mkdir(exist_ok=True)
    _csv(tmp_path / "data" / "f.csv", "time,force,u\n0,0,0\n0.1,10,4000\n0.3,10,4000\n")
    p = tmp_path / "sys" / "play.toml"
    p.parent.mkdir(exist_ok=True)
    p.write_text(f"""
[experiment]
stop = {stop}
step = 0.01
[components.play]
fmu = "Playback"
parameters = {{ {params} }}
[components.cmd]
fmu = "PlaybackCommand"
parameters = {{ file = "../data/f.csv", column = "u", scale = 0.5, hold = true }}
[record]
force = "play.force"
u1 = "cmd.u1"
u2 = "cmd.u2"
""")
    return p


def test_master_string_and_bool_parameters_relative_file(fmu_dir, tmp_path, monkeypatch):
    p = _system(tmp_path, 'file = "../data/f.csv", column = "force"')
    monkeypatch.chdir(tmp_path / "sys")                   # not where the CSV is
    s = loader.load(p)
    assert s.components["play"].parameters["file"] == str((tmp_path / "data" / "f.csv").resolve())
    r = master.simulate(s, fmu_dir=fmu_dir)
    t = r.time
    np.testing.assert_allclose(r["force"], np.interp(t, [0, 0.1, 0.3], [0, 10, 10]), atol=1e-12)
    want_u = 0.5 * np.where(t + 1e-12 >= 0.1, 4000.0, 0.0)    # hold: last row with time <= t
    np.testing.assert_array_equal(r["u1"], want_u)
    np.testing.assert_array_equal(r["u2"], want_u)


def test_master_bad_recording_fails_with_file_and_row(fmu_dir, tmp_path):
    p = _system(tmp_path, 'file = "../data/f.csv", column = "nope"')
    with pytest.raises(SimulationError, match=r"play \(Playback.fmu\).*f.csv: no column 'nope'") as e:
        master.simulate(loader.load(p), fmu_dir=fmu_dir)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("params,msg", [
    ('file = 3.0', r"parameters.file = 3.0: Playback.fmu's file is a String, give a quoted string"),
    ('file = "../data/f.csv", scale = "2"', r"parameters.scale = '2': Playback.fmu's scale is a Real"),
    ('file = "../data/f.csv", hold = 2', r"parameters.hold = 2: Playback.fmu's hold is a Boolean"),
])
def test_parameter_type_errors_name_file_and_key(fmu_dir, tmp_path, params, msg):
    p = _system(tmp_path, params)
    with pytest.raises(FlexError, match=msg) as e:
        master.simulate(loader.load(p), fmu_dir=fmu_dir)
    assert str(p) in str(e.value)


def test_ssp_carries_string_parameters(fmu_dir, tmp_path):
    p = _system(tmp_path, 'file = "../data/f.csv", column = "force"')
    s = loader.load(p)
    out = ssp.export_ssp(s, tmp_path / "play.ssp", fmu_dir=fmu_dir)
    with zipfile.ZipFile(out) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    comp = {c.get("name"): c for c in root.iter(f"{{{ssp.NS['ssd']}}}Component")}
    vals = {e.get("name"): e.find("ssv:String", ssp.NS).get("value")
            for e in comp["play"].iter(f"{{{ssp.NS['ssv']}}}Parameter")
            if e.find("ssv:String", ssp.NS) is not None}
    assert vals == {"file": s.components["play"].parameters["file"], "column": "force"}
    back = ssp.load_ssp(out)
    assert back.components["play"].parameters["column"] == "force"
    assert back.components["cmd"].parameters["hold"] is True
    r0, r1 = master.simulate(s, fmu_dir=fmu_dir), master.simulate(back)
    np.testing.assert_array_equal(r0["force"], r1["force"])
    with pytest.raises(FlexError, match="simulate_ssp cannot set String parameters"):
        ssp.ssp_parameter_set(s)


# -- the per-step player on Python floats and the parse once per content ----------

def test_player_on_floats_is_play_bit_for_bit():
    """Player's per-step value (Python floats, bisection) is play()'s (numpy) bit for bit, at
    random times, at every sample time and one ulp either side, inside and outside the span."""
    rng = np.random.default_rng(18)
    for trial in range(40):
        n = int(rng.integers(1, 30))
        t = np.cumsum(rng.uniform(1e-4, 1.0, n)) + rng.normal()
        v = rng.normal(size=n) * 10.0 ** rng.uniform(-4, 4)
        if n > 2:
            v[1] = v[2]                                  # a flat segment
        ts = np.concatenate([rng.uniform(t[0] - 1, t[-1] + 1, 50), t, np.nextafter(t, np.inf),
                             np.nextafter(t, -np.inf), t * (1 + 5e-13)])
        for hold in (False, True):
            want = playback.play(ts, t, v, hold=hold)
            got = np.array([playback._play_float(float(x), t.tolist(), v.tolist(), hold) for x in ts])
            assert np.array_equal(want.view(np.int64), got.view(np.int64)), (trial, hold)


def test_read_column_parses_a_file_once_and_an_edited_file_again(tmp_path):
    p = _csv(tmp_path / "c.csv", "time,a,b\n0,1,10\n1,2,20\n2,3,30\n")
    a, b = playback.read_column(p, "a"), playback.read_column(p, "b")
    assert len(playback._TABLES) >= 1 and b.values.tolist() == [10.0, 20.0, 30.0]
    a.values[0] = 99.0                                   # a caller's array is its own copy
    assert playback.read_column(p, "a").values.tolist() == [1.0, 2.0, 3.0]
    _csv(p, "time,a,b\n0,1,10\n1,2,21\n2,3,30\n")        # same size, same second: parsed again
    assert playback.read_column(p, "b").values.tolist() == [10.0, 21.0, 30.0]
    _csv(p, "time,a,b\n0,1,10\n1,x,20\n2,3,30\n")
    with pytest.raises(FlexError, match=r"c.csv row 3: column 'a'"):
        playback.read_column(p, "a")
    assert playback.read_column(p, "b").values.tolist() == [10.0, 20.0, 30.0]
    _csv(p, "time,a,b\n0,1,10\n0,2,20\n")
    with pytest.raises(FlexError, match=r"row 3: column 'time' = 0 does not increase"):
        playback.read_column(p, "b")
