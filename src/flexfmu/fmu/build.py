"""Build the FMUs of ``fmus/`` (installed as ``flexfmu.fmu.wrappers``) with pythonfmu.

Each wrapper ``<module>.py`` holds one :class:`flexfmu.fmu.base.FlexSlave`
subclass; its FMU bundles the ``flexfmu`` package (pure Python, without the
wrappers, the system files and bytecode caches), so the importing Python
needs only numpy and scipy. Builds go to a cache keyed by the code's content
hash (:func:`flexfmu.resources.fmu_cache_dir`) and the FMI version: an FMU is
built once per code version and reused by every process; an explicit ``out``
folder gets a copy.

``fmi=3`` builds the FMI 3.0 twin of a wrapper with pythonfmu3 (:mod:`flexfmu.fmu.fmi3`):
a generated three-line entry script ``<wrapper>_fmi3.py`` puts the FMI 2 wrapper class
behind :class:`flexfmu.fmu.fmi3.Fmi3Twin`; the FMU bundles the package with the
wrappers and pythonfmu's Python files. FMI 3 builds go to ``<cache>/fmi3/``.
A build is written to a temporary file and moved into place, so a killed or
concurrent build never leaves a half-written FMU.
"""
from __future__ import annotations

import contextlib
import io
import logging
import os
import re
import shutil
import tempfile
from pathlib import Path

from flexfmu import resources
from flexfmu.errors import FlexError

PACKAGE_DIR = resources.PACKAGE_DIR

#: model name -> wrapper script; the model name is the wrapper's class name
MODELS = {
    "Trajectory": "trajectory.py",
    "Controller": "controller.py",
    "ControllerThrustFeedback": "controller_thrust_feedback.py",
    "Rotors": "rotors.py",
    "RigidAirframe": "rigid_airframe.py",
    "FlexibleAirframe": "flexible_airframe.py",
    "StrainSensor": "strain_sensor.py",
    "StrainSensorHysteresis": "strain_sensor_hysteresis.py",
    "StrainSensorCreep": "strain_sensor_creep.py",
    "StrainSensorHysteresisCreep": "strain_sensor_hysteresis_creep.py",
    "Readout": "readout.py",
    "HysteresisCompensator": "hysteresis_compensator.py",
    "ClampedArm": "clamped_arm.py",
    "ForceProfile": "force_profile.py",
    "Playback": "playback.py",
    "PlaybackCommand": "playback_command.py",
    "PropellerRotors": "propeller_rotors.py",
    "RotorsLag": "rotors_lag.py",
    "RotorsGroundEffect": "rotors_ground_effect.py",
    "RotorsEffects": "rotors_effects.py",
    "Imu": "imu.py",
    "ThrustObserver": "thrust_observer.py",
}

#: what is not bundled into an FMU: bytecode, and the shipped non-code trees
_NOT_BUNDLED = ("__pycache__", "wrappers", "systems")


#: FMI versions ``build`` writes
FMI_VERSIONS = (2, 3)


def default_out(fmi: int = 2) -> Path:
    """The default FMU folder of FMI version ``fmi`` (the content-hash cache; FMI 3 in ``fmi3/``)."""
    _check_fmi(fmi)
    d = resources.fmu_cache_dir()
    return d if fmi == 2 else d / f"fmi{fmi}"


def _check_fmi(fmi) -> None:
    if fmi not in FMI_VERSIONS:
        raise FlexError(f"--fmi {fmi}: unknown FMI version; known: {', '.join(map(str, FMI_VERSIONS))}")


def wrapper_script(name: str) -> Path:
    if name not in MODELS:
        raise FlexError(f"unknown FMU {name!r}; known: {', '.join(sorted(MODELS))}")
    script = resources.wrappers_dir() / MODELS[name]
    if not script.exists():
        raise FlexError(f"FMU wrapper {script} is missing from the installed package")
    return script


def _bundle(tmp: Path) -> Path:
    """A clean copy of the flexfmu package to bundle (no caches, wrappers or systems)."""
    dest = tmp / "flexfmu"
    shutil.copytree(PACKAGE_DIR, dest, ignore=shutil.ignore_patterns(*_NOT_BUNDLED, "*.pyc"))
    return dest


#: the FMI 3 entry script of a wrapper (see flexfmu.fmu.fmi3)
_FMI3_ENTRY = '''"""{name} as an FMI 3.0 co-simulation FMU: the FMI 2 class of {module}.py behind
flexfmu.fmu.fmi3.Fmi3Twin (written by flexfmu build --fmi 3)."""
from flexfmu.fmu.fmi3 import twin
from pythonfmu3 import Fmi3Slave


_Twin = twin("{module}", "{name}")


class {name}(_Twin, Fmi3Slave):   # pythonfmu3 finds the class by this line's "Fmi3Slave"
    pass
'''


