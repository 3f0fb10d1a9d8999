"""No abort at exit after running the project's FMUs through fmpy (flexfmu.fmu.pythonfmu_exit).

pythonfmu 0.7's first-loaded binary releases its static ``pyState`` twice at process exit
(the C++ static destructor, then ``finalizePythonInterpreter``): a write into freed heap
memory that glibc sometimes reports as "corrupted double-linked list". The exit handler
runs ``finalizePythonInterpreter`` while the state is alive, which leaves it empty for both.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

FOUR = ("Trajectory", "Controller", "Rotors", "RigidAirframe")

_STATE = """
import sys
from flexfmu.fmu import pythonfmu_exit as px
for p in sys.argv[1:]:
    px.simulate_fmu(p, stop_time=0.01, output_interval=0.001)
before = px.state_pointers()
ran = px.finalize_loaded()
print(len(before), sum(v != (0, 0) for v in before.values()), len(ran),
      sum(v != (0, 0) for v in px.state_pointers().values()), len(px.finalize_loaded()))
"""

_PLAIN = """
import sys, fmpy
log = lambda *a: print(*a, file=sys.stderr)
for p in sys.argv[1:]:
    fmpy.simulate_fmu(p, stop_time=0.01, output_interval=0.001, logger=log, debug_logging=True)
"""

_FOUR = """
import sys
from flexfmu.fmu.pythonfmu_exit import simulate_fmu
for p in sys.argv[1:]:
    simulate_fmu(p, stop_time=0.01, output_interval=0.001)
print("ok")
"""


def _py(code, *args, timeout=120):
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=dict(os.environ))


def test_exit_handler_empties_the_state_of_the_library_that_stays(fmu_dir):
    """Two FMUs: one pythonfmu library stays loaded (the first; the second is unloaded by
    dlclose), its pyState is set; the handler runs once in it and leaves it empty."""
    p = _py(_STATE, *(fmu_dir / f"{n}.fmu" for n in FOUR[:2]))
    assert p.returncode == 0, p.stderr
    libs, set_before, ran, set_after, ran_again = map(int, p.stdout.split())
    assert libs >= 1 and set_before == libs and ran == libs
    assert set_after == 0 and ran_again == 0


def test_two_fmus_through_plain_fmpy_lose_the_package_the_helper_does_not(fmu_dir):
    """fmpy.simulate_fmu deletes its unzip folder after each run; the next flexfmu FMU of
    the process finds the flexfmu package it had imported from there gone. The helper runs
    from the project's unpack cache."""
    paths = [fmu_dir / f"{n}.fmu" for n in ("Trajectory", "Readout")]   # flight, then sensing
    plain = _py(_PLAIN, *paths)
    assert plain.returncode != 0 and "No module named" in plain.stderr and "flexfmu.fmu" in plain.stderr
    helped = _py(_FOUR, *paths)
    assert helped.returncode == 0 and helped.stdout.strip() == "ok", helped.stderr


#: the stress test's driver: imports once, then forks each process; a child runs the four
#: FMUs through fmpy and leaves the script normally (full interpreter and C teardown, where
#: the abort was), the parent keeps two children running and counts how each ended
_STRESS = """
import os, sys
import fmpy, numpy, lxml.etree                      # imported once, before the forks
import flexfmu.fmu.flight_slaves
from flexfmu.fmu.pythonfmu_exit import simulate_fmu
n, paths = int(sys.argv[1]), sys.argv[2:]
child, running, bad = False, 0, []
for i in range(n):
    if running == 2:
        pid, status = os.wait()
        running -= 1
        bad += [status] if status else []
    pid = os.fork()
    if pid == 0:
        child = True
        for p in paths:
            simulate_fmu(p, stop_time=0.01, output_interval=0.001)
        break
    running += 1
if not child:
    while running:
        pid, status = os.wait()
        running -= 1
        bad += [status] if status else []
    print("failed", len(bad), "statuses", bad[:5])
"""


@pytest.mark.slow
def test_20_processes_of_four_fmus_none_aborts(fmu_dir):
    """The stress test: 20 processes (60 until session 8, 200 before that; about 0.3 CPU s
    each), each runs 4 of the project's FMUs through fmpy and exits normally (the full
    interpreter and C teardown); none may fail (an abort is the wait status of SIGABRT, a Python
    error exit status 1). A guard more than a proof: the abort is rare in this workload (the same
    driver with the handler switched off: 0 of 120 processes aborted), so no count a test can
    afford detects it; the count is what catches a teardown that fails in a fair share of the
    exits: one failing in 20 % of them is missed by 20 processes with probability 0.8^20 = 1.2 %
    (by 60: 0.002 %), one failing in 30 % with 0.08 %, and one failing in every exit by any count.
    The proof is the handler's effect on the state (above), valgrind's report
    (docs/other-tools.md) and the paired runs there."""
    paths = [fmu_dir / f"{n}.fmu" for n in FOUR]
    first = _py(_FOUR, *paths)                          # unpack once, outside the count
    assert first.returncode == 0, first.stderr
    p = _py(_STRESS, 20, *paths, timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip().splitlines()[-1] == "failed 0 statuses []", p.stderr[-2000:]


_FMI3 = """
import sys
from pathlib import Path
from flexfmu.cosim import master
from flexfmu.fmu import pythonfmu_exit as px
from flexfmu.cosim.scenario import Options, configure
s = configure("traj1", Options(stop=0.01, airframe="rigid", sensors=False))
for c in s.components.values():
    c.fmi = 3
master.simulate(s, fmu_dir=Path(sys.argv[1]))
before = px.state_pointers()
ran = px.finalize_loaded()
print(sorted({p.split("/")[-2] for p in before}), sum(v != (0, 0) for v in before.values()),
      len(ran), sum(v != (0, 0) for v in px.state_pointers().values()))
"""


def test_exit_handler_covers_the_fmi3_twins(fmu_dir):
    """pythonfmu3's binary (FMI 3.0 twins, binaries/x86_64-linux/) has the same teardown;
    the master's handler empties its state too."""
    p = _py(_FMI3, fmu_dir)
    assert p.returncode == 0, p.stderr
    dirs, set_before, ran, set_after = p.stdout.rsplit("]", 1)[0] + "]", *p.stdout.rsplit("]", 1)[1].split()
    assert dirs == "['x86_64-linux']"
    assert int(set_before) >= 1 and int(ran) == int(set_before) and int(set_after) == 0
