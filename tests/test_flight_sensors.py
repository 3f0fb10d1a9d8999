"""Flight with sensors (issue 3 item 7): T3 on the fmpy master with a
StrainSensor and a Readout per arm (orchestration/systems/traj3.toml).

What the hinge sensors measure in flight (flexfmu.analysis.flight_metrics docstring):
the hinge moment, ``l_a (f - m_a a_n) +- J_a alpha``. In hover that is the
thrust minus the motor's weight; in a manoeuvre the motor masses' inertia
takes a part of every thrust change. The tests check the hover reading against
the library's chain, the manoeuvre against that Newton-Euler prediction, and
that the reading is the library's sensor chain applied to the moment, the
same for the bench rig as for the flexible airframe.
"""
import numpy as np
import pytest

from flexfmu.analysis import flight_metrics as flight
from flexfmu.cosim import loader, master
from flexfmu.cosim.scenario import Options, run
from flexfmu.flight import flexible
from flexfmu.flight.params import EQUIVALENT_RIGID, FlexibleParams
from flexfmu.sensing import beam, bridge
from flexfmu.sensing.gauge import gauge_resistance_change
from flexfmu.sensing.strain_sensor import StrainSensor

DESIGN = beam.design("design2")
P = FlexibleParams()
#: the flight readout of traj1-3.toml (5 V, gain 1, every step, 21 bit, -104.8 dB)
READOUT = {1: bridge.ReadoutParams(sample_rate=None, seed=1), 2: bridge.ReadoutParams(sample_rate=None, seed=2)}
#: Eq. 3.12 (as printed): mean gauge strain per newton at the motor of design 2, e (3 Ls + 8 Lc) / (8 E I)
#: with I = b d^3 / 12 (Eq. 3.3), written here from the design's numbers
STRAIN_PER_N = DESIGN.e * (3 * DESIGN.Ls + 8 * DESIGN.Lc) / (8 * DESIGN.E * DESIGN.b * DESIGN.d**3 / 12)
#: Eqs. 5.1 + 5.2: dR/R = GF eps on the top gauge, -GF eps on the bottom, V_o = -V_ex GF eps / 2 (5 V)
SENSITIVITY = -DESIGN.GF * 5.0 / 2 * STRAIN_PER_N


def _exact_bridge(force, r_top=108.5e3, r_bottom=84.5e3, excitation=5.0):
    """The exact half bridge (flexfmu.sensing.bridge's docstring) for a force [N] at the motor:
    V_ex (R_b / (R_t + R_b) - k), R_t = r_top (1 + GF eps), R_b = r_bottom (1 - GF eps), k balanced."""
    e = STRAIN_PER_N * force
    rt, rb = r_top * (1 + DESIGN.GF * e), r_bottom * (1 - DESIGN.GF * e)
    return excitation * (rb / (rt + rb) - r_bottom / (r_top + r_bottom))


@pytest.fixture(scope="module")
def t3(fmu_dir):
    """T3 flexible up to the end of the manoeuvre (1 s hover, 1-6 s diagonal)."""
    return run("traj3", Options(airframe="flexible", stop=6.0), fmu_dir=fmu_dir)


def _hover(r):
    return r.time < 1.0


def _library_bridge(moment, readout=READOUT[1]):
    top, bottom = gauge_resistance_change(beam.moment_to_strain(moment, DESIGN), DESIGN.GF)
    return bridge.bridge_output(top, bottom, readout)


