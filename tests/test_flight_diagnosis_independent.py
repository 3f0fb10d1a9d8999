"""Issue 17, recorded flights: the flight diagnosis on 16 flights of the independent flexible
simulator (tests/independent_flight.py: Newton-Euler written apart from the project's Lagrangian,
its own PD controller, its own rotor lag, frame drag, thrust factors and payload; a 5-30 Hz
multisine on the commands, the recorder's noise drawn here), one effect each, the manoeuvre early
(0.3-1.8 s) or late (2.2-3.7 s) in a 4 s record, rotor lags of 20-60 ms (the thesis' motors and the
field notes' 33-62 ms). Every flight is counted (no flight is skipped): at most 1 of 16 wrong,
median held-out gain over the flights with an effect >= 0.5. docs/diagnosis.md ("Recorded flights
from the independent flexible simulator") states the same counts."""
from __future__ import annotations

import numpy as np
import pytest

from independent_flight import Craft, flex_flight
from flexfmu.diagnosis.flights.rule import diagnose_flight
from flexfmu.sensing.flight_record import write_flight
from flexfmu.sensing.records import read

BASE = Craft.project()
EARLY, LATE = 0.3, 2.2            # manoeuvre start [s]; it lasts 1.5 s
MOVE, CLIMB = 0.8, 0.3            # [m] across and up (peak speed 1.0 m/s: drag shows)
#: name -> (generator keywords, expected cause, {parameter: (truth, relative tolerance)})
FLIGHTS = {
    "none_early": ({}, "none", {}),
    "none_late": ({"t_move": LATE}, "none", {}),
    "lag20_early": ({"tau": 0.020}, "rotor_lag", {"tau_m": (0.020, 0.25)}),
    "lag33_late": ({"tau": 0.033, "t_move": LATE}, "rotor_lag", {"tau_m": (0.033, 0.25)}),
    "lag40_late": ({"tau": 0.040, "t_move": LATE}, "rotor_lag", {"tau_m": (0.040, 0.25)}),
    "lag60_early": ({"tau": 0.060}, "rotor_lag", {"tau_m": (0.060, 0.25)}),
    "k1_weak_early": ({"k": (0.9, 1.0)}, "thrust_coefficient", {"k1": (0.9, 0.02), "k2": (1.0, 0.02)}),
    "k2_weak_late": ({"k": (1.0, 0.88), "t_move": LATE}, "thrust_coefficient", {"k2": (0.88, 0.02)}),
    "payload_early": ({"craft": Craft.project(payload=0.08 * BASE.mass)}, "mass", {"mass": (1.08 * BASE.mass, 0.02)}),
    "light_body_late": ({"craft": Craft.project(m_b=0.85 * BASE.m_b), "t_move": LATE}, "mass",
                        {"mass": (BASE.mass - 0.15 * BASE.m_b, 0.02)}),
    "drag_early": ({"drag": 0.4}, "drag", {"drag": (0.4, 0.2)}),
    "drag_late": ({"drag": 0.4, "t_move": LATE}, "drag", {"drag": (0.4, 0.2)}),
    "gain_up_early": ({"sens_scale": 1.08}, "sensor_gain", {"sensor_gain": (1.08, 0.01)}),
    "gain_down_late": ({"sens_scale": 0.93, "t_move": LATE}, "sensor_gain", {"sensor_gain": (0.93, 0.01)}),
    "soft_hinge_late": ({"craft": Craft.project(K=0.6 * BASE.K), "t_move": LATE}, "arm_stiffness",
                        {"K": (0.6 * BASE.K, 0.03)}),
    # a gain inside the calibration tolerance (1.73 %): a calibration note, not a cause
    "gain_calibration_early": ({"sens_scale": 1.012}, "none", {}),
}
OUT = ("x", "z", "phi", "gyro", "acc_x", "acc_z", "v1", "v2")


def _noise(dt=1e-3):
    from flexfmu.analysis.recorded_flight import MOCAP_NOISE
    from flexfmu.sensing.bridge import ReadoutParams
    from flexfmu.sensing.imu import ImuParams
    imu = ImuParams(sample_rate=1.0 / dt).noise_std
    v = ReadoutParams().noise_rms
    return {**MOCAP_NOISE, "gyro": imu[2], "acc_x": imu[0], "acc_z": imu[1], "v1": v, "v2": v}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    d = tmp_path_factory.mktemp("flex_indep16")
    noise = _noise()
    out = {}
    for i, (name, (kw, cause, truth)) in enumerate(FLIGHTS.items()):
        kw = {"t_move": EARLY, **kw}
        fl = flex_flight(T=4.0, sub=2, seed=60 + i, dither=50.0, move=MOVE, climb=CLIMB, d_move=1.5, smooth=True, **kw)
        rng = np.random.default_rng(80 + i)
        outs = {k: fl[k] + rng.normal(0.0, noise[k], fl["t"].shape) for k in OUT}
        p = write_flight(d, name, fl["t"], {"u1": fl["u1"], "u2": fl["u2"]}, outs, airframe="flexible")
        out[name] = (diagnose_flight(read(p)).as_json(), cause, truth)
    for name, (j, cause, _) in out.items():
        print(f"{name}: {j['cause']} (expected {cause}), gain {j['gain']:.3f}, "
              f"{ {k: round(v, 4) for k, v in j['parameters'].items()} }, fold gains "
              f"{[round(f['gain'], 2) for f in j['folds']]}, calibration "
              f"{ {c: round(v.get('ratio', float('nan')), 4) for c, v in j['calibration'].items()} }")
    return out


@pytest.mark.slow
def test_at_most_one_in_16_independent_flights_wrong(results):
    wrong = [(n, j["cause"], c) for n, (j, c, _) in results.items() if j["cause"] != c]
    print(f"independent flexible flights: {len(results) - len(wrong)} of {len(results)} right; wrong: {wrong}")
    assert len(results) == 16
    assert len(wrong) <= 1, wrong


@pytest.mark.slow
def test_median_heldout_gain_on_flights_with_an_effect(results):
    gains = [j["gain"] for j, c, _ in results.values() if c != "none"]
    print("held-out gains of the flights with an effect:", sorted(round(g, 3) for g in gains))
    assert len(gains) == 13 and np.median(gains) >= 0.5, gains


@pytest.mark.slow
def test_parameters_of_the_flights_named_right(results):
    """Every flight named right gives its parameters within the stated tolerance (lag 25 %,
    thrust factors, mass and sensor gain 1-2 %, K 3 %; drag 20 %: measured 0.334 and 0.380 for 0.4,
    the sensor-gain calibration taking part of its voltage signature, see docs/diagnosis.md)."""
    right = {n: r for n, r in results.items() if r[0]["cause"] == r[1]}
    assert len(right) >= 15, sorted(set(results) - set(right))           # the same count as above
    for name, (j, cause, truth) in right.items():
        for k, (v, rel) in truth.items():
            assert j["parameters"][k] == pytest.approx(v, rel=rel), (name, k, j["parameters"])


@pytest.mark.slow
def test_calibration_level_gain_is_a_note(results):
    j = results["gain_calibration_early"][0]
    note = j["calibration"]["sensor_gain"]
    assert note["within_tolerance"] and note["applied"] and note["ratio"] == pytest.approx(1.012, abs=0.004), note
    assert all(r["cause"] != "sensor_gain" for r in j["ranking"][1:] if r.get("significant"))
