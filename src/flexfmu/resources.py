"""Where the installed package keeps its shipped files, and the user's FMU cache.

The FMU wrappers (top-level ``fmus/``) and the system files
(``orchestration/systems/``) are mapped into the package by ``pyproject.toml``
as ``flexfmu.fmu.wrappers`` and ``flexfmu.cosim.systems``; this module finds
them through :mod:`importlib.resources`, the same way in a wheel and in an
editable install, so nothing reaches outside the package.

Built FMUs go to a cache folder keyed by the content hash of the code they
bundle: ``$FLEXFMU_CACHE`` or ``$XDG_CACHE_HOME/flexfmu`` (default
``~/.cache/flexfmu``) ``/fmus/<hash>/``. A changed source gets a new folder;
an unchanged one is reused by every process.
"""
from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from importlib import resources
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def _package_path(name: str) -> Path:
    return Path(str(resources.files(name)))


def wrappers_dir() -> Path:
    """Folder of the FMU wrapper scripts (``fmus/`` in the source tree)."""
    return _package_path("flexfmu.fmu.wrappers")


def systems_dir() -> Path:
    """Folder of the shipped system files (``orchestration/systems/`` in the source tree)."""
    return _package_path("flexfmu.cosim.systems")


def cache_root() -> Path:
    env = os.environ.get("FLEXFMU_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "flexfmu"


def _code_files() -> list[Path]:
    """The files an FMU bundles or is built from: flexfmu's Python and the wrappers."""
    files = [p for p in PACKAGE_DIR.rglob("*.py") if "__pycache__" not in p.parts]
    files += sorted(wrappers_dir().glob("*.py"))
    return sorted(set(files))


@lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 (first 16 hex digits) of every bundled source file, path and content."""
    h = hashlib.sha256()
    for p in _code_files():
        try:
            rel = p.relative_to(PACKAGE_DIR)
        except ValueError:
            rel = Path("wrappers") / p.name
        h.update(str(rel).encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


def fmu_cache_dir() -> Path:
    """The default FMU folder for this code: ``<cache_root>/fmus/<code_hash>``."""
    return cache_root() / "fmus" / code_hash()
