"""No abort at exit: pythonfmu's library teardown, run in the right order.

A process that ran pythonfmu FMUs sometimes ended, after its work, with glibc's
"corrupted double-linked list" (or "free(): corrupted unsorted chunks"). Found with
valgrind on the project's C host (``tests/c_host/host.c``; docs/other-tools.md):

* pythonfmu 0.7's binary (every FMU's ``binaries/linux64/<Model>.so`` is a copy; pythonfmu3
  0.3.4's, in FMI 3.0 FMUs, has the same code) keeps
  its interpreter guard in a static ``std::shared_ptr<PyState> pyState``, made at the
  first ``fmi2Instantiate``; a library destructor function, ``finalizePythonInterpreter``,
  resets it (``pyState = nullptr``);
* the binary has ``STB_GNU_UNIQUE`` symbols, so the first FMU library a process loads can
  never be unloaded (later copies bind those symbols to it, and ``dlclose`` unloads them,
  running their teardown in the right order); the first one's teardown runs at process
  exit, in the wrong order: first the
  C++ static destructor of ``pyState`` (an exit handler) frees the shared_ptr's 128-byte
  block but leaves the pointer in place, then ``finalizePythonInterpreter`` (run by
  ``_dl_fini``, later) releases that pointer again: it decrements a count inside the freed
  block (offset 8, where glibc keeps the links of its free lists) and may call through
  its freed vtable;
* a later ``free`` at exit (libgfortran's ``close_units`` of numpy's OpenBLAS, lxml's
  ``xmlCleanupParser``) walks the damaged free list and aborts. The write into freed
  memory happens at every exit of a process that instantiated a pythonfmu FMU (valgrind:
  "Invalid read of size 4 ... in finalizePythonInterpreter ... 8 bytes inside a block of
  size 128 free'd");
  whether it aborts depends on what that chunk is by then, hence "sometimes".

The fix, without changing pythonfmu: at interpreter exit (a Python ``atexit`` handler,
which runs before the C exit handlers), :func:`finalize_loaded` calls each loaded pythonfmu
library's own ``finalizePythonInterpreter`` while ``pyState`` is still alive. It releases
the block once, correctly, and leaves ``pyState`` empty, so that the static destructor and
the second ``finalizePythonInterpreter`` at exit find nothing to release. The function is
not exported: its offset is read from the library file's ELF symbol table, and its first
bytes in memory are compared with the file's before it is called.

:func:`install` registers the handler (once); every flexfmu FMU installs it when it is
instantiated in a Python process (:func:`install_in_python_host`: plain ``fmpy.simulate_fmu``
included), and so do the project's master, :func:`simulate_fmu`, the libcosim and the Ecos
runners.
"""
from __future__ import annotations

import atexit
import ctypes
import struct
from pathlib import Path

SYMBOL = b"finalizePythonInterpreter"
#: the static shared_ptr the function resets (pythonfmu's anonymous-namespace pyState)
STATE_SYMBOL = b"_ZN12_GLOBAL__N_17pyStateE"

#: an FMU's binaries folder: FMI 2.0 (pythonfmu) and FMI 3.0 (pythonfmu3, the same teardown)
_PLATFORM_DIRS = ("/binaries/linux64/", "/binaries/x86_64-linux/")

_installed = False
_done: list[str] = []


def install() -> None:
    """Register :func:`finalize_loaded` to run at interpreter exit (idempotent)."""
    global _installed
    if not _installed:
        atexit.register(finalize_loaded)
        _installed = True


def install_in_python_host() -> None:
    """:func:`install`, if the process is a Python interpreter (fmpy, libcosimpy, a user's
    script): every flexfmu FMU calls this when it is instantiated, so a host that knows
    nothing of this module (plain ``fmpy.simulate_fmu``) is safe too. Not in a C/C++ host,
    where pythonfmu made the interpreter itself and finalises it from
    ``finalizePythonInterpreter``: an atexit handler calling that function from inside its
    own ``Py_Finalize`` would re-enter it."""
    import os

    try:
        exe = os.path.basename(os.path.realpath("/proc/self/exe"))
    except OSError:
        return
    if exe.startswith("python"):
        install()


