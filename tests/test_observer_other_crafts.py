"""The ThrustObserver on crafts that are not its model (issue 17, last section): flights of the
independent flexible simulator (tests/independent_flight.py: Newton-Euler written apart from the
project's Lagrangian, its own controller, its own noise draws) whose K, c and masses are off the
observer's numbers by up to 10 %, whose gauges are 3 % more or less sensitive than the bench
calibration, or whose body carries a payload of 15 % of the mass. The observer always has the
bench numbers (ThrustObserverParams()). docs/thrust-observer.md ("On crafts that are not its
model") states the numbers these assert."""
from __future__ import annotations

import numpy as np
import pytest

from independent_flight import Craft, flex_flight
from flexfmu.analysis.observer import latency
from flexfmu.sensing.bridge import ReadoutParams
from flexfmu.sensing.imu import ImuParams
from flexfmu.sensing.thrust_observer import ThrustObserverParams, observe

H = 1e-3
BASE = Craft.project()
#: name -> (the true craft, gauge sensitivity / bench calibration)
CRAFTS = {
    "nominal": (BASE, 1.0),
    "K +10 %, c -10 %, J_b +10 %, m_b -10 %": (
        Craft.project(K=1.1 * BASE.K, c=0.9 * BASE.c, J_b=1.1 * BASE.J_b, m_b=0.9 * BASE.m_b), 1.0),
    "K -10 %, c +10 %, m_b +10 %, J_a +10 %": (
        Craft.project(K=0.9 * BASE.K, c=1.1 * BASE.c, m_b=1.1 * BASE.m_b, J_a=1.1 * BASE.J_a), 1.0),
    "payload 15 %, K -10 %, c -10 %": (Craft.project(payload=0.15 * BASE.mass, K=0.9 * BASE.K, c=0.9 * BASE.c), 1.0),
    "m_a +10 %": (Craft.project(m_a=1.1 * BASE.m_a), 1.0),
    "sensitivity -3 %": (BASE, 0.97),
}
#: the noise and multisine seed of each flight (the numbers of docs/thrust-observer.md)
SEEDS = dict(zip(CRAFTS, (0, 1, 2, 4, 5, 6)))
#: crafts whose arm mass and gauge sensitivity are the bench's (the two calibration constants the
#: flight cannot reveal, see test_arm_mass_and_sensitivity_errors_are_a_hover_bias)
CALIBRATED = [n for n in CRAFTS if not n.startswith(("m_a", "sensitivity"))]
HOVER = 0.5          # [s] the hover before the manoeuvre
SETTLE = 0.05        # [s] the filter's start, left out of the scores (as thrust_errors)


def _flight(craft, sens, seed):
    """A 4 s flight: hover, then a 1 m diagonal (1 m across, 1 m up) in 3 s on a minimum-jerk
    path (T3's shape and size), noise at the recorder's levels drawn here."""
    fl = flex_flight(craft=craft, sens_scale=sens, dither=0.0, T=4.0, move=1.0, climb=1.0, t_move=HOVER,
                     d_move=3.0, sub=2, smooth=True, seed=seed)
    rng = np.random.default_rng(100 + seed)
    imu = ImuParams(sample_rate=1.0 / H).noise_std
    v = ReadoutParams().noise_rms
    noise = {"v1": v, "v2": v, "acc_x": imu[0], "acc_z": imu[1], "gyro": imu[2]}
    y = {k: fl[k] + rng.normal(0.0, s, fl["t"].shape) for k, s in noise.items()}
    est = observe(y["v1"], y["v2"], y["acc_x"], y["acc_z"], y["gyro"], H, ThrustObserverParams(), with_payload=True)
    t = fl["t"]
    sel, hov = t >= SETTLE, (t >= SETTLE) & (t < HOVER)
    out = {"payload_hat": float(np.median(est[4][t > 1.0]))}
    for i in (1, 2):
        f, e = fl[f"f{i}"], est[i - 1]
        change = float(np.ptp(f[sel]))
        d = (e[sel] - e[hov].mean()) - (f[sel] - f[hov].mean())
        out[i] = {"change_N": change, "rms_percent": 100 * float(np.sqrt(np.mean((e[sel] - f[sel]) ** 2))) / change,
                  "change_from_hover_rms_percent": 100 * float(np.sqrt(np.mean(d ** 2))) / change,
                  "hover_bias_N": float(np.mean(e[hov] - f[hov])), "latency_s": latency(f[sel], e[sel], H)}
    return out


