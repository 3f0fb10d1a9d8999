"""Hysteresis and creep seen through the bench co-simulation (issue 3): ForceProfile -> ClampedArm ->
StrainSensor* -> Readout FMUs on the project master (flexfmu.cosim.builders.bench).

The library models are tested alone in test_hysteresis.py / test_creep.py; here the same effects
must survive the FMU chain: the hysteresis loop (voltage against force) is rate-independent, the
creep loop is not, and a stair relaxes with the configured creep time constant. Noise and the
ADC are off, so every area is compared with its closed form (tests/closed_forms.py) as far as
the derivation reaches.
"""
from __future__ import annotations

import numpy as np
import pytest
from closed_forms import (
    clamped_arm_foh,
    half_bridge_slope,
    pi_cycle_area,
    pi_uniform,
    prony_continuous,
    prony_zoh,
    sine_loop_area,
)
from scipy.optimize import curve_fit

from flexfmu.cosim import master
from flexfmu.cosim.builders import bench as make_system
from flexfmu.sensing import beam
from flexfmu.sensing.rig import ClampedArmParams

#: communication points per sine period at both rates, so the grid is identical in phase
PER_PERIOD = 1000
ARM = ClampedArmParams()
D2 = beam.PRESETS["design2"]
SPN = beam.strain_per_newton(D2)
#: bench bridge output per newton [V/N] at the loops' mid-force 6 N: the exact half bridge's slope
#: there (Table 4.5 resistances, 5 V). To first order in the bridge's curvature a loop centred on
#: 6 N (point-symmetric about its centre) scales with this slope: 2.0739e-3, 0.126 % above the
#: exact bridge's zero-load slope 2.0713e-3
K_V = half_bridge_slope(6.0 * SPN, D2.GF, 5.0, 108.5e3, 84.5e3) * SPN
#: the arm's moment / (F lever) on each loop's grid (first-order hold of the force, scipy's)
H_ARM = {f: clamped_arm_foh(f, PER_PERIOD, ARM.K, ARM.I, ARM.damping) for f in (0.1, 1.0)}


def _quiet(s):
    s.set_parameter("readout", "noise_db", -400.0)      # FMI encoding of "no noise"
    s.set_parameter("readout", "adc_bits", 0)           # no quantisation
    return s


def signed_area(x, y):
    """Signed area of the closed path (x, y): > 0 clockwise in (force, voltage), a leading reading."""
    xc, yc = np.append(x, x[0]), np.append(y, y[0])
    return float(np.sum(0.5 * (yc[1:] + yc[:-1]) * np.diff(xc)))


def loop(fmu_dir, sensor, frequency, periods):
    """Signed loop area [N V] of the last sine period, voltage against force."""
    h = 1.0 / (frequency * PER_PERIOD)
    s = _quiet(make_system("sine", sensor, stop=periods / frequency, step=h, sample_rate=0.0))
    s.set_parameter("profile", "frequency", frequency)
    r = master.simulate(s, fmu_dir=fmu_dir)
    F, V = r["force"][-PER_PERIOD - 1:], r["voltage"][-PER_PERIOD - 1:]
    assert np.ptp(F) == pytest.approx(12.0, rel=1e-6)
    return signed_area(F, V)


@pytest.fixture(scope="module")
def areas(fmu_dir):
    out = {}
    # start-up transients gone in the last period: the 21.3 Hz ringing decays as
    # exp(-zeta w_n t) = exp(-2.3 t / s), 10 s at 1 Hz; creep (tau = 2 s) needs 40 s at both rates
    periods = {("linear", 0.1): 2, ("linear", 1.0): 10, ("hysteresis", 0.1): 2,
               ("hysteresis", 1.0): 10, ("creep", 0.1): 4, ("creep", 1.0): 40}
    for (sensor, f), n in periods.items():
        out[sensor, f] = loop(fmu_dir, sensor, f, n)
    return out


def test_hysteresis_loop_is_rate_independent(areas):
    # the linear sensor's loop is the rig's own dynamic lag: the hinge moment K beta + c beta' lags
    # the force, area K_V pi A^2 |Im H(jw)|, Im H = -c I w^3 / |K - I w^2 + j c w|^2 (~1000x from
    # 0.1 to 1 Hz; 1004.4 in continuous time). On the sampled grid the exact area is that of the
    # FOH-discretised arm (w_n h = 1.34 at 0.1 Hz): measured 8.3165e-10 and 8.4841e-7 N V, both
    # within 3e-7 of the closed form, ratio 1020.153 within 4e-9. 1e-5: the bridge's second-order
    # curvature (~(2 * 5e-3 * 0.124)^2 = 1.5e-6) and rounding in a 1e-9-sized area.
    lin = {f: areas["linear", f] for f in (0.1, 1.0)}
    for f in (0.1, 1.0):
        assert lin[f] < 0                      # the reading lags the force
        assert -lin[f] == pytest.approx(K_V * sine_loop_area(6.0, PER_PERIOD, H_ARM[f]), rel=1e-5)
    assert lin[1.0] / lin[0.1] == pytest.approx(H_ARM[1.0].imag / H_ARM[0.1].imag, rel=1e-6)
    # the sensor's loop is what it adds to that at the same rate: the settled Prandtl-Ishlinskii
    # cycle 0..12 N, sum p_i 2 r_i (U - 2 r_i) (r_i = 0.3 * 12 N * i/8, p_i = 0.1/7) = 2.7 N^2
    # in force units, 5.5994e-3 N V; measured 5.4e-6 above it (the polygon cutting the
    # parallelograms' corners, O(1/N^2) at N = 1000): 5e-5
    h01, h1 = (abs(areas["hysteresis", f] - lin[f]) for f in (0.1, 1.0))
    r, p = pi_uniform(0.1, 0.3 * 12.0, 8)
    assert h01 == pytest.approx(K_V * pi_cycle_area(r, p, 12.0), rel=5e-5)
    # rate-independent, but at 1 Hz the arm's in-phase gain Re H is 1 + 2.19e-3 (0.1 Hz: 2e-5): the
    # moment's cycle is that much larger and the area grows as U^1.6 (sum 2r / sum 2r(1 - 2r/U),
    # thresholds fixed), so in force units h1/h01 = 1 + 0.6 (Re H(1) - Re H(0.1)) = 1.001312;
    # measured 1.001303. 3e-5: the lag's cross term with the hysteretic slope (~10 % of the
    # 1.5e-4 lin/h ratio) and the corner cutting
    assert h1 / h01 == pytest.approx(1 + 0.6 * (H_ARM[1.0].real - H_ARM[0.1].real), abs=3e-5)


