"""flexfmu: FMI co-simulation of a 2D multirotor with elastic, strain-sensing arms.

The public API for master scripts, in the spirit of ``from fmpy import simulate_fmu``::

    import flexfmu

    s = flexfmu.load_system("traj3")                 # a shipped scenario, a .toml or an .ssp
    s.set_fmu("sensor1", "StrainSensorHysteresis")   # swap a model: one call
    s.set_parameter("airframe", "K", 50.0)           # change a parameter
    r = flexfmu.simulate(s)                          # a Result with named arrays
    r["beta1"], r.time

    m = flexfmu.read_measurement("rec.csv")          # the measured-data format
    d = flexfmu.diagnose(m, out="diagnosis")         # what the simulation gets wrong
    flexfmu.build_fmus("fmus")                       # every FMU, for other tools

The layers, top to bottom (each imports only the ones below it):
``commands`` (the CLI) -> ``diagnosis``, ``sweep``, ``analysis`` -> ``cosim``
(system files, SSP, the fmpy master, libcosim) -> ``fmu`` (pythonfmu base
classes, build) -> ``flight`` and ``sensing`` (the physics, plain Python).
The names here are imported lazily, so an FMU that bundles this package
needs only numpy and scipy, not fmpy.
"""
import os as _os

# One BLAS thread: the models use tiny matrices, and a process that loaded FMU libraries
# and ran OpenBLAS's thread pool was seen to abort at interpreter exit ("corrupted
# double-linked list", 3 of 34 runs; 0 of 22 with one thread). Set before numpy loads.
for _k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_k, "1")

__version__ = "0.1.0"

#: public name -> (module, attribute)
_API = {
    "load_system": ("flexfmu.cosim.loader", "load"),
    "System": ("flexfmu.cosim.system", "System"),
    "simulate": ("flexfmu.cosim.master", "simulate"),
    "Result": ("flexfmu.cosim.master", "Result"),
    "read_measurement": ("flexfmu.sensing.records", "read"),
    "Measurement": ("flexfmu.sensing.measurement", "Measurement"),
    "diagnose": ("flexfmu.diagnosis.api", "diagnose"),
    "build_fmus": ("flexfmu.fmu.build", "build_all"),
    "FlexError": ("flexfmu.errors", "FlexError"),
    "SimulationError": ("flexfmu.errors", "SimulationError"),
}

__all__ = sorted(_API) + ["__version__"]


def __getattr__(name):
    if name in _API:
        import importlib

        mod, attr = _API[name]
        value = getattr(importlib.import_module(mod), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'flexfmu' has no attribute {name!r}")


def __dir__():
    return __all__
