"""Ctrl-C as the user means it: "stop", never "the model failed".

An FMU's Python runs in the same interpreter as the master, so a
KeyboardInterrupt can be raised inside an FMU's ``do_step``; pythonfmu turns
it into an fmi2Error ("Fatal py exception"), which would reach the user as a
model failure. Two mechanisms stop that, at the root:

* :func:`handling` (used by :func:`flexfmu.cli.main`) installs a SIGINT
  handler that records the interrupt; inside :func:`deferred` (the master's
  FMU calls) the handler only records it, so no FMU ever sees it, and the
  master raises KeyboardInterrupt at its next safe point (:func:`check`);
  outside, the handler raises KeyboardInterrupt at once, as Python's does
  (and so does a second Ctrl-C, should an FMU's step never return; the
  FMU's resulting error is then recognised by :func:`caused`);
* :func:`caused` tells the master whether an FMU failure is an interrupt in
  disguise (a SIGINT was recorded, or the FMU's log names KeyboardInterrupt),
  for callers that did not install the handler (the Python API).

The command line maps KeyboardInterrupt to ``flexfmu: interrupted``, exit 130.
"""
from __future__ import annotations

import contextlib
import signal
import threading

_state = {"pending": False, "defer": 0, "installed": False}


def _handler(signum, frame):
    again = _state["pending"]
    _state["pending"] = True
    if not _state["defer"] or again:     # a second Ctrl-C breaks out of an FMU that never returns
        raise KeyboardInterrupt


@contextlib.contextmanager
def handling():
    """Install the recording SIGINT handler for the duration (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, _handler)
    _state.update(pending=False, installed=True)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        _state.update(pending=False, installed=False)


@contextlib.contextmanager
def deferred():
    """Inside, a Ctrl-C is recorded, not raised; leaving normally raises it if one came."""
    _state["defer"] += 1
    try:
        yield
    finally:
        _state["defer"] -= 1
    check()


def pending() -> bool:
    return _state["pending"]


def check() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C was recorded (outside any :func:`deferred`)."""
    if _state["pending"] and not _state["defer"]:
        raise KeyboardInterrupt


def caused(log_messages) -> bool:
    """Whether an FMU failure with these log messages is an interrupt in disguise."""
    return _state["pending"] or any("KeyboardInterrupt" in m for m in log_messages)
