"""Hysteresis and creep seen through the bench co-simulation (issue 3): ForceProfile -> ClampedArm ->
StrainSensor* -> Readout FMUs on the project master (flexfmu.commands.bench.make_system).

The library models are tested alone in test_hysteresis.py / test_creep.py; here the same effects
must survive the FMU chain: the hysteresis loop (voltage against force) is rate-independent, the
creep loop is not, and a stair relaxes with the configured creep time constant.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import curve_fit

from flexfmu.commands.bench import make_system
from flexfmu.cosim import master

#: communication points per sine period at both rates, so the grid is identical in phase
PER_PERIOD = 1000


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
    for sensor, periods in (("linear", 2), ("hysteresis", 2), ("creep", 3)):
        for f in (0.1, 1.0):
            # creep (tau = 2 s) needs its start-up transient gone: 8 periods at 1 Hz
            n = 8 if (sensor == "creep" and f == 1.0) else periods
            out[sensor, f] = loop(fmu_dir, sensor, f, n)
    return out


def test_hysteresis_loop_is_rate_independent(areas):
    # the linear sensor's loop is the rig's own dynamic lag: the hinge moment K beta + c beta' lags
    # the force by ~ c I w^3 / K^2 (21.3 Hz arm), a thousand times more at 1 Hz than at 0.1 Hz;
    # the sensor's loop is what it adds to that at the same rate
    lin = {f: areas["linear", f] for f in (0.1, 1.0)}
    assert abs(lin[1.0]) == pytest.approx(1000 * abs(lin[0.1]), rel=0.05)
    h01, h1 = (abs(areas["hysteresis", f] - lin[f]) for f in (0.1, 1.0))
    assert h01 > 4 * abs(lin[1.0])             # a real loop, well above the rig's
    assert h1 == pytest.approx(h01, rel=0.03)


def test_creep_loop_depends_on_the_rate(areas):
    c01, c1 = (areas["creep", f] - areas["linear", f] for f in (0.1, 1.0))
    assert c01 < 0 and c1 < 0                  # the creeping reading lags the force
    # a single Prony term: loop ~ w tau / (1 + (w tau)^2), 0.49 at 0.1 Hz and 0.079 at 1 Hz
    assert abs(c01) > 3 * abs(c1)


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
    p, _ = curve_fit(lambda x, a, b, k: a - b * np.exp(-x / k), x, y, p0=(y[-1], y[-1] - y[0], 1.0))
    assert p[2] == pytest.approx(tau, rel=0.10)
