"""Rigid (Eq. 3.36) and flexible (Eqs. 3.37-3.45) airframes: invariants and FMU equality."""
import math

import numpy as np
import pytest

from flexfmu.errors import FlexError
from flexfmu.flight import _flexible_eom as eom
from flexfmu.flight.flexible import FlexibleAirframe, fastest_rates, hover_equilibrium
from flexfmu.flight.params import (
    EQUIVALENT_RIGID,
    THESIS_RIGID,
    FlexibleParams,
    RigidParams,
    equivalent_rigid,
)
from flexfmu.flight.rigid import RigidAirframe


def test_rigid_free_fall_and_hover():
    a = RigidAirframe(RigidParams(), z0=5.0)
    for _ in range(100):
        a.step(0.0, 0.0, 0.01)
    assert a.state[1] == pytest.approx(5.0 - 9.81 / 2, rel=1e-9)
    a = RigidAirframe()
    f = 0.46 * 9.81 / 2
    for _ in range(100):
        a.step(f, f, 0.01)
    assert a.outputs(f, f)["z"] == pytest.approx(1.0, abs=1e-12)
    # torque L (f2 - f1) turns the body counter-clockwise (Eq. 3.35)
    a = RigidAirframe()
    a.step(f - 0.1, f + 0.1, 0.1)
    assert a.state[2] == pytest.approx(0.5 * 0.308 * 0.2 / 0.0146 * 0.01, rel=1e-9)


def test_parameter_sets():
    assert THESIS_RIGID.J == 0.0146
    eq = equivalent_rigid(FlexibleParams())
    assert eq.m == pytest.approx(0.46)
    assert eq.L == pytest.approx(0.308)
    assert eq.J == pytest.approx(0.0016 + 2 * (0.00026 + 0.13 * 0.308**2))
    assert EQUIVALENT_RIGID.J == pytest.approx(0.0267846, abs=1e-7)
    with pytest.raises(FlexError, match="K"):
        FlexibleParams(K=-1.0)
    with pytest.raises(FlexError, match="c"):
        FlexibleParams(c=float("nan"))


