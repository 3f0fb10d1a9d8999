"""Issue 11, class 1: Ctrl-C at any moment is "flexfmu: interrupted", exit 130, no traceback,
nothing in --out; never a model failure, even when it lands inside an FMU's Python."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from flexfmu.cosim import master


def _interrupt_after(args, delay, out: Path):
    env = dict(os.environ)
    p = subprocess.Popen([sys.executable, "-m", "flexfmu.cli", *args, "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(delay)
    if p.poll() is not None:
        pytest.fail(f"{args} finished before the SIGINT at {delay} s: {p.stderr.read()}")
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    return p.returncode, err


def _assert_interrupted(rc, err, out: Path):
    # 130, or "ended by SIGINT" (Python itself re-raises SIGINT at exit in rare cases, seen only
    # on a loaded machine): either is exit status 130 (128 + SIGINT) to the shell
    assert rc in (130, -signal.SIGINT), err
    assert err.strip().splitlines()[-1] == "flexfmu: interrupted", err
    assert "Traceback" not in err and "failed" not in err and "error" not in err.lower(), err
    assert not out.exists()
    assert not list(out.parent.glob(f".{out.name}.flexfmu-*"))       # no temporary folder left


@pytest.fixture(scope="module")
def record(tmp_path_factory, fmu_dir):
    d = tmp_path_factory.mktemp("rec") / "rec"
    subprocess.run([sys.executable, "-m", "flexfmu.cli", "bench", "--profile", "sine",
                    "--sample-rate", "200", "--stop", "20", "--out", str(d)], check=True,
                   capture_output=True)
    return d / "bench_sine_linear.csv"


@pytest.mark.parametrize("delay", [0.8, 1.5, 3.0])
def test_run_interrupted(tmp_path, fmu_dir, delay):
    out = tmp_path / "out"
    # a 60 s flight: the 10 s one can finish (start to end, recording included) inside 3 s
    _assert_interrupted(*_interrupt_after(["run", "traj3", "--no-plots", "--stop", "60"], delay, out), out)


@pytest.mark.parametrize("delay", [0.8, 2.0])
def test_bench_interrupted(tmp_path, fmu_dir, delay):
    out = tmp_path / "out"
    _assert_interrupted(*_interrupt_after(["bench", "--profile", "stair"], delay, out), out)


@pytest.mark.parametrize("delay", [0.8, 1.5, 2.5])
def test_diagnose_interrupted(tmp_path, record, delay):
    out = tmp_path / "out"
    _assert_interrupted(*_interrupt_after(["diagnose", str(record)], delay, out), out)


def test_fmu_failure_from_keyboard_interrupt_is_an_interrupt():
    """Without the command line's handler (the Python API), pythonfmu's report of a
    KeyboardInterrupt inside the FMU is still raised as KeyboardInterrupt, not SimulationError."""
    inst = SimpleNamespace(name="airframe", path=Path("FlexibleAirframe.fmu"),
                           log=["Fatal py exception encountered: KeyboardInterrupt"])
    with pytest.raises(KeyboardInterrupt):
        master._fail(inst, "doStep", 1.0)


def test_a_ctrl_c_that_an_extension_turns_into_another_error_is_the_ctrl_c(monkeypatch, capsys):
    """A SIGINT during a C extension's import comes out as another error (scipy's HiGHS module:
    "ImportError: initialization failed", seen at 0.8 s into ``flexfmu run`` on a loaded
    machine): the command line still says ``interrupted``, exit 130, not a traceback."""
    import threading

    from flexfmu import cli

    if threading.current_thread() is not threading.main_thread():
        pytest.skip("the SIGINT handler is installed only in the main thread")

    def parser():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)                    # the handler raises KeyboardInterrupt here
        except KeyboardInterrupt as exc:
            raise ImportError("initialization failed") from exc
        raise AssertionError("no SIGINT arrived")

    monkeypatch.setattr(cli, "build_parser", parser)
    assert cli.main([]) == 130
    assert capsys.readouterr().err.strip() == "flexfmu: interrupted"
