"""Thesis 7.3.3 on the flexible hexarotor: the half bridge's cross-talk from lead-lag bending
and axial force (flexfmu.sensing.cross_talk) against hand formulas of the beam model, and the
study script orchestration/hexarotor_sensors.py."""
from __future__ import annotations

import json
import math
import runpy
from pathlib import Path

import numpy as np
import pytest

from flexfmu.sensing import beam
from flexfmu.sensing import cross_talk as ct
from flexfmu.sensing.bridge import ReadoutParams

D2 = beam.design("design2")
M = 0.4                                   # about the hover's flap moment [N m]


def test_an_ideal_pair_reads_no_lead_lag_bending_nor_axial_force():
    assert abs(ct.cross_talk(M, 0.3)) < 1e-9
    # an axial force strains both gauges alike: cancelled to first order; the exact bridge's
    # second-order term (shared x differential strain) is 0.006 % at 5 N
    assert abs(ct.cross_talk(M, 0.0, axial_force=5.0)) < 0.01
    # both gauges off centre alike: common mode, cancelled but for the exact bridge's 2nd order
    assert abs(ct.cross_talk(M, M, placement=ct.Placement(y_offset=1e-3))) < 0.05


@pytest.mark.parametrize("dy", [0.25e-3, 0.5e-3, 1e-3])
def test_offset_gauges_leak_dy_over_2e(dy):
    got = ct.cross_talk(M, M, placement=ct.Placement(dy=dy))
    want = -100 * dy / (2 * D2.e)                # I_flap = I_lag for the square design 2
    assert got == pytest.approx(want, rel=0.02)
    tall = D2.replace(b=0.013, d=0.026, e=0.013)    # twice as high: I_flap / I_lag = 4
    got = ct.cross_talk(M, M, placement=ct.Placement(dy=dy), design=tall)
    assert got == pytest.approx(-100 * dy / (2 * tall.e) * 4.0, rel=0.02)


def test_a_turned_pair_leaks_tan_theta_and_a_gf_mismatch_leaks_the_shared_strain():
    th = math.radians(2.0)
    assert ct.cross_talk(M, M, placement=ct.Placement(rotation=th)) == pytest.approx(-100 * math.tan(th), rel=0.02)
    # GF mismatch d: the shared strain eps_n leaks as d eps_n / (2 eps_f)
    N, d = 20.0, 0.1
    eps_n = N / (D2.E * D2.b * D2.d)
    eps_f = float(beam.moment_to_strain(M, D2))
    want = 100 * d * eps_n / (2 * eps_f)
    lin = ct.cross_talk(M, 0.0, axial_force=N, placement=ct.Placement(gf_mismatch=d),
                        readout=ReadoutParams(linearised=True))               # Eq. 5.2
    assert lin == pytest.approx(want, rel=1e-9)
    got = ct.cross_talk(M, 0.0, axial_force=N, placement=ct.Placement(gf_mismatch=d))
    assert got == pytest.approx(want, rel=0.05)      # the exact bridge adds its 2nd-order term


def test_hexarotor_sensors_study(tmp_path):
    root = Path(__file__).resolve().parents[1]
    mod = runpy.run_path(str(root / "orchestration" / "hexarotor_sensors.py"))
    assert mod["main"](["--out", str(tmp_path)]) == 0
    res = json.loads((tmp_path / "sensors.json").read_text())
    assert (tmp_path / "hexarotor_sensors.png").stat().st_size > 20_000
    assert "| 10 | 1 |" in (tmp_path / "report.md").read_text()
    level = [r for r in res["hovers"] if r["alpha_deg"] == 20 and r["axis"] == "roll" and r["angle_deg"] == 0]
    v = [r["v_mV[ideal]"] for r in level]
    np.testing.assert_allclose(v, v[0], rtol=1e-9)                      # six equal arms level
    # each arm's lead-lag moment alternates with the tilt: cross-talk of opposite sign
    x = [r["cross_talk_pct[top vs bottom 0.5 mm]"] for r in level]
    assert np.all(np.sign(x) == [1, -1, 1, -1, 1, -1]) and abs(x[0]) > 1
    tilted = [r for r in res["hovers"] if r["alpha_deg"] == 20 and r["axis"] == "roll" and r["angle_deg"] == 10]
    assert all(r["feasible"] for r in tilted) and np.ptp([r["v_mV[ideal]"] for r in tilted]) > 5
    # the thrust step: the flexible craft's quasi-static hinge moment is the rigid Newton-Euler one
    st = res["thrust_step"]
    np.testing.assert_allclose(st["quasi_static"], st["rigid_newton_euler"], atol=2e-3)
    assert 0.4 < st["quasi_static"][0] < 0.7 and st["peak"][0] > st["quasi_static"][0]


def test_flight_transmission_of_a_record(tmp_path):
    """A record whose moments are the static load reads the static slope and no departure;
    an inertial term added to one arm shows as its departure."""
    from flexfmu.flight import flexible3d as f3
    root = Path(__file__).resolve().parents[1]
    mod = runpy.run_path(str(root / "orchestration" / "hexarotor_sensors.py"))
    p = f3.Flexible3DParams()
    t = np.linspace(0, 8, 801)
    cols = {"time": t}
    for i in range(1, 7):
        f = 4.35 + (0.5 + 0.1 * i) * np.sin(t + i)
        s, a = p.spin[i - 1], p.alphas[i - 1]
        m = p.l_a * (f * math.cos(p.alpha) - p.m_a * p.g) - s * p.kappa * f * math.sin(a)
        if i == 2:
            m = m + 0.01 * np.cos(3 * t)
        cols[f"f{i}"], cols[f"moment{i}"] = f, m
    path = tmp_path / "results.csv"
    names = list(cols)
    np.savetxt(path, np.column_stack([cols[k] for k in names]), delimiter=",", header=",".join(names), comments="")
    out = mod["flight_transmission"](path)
    want = math.cos(p.alpha) - p.kappa * math.sin(p.alpha) / p.l_a      # s_i sin(alpha_i) = sin(alpha)
    assert out[0]["slope"] == pytest.approx(want, rel=1e-9) and out[0]["max_dev"] < 1e-12
    assert out[1]["max_dev"] == pytest.approx(0.01, rel=1e-3)
