"""Rotor step-response records (a time series after throttle steps): ``rotor_lag`` named with
its time constant, on records from a motor model written in this test (the speed's first-order
lag integrated with 10 substeps per sample, thrust c_f w^2 plus noise)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import flexfmu
from flexfmu.diagnosis.rotor import series as rotor_series

CF = 12.5e-4


def _record(tmp_path, name, tau, seed=0, dt=0.002, T=12.0, noise=0.01, steps_until=None):
    """Throttle steps between 3000 and 6000 rpm every 1.5 s, or (``steps_until``) every 0.7 s up
    to that time and the motor stopped after it."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T + dt / 2, dt)
    if steps_until is None:
        rpm = np.where((t % 3.0) < 1.5, 3000.0, 6000.0)        # throttle steps every 1.5 s
    else:
        rpm = np.where(t < steps_until, np.where((t % 1.4) < 0.7, 3000.0, 6000.0), 0.0)
    w_c = rpm * 2 * math.pi / 60
    w = np.empty_like(w_c)
    w[0] = w_c[0]
    for i in range(1, t.size):                                # this test's own integrator
        x = w[i - 1]
        for _ in range(10):
            x += (dt / 10) * ((w_c[i - 1] - x) / tau) if tau > 0 else 0.0
        w[i] = x if tau > 0 else w_c[i]
    thrust = CF * w * w + rng.normal(0, noise, t.size)
    csv = tmp_path / f"{name}.csv"
    np.savetxt(csv, np.column_stack([t, rpm, thrust]), delimiter=",", header="time,rpm,thrust_n",
               comments="", fmt="%.10g")
    csv.with_suffix(".toml").write_text('setup = "rotor"\n[columns]\ntime = "time"\nspeed = "rpm"\n'
                                        'thrust = "thrust_n"\n[units]\nspeed = "rpm"\nthrust = "N"\n')
    return csv


@pytest.mark.parametrize("tau, seed", [(0.05, 1), (0.12, 2), (0.3, 3)])
def test_rotor_lag_named_with_its_time_constant(tmp_path, tau, seed, fmu_dir):
    csv = _record(tmp_path, f"lag{seed}", tau, seed)
    m = flexfmu.read_measurement(csv)
    assert rotor_series.is_time_series(m)
    out = tmp_path / "o"
    j = flexfmu.diagnose(m, out=out, fmu_dir=fmu_dir)
    assert j["cause"] == "rotor_lag"
    # the Euler substeps of the generator lag by up to ~dt/20 more than the exact solution
    assert j["parameters"]["tau_m"] == pytest.approx(tau, rel=0.03)
    assert j["parameters"]["c_f"] == pytest.approx(CF, rel=0.01)
    # blocked cross-validation over the whole record: the pooled gain is the blocks' pooled mean
    # squares, and every block (each holds steps) gains
    folds = j["folds"]
    assert len(folds) == 4 and sum(f["samples"] for f in folds) == m.t.size
    m0 = sum(f["samples"] * f["heldout_mse_baseline"] for f in folds) / m.t.size
    m1 = sum(f["samples"] * f["heldout_mse_extended"] for f in folds) / m.t.size
    assert j["gain"] == pytest.approx(1 - math.sqrt(m1 / m0), abs=1e-9) and j["gain"] > 0.5
    assert all(f["gain"] > 0.5 and f["parameters"]["tau_m"] == pytest.approx(tau, rel=0.1) for f in folds)
    # the whole-record fits replayed by the FMUs (Rotors, RotorsLag) gain in-sample too, and the
    # replays are the vectorised models (RotorsLag's commands one step late: the lag steps
    # [t, t + h] with the command of t, as flexfmu.flight.rotor_effects.simulate;
    # tests/test_rotor_lag_timing.py)
    y = m.y
    b = np.loadtxt(out / "baseline.csv", delimiter=",", skiprows=1)[:, 1]
    e = np.loadtxt(out / "extended.csv", delimiter=",", skiprows=1)[:, 1]
    gain = 1 - np.sqrt(np.mean((y - e) ** 2)) / np.sqrt(np.mean((y - b) ** 2))
    assert gain > 0.9 and j["fmu_vs_vectorised_max_relative"] < 1e-9
    assert "RotorsLag" in (out / "extended.toml").read_text()


def test_steps_early_in_the_record_confirm_the_lag(tmp_path):
    """The steps lie in the first 4 s of 12 s, then the motor is stopped: the record's last 30 % is
    zero thrust and noise for both models (a tail-only score sees nothing there). Blocked
    cross-validation scores the steps: the first two blocks gain, the last two neither gain nor
    lose."""
    csv = _record(tmp_path, "early", 0.08, 4, steps_until=4.0)
    m = flexfmu.read_measurement(csv)
    j = flexfmu.diagnose(m)
    assert j["cause"] == "rotor_lag" and j["parameters"]["tau_m"] == pytest.approx(0.08, rel=0.03)
    g = [f["gain"] for f in j["folds"]]
    assert g[0] > 0.5 and g[1] > 0.3 and abs(g[2]) < 0.05 and abs(g[3]) < 0.05, g
    tail = m.t > m.t[0] + 0.7 * (m.t[-1] - m.t[0])
    assert np.all(m.u[tail] == 0.0)                          # nothing to see in the tail


def test_a_rotor_without_lag_is_none(tmp_path):
    j = flexfmu.diagnose(flexfmu.read_measurement(_record(tmp_path, "nolag", 0.0, 7)))
    assert j["cause"] == "none"


def test_static_operating_points_are_not_a_time_series():
    m = flexfmu.read_measurement(Path(__file__).parent / "data" / "thrust-stand" / "a1_11.csv")
    assert not rotor_series.is_time_series(m)
