"""Run a flexfmu system (or any SSP) in Ecos, a C++ co-simulation engine (``ecospy``).

Ecos is a fixed-step master that reads SSP archives (the components, their
connections and the SSD's inline parameter values) and steps every FMU from
t_n to t_n+1 on the outputs of t_n (Jacobi). :func:`run_ecos` hands it an
``.ssp`` (a :class:`~flexfmu.cosim.system.System` or a system file is exported
to a temporary one first) and returns the recorded variables on the
communication grid, as :func:`flexfmu.cosim.libcosim.run_libcosim` does.

What this module takes care of:

* ``ecospy`` needs the shared library ``libtbb.so.12``: the ``tbb`` wheel carries it (``preload_tbb``; or Debian's ``libtbb12``);
  without it the import fails, and :func:`available` says why;
* Ecos accumulates time by adding the step, so ``step_until(stop)`` can end
  one step short; the run takes ``n`` steps by count instead;
* its CSV writer prints 6 decimals, so the record is read after each step
  through ``get_real`` (identifiers ``instance::variable``) by a listener;
* its log goes to stdout at INFO by default, so the level is set to warn.
"""
from __future__ import annotations

import tempfile
import time as _time
from ctypes import byref, c_double
from pathlib import Path

import numpy as np

from flexfmu.fmu import pythonfmu_exit
from flexfmu.cosim.system import System
from flexfmu.cosim.system import n_steps as _n_steps
from flexfmu.errors import FlexError, SimulationError


def preload_tbb() -> Path | None:
    """Load ``libtbb.so.12`` from the ``tbb`` wheel (``<prefix>/lib``), if it is installed.

    ecospy's library needs ``libtbb.so.12`` and finds it only on the system's library path
    (Debian's ``libtbb12``). The ``tbb`` wheel (in the ``cosim`` and ``test`` extras) puts
    the same library in the environment's ``lib/``; loaded first with ``RTLD_GLOBAL``, it
    satisfies ecospy's dependency, so ``pip install`` alone is enough on a fresh machine.
    Returns the path loaded, or None (no wheel: the system's library is used, if any)."""
    import ctypes
    import sys

    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        lib = Path(prefix) / "lib" / "libtbb.so.12"
        if lib.is_file():
            ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
            return lib
    return None


def available() -> str | None:
    """None if ecospy imports, else one line saying why not (for a skip reason)."""
    try:
        preload_tbb()
        import ecospy  # noqa: F401
    except ImportError as exc:
        return f"ecospy cannot be imported ({exc}); pip install ecospy==0.7.2"
    except OSError as exc:                         # its library loads at import: no libtbb.so.12
        return f"ecospy cannot load its library ({exc}); pip install tbb==2023.2.0 (or apt-get install libtbb12)"
    return None


def run_ecos(source, step: float | None = None, stop: float | None = None,
             record=None, fmu_dir: Path | None = None) -> dict:
    """Co-simulate ``source`` in Ecos; returns ``{"time": ..., column: ...}`` arrays.

    ``source`` is an ``.ssp`` path, a :class:`System`, or a scenario name or system
    file (exported to a temporary ``.ssp``). ``step`` and ``stop`` default to the
    system's; ``record`` is a list of ``"instance.variable"`` or a dict
    ``column -> "instance.variable"`` (default: the system's record). Row 0 is the
    state after Ecos' initialisation at t = 0, row n the state at n * step. The wall
    time of the run (initialisation and steps, without the export) is in ``"_wall_time"``.
    """
    from flexfmu.cosim import ssp as _ssp
    from flexfmu.cosim.libcosim import record_refs
    from flexfmu.cosim.loader import load

    if isinstance(source, (str, Path)) and Path(source).suffix in (".ssp", ".ssd"):
        path = Path(source)
        system = _ssp.load_ssp(path)          # checks every FMU is in the archive
        return _run(path, system, step, stop, record_refs(record, system))
    system = source if isinstance(source, System) else load(source)
    with tempfile.TemporaryDirectory(prefix="flexfmu_ecos_") as tmp:
        path = _ssp.export_ssp(system, Path(tmp) / "system.ssp", fmu_dir=fmu_dir)
        return _run(path, _ssp.load_ssp(path), step, stop, record_refs(record, system))