def test_creep_loop_depends_on_the_rate(areas):
    # the creep sensor is G M + c x with tau x' = M - x (G = 0.97, c = 0.03, tau = 2 s): its loop
    # is G times the rig's loop plus c times the Prony term's loop of the moment's cycle (in-phase
    # gain Re H, see above); the term's loop on the sampled grid is exactly A^2 (N sin(2 pi/N)/2)
    # |Im H_zoh| (u held over the step ending at t_k, flexfmu.sensing.creep)
    c01, c1 = (areas["creep", f] - 0.97 * areas["linear", f] for f in (0.1, 1.0))
    assert c01 < 0 and c1 < 0                  # the creeping reading lags the force
    want = {f: K_V * H_ARM[f].real * 0.03 * sine_loop_area(6.0, PER_PERIOD, prony_zoh(f, 2.0, PER_PERIOD))
            for f in (0.1, 1.0)}
    # measured -3.41985e-3 and -5.5750e-4 N V, 4e-7 and 6e-7 off. 1e-5: the bridge's second-order curvature, the
    # remaining creep transient exp(-40 s / 2 s) = 2e-9 and the Prony term's response to the
    # rig's lag (3.6e-9 of the moment at 0.1 Hz, 3.6e-6 at 1 Hz)
    assert -c01 == pytest.approx(want[0.1], rel=1e-5)
    assert -c1 == pytest.approx(want[1.0], rel=1e-5)
    # loop ~ w tau / (1 + (w tau)^2): 0.487 at 0.1 Hz and 0.0791 at 1 Hz, ratio 6.16 in continuous
    # time; the zero-order hold's half-step lead makes it 6.134 on the grid (measured 6.1345)
    cont = prony_continuous(0.1, 2.0).imag / prony_continuous(1.0, 2.0).imag
    assert cont == pytest.approx(6.1615, rel=1e-4)
    assert c01 / c1 == pytest.approx(want[0.1] / want[1.0], rel=2e-5)
    assert c01 / c1 == pytest.approx(cont, rel=0.01)   # O(w h) = 2 pi / 1000 from the continuous


@pytest.mark.parametrize("tau", [1.5, 3.0])
def test_stair_relaxes_with_the_configured_tau(fmu_dir, tau):
    dwell = 10.0
    s = _quiet(make_system("stair", "creep", stop=2 * dwell, step=0.01, sample_rate=0.0))
    s.set_parameter("profile", "dwell", dwell)
    s.set_parameter("sensor", "creep_tau", tau)
    s.set_parameter("sensor", "creep_amplitude", 0.05)
    r = master.simulate(s, fmu_dir=fmu_dir)
    t, F, v = r.time, r["force"], r["voltage"] * 1e3     # [mV]
    ts = t[np.flatnonzero(np.diff(F))[0] + 1]
    assert ts == pytest.approx(dwell) and F[t.searchsorted(ts + 1)] == 4.0
    # from 3 s after the 2 -> 4 N step (the 21.3 Hz ringing is gone) to the next step
    sel = (t >= ts + 3.0) & (t < ts + dwell - 0.05)
    x, y = t[sel] - ts, v[sel]
    assert y[-1] > y[0]                                   # the reading creeps up under the load
    p, cov = curve_fit(lambda x, a, b, k: a - b * np.exp(-x / k), x, y, p0=(y[-1], y[-1] - y[0], 1.0))
    # the Prony term relaxes exactly with tau (exact zero-order hold of a constant force); what
    # disturbs the fit is the arm's 21.3 Hz ringing left from the step, exp(-2.3/s * 3 s) = 1e-3 of
    # it: measured tau -0.27 % (1.5 s) and -0.13 % (3 s), the fit's standard error 0.56 % and
    # 0.32 %: 1 %
    assert p[2] == pytest.approx(tau, rel=0.01)
    assert np.sqrt(cov[2, 2]) < 0.01 * tau
