"""The ThrustObserver on crafts that are not its model (issue 17, last section): flights of the
independent flexible simulator (tests/independent_flight.py: Newton-Euler written apart from the
project's Lagrangian, its own controller, its own noise draws) whose K, c and masses are off the
observer's numbers by up to 10 %, whose gauges are 3 % more or less sensitive than the bench
calibration, or whose body carries a payload of 15 % of the mass. The observer always has the
bench numbers (ThrustObserverParams()); with the weighed total mass ``m_total`` (a scale, payload
on) it also estimates the motor-side mass m_a_hat = (m_total - m_b - payload_hat) / 2.
docs/thrust-observer.md ("On crafts that are not its model") states the numbers these assert."""
from __future__ import annotations

import functools

import numpy as np
import pytest

from independent_flight import Craft, flex_flight
from flexfmu.analysis.observer import latency
from flexfmu.sensing.bridge import ReadoutParams
from flexfmu.sensing.imu import ImuParams
from flexfmu.sensing.thrust_observer import ThrustObserverParams, observe

H = 1e-3
BASE = Craft.project()
OBS = ThrustObserverParams()
#: name -> (the true craft, gauge sensitivity / bench calibration: both arms, or (left, right))
CRAFTS = {
    "nominal": (BASE, 1.0),
    "K +10 %, c -10 %, J_b +10 %, m_b -10 %": (
        Craft.project(K=1.1 * BASE.K, c=0.9 * BASE.c, J_b=1.1 * BASE.J_b, m_b=0.9 * BASE.m_b), 1.0),
    "K -10 %, c +10 %, m_b +10 %, J_a +10 %": (
        Craft.project(K=0.9 * BASE.K, c=1.1 * BASE.c, m_b=1.1 * BASE.m_b, J_a=1.1 * BASE.J_a), 1.0),
    "payload 15 %, K -10 %, c -10 %": (Craft.project(payload=0.15 * BASE.mass, K=0.9 * BASE.K, c=0.9 * BASE.c), 1.0),
    "m_a +10 %": (Craft.project(m_a=1.1 * BASE.m_a), 1.0),
    "m_a -10 %": (Craft.project(m_a=0.9 * BASE.m_a), 1.0),
    "sensitivity -3 %": (BASE, 0.97),
    "sensitivity +3 %": (BASE, 1.03),
    "m_a +10 %, payload 15 %, K -10 %, sensitivity -3 %": (
        Craft.project(m_a=1.1 * BASE.m_a, payload=0.15 * BASE.mass, K=0.9 * BASE.K), 0.97),
    "sensitivity -3 % left, -1 % right": (BASE, (0.97, 0.99)),
}
COMBINED = "m_a +10 %, payload 15 %, K -10 %, sensitivity -3 %"
#: gauges that differ from each other: the part m_total cannot correct
UNEQUAL = "sensitivity -3 % left, -1 % right"
#: the noise seed of each flight (the numbers of docs/thrust-observer.md)
SEEDS = dict(zip(CRAFTS, (0, 1, 2, 4, 5, 7, 6, 8, 9, 10)))


def _sens(name, i=None):
    s = CRAFTS[name][1]
    s = (s, s) if isinstance(s, float) else s
    return s if i is None else s[i - 1]


#: crafts whose arm mass and gauge sensitivity are the bench's (the two calibration constants the
#: flight alone cannot reveal, see test_arm_mass_and_sensitivity_errors_are_a_hover_bias)
CALIBRATED = [n for n in CRAFTS if _sens(n) == (1.0, 1.0) and CRAFTS[n][0].m_a == BASE.m_a]
#: the flights also observed with a wrong weighed mass: name -> m_total / true total mass
WRONG_TOTAL = {"nominal": 1.01, COMBINED: 0.99}
HOVER = 0.5          # [s] the hover before the manoeuvre
SETTLE = 0.05        # [s] the filter's start, left out of the scores (as thrust_errors)


@functools.lru_cache(maxsize=None)
def _simulate(craft):
    """A 4 s flight: hover, then a 1 m diagonal (1 m across, 1 m up) in 3 s on a minimum-jerk
    path (T3's shape and size), without dither (so the flight is the craft's alone: a gauge
    sensitivity only scales its voltages)."""
    return flex_flight(craft=craft, dither=0.0, T=4.0, move=1.0, climb=1.0, t_move=HOVER,
                       d_move=3.0, sub=2, smooth=True, seed=0)