def test_hover_voltage_is_the_library_prediction(t3):
    h = _hover(t3)
    f_hover, beta_hover = flexible.hover_equilibrium(P)
    m_hover = P.K * beta_hover                    # K beta + c beta', beta' = 0 in hover
    np.testing.assert_allclose(t3["moment1"][h], m_hover, rtol=1e-5)
    v_pred = float(_library_bridge(m_hover))
    assert v_pred == pytest.approx(_exact_bridge(m_hover / beam.lever_arm(DESIGN)), rel=1e-12)
    assert 2.0e-3 < v_pred < 2.1e-3              # positive thrust, positive voltage [V]
    for arm in (1, 2):
        np.testing.assert_allclose(t3[f"v_bridge{arm}"][h], v_pred, rtol=1e-5)
        # the recorded voltage: the same plus seeded white noise of -104.8 dB (5.75 uV rms)
        v = t3[f"v{arm}"][h]
        noise = READOUT[arm].noise_rms
        assert abs(v.mean() - v_pred) < 5 * noise / np.sqrt(v.size) + READOUT[arm].lsb
        assert np.std(v - t3[f"v_bridge{arm}"][h]) == pytest.approx(noise, rel=0.1)
    # against the sensitivity: 2.104 mV/N (Eqs. 5.3/5.4), times the exact bridge's
    # factor for the unequal base resistances (Table 4.5), times the force the
    # hinge carries in hover: the thrust minus the motor's weight
    S = SENSITIVITY
    assert beam.sensitivity(DESIGN, 5.0) == pytest.approx(S, rel=1e-12)
    assert S == pytest.approx(2.104e-3, abs=0.5e-6)          # the thesis' 2.104 mV/N, rounded
    rt, rb = READOUT[1].r_top, READOUT[1].r_bottom
    factor = 4 * rt * rb / (rt + rb) ** 2
    f_eq = f_hover - P.m_a * P.g                  # 0.981 N of the 2.256 N thrust
    # the hinge carries l_a (f - m_a g cos beta) (cos beta = 1 - 1.6e-6) = K beta; the sensor reads it
    # as the force moment / lever at its own lever arm, 154.195 mm (Eq. 3.19) against l_a = 154.2 mm
    f_sensor = m_hover / beam.lever_arm(DESIGN)
    assert f_sensor == pytest.approx(f_eq * P.l_a / beam.lever_arm(DESIGN), rel=3e-6)
    # the exact bridge is above the linearised S factor F by its curvature: V = S factor F
    # (1 + |GF| (R_t - R_b)/(R_t + R_b) eps + O(eps^2)), 1.03e-4 at 0.98 N (third order ~1e-8)
    curv = abs(DESIGN.GF) * (rt - rb) / (rt + rb) * STRAIN_PER_N * f_sensor
    assert _exact_bridge(f_sensor) / (S * factor * f_sensor) == pytest.approx(1 + curv, rel=1e-7)
    for arm in (1, 2):
        v = t3[f"v{arm}"][h]
        # the mean of the n = 1000 hover samples carries the noise 5.75 uV / sqrt(n) = 0.18 uV
        # (measured -1.7 and -0.7 sigma): 4 sigma, and the ADC step
        assert v.mean() == pytest.approx(_exact_bridge(f_sensor), rel=0,
                                         abs=4 * READOUT[arm].noise_rms / np.sqrt(v.size) + READOUT[arm].lsb)
        assert v.mean() < 0.5 * S * f_hover        # not sensitivity x thrust: the motor hangs on the arm
    summ = flight.summary(t3)["sensors"]
    assert summ["sensitivity_V_per_N"] == pytest.approx(S, rel=1e-12)
    # the slope at zero load from a 1 mN difference: S factor (1 + curvature over 0.5 mN, 1e-7)
    assert summ["bridge_slope_V_per_N"] == pytest.approx(S * factor, rel=1e-6)
    # the summary's static calibration gives the hover thrust back, v / slope + m_a g = f_sensor
    # (1 + curv) + m_a g: 1.3e-4 N above the thrust (lever and curvature), plus the noise above
    for arm in (1, 2):
        a = summ[f"arm{arm}"]
        v = t3[f"v{arm}"][h]
        noise_n = (4 * READOUT[arm].noise_rms / np.sqrt(v.size) + READOUT[arm].lsb) / (S * factor)   # [N]
        assert a["hover_thrust_N"] == pytest.approx(f_hover, rel=1e-6)
        assert a["hover_thrust_from_voltage_N"] == pytest.approx(f_sensor * (1 + curv) + P.m_a * P.g,
                                                                 rel=0, abs=noise_n)
        assert a["hover_v_out_V"] == pytest.approx(t3[f"v{arm}"][h].mean())
        assert a["min_v_bridge_V"] < a["hover_v_bridge_V"] < a["max_v_bridge_V"]


