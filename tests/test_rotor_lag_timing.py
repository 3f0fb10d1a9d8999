"""The timing of the motor lag: a command step, the RotorsLag FMU through fmpy, the rotor replay
on the master and flexfmu.flight.rotor_effects.simulate compared sample by sample with the
first-order step response written here by hand.

The convention (FMI 2): an input set before doStep(t, h) holds over [t, t + h], an output read
after the step is the value at t + h. The recorded command is held from its sample to the next,
so the speed at t[i] comes from the step t[i-1] -> t[i] with the command of t[i-1]: a command
that steps at t[s] changes nothing at t[s], and the speed at t[s + j] is
w1 + (w0 - w1) exp(-j h / tau)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import flexfmu
from flexfmu.diagnosis import replay
from flexfmu.diagnosis.rotor.replay import RotorConfig, write_rotor_system
from flexfmu.flight.rotor_effects import RotorEffectsParams, simulate

CF = 12.5e-4
H, TAU, N, S = 0.01, 0.05, 41, 10          # step [s], time constant [s], samples, the step's sample
W0, W1 = 100.0, 300.0                      # commanded speeds before and after the step [rad/s]


def _by_hand():
    """Speeds [rad/s] at t = k H: W0 up to and including t[S], then W1 + (W0 - W1) exp(-j H / TAU)."""
    j = np.arange(N) - S
    return np.where(j <= 0, W0, W1 + (W0 - W1) * np.exp(-np.maximum(j, 0) * H / TAU))


def _command():
    t = np.arange(N) * H
    return t, np.where(np.arange(N) < S, W0, W1) ** 2          # u = |w| w


def _speed(f):
    return np.sqrt(np.asarray(f) / CF)


def test_vectorised_lag_is_the_step_response_by_hand():
    t, u = _command()
    f1, f2 = simulate(t, u, u, 1.0, RotorEffectsParams(c_f=CF, tau_m=TAU))
    np.testing.assert_allclose(_speed(f1), _by_hand(), rtol=1e-12)
    assert f1[S] == f1[0] and f1[S + 1] > f1[S]                 # the step shows one sample later
    assert _speed(f1[S + 5]) == pytest.approx(W1 + (W0 - W1) * math.exp(-1), rel=1e-12)  # t - t_s = tau


def test_fmu_through_fmpy_follows_the_fmi_convention(runner):
    """The command of t set before doStep(t, h), the thrust read after it: the FMU is the
    vectorised model and the hand-written response, sample by sample."""
    t, u = _command()
    r = runner("RotorsLag", {"c_f": CF, "tau_m": TAU, "u1": u[0], "u2": u[0]}, instance="timing")
    got = [r.get("f1")[0]]
    for i in range(N - 1):
        r.set(u1=u[i], u2=u[i])                                 # holds over [t[i], t[i+1]]
        r.step(H)
        got.append(r.get("f1")[0])                              # the value at t[i+1]
    f1, _ = simulate(t, u, u, 1.0, RotorEffectsParams(c_f=CF, tau_m=TAU))
    np.testing.assert_allclose(got, f1, rtol=1e-9, atol=0)
    np.testing.assert_allclose(_speed(got), _by_hand(), rtol=1e-9)


def _replay(tmp_path, cfg, fmu_dir):
    t, u = _command()
    csv = tmp_path / "step.csv"
    np.savetxt(csv, np.column_stack([t, np.sqrt(u), CF * u]), delimiter=",",
               header="time,speed,thrust", comments="", fmt="%.17g")
    csv.with_suffix(".toml").write_text('setup = "rotor"\n[columns]\ntime = "time"\nspeed = "speed"\n'
                                        'thrust = "thrust"\n[units]\nspeed = "rad/s"\nthrust = "N"\n')
    m = flexfmu.read_measurement(csv)
    grid = replay.Grid(m.t - m.t[0], H, True, m.t, hold=True)
    path = write_rotor_system(tmp_path / f"{cfg.fmu}.toml", m, grid, cfg, "timing")
    return path, replay.run(path, grid, "thrust", fmu_dir)


def _csv_times(path, name):
    assert f'file = "{name}"' in path.read_text()
    return np.loadtxt(path.parent / name, delimiter=",", skiprows=1)[:, 0]


def test_replay_of_a_recorded_step_runs_with_the_record(tmp_path, fmu_dir):
    """PlaybackCommand -> RotorsLag on the project master (as the rotor diagnosis replays a
    step-response record): not one sample ahead (with the rows at their own times it got the
    command of t + h: 31 of the 41 samples off, by up to 86 %). Both run on Gauss-Seidel with
    the flight replay's timing (replay.write_commands): the lag's commands are played one step
    late, the algebraic Rotors' at their own times."""
    t, u = _command()
    lag = RotorConfig("RotorsLag", {"c_f": CF, "tau_m": TAU})
    path, got = _replay(tmp_path, lag, fmu_dir)
    f1, _ = simulate(t, u, u, 1.0, RotorEffectsParams(c_f=CF, tau_m=TAU))
    np.testing.assert_allclose(got, f1, rtol=1e-9, atol=0)
    np.testing.assert_allclose(_speed(got), _by_hand(), rtol=1e-9)
    assert 'algorithm = "gauss-seidel"' in path.read_text()
    np.testing.assert_allclose(_csv_times(path, "input_one_step_late.csv"), t + H, rtol=0, atol=1e-15)
    path, got = _replay(tmp_path, RotorConfig("Rotors", {"c_f": CF}), fmu_dir)
    assert 'algorithm = "gauss-seidel"' in path.read_text()
    np.testing.assert_allclose(_csv_times(path, "input.csv"), t, rtol=0, atol=0)
    np.testing.assert_allclose(got, CF * u, rtol=1e-12, atol=0)  # the thrust of the command of t


def test_the_command_timing_is_one_function(tmp_path):
    """write_commands: one step late for an integrating consumer, at the record's times for an
    algebraic one; the values are the record's either way."""
    t, u = _command()
    for integrated, shift in ((True, H), (False, 0.0)):
        p = tmp_path / f"c{integrated}.csv"
        replay.write_commands(p, t, {"u1": u, "u2": 2 * u}, H, integrated)
        assert p.read_text().splitlines()[0] == "time,u1,u2"
        d = np.loadtxt(p, delimiter=",", skiprows=1)
        np.testing.assert_array_equal(d[:, 0], t + shift)
        np.testing.assert_array_equal(d[:, 1:], np.column_stack([u, 2 * u]))
