"""Zip archives (FMUs, ``.ssp``) unpacked once per content, into the cache, never left half-done.

:func:`unpacked` gives ``<cache_root>/unpacked/<kind>-<sha256>/`` for an
archive: keyed by the SHA-256 of its bytes, so every run and process that
loads the same FMU or SSP reuses one folder (an FMU's shared library is then
loaded once per process, whatever the number of runs), and a changed archive
gets a new one. The archive is unpacked into ``.part-<pid>-<random>`` beside
it and renamed into place: a killed process (SIGKILL included) leaves only a
part folder, which the next call removes once its process is gone. Nothing
lands in the system's temporary folder.

Every problem is one :class:`FlexError` line naming the archive (and the
member): not a zip, a corrupt member (a broken deflate stream, a bad CRC), a
member that points outside the archive.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import zipfile
import zlib
from pathlib import Path

from flexfmu import resources
from flexfmu.errors import FlexError

#: (path, mtime_ns, size) -> SHA-256 hex digest, for the life of the process
_DIGESTS: dict[tuple, str] = {}
_PART = ".part-"


def root() -> Path:
    return resources.cache_root() / "unpacked"


def digest(path: Path) -> str:
    """SHA-256 of the file (memoised on path, mtime and size)."""
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    d = _DIGESTS.get(key)
    if d is None:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        d = _DIGESTS[key] = h.hexdigest()
    return d


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def sweep_stale(folder: Path | None = None) -> None:
    """Remove part folders whose process is gone (a killed unpack)."""
    folder = folder or root()
    if not folder.is_dir():
        return
    for p in folder.glob(f"{_PART}*"):
        try:
            pid = int(p.name[len(_PART):].split("-", 1)[0])
        except ValueError:
            continue
        if pid != os.getpid() and not _alive(pid):
            shutil.rmtree(p, ignore_errors=True)


def _extract_all(path: Path, dest: Path, what: str) -> None:
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        raise FlexError(f"{path}: not a zip archive (an {what} is a zip)") from None
    with zf:
        base = dest.resolve()
        for info in zf.infolist():
            target = (base / info.filename).resolve()
            if target != base and base not in target.parents:
                raise FlexError(f"{path}: archive member {info.filename!r} points outside the archive")
            try:
                zf.extract(info, dest)
            except (zipfile.BadZipFile, zlib.error, EOFError, ValueError, NotImplementedError) as exc:
                raise FlexError(f"{path}: archive member {info.filename!r} is corrupt "
                                f"({' '.join(str(exc).split()) or type(exc).__name__}); "
                                f"the {what} is damaged") from None
            except OSError as exc:
                raise FlexError(f"{path}: cannot unpack member {info.filename!r} "
                                f"({exc.strerror or exc})") from None


def unpacked(path: Path, kind: str, required: str | None = None) -> Path:
    """The folder holding ``path`` unpacked (``kind``: "fmu" or "ssp", in errors and the
    folder name). ``required``: a member the archive must have (e.g. ``SystemStructure.ssd``)."""
    path = Path(path)
    what = {"fmu": "FMU", "ssp": ".ssp"}.get(kind, kind)
    try:
        key = digest(path)
    except OSError as exc:
        raise FlexError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    top = root()
    dest = top / f"{kind}-{key[:24]}"
    if dest.is_dir():
        return dest
    try:
        top.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FlexError(f"cache folder {top}: cannot create it ({exc.strerror})") from None
    sweep_stale(top)
    part = Path(tempfile.mkdtemp(prefix=f"{_PART}{os.getpid()}-", dir=top))
    try:
        _extract_all(path, part, what)
        if required and not (part / required).exists():
            raise FlexError(f"{path}: no {required} in the archive")
        try:
            os.rename(part, dest)
        except OSError:
            if not dest.is_dir():       # not a concurrent unpack of the same content
                raise
    finally:
        shutil.rmtree(part, ignore_errors=True)
    return dest
