"""One way to write a command's output folder: whole or not at all, never over a user's files.

:func:`output_dir` gives a fresh temporary folder beside ``--out``; the command
writes everything there; only when it has finished without error does the
temporary folder take the place of ``--out`` (two renames on one file system).
A failure, Ctrl-C or an error leaves ``--out`` as it was and removes the
temporary folder; a SIGKILL leaves it behind, and the next run into the same
``--out`` removes it.

An existing ``--out`` is replaced only if it is empty or holds exactly an
earlier flexfmu output (listed in its ``.flexfmu-output.json`` manifest), so a
re-run never leaves a stale file beside new ones (an old ``report.md`` beside
a new ``diagnosis.json``) and never overwrites or deletes a file flexfmu did
not write (a user's ``input.csv``): such a folder is refused with one line.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
from pathlib import Path

from flexfmu.errors import FlexError

MANIFEST = ".flexfmu-output.json"
_TMP = ".flexfmu-tmp-"
_OLD = ".flexfmu-old-"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:      # exists, owned by someone else
        pass
    return True


def _sweep_stale(parent: Path, name: str) -> None:
    """Remove temporary folders of earlier runs into ``parent/name`` whose process is gone."""
    for prefix in (_TMP, _OLD):
        for p in parent.glob(f".{name}{prefix}*"):
            try:
                pid = int(p.name.rsplit("-", 1)[1])
            except (IndexError, ValueError):
                continue
            if not _alive(pid):
                shutil.rmtree(p, ignore_errors=True)


def _written_by_flexfmu(out: Path) -> list[str]:
    """Names in ``out`` that no flexfmu manifest there accounts for."""
    names = sorted(p.name for p in out.iterdir())
    listed: set[str] = set()
    man = out / MANIFEST
    if man.is_file():
        try:
            listed = set(json.loads(man.read_text()).get("files", []))
        except (ValueError, OSError, AttributeError):
            listed = set()
        listed.add(MANIFEST)
    return [n for n in names if n not in listed]


def check_target(out: Path, option: str = "--out") -> Path:
    """Check that ``out`` may be (re)written; returns it. One-line FlexError otherwise."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FlexError(f"{option} {out}: is a file, not a folder; give a folder to write into")
    if out.is_dir():
        foreign = _written_by_flexfmu(out)
        if foreign:
            shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
            raise FlexError(f"{option} {out}: the folder holds files flexfmu did not write "
                            f"({shown}); give an empty or new folder")
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FlexError(f"{option} {out}: cannot create {parent} ({exc.strerror})") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise FlexError(f"{option} {out}: no permission to write in {parent}")
    return out


@contextlib.contextmanager
def output_dir(out, command: str, option: str = "--out"):
    """``with output_dir(out, "diagnose") as tmp:`` write into ``tmp``; on success it becomes ``out``."""
    out = check_target(Path(out), option)
    parent = out.resolve().parent
    _sweep_stale(parent, out.name)
    tmp = parent / f".{out.name}{_TMP}{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        tmp.mkdir()
    except OSError as exc:
        raise FlexError(f"{option} {out}: cannot write in {parent} ({exc.strerror})") from None
    try:
        yield tmp
        files = sorted(p.name for p in tmp.iterdir())
        (tmp / MANIFEST).write_text(json.dumps({"command": command, "files": files}, indent=1) + "\n")
        old = parent / f".{out.name}{_OLD}{os.getpid()}"
        if out.exists():
            os.rename(out, old)
        try:
            os.rename(tmp, out)
        except OSError:
            if old.exists():
                os.rename(old, out)            # put the earlier output back
            raise
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
