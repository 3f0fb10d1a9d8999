"""Build the FMUs of ``fmus/`` with pythonfmu.

Each wrapper ``fmus/<module>.py`` holds one :class:`flexfmu.fmi.FlexSlave`
subclass; its FMU bundles the whole ``flexfmu`` package (pure Python), so the
importing Python needs only numpy and scipy. Builds are cached: an FMU is
rebuilt only when a source file is newer than it (or ``force``).
"""
from __future__ import annotations

import contextlib
import io
import logging
from pathlib import Path

from .errors import FlexError

PACKAGE_DIR = Path(__file__).resolve().parent
ROOT = PACKAGE_DIR.parents[1]
FMU_SOURCES = ROOT / "fmus"
DEFAULT_OUT = ROOT / "build" / "fmus"

#: model name -> wrapper script; the model name is the wrapper's class name
MODELS = {
    "Trajectory": "trajectory.py",
    "Controller": "controller.py",
    "Rotors": "rotors.py",
    "RigidAirframe": "rigid_airframe.py",
    "FlexibleAirframe": "flexible_airframe.py",
    "StrainSensor": "strain_sensor.py",
    "StrainSensorHysteresis": "strain_sensor_hysteresis.py",
    "StrainSensorCreep": "strain_sensor_creep.py",
    "StrainSensorHysteresisCreep": "strain_sensor_hysteresis_creep.py",
    "Readout": "readout.py",
    "ClampedArm": "clamped_arm.py",
    "ForceProfile": "force_profile.py",
    "Playback": "playback.py",
    "PlaybackCommand": "playback_command.py",
    "PropellerRotors": "propeller_rotors.py",
}


def register(name: str, script: str) -> None:
    """Add an FMU to the build list (used by later subsystems)."""
    MODELS[name] = script


def _sources_mtime() -> float:
    files = list(PACKAGE_DIR.rglob("*.py")) + list(FMU_SOURCES.glob("*.py"))
    return max(f.stat().st_mtime for f in files)


def build_one(name: str, out: Path = DEFAULT_OUT, force: bool = False) -> Path:
    """Build ``out/<name>.fmu`` (if stale) and return its path."""
    from pythonfmu import FmuBuilder

    if name not in MODELS:
        raise FlexError(f"unknown FMU {name!r}; known: {', '.join(sorted(MODELS))}")
    script = FMU_SOURCES / MODELS[name]
    if not script.exists():
        raise FlexError(f"FMU wrapper {script} is missing (run from a source checkout)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{name}.fmu"
    if not force and target.exists() and target.stat().st_mtime >= _sources_mtime():
        return target
    logging.getLogger("pythonfmu").setLevel(logging.WARNING)
    with contextlib.redirect_stdout(io.StringIO()):
        FmuBuilder.build_FMU(script, dest=target, project_files=[PACKAGE_DIR],
                             needsExecutionTool="false", canGetAndSetFMUstate="true",
                             canHandleVariableCommunicationStepSize="true")
    return target


def build_all(out: Path = DEFAULT_OUT, force: bool = False, names=None) -> list[Path]:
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
    return build_one(name_or_path, fmu_dir or DEFAULT_OUT)