def _symbols(data: bytes, names) -> dict:
    """{name: st_value} for ``names`` in an ELF64 little-endian file's .symtab (or {})."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        return {}
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    out = {}
    for i in range(shnum):
        sh_type, = struct.unpack_from("<I", data, shoff + i * shentsize + 4)
        if sh_type != 2:                                            # SHT_SYMTAB
            continue
        off, size, link, _, _, entsize = struct.unpack_from("<QQIIQQ", data,
                                                            shoff + i * shentsize + 0x18)
        stroff, = struct.unpack_from("<Q", data, shoff + link * shentsize + 0x18)
        for k in range(size // entsize):
            st_name, = struct.unpack_from("<I", data, off + k * entsize)
            end = data.index(b"\0", stroff + st_name)
            name = data[stroff + st_name:end]
            if name in names:
                out[name] = struct.unpack_from("<Q", data, off + k * entsize + 8)[0]
    return out


def _loaded_fmu_libraries() -> dict:
    """{path in /proc/self/maps: (load base, file to read)} of the loaded FMU binaries
    (``.../binaries/linux64/*.so``, FMI 3: ``.../binaries/x86_64-linux/*.so``; a deleted file
    is read through /proc/self/map_files)."""
    libs: dict = {}
    try:
        lines = Path("/proc/self/maps").read_text().splitlines()
    except OSError:
        return libs
    for line in lines:
        parts = line.split(None, 5)
        if len(parts) < 6:
            continue
        span, _, offset, _, _, path = parts
        name = path.removesuffix(" (deleted)")
        if not any(d in name for d in _PLATFORM_DIRS) or not name.endswith(".so") \
                or int(offset, 16) != 0:
            continue
        lo, hi = (int(x, 16) for x in span.split("-"))
        src = name if Path(name).exists() else f"/proc/self/map_files/{span}"
        libs.setdefault(name, (lo, src))
    return libs


def finalize_loaded() -> list[str]:
    """Run ``finalizePythonInterpreter`` of every loaded pythonfmu library once (see the
    module's text); returns the libraries it ran in. Never raises (an exit handler)."""
    ran = []
    for name, (base, src) in _loaded_fmu_libraries().items():
        if name in _done:
            continue
        try:
            data = Path(src).read_bytes()
            sym = _symbols(data, {SYMBOL})
            off = sym.get(SYMBOL)
            if off is None:
                continue
            code = ctypes.string_at(base + off, 16)
            if code != data[off:off + 16]:                     # not the code the file has there
                continue
            ctypes.CFUNCTYPE(None)(base + off)()
            _done.append(name)
            ran.append(name)
        except Exception:
            continue
    return ran


def state_pointers() -> dict:
    """{library: (object pointer, control block pointer)} of each loaded pythonfmu library's
    static ``pyState`` (both 0 once it is empty): what :func:`finalize_loaded` changes."""
    out = {}
    for name, (base, src) in _loaded_fmu_libraries().items():
        try:
            off = _symbols(Path(src).read_bytes(), {STATE_SYMBOL}).get(STATE_SYMBOL)
        except OSError:
            continue
        if off is not None:
            out[name] = struct.unpack("<QQ", ctypes.string_at(base + off, 16))
    return out


def simulate_fmu(filename, **kwargs):
    """``fmpy.simulate_fmu(filename, **kwargs)`` for flexfmu FMUs, safe in a process that
    runs several of them and exits: the FMU is unpacked once into the project's cache (kept,
    shared by processes; :mod:`flexfmu.unpack`; fmpy's own temporary folder is deleted after
    each run, and the next flexfmu FMU of the process then finds the ``flexfmu`` package it
    imported from there gone: ``No module named 'flexfmu.fmu.sensing_slaves'`` after Trajectory), and the exit
    handler is installed (:func:`install`)."""
    import fmpy

    from flexfmu import unpack

    install()
    d = unpack.unpacked(Path(filename), "fmu", required="modelDescription.xml")
    return fmpy.simulate_fmu(str(d), **kwargs)