def _score(fl, est):
    t = fl["t"]
    sel, hov = t >= SETTLE, (t >= SETTLE) & (t < HOVER)
    out = {"payload_hat": float(np.median(est[4][t > 1.0])), "m_a_hat": float(np.median(est[5][t > 1.0]))}
    for i in (1, 2):
        f, e = fl[f"f{i}"], est[i - 1]
        change = float(np.ptp(f[sel]))
        d = (e[sel] - e[hov].mean()) - (f[sel] - f[hov].mean())
        out[i] = {"change_N": change, "rms_percent": 100 * float(np.sqrt(np.mean((e[sel] - f[sel]) ** 2))) / change,
                  "change_from_hover_rms_percent": 100 * float(np.sqrt(np.mean(d ** 2))) / change,
                  "hover_bias_N": float(np.mean(e[hov] - f[hov])), "latency_s": latency(f[sel], e[sel], H),
                  "hover_moment_Nm": float(np.mean(fl[f"moment{i}"][hov])),
                  "error": e[sel] - f[sel], "truth": f[sel]}
    return out


def _flight(name):
    """The observer on the flight of craft ``name`` with the recorder's noise (drawn here): with the
    bench numbers alone (``bench``), with the weighed total mass (``m_total``) and, for the crafts of
    :data:`WRONG_TOTAL`, with a wrong one (``wrong_total``)."""
    craft = CRAFTS[name][0]
    fl = dict(_simulate(craft))
    fl["v1"], fl["v2"] = _sens(name, 1) * fl["v1"], _sens(name, 2) * fl["v2"]
    seed = SEEDS[name]
    rng = np.random.default_rng(100 + seed)
    imu = ImuParams(sample_rate=1.0 / H).noise_std
    v = ReadoutParams().noise_rms
    noise = {"v1": v, "v2": v, "acc_x": imu[0], "acc_z": imu[1], "gyro": imu[2]}
    y = {k: fl[k] + rng.normal(0.0, s, fl["t"].shape) for k, s in noise.items()}
    cols = [y[k] for k in ("v1", "v2", "acc_x", "acc_z", "gyro")]
    totals = {"bench": None, "m_total": craft.mass}
    if name in WRONG_TOTAL:
        totals["wrong_total"] = WRONG_TOTAL[name] * craft.mass
    return {k: _score(fl, observe(*cols, H, ThrustObserverParams(m_total=m), with_payload=True))
            for k, m in totals.items()} | {"beta0": fl["beta0"]}


@pytest.fixture(scope="module")
def flights():
    out = {name: _flight(name) for name in CRAFTS}
    for name, runs in out.items():
        for k, r in runs.items():
            if k == "beta0":
                continue
            print(f"{name} [{k}]: payload_hat {1e3 * r['payload_hat']:.1f} g, m_a_hat {1e3 * r['m_a_hat']:.1f} g;",
                  "; ".join(f"rotor {i}: change {r[i]['change_N']:.3f} N, rms {r[i]['rms_percent']:.2f} %, "
                            f"from hover {r[i]['change_from_hover_rms_percent']:.2f} %, hover bias "
                            f"{1e3 * r[i]['hover_bias_N']:.1f} mN, latency {1e3 * r[i]['latency_s']:.0f} ms"
                            for i in (1, 2)))
    return out


@pytest.mark.parametrize("name", CALIBRATED)
def test_observer_meets_the_goal_on_crafts_that_are_not_its_model(flights, name):
    """K, c, m_b, J_b, J_a off by 10 %, a payload of 15 % of the mass, bench numbers only: rms
    error <= 5 % of the thrust change (the goal; measured 1.35-1.53 %, asserted <= 2 %) and latency
    < 20 ms (measured 12-16 ms, asserted <= 18 ms)."""
    r = flights[name]["bench"]
    for i in (1, 2):
        assert 0.1 < r[i]["change_N"] < 0.25, (name, i, r[i])              # T3's size of manoeuvre
        assert r[i]["rms_percent"] <= 2.0, (name, i, r[i])
        assert r[i]["latency_s"] <= 0.018, (name, i, r[i])


