"""A flexfmu FMU loaded by a small C host (tests/c_host/host.c), no Python host.

pythonfmu's binary does not link libpython; the host process must provide it
(LD_PRELOAD) and the embedded interpreter must find its standard library
(PYTHONHOME) and numpy/scipy (PYTHONPATH). See docs/other-tools.md.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from flexfmu.fmu.build import build_one, default_out

HERE = Path(__file__).resolve().parent
LIBPYTHON = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")
SITE = sysconfig.get_paths()["purelib"]          # this environment's site-packages (numpy, scipy)

pytestmark = [
    pytest.mark.skipif(sys.platform != "linux", reason="the C host is written for linux64"),
    pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed"),
    pytest.mark.skipif(not LIBPYTHON.name.endswith(".so") or not LIBPYTHON.exists(),
                       reason=f"no shared libpython ({LIBPYTHON}); Python built without "
                              f"--enable-shared"),
]


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    exe = tmp_path_factory.mktemp("c_host") / "host"
    subprocess.run(["gcc", "-O1", "-Wall", "-Werror", "-o", str(exe), str(HERE / "c_host" / "host.c"),
                    "-ldl"], check=True, capture_output=True, text=True)
    return exe


def _extract(name, tmp):
    from fmpy import read_model_description

    fmu = build_one(name, default_out())
    md = read_model_description(str(fmu))
    d = tmp / name
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(d)
    so = d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    return so, md.guid, (d / "resources").as_uri(), vrs


def _env(**extra):
    env = {"PATH": "/usr/bin:/bin", "PYTHONNOUSERSITE": "1"}
    env.update(extra)
    return env


FULL = dict(LD_PRELOAD=str(LIBPYTHON), PYTHONHOME=sys.base_prefix, PYTHONPATH=SITE)


def _run(host, fmu, step, n, out, sets=(), env=None):
    so, guid, uri, vrs = fmu
    args = [str(host), str(so), guid, uri, repr(step), str(n), str(vrs[out])]
    args += [f"{vrs[k]}={v!r}" for k, v in sets]
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=60)


def _value(proc):
    assert proc.returncode == 0, proc.stderr
    t, v = proc.stdout.split()
    return float(t.split("=")[1]), float(v.split("=")[1])


def test_rigid_airframe_free_fall(host, tmp_path):
    fmu = _extract("RigidAirframe", tmp_path)
    proc = _run(host, fmu, 0.01, 100, "z", [("f1", 0.0), ("f2", 0.0), ("z0", 1.0)],
                env=_env(**FULL))
    t, z = _value(proc)
    assert t == pytest.approx(1.0)
    assert z == pytest.approx(1.0 - 9.81 / 2, abs=1e-9)


def _in_process(fmu, step, n, out, sets=()):
    """The same extracted FMU run the same way (sets before initialisation, n steps of
    ``step``) in this Python process through fmpy: the reference for the C host."""
    from fmpy.fmi2 import FMU2Slave

    so, guid, _, vrs = fmu
    slave = FMU2Slave(guid=guid, unzipDirectory=str(so.parents[2]), modelIdentifier=so.stem,
                      instanceName="in_process")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0, stopTime=n * step)
        for k, v in sets:
            slave.setReal([vrs[k]], [v])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        for k in range(n):
            slave.doStep(k * step, step)
        return slave.getReal([vrs[out]])[0]
    finally:
        slave.terminate()
        slave.freeInstance()


def _library(n, step, out):
    """The library model the FMU wraps, at the FMU's defaults, stepped the same way."""
    from flexfmu.flight.flexible import FlexibleAirframe
    from flexfmu.flight.params import hover_thrust

    model, f = FlexibleAirframe(), hover_thrust()
    for k in range(n):
        model.step(f, f, step, k * step)
    return model.outputs(f, f)[out]


def test_flexible_airframe_needs_numpy_scipy(host, tmp_path):
    """FlexibleAirframe imports numpy and scipy inside the FMU. The C host must give the
    numbers the same FMU gives in-process and the library model gives: the same Python
    code on the same numpy/scipy, so they agree to rounding. 1e-12 leaves room for a
    different BLAS path only; z ~ 1 m and beta1 ~ 1.8e-3 rad, so a wrong step count, a
    lost parameter or a different start (beta = 0 instead of the hover deflection,
    1.8e-3 rad) is many orders of magnitude larger."""
    fmu = _extract("FlexibleAirframe", tmp_path)
    for n, out in ((200, "z"), (10, "beta1")):
        t, v = _value(_run(host, fmu, 0.001, n, out, env=_env(**FULL)))
        assert t == pytest.approx(n * 0.001, abs=1e-12)
        assert v == pytest.approx(_in_process(fmu, 0.001, n, out), abs=1e-12, rel=0)
        assert v == pytest.approx(_library(n, 0.001, out), abs=1e-12, rel=0)


def test_what_fails_without_the_environment(host, tmp_path):
    fmu = _extract("RigidAirframe", tmp_path)
    bare = _run(host, fmu, 0.01, 1, "z", env=_env())
    assert bare.returncode != 0 and "undefined symbol" in bare.stderr      # no libpython
    no_home = _run(host, fmu, 0.01, 1, "z", env=_env(LD_PRELOAD=str(LIBPYTHON)))
    if sys.base_prefix != "/usr":                    # a distro Python finds its prefix itself
        assert no_home.returncode != 0 and "No module named" in no_home.stderr


@pytest.fixture(scope="module")
def shim(tmp_path_factory):
    so = tmp_path_factory.mktemp("shim") / "keep_tstate.so"
    subprocess.run(["gcc", "-O2", "-Wall", "-Werror", "-shared", "-fPIC", "-o", str(so),
                    str(HERE / "c_host" / "keep_tstate.c"), "-ldl"], check=True, capture_output=True)
    return so


def test_kept_thread_state_same_numbers(host, shim, tmp_path):
    """The host's per-call timing mode (HOST_BENCH) with the thread state as pythonfmu makes it
    per call, kept by the host, and kept by the preloaded shim: the same free fall at
    t = 0.1 s, digit for digit, then a per-call time for each kind of call."""
    fmu = _extract("RigidAirframe", tmp_path)
    sets = [("f1", 0.0), ("f2", 0.0), ("z0", 1.0)]
    runs = {}
    for name, extra in {"plain": {}, "host": {"HOST_KEEP_TSTATE": "1"},
                        "shim": {"LD_PRELOAD": f"{shim} {LIBPYTHON}"}}.items():
        proc = _run(host, fmu, 0.01, 10, "z", sets, env=_env(**{**FULL, "HOST_BENCH": "200", **extra}))
        assert proc.returncode == 0, proc.stderr
        first, bench = proc.stdout.splitlines()
        assert first.startswith("t=0.1 ") and bench.startswith("bench ")
        us = dict(kv.split("=") for kv in bench.split()[1:])
        assert set(us) == {"doStep_us", "setReal_us", "getReal_us"} and all(float(v) > 0 for v in us.values())
        runs[name] = first
    assert runs["plain"] == runs["host"] == runs["shim"]
