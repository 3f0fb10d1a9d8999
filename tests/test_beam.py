import math

import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.sensing import beam, design_checks

D2 = beam.PRESETS["design2"]


def test_design2_stiffness_eq320():
    assert beam.rotational_stiffness(D2) == pytest.approx(288.48, abs=0.5)


def test_design2_hinge_location_and_lever():
    # Eq. 3.17 gives 9.3047 mm: "9.31" of the issue is within 0.01 mm (the thesis does not print it)
    assert beam.hinge_location(D2) * 1e3 == pytest.approx(9.31, abs=0.01)
    assert beam.hinge_location(D2) * 1e3 == pytest.approx(9.3047, abs=1e-4)
    # Eq. 3.17 closed form
    Ls, Lc = D2.Ls, D2.Lc
    assert beam.hinge_location(D2) == pytest.approx((Ls + 3 * Lc) * Ls / (3 * Ls + 6 * Lc), rel=1e-12)
    assert beam.lever_arm(D2) * 1e3 == pytest.approx(154.2, abs=0.05)  # Table 6.1


def test_stiffness_matches_eq320_closed_form():
    Ls, Lc, E, I = D2.Ls, D2.Lc, D2.E, D2.I
    xj = (Ls + 3 * Lc) * Ls / (3 * Ls + 6 * Lc)
    K = (Ls + Lc - xj) * 2 * E * I / ((Ls + 2 * Lc) * Ls)
    assert beam.rotational_stiffness(D2) == pytest.approx(K, rel=1e-12)


def test_sensitivity_design2_5V():
    s = beam.sensitivity(D2, 5.0)
    assert s == pytest.approx(2.104e-3, rel=0.005)
    assert s > 0  # positive thrust -> positive voltage with GF < 0
    assert 12 * s * 1e3 == pytest.approx(25.2, abs=0.1)
    # Eq. 5.4 closed form
    assert s == pytest.approx(-D2.GF * D2.e * (3 * D2.Ls + 8 * D2.Lc) * 5.0 / (16 * D2.E * D2.I), rel=1e-12)
    assert beam.sensitivity(D2, 2.0) == pytest.approx(s * 2 / 5, rel=1e-12)


def test_second_moment_and_cantilever_closed_forms():
    assert float(beam.second_moment(0.013, 0.02)) == pytest.approx(0.013 * 0.02**3 / 12)
    F, L, E, I = 3.0, 0.3, 2.3e9, 1e-8
    d, s = beam.cantilever_tip(F, L, E, I)
    assert d == pytest.approx(F * L**3 / (3 * E * I))      # Eq. 3.5a
    assert s == pytest.approx(F * L**2 / (2 * E * I))      # Eq. 3.5b
    # slope is the derivative of the deflection (3.2 vs 3.4)
    x = np.linspace(0.01, L, 7)
    h = 1e-7
    num = (beam.cantilever_deflection(x + h, F, L, E, I) - beam.cantilever_deflection(x - h, F, L, E, I)) / (2 * h)
    np.testing.assert_allclose(num, beam.cantilever_slope(x, F, L, E, I), rtol=1e-6)


def test_hinge_end_eq313_and_derivative():
    F = 12.0
    slope, defl = beam.hinge_end(F, D2.Ls, D2.Lc, D2.E, D2.I)
    Ls, Lc, E, I = D2.Ls, D2.Lc, D2.E, D2.I
    assert slope == pytest.approx(F * Ls * (Ls + 2 * Lc) / (2 * E * I))
    assert defl == pytest.approx(F * Ls**2 * (2 * Ls + 3 * Lc) / (6 * E * I))
    x = np.linspace(0.001, Ls, 5)
    h = 1e-8
    num = (beam.hinge_deflection(x + h, F, Ls, Lc, E, I) - beam.hinge_deflection(x - h, F, Ls, Lc, E, I)) / (2 * h)
    np.testing.assert_allclose(num, beam.hinge_slope(x, F, Ls, Lc, E, I), rtol=1e-6)
    # the stiffness reproduces the hinge: K * beta(Ls) = F * lever
    assert beam.rotational_stiffness(D2) * slope == pytest.approx(F * beam.lever_arm(D2))


def test_strain_models_design2():
    th = beam.strain_per_newton(D2, "thesis")
    assert th == pytest.approx(D2.e * (3 * D2.Ls + 8 * D2.Lc) / (8 * D2.E * D2.I))
    assert beam.strain_per_newton(D2, "beam") / th - 1 == pytest.approx(0.0157, abs=2e-4)
    # exact mean of Eq. 3.8: (6 Ls + 8 Lc), the 3.12 integration slip
    assert beam.strain_per_newton(D2, "slope") == pytest.approx(D2.e * (6 * D2.Ls + 8 * D2.Lc) / (8 * D2.E * D2.I))
    with pytest.raises(FlexError, match="strain_model"):
        beam.strain_per_newton(D2, "bogus")


def test_strain_models_design1():
    d1 = beam.PRESETS["design1-tall-mini"]
    th = beam.strain_per_newton(d1)
    assert th == pytest.approx(d1.e * (4 * d1.L - d1.Ls) / (4 * d1.E * d1.I))   # Eq. 3.9
    assert beam.strain_per_newton(d1, "slope") == pytest.approx(th, rel=1e-12)  # 3.9 integrates 3.8 correctly
    assert beam.strain_per_newton(d1, "beam") / th - 1 == pytest.approx(-0.0485, abs=5e-4)


def test_moment_to_strain_equals_force_strain():
    F = np.array([0.0, 3.0, 12.0])
    np.testing.assert_allclose(beam.moment_to_strain(F * beam.lever_arm(D2), D2), beam.mean_strain(F, D2), rtol=1e-14)
    with pytest.raises(FlexError, match="moment"):
        beam.moment_to_strain([1.0, np.nan], D2)


