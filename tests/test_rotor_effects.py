"""Rotors variants (RotorsLag, RotorsGroundEffect, RotorsEffects): library closed forms,
each FMU through fmpy against the library, neutral values equal Rotors bit for bit, and a
weak rotor worsens the T3 flight."""
import math

import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.flight.rotor_effects import (
    R_THESIS,
    TAU_M_THESIS,
    RotorEffects,
    RotorEffectsParams,
    ground_effect_ratio,
    lag_speed,
    saturate_command,
    simulate,
    sine_peak_thrust,
)
from flexfmu.flight.rotors import C_F

H = 1e-3
U_SEQ = [(1800.0, 1850.0), (2500.0, 1200.0), (-40.0, 0.0), (3000.0, 3000.0), (1809.6, 1809.6)]


def test_ground_effect_closed_form():
    # Cheeseman-Bennett at z = R: 1 / (1 - 1/16) = 16/15
    assert ground_effect_ratio(0.2, 0.2) == pytest.approx(16.0 / 15.0, rel=1e-15)
    assert ground_effect_ratio(0.4, 0.2) == pytest.approx(1.0 / (1.0 - 1.0 / 64.0), rel=1e-15)
    # clamped at z_min_ratio R (default R/2: 4/3), also below the ground
    assert ground_effect_ratio([0.05, 0.0, -1.0], 0.2) == pytest.approx([4.0 / 3.0] * 3)
    assert ground_effect_ratio(0.07, 0.2, z_min_ratio=0.35) == pytest.approx(1 / (1 - (1 / 1.4) ** 2))
    assert ground_effect_ratio([0.01, 1.0], 0.0).tolist() == [1.0, 1.0]
    with pytest.raises(FlexError, match="z_min_ratio"):
        RotorEffectsParams(R=0.1, z_min_ratio=0.25)


def test_lag_and_saturation_closed_forms():
    assert lag_speed(0.0, 50.0, 0.03, 0.08) == pytest.approx(50.0 * (1 - math.exp(-0.03 / 0.08)))
    assert lag_speed(3.0, 50.0, 0.03, 0.0) == 50.0
    assert saturate_command([-900.0, 100.0, 900.0], 20.0).tolist() == [-400.0, 100.0, 400.0]
    u = np.array([-1e3, 1.23456789e3])
    assert saturate_command(u).tolist() == u.tolist()          # inf: the identity


def test_thesis_motor_lag_bracket():
    """The default tau_m reproduces thesis 5.3: a 0..12 N sine is followed at 0.5 Hz (peak within
    0.3 N) but falls visibly short of 12 N at 1 Hz (by more than 0.5 N)."""
    assert TAU_M_THESIS == 0.08
    hi_05, _ = sine_peak_thrust(0.5, TAU_M_THESIS)
    hi_1, lo_1 = sine_peak_thrust(1.0, TAU_M_THESIS)
    assert 12.0 - hi_05 < 0.3
    assert 12.0 - hi_1 > 0.5
    assert hi_1 == pytest.approx(11.30, abs=0.01) and lo_1 > 0.3     # no longer back to 0 N
    assert sine_peak_thrust(1.0, 0.0)[0] == pytest.approx(12.0, abs=1e-3)


def test_library_neutral_is_rotors_bitwise():
    m = RotorEffects(RotorEffectsParams(), U_SEQ[0])
    for u1, u2 in U_SEQ:
        m.step(u1, u2, H)
        assert m.thrust(u1, u2, 0.3) == (float(C_F * u1), float(C_F * u2))
    t = np.arange(len(U_SEQ)) * H
    f1, f2 = simulate(t, [u[0] for u in U_SEQ], [u[1] for u in U_SEQ], 0.05)
    assert f1.tolist() == [C_F * u[0] for u in U_SEQ]


def _run(r, seq, heights=None):
    out = []
    for i, (u1, u2) in enumerate(seq):
        r.set(u1=u1, u2=u2, height=1.0 if heights is None else heights[i])
        r.step(H)
        out.append(r.get("f1", "f2"))
    return np.array(out)


@pytest.mark.parametrize("name, neutral", [
    ("RotorsLag", {"tau_m": 0.0}),
    ("RotorsGroundEffect", {"R": 0.0}),
    ("RotorsEffects", {}),
])
def test_fmu_neutral_equals_rotors_bitwise(runner, name, neutral):
    heights = [1.0, 0.05, 0.2, 0.01, 2.0]
    ref = _run(runner("Rotors", instance="ref"), U_SEQ, heights)
    got = _run(runner(name, neutral), U_SEQ, heights)
    np.testing.assert_array_equal(got, ref)