def test_mass_matrix_symmetric_positive_definite():
    p = FlexibleParams().as_tuple()
    for q in [(0, 0, 0, 0, 0), (1, 2, 0.3, 0.2, -0.1), (0, 0, -1.0, 0.5, 0.4)]:
        M = np.array(eom.mass_matrix(*q, *p))
        assert np.allclose(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def _energy_drift(substeps_factor, integrator="rk4"):
    p = FlexibleParams(c=0.0)
    a = FlexibleAirframe(p, beta1_0=0.08, beta2_0=-0.03, omega0=0.5, vx0=0.2, vz0=1.0, h=1e-3,
                         integrator=integrator)
    if integrator == "rk4":
        a.substeps *= substeps_factor
        a.set_step = lambda h: None          # keep the refined substeps
    h = 1e-3 / (1 if integrator == "rk4" else substeps_factor)
    e0 = a.energy()
    drift, beta_max = 0.0, 0.0
    for _ in range(round(1e-3 / h) * 1000):
        a.step(0.0, 0.0, h)
        drift = max(drift, abs(a.energy() - e0))
        beta_max = max(beta_max, abs(a.state[3] - a.state[4]))
    return drift, beta_max


def test_energy_conserved_without_damping_and_thrust():
    e_hinge = 0.5 * 83.9 * (0.08**2 + 0.03**2)       # initial spring energy [J]
    drift, beta_max = _energy_drift(1)
    assert beta_max > 0.05                          # the hinges really oscillate
    assert drift < 1e-3 * e_hinge, drift            # RK4 at the default substeps
    fine, _ = _energy_drift(4)
    assert fine < drift / 200                       # vanishes as h^5: a numerical error only
    assert fine < 1e-5 * e_hinge
    # the exponential integrator (hinge springs exact about the start pose, ETDRK4 on the rest at 1 ms)
    drift_l, beta_max_l = _energy_drift(1, "etdrk4")
    assert beta_max_l > 0.05
    assert drift_l < 1e-3 * e_hinge, drift_l
    fine_l, _ = _energy_drift(2, "etdrk4")          # 0.5 ms steps: a numerical error only
    assert fine_l < drift_l / 16, (fine_l, drift_l)   # measured: / 28 (fourth order + 1)
    # with damping, energy decays
    b = FlexibleAirframe(FlexibleParams(), beta1_0=0.08, beta2_0=-0.03, h=1e-3)
    e0 = b.energy()
    for _ in range(200):
        b.step(0.0, 0.0, 1e-3)
    assert b.energy() < e0 - 0.1 * e_hinge


def test_thrust_generalised_force_is_virtual_work():
    """B(q) from the Jacobian agrees with a finite-difference virtual displacement."""
    p = FlexibleParams().as_tuple()
    q = np.array([0.1, 0.2, 0.3, 0.05, -0.04])
    B = np.array(eom.thrust_map(*q, *p))
    n = np.array(eom.thrust_directions(*q, *p))
    for j in range(5):
        dq = np.zeros(5)
        dq[j] = 1e-7
        P_plus = np.array(eom.motor_positions(*(q + dq), *p))
        P_minus = np.array(eom.motor_positions(*(q - dq), *p))
        dP = (P_plus - P_minus) / 2e-7
        assert B[j, 0] == pytest.approx(dP[:2] @ n[:2], abs=1e-7)
        assert B[j, 1] == pytest.approx(dP[2:] @ n[2:], abs=1e-7)


def test_hover_equilibrium_holds():
    p = FlexibleParams()
    f, b = hover_equilibrium(p)
    assert 2 * f == pytest.approx(4.5126, rel=1e-5)   # slightly above m g: the arms tilt in
    assert 2 * f > 4.5126
    assert b == pytest.approx((f - 0.13 * 9.81) * 0.1542 / 83.9, rel=1e-3)
    a = FlexibleAirframe(p, h=1e-3)
    for _ in range(1000):
        a.step(f, f, 1e-3)
    o = a.outputs(f, f)
    assert abs(o["z"] - 1.0) < 1e-10 and abs(o["vz"]) < 1e-10
    assert abs(o["beta1"] - b) < 1e-12 and abs(o["beta2"] - b) < 1e-12
    # the rigid-model hover thrust is not an equilibrium: z drifts down
    a = FlexibleAirframe(p, h=1e-3)
    for _ in range(1000):
        a.step(4.5126 / 2, 4.5126 / 2, 1e-3)
    assert a.state[1] < 1.0 - 1e-7


def test_no_hover_equilibrium_for_soft_hinge():
    with pytest.raises(FlexError, match="no static hover equilibrium"):
        hover_equilibrium(FlexibleParams(K=0.4))


def test_substeps_follow_K():
    low = FlexibleAirframe(FlexibleParams(K=10.0), h=1e-3, integrator="rk4").substeps
    mid = FlexibleAirframe(FlexibleParams(), h=1e-3, integrator="rk4").substeps
    high = FlexibleAirframe(FlexibleParams(K=1e6), h=1e-3, integrator="rk4").substeps
    assert low <= mid < high
    w, _ = fastest_rates(FlexibleParams(K=1e6))
    assert w * 1e-3 / high <= 0.15


def test_stiff_limit_equals_equivalent_rigid():
    """K = 1e6: the flexible airframe follows the equivalent rigid body."""
    pf = FlexibleParams(K=1e6, c=50.0)
    flex = FlexibleAirframe(pf, h=1e-3)
    rig = RigidAirframe(equivalent_rigid(pf))
    f, _ = hover_equilibrium(pf)
    for i in range(300):
        t = i * 1e-3
        f1, f2 = f + 0.3 * math.sin(7 * t), f - 0.2 * math.sin(5 * t)
        flex.step(f1, f2, 1e-3)
        rig.step(f1, f2, 1e-3)
    of, orr = flex.outputs(), rig.outputs()
    for k in ("x", "z", "phi", "vx", "vz", "omega"):
        assert of[k] == pytest.approx(orr[k], abs=2e-5), k
    assert abs(of["phi"]) > 1e-3          # it did rotate


def _fmu_vs_library(runner, name, lib, params, n=300, h=1e-3):
    r = runner(name, params)
    outs = ("x", "z", "phi", "vx", "vz", "omega", "beta1", "beta2", "beta1_dot",
            "beta2_dot", "moment1", "moment2", "ax", "az", "omega_dot")
    for i in range(n):
        f1, f2 = 2.3 + 0.2 * math.sin(9 * i * h), 2.2
        r.set(f1=f1, f2=f2)
        r.step(h)
        lib.step(f1, f2, h)
    got = r.get(*outs)
    want = lib.outputs(f1, f2)
    assert got == pytest.approx([want[k] for k in outs], rel=1e-12, abs=1e-15)


def test_rigid_fmu_equals_library(runner):
    _fmu_vs_library(runner, "RigidAirframe", RigidAirframe(EQUIVALENT_RIGID), {})


@pytest.mark.parametrize("integrator", ["etdrk4", "rk4"])
def test_flexible_fmu_equals_library(runner, integrator):
    """The FMU delegates to the library with the integrator its String parameter names."""
    p = FlexibleParams(K=50.0, c=0.1)
    _fmu_vs_library(runner, "FlexibleAirframe", FlexibleAirframe(p, h=1e-3, integrator=integrator),
                    {"K": 50.0, "c": 0.1, "integrator": integrator})
    r = runner("FlexibleAirframe", {"K": 50.0, "c": 0.1, "integrator": integrator}, instance="sub")
    r.step(1e-3)
    want = {"etdrk4": 1, "rk4": FlexibleAirframe(p, h=1e-3, integrator="rk4").substeps}[integrator]
    assert r.get("substeps") == [want] and want == (1 if integrator == "etdrk4" else 3)


def test_rigid_moment_matches_stiff_flexible_moment():
    pf = FlexibleParams(K=1e5, c=20.0)
    f, b = hover_equilibrium(pf)
    flex = FlexibleAirframe(pf, h=1e-3)
    rig = RigidAirframe(equivalent_rigid(pf))
    assert flex.outputs()["moment1"] == pytest.approx(rig.outputs(f, f)["moment1"], rel=1e-3)