def _build_fmi2(name: str, script: Path, tmp: Path) -> Path:
    from pythonfmu import FmuBuilder

    part = tmp / f"{name}.fmu"
    FmuBuilder.build_FMU(script, dest=part, project_files=[_bundle(tmp)],
                         needsExecutionTool="false", canGetAndSetFMUstate="true",
                         canHandleVariableCommunicationStepSize="true")
    return part


def _build_fmi3(name: str, script: Path, tmp: Path) -> Path:
    import pythonfmu
    from pythonfmu3 import FmuBuilder

    bundle = _bundle(tmp)
    shutil.copytree(script.parent, bundle / "fmu" / "wrappers",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    fmi2 = tmp / "pythonfmu"                 # the FMI 2 base class of the wrappers (its .py files)
    fmi2.mkdir()
    for f in Path(pythonfmu.__file__).parent.glob("*.py"):
        shutil.copy2(f, fmi2)
    entry = tmp / f"{script.stem}_fmi3.py"  # not the FMI 2 module name: both twins in one process
    entry.write_text(_FMI3_ENTRY.format(name=name, module=script.stem))
    out = tmp / "out"
    FmuBuilder.build_FMU(entry, dest=out, project_files=[bundle, fmi2],
                         needsExecutionTool="false", canGetAndSetFMUState="true",
                         canHandleVariableCommunicationStepSize="true")
    (built,) = out.glob("*.fmu")            # <modelIdentifier>.fmu: the wrapper class' name
    return built


def _build_into_cache(name: str, fmi: int = 2) -> Path:
    cache = default_out(fmi)
    target = cache / f"{name}.fmu"
    if target.exists():
        return target
    script = wrapper_script(name)
    cache.mkdir(parents=True, exist_ok=True)
    for log in ("pythonfmu", "pythonfmu3"):
        logging.getLogger(log).setLevel(logging.WARNING)
    _sweep_stale_builds(cache)
    with tempfile.TemporaryDirectory(prefix=f".build_{name}_{os.getpid()}_", dir=cache) as tmp:
        with contextlib.redirect_stdout(io.StringIO()):
            part = (_build_fmi2 if fmi == 2 else _build_fmi3)(name, script, Path(tmp))
        os.replace(part, target)            # atomic: a concurrent builder wrote the same bytes
    return target


def _sweep_stale_builds(cache: Path) -> None:
    """Remove the build folders of killed builds (``.build_<name>_<pid>_*`` whose process is gone)."""
    for p in cache.glob(".build_*"):
        m = re.match(r"\.build_[A-Za-z0-9]+_(\d+)_", p.name)
        if not m:
            continue
        pid = int(m.group(1))
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(p, ignore_errors=True)
        except PermissionError:
            pass


def build_one(name: str, out: Path | None = None, force: bool = False, fmi: int = 2) -> Path:
    """``out/<name>.fmu`` (FMI version ``fmi``) for the current code (default ``out``: the
    cache); returns its path. ``force`` rebuilds the cached FMU even if it exists."""
    if force:
        (default_out(fmi) / f"{name}.fmu").unlink(missing_ok=True)
    built = _build_into_cache(name, fmi)
    if out is None or Path(out).resolve() == built.parent.resolve():
        return built
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FlexError(f"--out {out}: cannot create the folder ({exc.strerror})") from None
    target = out / f"{name}.fmu"
    if not force and _same_file_stamp(target, built):
        return target
    part = out / f".{name}.fmu.part"
    shutil.copy2(built, part)             # keeps the cache's mtime: the stamp of this build
    os.replace(part, target)
    return target


def _same_file_stamp(target: Path, built: Path) -> bool:
    """``target`` is a copy of ``built`` (same size and modification time, as copy2 leaves it):
    no 1 MB byte comparison per FMU and simulation."""
    try:
        a, b = target.stat(), built.stat()
    except FileNotFoundError:
        return False
    return a.st_size == b.st_size and a.st_mtime_ns == b.st_mtime_ns


def build_all(out: Path | None = None, force: bool = False, names=None, fmi: int = 2) -> list[Path]:
    """Build every FMU (or ``names``) of FMI version ``fmi`` into ``out``; returns their paths."""
    _check_fmi(fmi)
    return [build_one(n, out, force, fmi) for n in (names or MODELS)]


def fmu_path(name_or_path: str, fmu_dir: Path | None = None, base: Path | None = None) -> Path:
    """Resolve an FMU reference of a system file: a model name (built on
    demand into ``fmu_dir``) or a path to an ``.fmu`` (relative to ``base``)."""
    if name_or_path.endswith(".fmu"):
        p = Path(name_or_path)
        if not p.is_absolute() and base is not None:
            p = base / p
        if not p.exists():
            raise FlexError(f"FMU file {p} does not exist")
        return p
    return build_one(name_or_path, fmu_dir)
