"""Issue 11, classes 2, 4 and 5: bad system files, runs that would not do what was asked,
and what a run leaves behind. Each error is one line naming the file and the key; nothing
is written to --out."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest

from flexfmu import unpack
from flexfmu.cli import main
from flexfmu.cosim import loader, master, system
from flexfmu.errors import FlexError

SYSTEMS = Path(system.resources.systems_dir())
PB_SYSTEM = """[experiment]
stop = 1.0
step = 0.001

[components.pb]
fmu = "Playback"
parameters = { file = "x.csv", column = "u" }

[components.airframe]
fmu = "RigidAirframe"

[connections]
"airframe.f1" = "pb.file"

[record]
x = "airframe.x"
"""


def _one_line_error(capsys, argv, *needles):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, (n, err)
    return err


def _traj3(tmp_path, old, new, name="sys.toml"):
    text = (SYSTEMS / "traj3.toml").read_text()
    assert re.search(old, text, flags=re.M)
    p = tmp_path / name
    p.write_text(re.sub(old, new, text, count=1, flags=re.M))
    return p


@pytest.mark.parametrize("old, new, needles", [
    (r"^step = .*$", 'step = "fast"', ["experiment.step = 'fast'", "number"]),
    (r'fmu = "Rotors"', 'fmu = "Rotorz"', ["components.rotors.fmu = 'Rotorz'", "unknown FMU"]),
    (r"^stop = .*$", "stop = 0.32\nstep = 0.07", None),      # duplicate key: TOML error, one line
    (r"^\[experiment\]", "[experiment]\nstpo = 3", ["experiment.stpo", "unknown key"]),
    (r"^\[record\]", '[record]\nbad = "airframe.K"', ["record.bad", "not a Real output"]),
])
def test_bad_system_file_is_one_line(tmp_path, capsys, fmu_dir, old, new, needles):
    p = _traj3(tmp_path, old, new)
    out = tmp_path / "out"
    _one_line_error(capsys, ["run", str(p), "--out", str(out), "--no-plots"], str(p), *(needles or []))
    assert not out.exists()


def test_components_not_a_table(tmp_path, capsys):
    p = tmp_path / "five.toml"
    p.write_text("components = 5\n")
    _one_line_error(capsys, ["run", str(p), "--out", str(tmp_path / "o")], str(p),
                    "components = 5 must be a table")


def test_parameter_port_into_an_input_is_refused_before_running(tmp_path, capsys, fmu_dir):
    (tmp_path / "x.csv").write_text("time,u\n0,1\n1,1\n")
    p = tmp_path / "pb.toml"
    p.write_text(PB_SYSTEM)
    with pytest.raises(FlexError, match=r'pb\.toml: connections\."airframe\.f1" = "pb\.file": '
                                        r"pb\.file is a .*parameter, not an output"):
        master.simulate(loader.load(p))
    p.write_text(PB_SYSTEM.replace('"airframe.f1" = "pb.file"', '"airframe.x" = "pb.file"'))
    with pytest.raises(FlexError, match="not an output|not an input"):
        master.simulate(loader.load(p))


@pytest.fixture(scope="module")
def traj3_ssp(tmp_path_factory, fmu_dir):
    p = tmp_path_factory.mktemp("ssp") / "traj3.ssp"
    assert main(["export-ssp", "traj1", "--out", str(p)]) == 0
    return p


def _rewrite(src: Path, dst: Path, edit):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "SystemStructure.ssd":
                data = edit(data.decode()).encode()
            zout.writestr(info, data)


def test_ssp_stop_time_not_a_number(tmp_path, capsys, traj3_ssp):
    bad = tmp_path / "ten.ssp"
    _rewrite(traj3_ssp, bad, lambda t: re.sub(r'stopTime="[^"]*"', 'stopTime="ten"', t))
    _one_line_error(capsys, ["run", str(bad), "--out", str(tmp_path / "o")], str(bad),
                    "stopTime='ten' is not a number")
    assert not (tmp_path / "o").exists()


def test_ssp_broken_deflate_stream(tmp_path, capsys, traj3_ssp):
    data = bytearray(traj3_ssp.read_bytes())
    with zipfile.ZipFile(traj3_ssp) as zf:
        info = max(zf.infolist(), key=lambda i: i.compress_size)
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    for k in range(start + 1000, start + 1200):
        data[k] ^= 0x5A
    bad = tmp_path / "broken.ssp"
    bad.write_bytes(bytes(data))
    err = _one_line_error(capsys, ["run", str(bad), "--out", str(tmp_path / "o")], str(bad),
                          f"archive member {info.filename!r} is corrupt")
    assert "zlib" not in err.split("corrupt")[0]
    assert not (tmp_path / "o").exists()


# -- class 5: runs that would not do what was asked ----------------------------------------

@pytest.mark.parametrize("argv, needle", [
    (["run", "traj1", "--step", "1", "--stop", "0.3"], "--step = 1 s is longer than the run"),
    (["run", "traj1", "--step", "0.07", "--stop", "0.32"],
     "--stop = 0.32 s is not a whole number of steps of 0.07 s"),
    (["bench", "--sample-rate", "-50"], "--sample-rate must be > 0, got -50"),
    (["bench", "--sample-rate", "0"], "--sample-rate must be > 0, got 0"),
    (["bench", "--stop", "-1"], "--stop must be > 0"),
    (["bench", "--sample-rate", "5000"], "above the communication rate"),
    (["run", "traj1", "--K", "-2"], "--K must be > 0"),
    (["sweep", "traj1", "--param", "airframe.K=1,2", "--workers", "-1"], "--workers must be >= 0"),
    (["design", "--force", "nan"], "not a finite number"),
])
def test_runs_that_would_not_do_what_was_asked(tmp_path, capsys, fmu_dir, argv, needle):
    out = tmp_path / "out"
    _one_line_error(capsys, [*argv, "--out", str(out)] if argv[0] != "design" else argv, needle)
    assert not out.exists()


def test_stop_not_a_whole_number_of_steps_in_a_file(tmp_path):
    p = _traj3(tmp_path, r"^stop = .*$", "stop = 0.32")
    text = p.read_text()
    p.write_text(re.sub(r"^step = .*$", "step = 0.07", text, count=1, flags=re.M))
    with pytest.raises(FlexError, match=r"experiment\.stop = 0\.32 s is not a whole number of steps"
                                        r".*use stop = 0\.28 or 0\.35"):
        loader.load(p)
    s = loader.load("traj1")
    s.stop, s.step = 0.3, 1.0                 # set through the API: refused by the master too
    with pytest.raises(FlexError, match="longer than the run"):
        master.simulate(s)


# -- class 2: leftovers --------------------------------------------------------------------

def test_a_run_leaves_no_temporary_folders_and_reuses_the_unpacked_fmus(tmp_path, fmu_dir):
    tmp = Path(tempfile.gettempdir())
    before = set(tmp.glob("flexfmu_fmus_*")) | set(tmp.glob("flexfmu-ssp-*"))
    env = dict(os.environ, FLEXFMU_CACHE=str(tmp_path / "cache"))
    code = ("import flexfmu; s = flexfmu.load_system('traj1'); s.stop = 0.01; flexfmu.simulate(s); "
            "from flexfmu import unpack; print(sorted(p.name for p in unpack.root().iterdir()))")
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                           check=True).stdout for _ in range(2)]
    assert runs[0] == runs[1] and "fmu-" in runs[0]             # the second run reused the folders
    after = set(tmp.glob("flexfmu_fmus_*")) | set(tmp.glob("flexfmu-ssp-*"))
    assert after <= before


def test_unpack_is_keyed_by_content_and_removes_parts_of_killed_processes(tmp_path, monkeypatch):
    monkeypatch.setenv("FLEXFMU_CACHE", str(tmp_path / "cache"))
    a = tmp_path / "a.zip"
    with zipfile.ZipFile(a, "w") as zf:
        zf.writestr("modelDescription.xml", "<x/>")
    b = tmp_path / "b.zip"
    b.write_bytes(a.read_bytes())
    d = unpack.unpacked(a, "fmu")
    assert unpack.unpacked(b, "fmu") == d and (d / "modelDescription.xml").exists()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = unpack.root() / f".part-{dead.pid}-abc"
    stale.mkdir()
    mine = unpack.root() / f".part-{os.getpid()}-live"
    mine.mkdir()
    c = tmp_path / "c.zip"
    with zipfile.ZipFile(c, "w") as zf:
        zf.writestr("other.txt", "y")
    unpack.unpacked(c, "fmu")
    assert not stale.exists() and mine.exists()
    d = tmp_path / "d.zip"
    with zipfile.ZipFile(d, "w") as zf:
        zf.writestr("only.txt", "z")
    with pytest.raises(FlexError, match="no modelDescription.xml"):
        unpack.unpacked(d, "fmu", required="modelDescription.xml")
    assert {p.name for p in unpack.root().glob(".part-*")} == {mine.name}   # a failed unpack leaves none


def test_killed_builds_leave_nothing_behind(tmp_path):
    from flexfmu.fmu import build
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".build_Rotors_{dead.pid}_x_y"
    live = tmp_path / f".build_Rotors_{os.getpid()}_abc"
    stale.mkdir()
    live.mkdir()
    build._sweep_stale_builds(tmp_path)
    assert not stale.exists() and live.exists()


def test_every_shipped_system_matches_its_fmus(fmu_dir):
    """Each shipped system file (hover_gust_observer included) loads and its connections, records
    and parameters match the FMUs' model descriptions (the check the master makes before running)."""
    from fmpy import read_model_description
    names = system.scenarios()
    assert {"hover_gust", "hover_gust_observer", "traj3_observer"} <= set(names)
    mds = {}
    for name in names:
        s = loader.load(name)
        system.validate(s)
        paths = {inst: master.fmu_path(c.fmu, fmu_dir, s.base).resolve() for inst, c in s.components.items()}
        for p in paths.values():
            if p not in mds:
                mds[p] = {v.name: v for v in read_model_description(str(p)).modelVariables}
        system.check_variables(s, {i: mds[p] for i, p in paths.items()}, {i: p.name for i, p in paths.items()})
