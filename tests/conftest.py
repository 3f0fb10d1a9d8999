"""Shared fixtures: the FMUs are built once per test session into a temp folder.

Distribution over xdist workers (the README's ``-n auto --dist loadgroup``): a test that uses a
module-, class- or session-scoped fixture of its own file is put in one ``xdist_group`` with
every other test of that file that shares such a fixture with it (directly or through a chain
of tests), and so is every test of any file that uses one of the session fixtures of
:data:`CROSS_FILE` here, so the fixture is built on one worker only; every other test is scheduled on its
own, so a long file of independent tests is spread over all workers instead of making the
wall time on one. xdist sends the groups (the units with more than one test) first, then the
tests on their own, the ``slow`` ones first (under ``--dist loadgroup`` only: the items are not
reordered in one process, where a file's module fixtures need its tests together).

CPU accounting: with ``FLEXFMU_TEST_CPU=DIR`` set, every process (each xdist worker, or the one
process) appends one JSON line per test phase to ``DIR/cpu-<pid>.jsonl``: node id, xdist group,
phase, CPU seconds (``os.times``, with the finished subprocesses: a number the machine's load
leaves alone), written as each phase ends, so an interrupted run still counts what ran. ``python
ci/suite_cpu.py DIR`` sums them per file and per group: the suite's CPU total, and whether
one group is the critical path of ``--dist loadgroup`` (longer than the total over the workers).
"""
from __future__ import annotations

import os

for _k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):   # see flexfmu/__init__.py
    os.environ.setdefault(_k, "1")

import json  # noqa: E402
import shutil
import tempfile
from pathlib import Path

import pytest  # noqa: E402
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from flexfmu.fmu.build import build_all

#: session fixtures of this file that tests of several files share (each is built once per
#: worker): every test that uses one, directly or through another fixture, joins one group
CROSS_FILE = ("t3_observer_open_loop",)


def _shared_fixtures(item) -> list[str]:
    """The names of the non-function-scoped fixtures of ``item``'s own file that it uses."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return []
    file = item.nodeid.split("::", 1)[0]
    return sorted(name for name, defs in info.name2fixturedefs.items()
                  if defs and defs[-1].scope != "function" and defs[-1].baseid.split("::", 1)[0] == file)


def pytest_collection_modifyitems(config, items):
    """Group the tests of a file that share an expensive fixture (see the module docstring)."""
    parent: dict[str, str] = {}

    def find(k):
        while parent.setdefault(k, k) != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    uses = {}
    for item in items:
        file = item.nodeid.split("::", 1)[0]
        keys = [f"{file}::{name}" for name in _shared_fixtures(item)]
        keys += [f"tests/conftest.py::{name}" for name in CROSS_FILE if name in getattr(item, "fixturenames", ())]
        for k in keys[1:]:
            parent[find(k)] = find(keys[0])
        uses[item] = keys
    for item, keys in uses.items():
        if keys and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(find(keys[0])))
    if config.getoption("dist", "no") == "loadgroup":
        # xdist sends the units by their number of tests (a stable sort, so the tests on their
        # own go in this order): the slow ones first, so no worker is left with one at the end
        items.sort(key=lambda it: not (it.get_closest_marker("slow") and it.get_closest_marker("xdist_group") is None))


def _cpu_line(item, phase: str, seconds: float) -> None:
    d = os.environ.get("FLEXFMU_TEST_CPU")
    if not d:
        return
    m = item.get_closest_marker("xdist_group")
    group = (m.args[0] if m.args else m.kwargs.get("name")) if m else None
    Path(d).mkdir(parents=True, exist_ok=True)
    with open(Path(d) / f"cpu-{os.getpid()}.jsonl", "a") as f:
        f.write(json.dumps({"nodeid": item.nodeid, "group": group, "phase": phase,
                            "cpu_s": round(seconds, 4)}) + "\n")


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (the CLI tests' subprocesses)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _timed(phase):
    @pytest.hookimpl(hookwrapper=True)
    def hook(item):
        t0 = _cpu()
        yield
        _cpu_line(item, phase, _cpu() - t0)
    return hook


pytest_runtest_setup = _timed("setup")
pytest_runtest_call = _timed("call")
pytest_runtest_teardown = _timed("teardown")


@pytest.fixture(scope="session")
def fmu_dir():
    d = Path(tempfile.mkdtemp(prefix="flexfmu_test_fmus_"))
    build_all(d)      # from the content-hash cache: always the current code
    yield d
    shutil.rmtree(d, ignore_errors=True)


class FmuRunner:
    """Drive one FMU through fmpy's FMU2Slave: set parameters, then step with inputs."""

    def __init__(self, path: Path, params: dict | None = None, instance="inst"):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for k, v in (params or {}).items():
            if self.types[k] == "Boolean":
                self.fmu.setBoolean([self.vr[k]], [bool(v)])
            elif self.types[k] == "String":
                self.fmu.setString([self.vr[k]], [str(v)])
            else:
                self.fmu.setReal([self.vr[k]], [float(v)])
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set(self, **inputs):
        for k, v in inputs.items():
            self.fmu.setReal([self.vr[k]], [float(v)])

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, h):
        self.fmu.doStep(self.t, h)
        self.t += h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


@pytest.fixture
def runner(fmu_dir):
    opened = []

    def make(name, params=None, instance="inst"):
        r = FmuRunner(fmu_dir / f"{name}.fmu", params, instance)
        opened.append(r)
        return r
    yield make
    for r in opened:
        r.close()


#: the faults of the T3 observer flights (flexfmu.cosim.builders.observer_flight)
T3_FAULTS = ("nominal", "weak", "lag", "ground", "all")


@pytest.fixture(scope="session")
def t3_observer_open_loop(fmu_dir):
    """T3's observer system, open loop (no thrust feedback), 3.5 s (the hover and the first 2.5 s
    of the manoeuvre), one flight per fault: test_thrust_observer.py's bounds on all of it and
    test_thrust_feedback.py's open-loop peaks on its first 3.0 s (a flight to 3.5 s is, sample for
    sample, the flight to 3.0 s up to 3.0 s: no component's parameter depends on the stop time;
    checked on the weak-rotor flight, max difference 0). One flight set for both files."""
    import flexfmu
    from flexfmu.analysis import observer as obs_analysis
    return {f: flexfmu.simulate(obs_analysis.flight_system(3, f, stop=3.5), fmu_dir=fmu_dir) for f in T3_FAULTS}