@pytest.mark.parametrize("name", list(CRAFTS))
def test_change_from_hover_meets_the_goal_on_every_craft(flights, name):
    """Scored as the change from the hover before the manoeuvre (both hover means removed), every
    craft, the miscalibrated ones included, is within the goal with the bench numbers alone:
    measured 1.05-3.29 % (m_a -10 % the largest: the motor mass's inertial load dm_a (a_z - g)),
    asserted <= 3.5 %; latency <= 18 ms."""
    r = flights[name]["bench"]
    for i in (1, 2):
        assert r[i]["change_from_hover_rms_percent"] <= 3.5, (name, i, r[i])
        assert r[i]["latency_s"] <= 0.018, (name, i, r[i])


def _mirror(name):
    """The body-side mass the flight shows beyond the observer's m_b: (1 + e)(m_b + payload) - m_b
    for a gauge sensitivity 1 + e (the gauges read (1 + e) times the body's load, the IMU does not;
    e the two arms' mean)."""
    craft = CRAFTS[name][0]
    return 0.5 * sum(_sens(name)) * (craft.m_b + craft.payload) - OBS.m_b


def test_payload_is_estimated_in_flight(flights):
    """The flight shows a payload (and a body-mass error, the same thing): payload_hat within 5 %
    of the truth or 2 g (measured: 69.1 g for 69 g, +-20.0/20.1 g for a 20 g body-mass error,
    0.0 g where there is none); a sensitivity error 1 + e shows as the mirrored body-side mass
    (1 + e)(m_b + payload) - m_b (-6.0 / +6.0 g for -3 / +3 %, 61.0 g for the combined craft's 69 g
    payload at -3 %), asserted within 1 g."""
    for name, (c, _) in CRAFTS.items():
        got = flights[name]["bench"]["payload_hat"]
        truth = c.m_b + c.payload - BASE.m_b
        if _sens(name) == (1.0, 1.0):
            assert got == pytest.approx(truth, abs=max(0.05 * abs(truth), 2e-3)), (name, got, truth)
        else:
            assert got == pytest.approx(_mirror(name), abs=1e-3), (name, got, _mirror(name))


def _bias_prediction(name, r, beta0):
    """The hover bias of the bench-numbers observer on craft ``name``: the hinge balance
    l_a f = M + m_a l_a a_z + ... read with a gauge sensitivity 1 + e and the bench m_a gives
    e M / l_a - (m_a - m_a,bench) g cos(beta) per rotor (M: that rotor's true hover moment)."""
    craft = CRAFTS[name][0]
    return [(_sens(name, i) - 1.0) * r[i]["hover_moment_Nm"] / BASE.l_a - (craft.m_a - OBS.m_a) * BASE.g * np.cos(beta0)
            for i in (1, 2)]


MISCALIBRATED = [n for n in CRAFTS if n not in CALIBRATED]


@pytest.mark.parametrize("name", MISCALIBRATED)
def test_arm_mass_and_sensitivity_errors_are_a_hover_bias(flights, name):
    """Without the weighed mass, what the observer is most sensitive to: the arm mass m_a, then the
    gauge sensitivity. An arm-mass error dm_a is a thrust error dm_a a_z (127 mN for 10 %: 70-94 % of
    the thrust change), a sensitivity error e one of e M / l_a (29 mN for 3 %: 17-21 %). The flight
    alone cannot reveal either: the gauges see the body-side share of the load, the IMU the specific
    force. Asserted: the hover bias is the prediction within 5 %; rms > 50 % where m_a is off,
    > 5 % for the gauges alone (measured 5.8-20.5 %; so the correction of the next test is what
    removes it)."""
    r = flights[name]["bench"]
    pred = _bias_prediction(name, r, flights[name]["beta0"])
    for i in (1, 2):
        assert r[i]["hover_bias_N"] == pytest.approx(pred[i - 1], rel=0.05), (name, i, r[i]["hover_bias_N"], pred)
        assert r[i]["rms_percent"] > (50.0 if CRAFTS[name][0].m_a != BASE.m_a else 5.0), (name, i, r[i])


