"""The shipped SSP of T3 (flexible airframe, 8 FMUs) in a third master: Ecos (ecospy).

Ecos is a fixed-step Jacobi master. Its flight is the project's Jacobi flight: every
recorded column of the components with state (airframe, trajectory, sensors,
readouts) agrees row by row to 1e-9 of the signal's range (measured: ~5e-13, Ecos
accumulates time as t += h). The algebraic FMUs (controller and rotors: their outputs
follow their inputs at every read) are read by Ecos after it has passed the step's
outputs on to their inputs, so their row n is the project's row n + 1 (measured: ~5e-13
of range after that shift, 4e-3 without it).
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu.cosim import ecos, loader, master, ssp
from flexfmu.fmu.build import build_all, default_out

_why = ecos.available()
pytestmark = pytest.mark.skipif(_why is not None, reason=_why or "")
STOP = 1.5          # the manoeuvre starts at t = 1 s: half a second of it
TOL = 1e-9          # of each signal's range
#: components whose outputs are algebraic in their inputs (read after Ecos' transfer)
ALGEBRAIC = ("controller", "rotors")


def test_ecos_needs_no_system_package():
    """The README's install is enough: ecospy's libtbb.so.12 is the tbb wheel's (from the
    test extra), loaded before ecospy, not a system package (a fresh machine has none)."""
    import sys
    from pathlib import Path

    lib = ecos.preload_tbb()
    assert lib is not None and Path(sys.prefix) in lib.parents
    maps = Path("/proc/self/maps").read_text()
    assert str(lib.resolve().parent) in maps and "libtbb.so.12" in maps


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    build_all(default_out())
    path = ssp.export_ssp(loader.load("traj3"), tmp_path_factory.mktemp("ecos") / "t3.ssp")
    s = loader.load(path)
    s.stop, s.algorithm = STOP, "jacobi"
    return s, master.simulate(s), ecos.run_ecos(path, stop=STOP)


def test_ecos_runs_the_shipped_t3_ssp_as_the_project_jacobi(runs):
    s, ref, got = runs
    assert s.components["airframe"].fmu.endswith("FlexibleAirframe.fmu")
    assert len(got["time"]) == len(ref.time) == round(STOP / s.step) + 1
    assert np.array_equal(got["time"], ref.time)
    assert np.ptp(ref["x"]) > 2e-4                  # the window holds the start of the manoeuvre
    worst = {}
    for col, (inst, _) in s.record.items():
        rng = np.ptp(ref[col]) or 1.0
        if inst in ALGEBRAIC:
            d = np.abs(got[col][:-1] - ref[col][1:]).max()
            assert np.abs(got[col] - ref[col]).max() / rng > 100 * TOL, col   # the shift is real
        else:
            d = np.abs(got[col] - ref[col]).max()
        worst[col] = d / rng
    assert max(worst.values()) < TOL, {k: f"{v:.1e}" for k, v in worst.items() if v >= TOL}


def test_ecos_errors_are_one_line(runs, tmp_path):
    from flexfmu.errors import FlexError
    with pytest.raises(FlexError, match=r"record nope: unknown component 'ghost'"):
        ecos.run_ecos("traj3", stop=0.01, record={"nope": "ghost.x"})
    with pytest.raises(FlexError, match="not a whole number of steps"):
        ecos.run_ecos("traj3", stop=0.0105)
