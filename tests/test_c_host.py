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


def test_flexible_airframe_needs_numpy_scipy(host, tmp_path):
    """FlexibleAirframe imports numpy and scipy inside the FMU."""
    fmu = _extract("FlexibleAirframe", tmp_path)
    t, z = _value(_run(host, fmu, 0.001, 200, "z", env=_env(**FULL)))
    assert t == pytest.approx(0.2)
    assert abs(z - 1.0) < 0.2                       # default hover-ish thrust, no blow-up
    t, b = _value(_run(host, fmu, 0.001, 10, "beta1", env=_env(**FULL)))
    assert 0.0 < b < 0.01                           # the hover deflection, tip up


def test_what_fails_without_the_environment(host, tmp_path):
    fmu = _extract("RigidAirframe", tmp_path)
    bare = _run(host, fmu, 0.01, 1, "z", env=_env())
    assert bare.returncode != 0 and "undefined symbol" in bare.stderr      # no libpython
    no_home = _run(host, fmu, 0.01, 1, "z", env=_env(LD_PRELOAD=str(LIBPYTHON)))
    if sys.base_prefix != "/usr":                    # a distro Python finds its prefix itself
        assert no_home.returncode != 0 and "No module named" in no_home.stderr