@pytest.mark.parametrize("name", [n for n in CRAFTS if n != UNEQUAL])
def test_weighed_total_mass_meets_the_goal_on_every_craft(flights, name):
    """With m_total (the craft weighed as it flies) the observer uses the motor-side mass
    m_a_hat = (m_total - m_b - payload_hat) / 2: an m_a error is corrected, and a sensitivity error's
    mirrored payload moves m_a_hat by -e (m_b + payload) / 2, which cancels the collective part of
    e M / l_a (the sum of the thrusts is pinned to m_total times the specific force). Every craft:
    rms <= 2 % (the goal 5 %; measured 1.28-1.60 %), latency <= 18 ms (measured 9-15 ms), hover bias
    <= 4 mN (measured <= 3.4 mN, the payload estimate's start); where the bench numbers are off,
    the hover bias is under 5 % of the one without m_total (measured <= 1.5 %), and m_a_hat is
    m_a - e (m_b + payload) / 2 within 0.5 g."""
    r, r0 = flights[name]["m_total"], flights[name]["bench"]
    craft, sens = CRAFTS[name][0], _sens(name, 1)
    for i in (1, 2):
        assert r[i]["rms_percent"] <= 2.0, (name, i, r[i])
        assert r[i]["latency_s"] <= 0.018, (name, i, r[i])
        assert abs(r[i]["hover_bias_N"]) <= 4e-3, (name, i, r[i])
        if name in MISCALIBRATED:
            assert abs(r[i]["hover_bias_N"]) < 0.05 * abs(r0[i]["hover_bias_N"]), (name, i, r[i], r0[i])
    assert r["payload_hat"] == r0["payload_hat"]                 # the filter is the same; only the thrust moves
    expect = craft.m_a - (sens - 1.0) * (craft.m_b + craft.payload) / 2
    assert r["m_a_hat"] == pytest.approx(expect, abs=5e-4), (name, r["m_a_hat"], expect)


@pytest.mark.parametrize("name", list(WRONG_TOTAL))
def test_a_wrong_total_mass_is_a_hover_bias(flights, name):
    """m_total off by delta (here +1 % and -1 %) moves m_a_hat by delta m_total / 2 and each thrust by
    that times the motor mass load, delta m_total g cos(beta) / 2 in hover (22.6 mN for 1 % of
    0.46 kg): asserted within 5 % of the hover-bias change; rms 15-16 % of the change (asserted
    12-17 %), the new worst number. The thrust is linear in m_total (the filter does not depend on
    it), so the 1 % run also gives any other delta: with |delta| <= 0.25 % (1.1-1.4 g) rms <= 5 %
    (asserted)."""
    craft, _ = CRAFTS[name]
    r, r0 = flights[name]["wrong_total"], flights[name]["m_total"]
    delta = WRONG_TOTAL[name] - 1.0
    pred = delta * craft.mass * BASE.g * np.cos(flights[name]["beta0"]) / 2
    for i in (1, 2):
        assert r[i]["hover_bias_N"] - r0[i]["hover_bias_N"] == pytest.approx(pred, rel=0.05), (name, i, r[i])
        assert 12.0 <= r[i]["rms_percent"] <= 17.0, (name, i, r[i])
        for d in (-0.0025, 0.0025):
            e = r0[i]["error"] + d / delta * (r[i]["error"] - r0[i]["error"])
            rms = 100 * float(np.sqrt(np.mean(e ** 2))) / r[i]["change_N"]
            assert rms <= 5.0, (name, i, d, rms)


def test_unequal_gauges_keep_half_their_difference(flights):
    """What m_total cannot correct: the two gauges' sensitivities differing (1 + e1, 1 + e2). The
    mirrored payload holds their mean, so each thrust keeps (e_i - (e1 + e2) / 2) M_i / l_a, i.e.
    -+(e1 - e2) / 2 times the hinge moment's thrust share: -+9.8 mN for -3 / -1 % (measured -9.7 /
    +9.6 mN; without m_total -29.4 / -10.1 mN): asserted within 10 % of that prediction; rms 6.9 /
    5.8 %, over the goal (asserted > 5 %). In hover a differential gauge error is an external
    moment on the body, as a centre-of-mass offset is: the flight does not tell them apart."""
    r = flights[UNEQUAL]["m_total"]
    craft = CRAFTS[UNEQUAL][0]
    e = [_sens(UNEQUAL, i) - 1.0 for i in (1, 2)]
    m_a_hat = craft.m_a - 0.5 * sum(e) * (craft.m_b + craft.payload) / 2
    assert r["m_a_hat"] == pytest.approx(m_a_hat, abs=5e-4)
    for i in (1, 2):
        pred = e[i - 1] * r[i]["hover_moment_Nm"] / BASE.l_a + (m_a_hat - craft.m_a) * BASE.g * np.cos(flights[UNEQUAL]["beta0"])
        assert abs(pred) > 8e-3
        assert r[i]["hover_bias_N"] == pytest.approx(pred, rel=0.1), (i, r[i]["hover_bias_N"], pred)
        assert r[i]["rms_percent"] > 5.0, (i, r[i])