def test_voltages_track_the_thrusts_in_the_manoeuvre(t3):
    m = (t3.time >= 1.0) & (t3.time <= 6.0)
    f1, f2 = t3["f1"][m], t3["f2"][m]
    vb1, vb2 = t3["v_bridge1"][m], t3["v_bridge2"][m]
    S = flight.sensor_calibration(t3.system, 1)["bridge_slope_V_per_N"] * P.l_a / beam.lever_arm(DESIGN)
    assert np.ptp(f1 - f2) > 0.015                # T3 does turn the craft
    assert np.corrcoef(vb1 - vb2, f1 - f2)[0, 1] > 0.999
    assert np.corrcoef(vb1 + vb2, f1 + f2)[0, 1] > 0.999
    # Newton-Euler on the arm beyond the hinge (flexfmu.flight.rigid): the motor masses
    # take up 1 - (1 - 2 m_a/m) of a collective change and most of a difference
    rp = EQUIVALENT_RIGID
    L, la = rp.L, P.l_a
    k_sum = 1 - 2 * P.m_a / rp.m                                  # 0.435
    k_diff = 1 - 2 * L * (la * P.m_a * L + P.J_a) / (rp.J * la)   # 0.040
    assert np.polyfit(f1 + f2, vb1 + vb2, 1)[0] == pytest.approx(S * k_sum, rel=0.01)
    assert np.polyfit(f1 - f2, vb1 - vb2, 1)[0] == pytest.approx(S * k_diff, rel=0.01)
    # the recorded (noisy, seeded) voltage of each arm follows its rotor's thrust
    for arm in (1, 2):
        assert np.corrcoef(t3[f"v{arm}"][m], t3[f"f{arm}"][m])[0, 1] > 0.98


def test_reading_is_the_library_chain_on_the_flight_moment(t3):
    """The recorded strain and voltages are the library's sensor and readout
    applied to the flight's moment history, exactly."""
    t = t3.time
    for arm in (1, 2):
        top, bottom, strain = StrainSensor().simulate(t, t3[f"moment{arm}"], beta=t3[f"beta{arm}"])
        np.testing.assert_array_equal(strain, t3[f"strain{arm}"])
        v_bridge, v_out = bridge.record(t, top, bottom, READOUT[arm])
        np.testing.assert_array_equal(v_bridge, t3[f"v_bridge{arm}"])
        np.testing.assert_array_equal(v_out, t3[f"v{arm}"])
    assert not np.array_equal(t3["v1"], t3["v2"])      # distinct seeds: independent noise


def test_bench_rig_gives_the_same_reading_for_the_same_moment(t3, fmu_dir):
    """The bench chain (ForceProfile -> ClampedArm -> StrainSensor -> Readout FMUs)
    loaded with the force that makes the flight's hover moment reads as the flight."""
    m_hover = float(t3["moment1"][0])
    s = loader.load("bench")
    lever = beam.lever_arm(DESIGN)                 # ClampedArm default lever
    F = m_hover / lever
    s.components["profile"].parameters.update(profile_id=0, f_min=F, f_max=F)
    s.stop = 0.01
    b = master.simulate(s, fmu_dir=fmu_dir)
    np.testing.assert_allclose(b["moment"], m_hover, rtol=1e-12)
    np.testing.assert_allclose(b["strain"], t3["strain1"][0], rtol=1e-12)
    np.testing.assert_allclose(b["v_bridge"], t3["v_bridge1"][0], rtol=1e-12)


def test_rigid_airframe_swap_keeps_the_sensors(fmu_dir, t3):
    r = run("traj3", Options(airframe="rigid", stop=0.3), fmu_dir=fmu_dir)
    assert r.system.components["airframe"].fmu == "RigidAirframe"
    assert np.all(r["beta1"] == 0)
    # the rigid arm carries l_a (f - m_a g) in hover, as the flexible hinge does
    np.testing.assert_allclose(r["moment1"], P.l_a * (r["f1"] - P.m_a * P.g), rtol=1e-9)
    for arm in (1, 2):
        np.testing.assert_allclose(r[f"v_bridge{arm}"], t3[f"v_bridge{arm}"][0], rtol=1e-4)
    s = flight.summary(r)["sensors"]
    assert s["arm1"]["hover_thrust_from_voltage_N"] == pytest.approx(r["f1"][0], rel=0.01)


def test_sensors_only_listen(fmu_dir, t3):
    """Dropping the sensors (Options(sensors=False), ``--no-sensors``) leaves the flight
    bit for bit the same: nothing feeds back from the measuring chain."""
    r = run("traj3", Options(airframe="flexible", stop=0.5, sensors=False), fmu_dir=fmu_dir)
    assert not flight.has_sensors(r) and "sensors" not in flight.summary(r)
    assert not any(n.startswith(("sensor", "readout")) for n in r.system.components)
    n = len(r.time)
    for col in ("x", "z", "phi", "beta1", "beta2", "f1", "f2", "moment1"):
        np.testing.assert_array_equal(r[col], t3[col][:n])