@pytest.fixture(scope="module")
def flights():
    out = {name: _flight(c, s, seed=SEEDS[name]) for name, (c, s) in CRAFTS.items()}
    for name, r in out.items():
        print(f"{name}: payload_hat {1e3 * r['payload_hat']:.1f} g;",
              "; ".join(f"rotor {i}: change {r[i]['change_N']:.3f} N, rms {r[i]['rms_percent']:.2f} %, "
                        f"from hover {r[i]['change_from_hover_rms_percent']:.2f} %, hover bias "
                        f"{1e3 * r[i]['hover_bias_N']:.1f} mN, latency {1e3 * r[i]['latency_s']:.0f} ms"
                        for i in (1, 2)))
    return out


@pytest.mark.parametrize("name", CALIBRATED)
def test_observer_meets_the_goal_on_crafts_that_are_not_its_model(flights, name):
    """K, c, m_b, J_b, J_a off by 10 %, a payload of 15 % of the mass: rms error <= 5 % of the
    thrust change (the goal; measured 1.35-1.53 %, asserted <= 2 %) and latency < 20 ms
    (measured 12-16 ms, asserted <= 18 ms)."""
    r = flights[name]
    for i in (1, 2):
        assert 0.1 < r[i]["change_N"] < 0.25, (name, i, r[i])              # T3's size of manoeuvre
        assert r[i]["rms_percent"] <= 2.0, (name, i, r[i])
        assert r[i]["latency_s"] <= 0.018, (name, i, r[i])


@pytest.mark.parametrize("name", list(CRAFTS))
def test_change_from_hover_meets_the_goal_on_every_craft(flights, name):
    """Scored as the change from the hover before the manoeuvre (both hover means removed), every
    craft, the miscalibrated ones included, is within the goal: measured 1.05-1.53 %, asserted
    <= 2 %; latency <= 18 ms."""
    r = flights[name]
    for i in (1, 2):
        assert r[i]["change_from_hover_rms_percent"] <= 2.0, (name, i, r[i])
        assert r[i]["latency_s"] <= 0.018, (name, i, r[i])


def test_payload_is_estimated_in_flight(flights):
    """The flight shows a payload (and a body-mass error, the same thing): payload_hat within 5 %
    of the truth or 2 g (measured: 69.1 g for 69 g, +-20.0/20.1 g for a 20 g body-mass error,
    0.0 g where there is none)."""
    for name, (c, s) in CRAFTS.items():
        truth = c.m_b + c.payload - BASE.m_b
        got = flights[name]["payload_hat"]
        if name.startswith("sensitivity"):
            continue                                   # mirrored: test_arm_mass_and_sensitivity_...
        assert got == pytest.approx(truth, abs=max(0.05 * abs(truth), 2e-3)), (name, got, truth)


def test_arm_mass_and_sensitivity_errors_are_a_hover_bias(flights):
    """What the observer is most sensitive to, and why the flight cannot reveal it: the hinge balance
    l_a f = M + m_a l_a a_z + ... makes the thrust the gauges' moment plus the motor mass's load, so
    an arm-mass error dm_a is a thrust error dm_a a_z (dm_a g cos b in hover, 127 mN for 10 %: 85-94 %
    of the thrust change) and a sensitivity error e one of e M / l_a (29 mN for 3 %: 17-20 %). The
    gauges see only the body's share of the load (m_b + payload) a_z / 2, and the IMU the specific
    force, which no mass changes: so neither dm_a nor e is observable in flight (a sensitivity error
    shows only as a mirrored payload, e (M1 + M2) / (l_a g)), and both need the bench (weighing,
    calibration). Asserted: the hover bias is that prediction within 5 %, and the scored change
    from hover stays within the goal (test above)."""
    from flexfmu.sensing.thrust_observer import ThrustObserver
    b0 = ThrustObserver().s0[0]
    m0 = BASE.l_a * (BASE.mass * BASE.g / (2 * np.cos(b0))) - BASE.m_a * BASE.g * BASE.l_a * np.cos(b0)
    r = flights["m_a +10 %"]
    for i in (1, 2):
        pred = -0.1 * BASE.m_a * BASE.g * np.cos(b0)
        assert r[i]["hover_bias_N"] == pytest.approx(pred, rel=0.05), (i, r[i], pred)
        assert r[i]["rms_percent"] > 50.0
    r = flights["sensitivity -3 %"]
    for i in (1, 2):
        pred = -0.03 * m0 / BASE.l_a
        assert r[i]["hover_bias_N"] == pytest.approx(pred, rel=0.05), (i, r[i], pred)
    assert r["payload_hat"] == pytest.approx(-0.03 * 2 * m0 / (BASE.l_a * BASE.g), rel=0.2), r["payload_hat"]
