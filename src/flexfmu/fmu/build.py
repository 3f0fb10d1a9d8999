"""Build the FMUs of ``fmus/`` (installed as ``flexfmu.fmu.wrappers``) with pythonfmu.

Each wrapper ``<module>.py`` holds one :class:`flexfmu.fmu.base.FlexSlave`
subclass; its FMU bundles the ``flexfmu`` package (pure Python, without the
wrappers, the system files and bytecode caches), so the importing Python
needs only numpy and scipy. Builds go to a cache keyed by the code's content
hash (:func:`flexfmu.resources.fmu_cache_dir`): an FMU is built once per code
version and reused by every process; an explicit ``out`` folder gets a copy.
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
    "RigidHexarotor": "rigid_hexarotor.py",
    "FlexibleHexarotor": "flexible_hexarotor.py",
    "FlexibleQuadrotor": "flexible_quadrotor.py",
    "RigidQuadrotor": "rigid_quadrotor.py",
    "HexarotorController": "hexarotor_controller.py",
    "QuadrotorController": "quadrotor_controller.py",
    "HexarotorRotors": "hexarotor_rotors.py",
    "QuadrotorRotors": "quadrotor_rotors.py",
    "PoseTrajectory": "pose_trajectory.py",
    "Imu3D": "imu3d.py",
}

#: what is not bundled into an FMU: bytecode, and the shipped non-code trees
_NOT_BUNDLED = ("__pycache__", "wrappers", "systems")


def default_out() -> Path:
    """The default FMU folder (the content-hash cache)."""
    return resources.fmu_cache_dir()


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


def _build_into_cache(name: str) -> Path:
    from pythonfmu import FmuBuilder

    cache = default_out()
    target = cache / f"{name}.fmu"
    if target.exists():
        return target
    script = wrapper_script(name)
    cache.mkdir(parents=True, exist_ok=True)
    logging.getLogger("pythonfmu").setLevel(logging.WARNING)
    _sweep_stale_builds(cache)
    with tempfile.TemporaryDirectory(prefix=f".build_{name}_{os.getpid()}_", dir=cache) as tmp:
        tmp = Path(tmp)
        part = tmp / f"{name}.fmu"
        with contextlib.redirect_stdout(io.StringIO()):
            FmuBuilder.build_FMU(script, dest=part, project_files=[_bundle(tmp)],
                                 needsExecutionTool="false", canGetAndSetFMUstate="true",
                                 canHandleVariableCommunicationStepSize="true")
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


def build_one(name: str, out: Path | None = None, force: bool = False) -> Path:
    """``out/<name>.fmu`` for the current code (default ``out``: the cache); returns its path.

    ``force`` rebuilds the cached FMU even if it exists."""
    if force:
        (default_out() / f"{name}.fmu").unlink(missing_ok=True)
    built = _build_into_cache(name)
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


def build_all(out: Path | None = None, force: bool = False, names=None) -> list[Path]:
    """Build every FMU (or ``names``) into ``out``; returns their paths."""
    return [build_one(n, out, force) for n in (names or MODELS)]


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
