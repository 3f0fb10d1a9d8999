"""Flight scenarios: load a system, apply options, run it on the master.

The glue between the command line / chapter-6 script and the master: picks
the airframe (one line of the system), sets hinge K and c, the rigid
parameter set, the step and the algorithm, and runs the co-simulation.

The flight systems traj1-3 carry a StrainSensor and a Readout per arm (the
bridge voltages v1, v2). They only listen to the airframe (nothing feeds
back), so ``Options(sensors=False)`` drops them, and every column they
feed, without changing the flight: a faster run where only the flight
matters (about a quarter less wall time for a flexible T3).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from flexfmu.cosim import loader, master, system
from flexfmu.errors import FlexError, SimulationError
from flexfmu.flight.params import RIGID_SETS

AIRFRAMES = {"rigid": "RigidAirframe", "flexible": "FlexibleAirframe"}
#: airframe model name -> kind
AIRFRAME_KINDS = {v: k for k, v in AIRFRAMES.items()}
#: parameters one airframe has and the other has not (dropped when swapping)
_OWN_PARAMETERS = {"RigidAirframe": ("m", "J", "L"), "FlexibleAirframe": ("K", "c")}
#: model names of the measuring chain (StrainSensor and its variants, Readout)
SENSOR_MODELS = ("StrainSensor", "Readout")


@dataclass
class Options:
    airframe: str | None = None       # rigid | flexible | None (as in the file)
    K: float | None = None            # hinge stiffness [N m/rad]
    c: float | None = None            # hinge damping [N m s/rad]
    rigid_set: str = "equivalent"     # thesis | equivalent (rigid airframe and controller)
    step: float | None = None         # communication step [s]
    stop: float | None = None         # stop time [s]
    algorithm: str | None = None      # gauss-seidel | jacobi
    sensors: bool = True              # False: drop the arm sensors and readouts


def model_name(fmu: str, base: Path | None = None) -> str:
    """The model name of a component's ``fmu`` entry: the name itself, or an ``.fmu``
    file's ``modelName`` (read from its model description)."""
    if not fmu.endswith(".fmu"):
        return fmu
    from fmpy import read_model_description

    from flexfmu.fmu.build import fmu_path
    return read_model_description(str(fmu_path(fmu, None, base))).modelName


def airframe_kind(s: system.System) -> str | None:
    """``"rigid"`` or ``"flexible"`` for a flight system's ``airframe`` component, else None."""
    if "airframe" not in s.components:
        return None
    return AIRFRAME_KINDS.get(model_name(s.components["airframe"].fmu, s.base))


def _is_sensor(fmu: str) -> bool:
    return Path(fmu).stem.startswith(SENSOR_MODELS)


def without_sensors(s: system.System) -> system.System:
    """A copy of ``s`` without its sensor/readout components, their connections
    and record columns (an error if anything else is fed by one of them)."""
    s = s.copy()
    drop = {n for n, c in s.components.items() if _is_sensor(c.fmu)}
    for dst, dv, src, sv in s.connections:
        if src in drop and dst not in drop:
            raise FlexError(f"{s.label}: {dst}.{dv} is fed by the sensor chain ({src}.{sv}); "
                            "the sensors cannot be dropped")
    for n in drop:
        del s.components[n]
    s.connections = [c for c in s.connections if c[0] not in drop and c[2] not in drop]
    s.record = {k: v for k, v in s.record.items() if v[0] not in drop}
    if s.order:
        s.order = [n for n in s.order if n not in drop]
    return s


def configure(ref, opts: Options = Options()) -> system.System:
    """Load ``ref`` (scenario name or system file) and apply ``opts``."""
    s = ref.copy() if isinstance(ref, system.System) else loader.load(ref)
    if not opts.sensors:
        s = without_sensors(s)
    if "airframe" in s.components:
        if opts.airframe:
            if opts.airframe not in AIRFRAMES:
                raise FlexError(f"--airframe {opts.airframe!r}: use rigid or flexible")
            new = AIRFRAMES[opts.airframe]
            old = Path(s.components["airframe"].fmu).stem
            if old != new:      # the other airframe's own parameters do not carry over
                for k in _OWN_PARAMETERS.get(old, ()):
                    s.components["airframe"].parameters.pop(k, None)
            s.set_fmu("airframe", new)
        kind = airframe_kind(s)
        flexible = kind == "flexible"
        if opts.K is not None or opts.c is not None:
            if not flexible:
                raise FlexError("K and c apply to the flexible airframe only")
            if opts.K is not None:
                s.set_parameter("airframe", "K", opts.K)
            if opts.c is not None:
                s.set_parameter("airframe", "c", opts.c)
        if opts.rigid_set not in RIGID_SETS:
            raise FlexError(f"rigid set {opts.rigid_set!r}: use thesis or equivalent")
        rp = RIGID_SETS[opts.rigid_set]
        if kind == "rigid":
            s.set_parameter("airframe", "J", rp.J)
            s.set_parameter("airframe", "m", rp.m)
            s.set_parameter("airframe", "L", rp.L)
        if "controller" in s.components:
            s.set_parameter("controller", "J", rp.J)
            s.set_parameter("controller", "m", rp.m)
            s.set_parameter("controller", "L", rp.L)
    if opts.step is not None:
        s.step = float(opts.step)
    if opts.stop is not None:
        s.stop = float(opts.stop)
    if opts.algorithm is not None:
        s.algorithm = opts.algorithm
    system.validate(s, keys={k: f"--{k}" for k in ("step", "stop", "algorithm")
                             if getattr(opts, k) is not None})
    return s


def run(ref, opts: Options = Options(), fmu_dir: Path | None = None, progress=None):
    """Configure and simulate; returns a :class:`flexfmu.cosim.master.Result`."""
    return master.simulate(configure(ref, opts), fmu_dir=fmu_dir, progress=progress)


def fly(ref, opts: Options = Options(), reference: bool = True, fmu_dir: Path | None = None,
        progress=None) -> tuple[system.System, dict]:
    """Fly a flight system and, with ``reference``, the same flight with the other airframe.

    Returns ``(system, {kind: Result})`` with kind ``"rigid"``/``"flexible"``; the system's
    own airframe comes first. ``progress(label)`` may return a callback taking the
    fraction done (and a ``close()``-able bar), as the command line's progress bars do."""
    s = configure(ref, opts)
    kind = airframe_kind(s)
    if kind is None:
        raise FlexError(f"{s.label}: a flight system needs a component named 'airframe' with "
                        f"the FMU RigidAirframe or FlexibleAirframe")
    plan = [(kind, s)]
    if reference:
        other = "rigid" if kind == "flexible" else "flexible"
        plan.append((other, configure(s, Options(airframe=other, rigid_set=opts.rigid_set,
                                                 sensors=opts.sensors))))
    runs = {}
    for k, sk in plan:
        cb, bar = progress(k) if progress else (None, None)
        try:
            runs[k] = run(sk, fmu_dir=fmu_dir, progress=cb)
        finally:
            if bar is not None:
                bar.close()
    return s, runs


def try_run(ref, opts: Options = Options(), fmu_dir: Path | None = None):
    """Like :func:`run` but returns (result or None, error message or None)
    when the simulation itself fails (divergence, no hover equilibrium)."""
    try:
        return run(ref, opts, fmu_dir), None
    except SimulationError as exc:
        return None, str(exc)