def _run(path: Path, system: System, step, stop, refs: dict) -> dict:
    why = available()
    if why:
        raise FlexError(f"Ecos: {why}")
    from ecospy import EcosLib, EcosSimulation, SimulationListener

    step = system.step if step is None else float(step)
    stop = system.stop if stop is None else float(stop)
    if system.start != 0.0:
        raise FlexError(f"{path}: Ecos runs here start at t = 0 (start = {system.start})")
    n = _n_steps(0.0, stop, step)
    if n is None:
        raise FlexError(f"Ecos: stop {stop} s is not a whole number of steps of {step} s")
    for col, (inst, var) in refs.items():
        if inst not in system.components:
            raise FlexError(f"{path}: record {col}: unknown component {inst!r} "
                            f"(have {', '.join(system.components)})")
    EcosLib.set_log_level("warn")
    pythonfmu_exit.install()                  # no abort at process exit (see there)
    ids = [f"{inst}::{var}" for inst, var in refs.values()]
    rows = np.empty((n + 1, len(ids)))
    wall0 = _time.perf_counter()
    try:
        sim = EcosSimulation(ssp_path=str(path.resolve()), step_size=step)
    except Exception as exc:
        raise SimulationError(f"{path}: Ecos could not load the system "
                              f"({' '.join(str(exc).split())})") from None
    try:
        get = sim._get_real                   # ecospy's ctypes function: one call per value
        handle = sim.sim
        val = c_double()
        keys = [i.encode() for i in ids]

        def sample(r):
            row = rows[r]
            for k, key in enumerate(keys):
                if not get(handle, key, byref(val)):
                    raise SimulationError(f"{path}: Ecos has no real variable "
                                          f"{ids[k].replace('::', '.')} ({EcosLib.get_last_error()})")
                row[k] = val.value

        count, errors = [0], []

        class _Rec(SimulationListener):       # an exception in a ctypes callback is lost: keep it
            def post(self, info):
                count[0] += 1
                try:
                    sample(count[0])
                except Exception as exc:
                    errors.append(exc)

        for inst, comp in system.components.items():   # Ecos does not apply the SSD's own
            for k, v in comp.parameters.items():      # ParameterBindings: set them before init
                ident = f"{inst}::{k}"
                try:
                    if isinstance(v, bool):
                        sim.set_bool(ident, v)
                    elif isinstance(v, str):
                        sim.set_string(ident, v)
                    else:
                        sim.set_real(ident, float(v))
                except Exception as exc:
                    raise SimulationError(f"{path}: Ecos cannot set parameter {inst}.{k} = {v!r} "
                                          f"({' '.join(str(exc).split())})") from None
        t_init = _time.perf_counter()
        if not sim.init():
            raise SimulationError(f"{path}: Ecos initialisation failed ({EcosLib.get_last_error()})")
        sample(0)
        sim.add_listener("flexfmu_record", _Rec())
        t_steps = _time.perf_counter()
        sim.step(n)
        wall = _time.perf_counter() - wall0
        if errors:
            raise errors[0]
        if count[0] != n:
            raise SimulationError(f"{path}: Ecos took {count[0]} of {n} steps "
                                  f"({EcosLib.get_last_error()})")
        sim.terminate()
    finally:
        sim.free()
    cols = {"time": np.arange(n + 1) * step}
    for k, col in enumerate(refs):
        cols[col] = rows[:, k]
    cols["_wall_time"] = wall
    cols["_init_time"], cols["_step_time"] = t_steps - t_init, wall0 + wall - t_steps
    return cols