def test_width_for_dr_eq71():
    b = beam.width_for_dr(1.94e-4, 12.0)
    assert b * 1e3 == pytest.approx(48.6, abs=0.5)
    # Eq. 7.1 closed form
    Ls, Lc, E, GF = D2.Ls, D2.Lc, D2.E, D2.GF
    assert b == pytest.approx((-3 * GF * (3 * Ls + 8 * Lc) * 12.0 / (1.94e-4 * 4 * E)) ** (1 / 3), rel=1e-12)


def test_snr_thesis_path_reproduced_and_corrected():
    th = beam.dr_for_snr(25, -104.8, 5.0, "thesis")
    assert th["v_ratio"] == pytest.approx(12.2, abs=0.05)
    assert th["v_max"] == pytest.approx(4.84e-4, rel=2e-3)
    assert th["dr"] == pytest.approx(1.94e-4, rel=3e-3)
    zp = beam.dr_for_snr(25, -104.8, 5.0, "zero_to_peak")
    assert zp["signal_db"] == pytest.approx(-79.8)
    assert zp["v_ratio"] == pytest.approx(17.78, abs=0.01)
    assert zp["v_rms"] == pytest.approx(10 ** (-79.8 / 20))
    assert zp["v_max"] == pytest.approx(2 * math.sqrt(2) * 10 ** (-79.8 / 20))
    assert zp["dr"] == pytest.approx(1.158e-4, rel=2e-3)
    pk = beam.dr_for_snr(25, -104.8, 5.0, "peak")
    assert pk["dr"] == pytest.approx(zp["dr"] / 2)
    out = beam.design_for_snr(convention="zero_to_peak")
    assert out["b"] * 1e3 == pytest.approx(57.7, abs=0.1)


def test_table41_heights_and_hypothesis():
    tall = beam.height_for_deflection(0.308, 14.0, 0.004, 2.3e9, b=0.013)
    sq = beam.height_for_deflection(0.308, 14.0, 0.004, 2.3e9)
    assert tall * 1e3 == pytest.approx(23.9, abs=0.05)
    assert sq * 1e3 == pytest.approx(20.5, abs=0.05)
    # a single factor of 2 (E/2, delta/2 or 2F) reproduces the printed 30.1 and 24.4
    assert beam.height_for_deflection(0.308, 14.0, 0.004, 1.15e9, b=0.013) * 1e3 == pytest.approx(30.1, abs=0.05)
    assert beam.height_for_deflection(0.308, 14.0, 0.002, 2.3e9) * 1e3 == pytest.approx(24.4, abs=0.05)
    chk = design_checks.table41_check()
    for k in ("tall", "square"):
        assert chk[k]["I_ratio"] == pytest.approx(2.0, abs=0.02)
    # the minis follow from the table's heights with e = d/2, not e = b/2
    assert chk["tall"]["mini_height_e_d2"] * 1e3 == pytest.approx(8.5, abs=0.06)
    assert chk["square"]["mini_height_e_d2"] * 1e3 == pytest.approx(6.9, abs=0.05)
    assert chk["tall"]["mini_height_e_b2"] * 1e3 > 12


def test_k6209_hypothesis():
    chk = design_checks.k6209_check()
    assert chk["K_b49"] == pytest.approx(5.82e4, rel=0.01)
    assert chk["K_b_eq71"] == pytest.approx(5.6e4, rel=0.01)
    assert chk["b_square_needed"] * 1e3 == pytest.approx(28.0, abs=0.01)
    assert beam.stiffness_for_width(0.028) == pytest.approx(6209, rel=1e-3)


def test_damping_numbers():
    assert float(beam.damping_ratio(0.1094)) == pytest.approx(0.0174, abs=5e-5)
    d = beam.thesis_damping()
    assert d["c_thesis"] == pytest.approx(0.606, abs=5e-4)
    assert d["inertia"] == pytest.approx(83.9 / (2 * math.pi * 21.3) ** 2)
    assert d["c_consistent"] == pytest.approx(0.0218, abs=1e-4)
    assert d["c_consistent"] == pytest.approx(2 * d["zeta"] * 83.9 / d["omega_n"])
    assert float(beam.log_decrement_from_ratio(beam.damping_ratio(0.1094))) == pytest.approx(0.1094)
    with pytest.raises(FlexError, match="inertia"):
        beam.damping_coefficient(0.01, 100.0, -1.0)


def test_presets_and_validation():
    assert set(beam.PRESETS) == {"design1-tall", "design1-square", "design1-tall-mini", "design1-square-mini", "design2"}
    assert beam.PRESETS["design1-tall"].e == pytest.approx(0.0065)  # e = b/2 (Sec. 4.1.1)
    assert beam.PRESETS["design1-tall-mini"].L == pytest.approx(0.10267)
    assert beam.design("design2", b=0.02).b == 0.02
    with pytest.raises(FlexError, match="b must be > 0"):
        beam.design("design2", b=-0.01)
    with pytest.raises(FlexError, match="E must be finite"):
        beam.design("design2", E=float("nan"))
    with pytest.raises(FlexError, match="unknown"):
        beam.design("design3")
    with pytest.raises(FlexError, match="Ls"):
        beam.SensorDesign(L=0.01, Ls=0.019)


def test_design1_equivalent_hinge():
    d1 = beam.PRESETS["design1-tall"]
    assert beam.hinge_location(d1) == pytest.approx(d1.L / 3)
    assert beam.rotational_stiffness(d1) == pytest.approx(4 * d1.E * d1.I / (3 * d1.L))
