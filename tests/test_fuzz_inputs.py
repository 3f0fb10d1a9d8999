"""Issue 11: seeded fuzzing of the measurement reader and the system-file loader. Random
corruptions of good files (truncation, byte flips, deleted, duplicated and swapped lines,
swapped cells) give a correct result or one FlexError line, never another exception."""
from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from flexfmu.cosim import loader, master, system
from flexfmu.errors import FlexError
from flexfmu.fmu.build import fmu_path
from flexfmu.sensing import measurement

DATA = Path(__file__).parent / "data" / "thrust-stand"
N = 60                                   # corruptions per file and kind


def _lines(b: bytes) -> list[bytes]:
    return b.split(b"\n")


def corrupt(data: bytes, rng: np.random.Generator, kind: str) -> bytes:
    if not data:
        return data
    if kind == "truncate":
        return data[: int(rng.integers(0, len(data)))]
    if kind == "flip":
        b = bytearray(data)
        for i in rng.integers(0, len(b), size=int(rng.integers(1, 6))):
            b[i] = int(rng.integers(0, 256))
        return bytes(b)
    lines = _lines(data)
    i, j = (int(v) for v in rng.integers(0, len(lines), size=2))
    if kind == "delete":
        del lines[i]
    elif kind == "duplicate":
        lines.insert(j, lines[i])
    elif kind == "swap_lines":
        lines[i], lines[j] = lines[j], lines[i]
    elif kind == "swap_cells":
        cells = lines[i].split(b",")
        if len(cells) > 1:
            a, c = (int(v) for v in rng.integers(0, len(cells), size=2))
            cells[a], cells[c] = cells[c], cells[a]
        lines[i] = b",".join(cells)
    return b"\n".join(lines)


KINDS = ["truncate", "flip", "delete", "duplicate", "swap_lines", "swap_cells"]


def _one_line(exc: FlexError):
    text = str(exc)
    assert text and "\n" not in text and "Traceback" not in text, text


@pytest.fixture(scope="module")
def bench_record(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    t = np.arange(400) / 50.0
    f = 6.0 + 6.0 * np.sin(2 * np.pi * 0.2 * t)
    return measurement.write_bench(d, "rec", t, f, 2.07e-3 * f + 1e-5 * np.sin(7 * t))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("which", ["bench_csv", "bench_toml", "rotor_csv", "rotor_toml"])
def test_measurement_reader_fuzz(tmp_path, bench_record, kind, which):
    src_csv = bench_record if which.startswith("bench") else DATA / "a1_11.csv"
    rng = np.random.default_rng([KINDS.index(kind), len(which), ord(which[0])])
    for k in range(N):
        csv, toml = tmp_path / f"m{k}.csv", tmp_path / f"m{k}.toml"
        shutil.copy(src_csv, csv)
        shutil.copy(src_csv.with_suffix(".toml"), toml)
        target = csv if which.endswith("csv") else toml
        target.write_bytes(corrupt(target.read_bytes(), rng, kind))
        try:
            m = measurement.read(csv)
            measurement.check_signals(m)
        except FlexError as exc:
            _one_line(exc)
            continue
        assert m.t.size >= 2 and np.all(np.diff(m.t) > 0)
        assert np.all(np.isfinite(m.u)) and np.all(np.isfinite(m.y))


@pytest.fixture(scope="module")
def model_variables(fmu_dir):
    """Model name or FMU path -> (variables, file name), read once."""
    cache = {}

    def get(ref, base):
        key = (ref, str(base))
        if key not in cache:
            path = fmu_path(ref, fmu_dir, base).resolve()
            md, _ = master._unzipped(path)
            cache[key] = ({v.name: v for v in md.modelVariables}, path.name)
        return cache[key]
    return get


def _check_system(s, model_variables):
    """What the master checks before anything runs, without running."""
    variables, names = {}, {}
    for name, comp in s.components.items():
        try:
            variables[name], names[name] = model_variables(comp.fmu, s.base)
        except FlexError as exc:
            raise FlexError(f"{s.label}: components.{name}.fmu = {comp.fmu!r}: {exc}") from None
    system.validate(s)
    system.check_variables(s, variables, names)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", ["traj3", "bench"])
def test_system_file_loader_fuzz(tmp_path, model_variables, kind, name):
    good = (system.resources.systems_dir() / f"{name}.toml").read_bytes()
    rng = np.random.default_rng([KINDS.index(kind), len(name)])
    ok = 0
    for k in range(N):
        p = tmp_path / f"s{k}.toml"
        p.write_bytes(corrupt(good, rng, kind))
        try:
            s = loader.load(p)
            _check_system(s, model_variables)
        except FlexError as exc:
            _one_line(exc)
            continue
        ok += 1
        assert s.components and s.step > 0 and s.stop > s.start
    assert ok < N or kind in ("swap_lines", "swap_cells", "duplicate", "delete")


@pytest.fixture(scope="module")
def ssp_file(tmp_path_factory, fmu_dir):
    from flexfmu.cosim import ssp
    p = tmp_path_factory.mktemp("ssp") / "traj1.ssp"
    ssp.export_ssp(loader.load("traj1"), p, fmu_dir=fmu_dir)
    return p


@pytest.fixture(scope="module")
def ssp_without_ssd(ssp_file):
    """The archive's other members, compressed once: (that zip, the SSD's entry, its bytes)."""
    base = ssp_file.with_name("without_ssd.ssp")
    with zipfile.ZipFile(ssp_file) as zin, zipfile.ZipFile(base, "w") as zout:
        for info in zin.infolist():
            if info.filename == "SystemStructure.ssd":
                ssd = (info, zin.read(info))
            else:
                zout.writestr(info, zin.read(info))
    return base, *ssd


@pytest.mark.parametrize("kind", ["truncate", "flip", "ssd_flip", "ssd_delete", "ssd_swap_lines"])
def test_ssp_loader_fuzz(tmp_path, monkeypatch, ssp_file, ssp_without_ssd, kind):
    monkeypatch.setenv("FLEXFMU_CACHE", str(tmp_path / "cache"))
    rng = np.random.default_rng([len(kind), ord(kind[-1])])
    for k in range(12):
        p = tmp_path / f"x{k}.ssp"
        if kind.startswith("ssd_"):      # the FMUs copied as compressed, the corrupted SSD added
            base, info, ssd = ssp_without_ssd
            shutil.copyfile(base, p)
            with zipfile.ZipFile(p, "a") as zout:
                zout.writestr(info, corrupt(ssd, rng, kind[4:]))
        else:
            p.write_bytes(corrupt(ssp_file.read_bytes(), rng, kind))
        try:
            s = loader.load(p)
        except FlexError as exc:
            _one_line(exc)
            continue
        assert s.components and s.step > 0