def test_fmu_defaults(runner):
    """RotorsEffects is neutral at its defaults; RotorsLag and RotorsGroundEffect default to
    the thesis motor (tau_m = 0.08 s) and propeller (R = 0.1651 m)."""
    r = runner("RotorsLag")
    assert r.get("tau_m") == [TAU_M_THESIS]
    r = runner("RotorsGroundEffect")
    assert r.get("R") == [pytest.approx(R_THESIS)]
    r.set(u1=1000.0, u2=1000.0, height=R_THESIS)
    r.step(H)
    assert r.get("f1")[0] == pytest.approx(C_F * 1000.0 * 16 / 15, rel=1e-12)


def test_lag_step_response_is_one_minus_exp(runner):
    """From rest (u = 0) a command step to w_c: w(t) = w_c (1 - exp(-t / tau)) at every step end."""
    tau, w_c = 0.05, 40.0
    # u = 0 set in initialisation mode: the motors start at rest (in equilibrium with it)
    r = runner("RotorsLag", {"tau_m": tau, "u1": 0.0, "u2": 0.0}, instance="lag")
    r.step(H)                                # still at rest
    assert r.get("f1", "f2") == [0.0, 0.0]
    t, w = [], []
    r.set(u1=w_c**2, u2=-(w_c**2))
    for k in range(1, 301):
        r.step(H)
        f1, f2 = r.get("f1", "f2")
        t.append(k * H)
        w.append((math.sqrt(f1 / C_F), -math.sqrt(-f2 / C_F)))
    w = np.array(w)
    closed = w_c * (1.0 - np.exp(-np.array(t) / tau))
    np.testing.assert_allclose(w[:, 0], closed, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(w[:, 1], -closed, rtol=1e-12, atol=1e-12)
    assert w[49, 0] == pytest.approx(w_c * (1 - math.exp(-1)), rel=1e-12)   # t = tau: 63.2 %


def test_effects_fmu_equals_library(runner):
    """Every effect on at once, through fmpy, against flexfmu.flight.rotor_effects.simulate."""
    p = RotorEffectsParams(tau_m=0.03, R=0.15, z_min_ratio=0.4, k1=0.85, k2=1.1, w_max=52.0)
    rng = np.random.default_rng(3)
    n = 200
    u1 = rng.uniform(-500, 3500, n)
    u2 = rng.uniform(0, 3500, n)
    z = rng.uniform(0.0, 0.6, n)
    r = runner("RotorsEffects", dict(tau_m=p.tau_m, R=p.R, z_min_ratio=p.z_min_ratio,
                                     k1=p.k1, k2=p.k2, w_max=p.w_max, u1=u1[0], u2=u2[0],
                                     height=z[0]), instance="all")
    got = [r.get("f1", "f2")]            # before the first step: the speeds at the first command
    for i in range(1, n):
        r.set(height=z[i])
        r.step(H)                        # commands of step i-1 held over the step
        got.append(r.get("f1", "f2"))
        r.set(u1=u1[i], u2=u2[i])
    t = np.arange(n) * H
    f1, f2 = simulate(t, u1, u2, z, p)
    np.testing.assert_allclose(np.array(got), np.column_stack([f1, f2]), rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(f1)) <= C_F * 52.0**2 * 0.85 * 4 / 3 + 1e-12


def test_ground_effect_fmu_equals_library(runner):
    z = np.array([0.05, 0.1, 0.1651, 0.33, 1.0, 3.0])
    r = runner("RotorsGroundEffect", instance="ge")
    got = _run(r, [(2000.0, 1500.0)] * len(z), z)
    expect = C_F * np.array([2000.0, 1500.0]) * ground_effect_ratio(z, R_THESIS)[:, None]
    np.testing.assert_allclose(got, expect, rtol=1e-14)


def test_weak_rotor_worsens_t3_tracking():
    """T3 (flexible airframe, sensors off, 4 s) with RotorsEffects: at its defaults the flight
    equals the Rotors one exactly; a worn left propeller (k1 = 0.85) tracks far worse
    (measured: rms position error 6.6 mm nominal, 192 mm weak)."""
    from flexfmu.cosim.loader import load
    from flexfmu.cosim.master import simulate as run
    from flexfmu.cosim.scenario import without_sensors

    def flight(fmu, **params):
        s = without_sensors(load("traj3"))
        s.stop = 4.0
        s.set_fmu("rotors", fmu)
        for k, v in params.items():
            s.set_parameter("rotors", k, v)
        return run(s)

    def rms_error(res):
        ex = np.asarray(res["x"]) - np.asarray(res["x_ref"])
        ez = np.asarray(res["z"]) - np.asarray(res["z_ref"])
        return float(np.sqrt(np.mean(ex**2 + ez**2)))

    base, neutral = flight("Rotors"), flight("RotorsEffects")
    for col in base.columns:
        np.testing.assert_array_equal(neutral[col], base[col])
    nominal, weak = rms_error(base), rms_error(flight("RotorsEffects", k1=0.85))
    assert nominal < 0.01
    assert weak > 10 * nominal, (nominal, weak)
