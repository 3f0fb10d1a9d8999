"""Diagnosis of recorded flights (issue 13), the co-simulated part: effects hidden in closed-loop
co-simulated flights (T3, take-offs from 12 cm for the ground effect, hovers with gusts, a T2;
controller in the loop) must be named and measured. The rest of the flight diagnosis' tests
(open-loop multisine flights, the independent rigid and flexible simulators, bad files, the
command) are in ``test_flight_diagnosis.py``; this file's flights are one
``xdist_group`` (tests/conftest.py), apart from that file's, so they run side by side under
``--dist loadgroup``."""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu.analysis.recorded_flight import record_flight
from flexfmu.diagnosis.flights.rule import diagnose_flight
from flexfmu.sensing.records import read

#: (name, effect, noise scale, with voltages, expected cause, {parameter: truth})
COSIM = [
    ("k2_weak", {"k2": 0.85}, 1, True, "thrust_coefficient", {"k2": 0.85, "k1": 1.0}),
    ("k1_weak_n3", {"k1": 0.9}, 3, True, "thrust_coefficient", {"k1": 0.9}),
    ("k1_weak_nov", {"k1": 0.88}, 1, False, "thrust_coefficient", {"k1": 0.88}),
    ("mass_up", {"m_b": 0.23}, 1, True, "mass", {"mass": 0.49}),
    ("mass_down_n3", {"m_b": 0.17}, 3, True, "mass", {"mass": 0.43}),
    ("mass_up_nov", {"m_b": 0.25}, 1, False, "mass", {"mass": 0.51}),
    ("gain_up", {"readout_gain": 1.08}, 1, True, "sensor_gain", {"sensor_gain": 1.08}),
    ("gain_down_n3", {"readout_gain": 0.92}, 3, True, "sensor_gain", {"sensor_gain": 0.92}),
    ("gain_up2", {"readout_gain": 1.15}, 1, True, "sensor_gain", {"sensor_gain": 1.15}),
    ("lag_50ms", {"tau_m": 0.05}, 1, True, "rotor_lag", {"tau_m": 0.05}),
    ("lag_100ms", {"tau_m": 0.1}, 1, True, "rotor_lag", {"tau_m": 0.1}),
    ("lag_100ms_nov", {"tau_m": 0.1}, 1, False, "rotor_lag", {"tau_m": 0.1}),
    ("ground_165", {"R": 0.165}, 1, True, "ground_effect", {"R": 0.165}),
    ("ground_200_n3", {"R": 0.2}, 3, True, "ground_effect", {"R": 0.2}),
    ("ground_130_nov", {"R": 0.13}, 1, False, "ground_effect", {"R": 0.13}),
    ("nominal", {}, 1, True, "none", {}),
    ("nominal_n3_nov", {}, 3, False, "none", {}),
]


@pytest.fixture(scope="module")
def cosim_results(tmp_path_factory, fmu_dir):
    d = tmp_path_factory.mktemp("flights")
    out = {}
    for i, (name, eff, ns, v, cause, truth) in enumerate(COSIM):
        low = name.startswith("ground")          # a take-off from 12 cm (T1 shape) for the ground effect
        p = record_flight(d, name, "traj1" if low else "traj3", effects=eff, noise_scale=ns, voltages=v,
                          stop=5.0, seed=i, heights=(0.12, 0.7) if low else None)
        out[name] = (diagnose_flight(read(p)).as_json(), cause, truth)
    return out


#: flights with the gusts of hover_gust (unknown to the diagnosis), T2, and a softer hinge
EXTRA = [
    ("gust_k2", "hover_gust", {"k2": 0.9}, 1, True, "thrust_coefficient", {"k2": 0.9, "k1": 1.0}),
    ("t2_k1_n3", "traj2", {"k1": 0.88}, 3, True, "thrust_coefficient", {"k1": 0.88}),
    # gusts and a softer hinge (K = 55): neither can be named, and the diagnosis must say so
    ("gust_soft_hinge", "hover_gust", {"K": 55.0}, 1, True, None, {}),
]


@pytest.fixture(scope="module")
def extra_results(tmp_path_factory, fmu_dir):
    d = tmp_path_factory.mktemp("flights_extra")
    out = {}
    for i, (name, sc, eff, ns, v, cause, truth) in enumerate(EXTRA):
        p = record_flight(d, name, sc, effects=eff, noise_scale=ns, voltages=v,
                          stop=5.0, seed=40 + i)
        out[name] = (diagnose_flight(read(p)).as_json(), cause, truth)
    return out


def _summary(results):
    """Causes right, and per cause the median held-out gain of each output that carried the
    evidence (issue 13's numbers), printed for the README."""
    per = {}
    for n, (j, c, _) in results.items():
        if c and j["cause"] == c and c != "none":
            for k, g in j["gain_per_output"].items():
                if j["evidence"].get(k, {}).get("carries_evidence"):
                    per.setdefault(c, {}).setdefault(k, []).append(g)
    return {c: {k: round(float(np.median(v)), 3) for k, v in d.items()} for c, d in per.items()}


def _summary_affected(results, miss=3.0):
    """Per cause, the median held-out gain over the (flight, output) pairs whose baseline misses
    by more than ``miss`` noise levels beyond the noise (``gain_room_per_output``): the outputs
    the cause measurably affects; with how many pairs that is."""
    per = {}
    for n, (j, c, _) in results.items():
        if c and j["cause"] == c and c != "none":
            for k, g in j["gain_per_output"].items():
                if j["gain_room_per_output"][k]["miss_beyond_noise"] > miss:
                    per.setdefault(c, []).append(g)
    return {c: (round(float(np.median(v)), 3), len(v)) for c, v in per.items()}


def test_cosim_flights_causes_right(cosim_results, extra_results):
    allr = {**cosim_results, **{n: r for n, r in extra_results.items() if r[1]}}
    wrong = [(n, j["cause"], c) for n, (j, c, _) in allr.items() if j["cause"] != c]
    print({n: (j["cause"], round(j["gain"], 3)) for n, (j, _, _) in allr.items()})
    volt = [n for n, (j, _, _) in allr.items() if "v1" in j["noise_rms"]]
    print(f"causes right: {len(allr) - len(wrong)} of {len(allr)} "
          f"({sum(n not in dict((w[0], 1) for w in wrong) for n in volt)} of {len(volt)} with voltages); "
          f"median held-out gain per cause and evidence-carrying output: {_summary(allr)}")
    aff = _summary_affected(allr)
    print(f"median held-out gain per cause over outputs missed by > 3 noise levels (median, pairs): {aff}")
    assert all(m >= 0.5 for m, _ in aff.values()), aff
    assert len(wrong) <= max(1, len(allr) // 16), wrong


def test_gust_hover_and_t2_parameters(extra_results):
    for name, (j, cause, truth) in extra_results.items():
        if cause in (None, "none"):
            continue
        for k, v in truth.items():
            tol = 0.25 * v if k == "tau_m" else 0.01 * abs(v)
            assert j["parameters"][k] == pytest.approx(v, abs=tol), (name, k, j["parameters"])
        assert j["gain"] > 0.3, (name, j["gain"])


def test_gust_only_flight_is_not_a_physical_cause(extra_results):
    """A gust is a real disturbance the replay does not know: the diagnosis must not blame a
    physical cause for it with confidence."""
    j = extra_results["gust_soft_hinge"][0]
    assert j["cause"] in ("unexplained", "none") or j["confidence"] < 0.5, (j["cause"], j["confidence"])


def test_soft_hinge_on_a_gust_hover_is_reported_not_identifiable(extra_results):
    j = extra_results["gust_soft_hinge"][0]
    print("gust + soft hinge:", j["cause"], round(j["confidence"], 3), j["hinge_excitation"])
    why = j["not_identifiable"]["arm_stiffness"]
    assert "not identifiable from this record" in why and "significance threshold" in why
    assert j["hinge_excitation"]["K x 0.5"]["heldout_mse_change"] < 0.1
    assert all(r["cause"] != "arm_stiffness" for r in j["ranking"])


def test_cosim_flights_parameters_and_gains(cosim_results):
    gains = []
    right = {n: r for n, r in cosim_results.items() if r[0]["cause"] == r[1]}
    # the same count test_cosim_flights_causes_right allows (one wrong in 16), not a skipped miss
    assert len(right) >= len(cosim_results) - max(1, len(cosim_results) // 16), sorted(set(cosim_results) - set(right))
    for name, (j, cause, truth) in right.items():
        if cause == "none":
            assert not j["parameters"], (name, j["parameters"])
            continue
        gains.append(j["gain"])
        for k, v in truth.items():
            # lag: weakly excited by T3's smooth commands; ground effect: R from a 4 % thrust change
            tol = 0.25 * v if k == "tau_m" else 0.03 * v if k == "R" else 0.01 * abs(v)
            assert j["parameters"][k] == pytest.approx(v, abs=tol), (name, k, j["parameters"])
        # recomputed from the predictions: the extended model is closer on the held-out part
        assert j["extended"]["rmse"] < j["baseline"]["rmse"]
    assert np.median(gains) >= 0.5, gains


def test_outputs_that_carry_the_evidence(cosim_results):
    j = cosim_results["gain_up"][0]
    ev = {k: e["carries_evidence"] for k, e in j["evidence"].items()}
    assert ev["v1"] and ev["v2"]                       # a sensor gain shows in the voltages ...
    assert not ev["x"] and not ev["z"] and not ev["acc_z"]   # ... and not in the motion
    j = cosim_results["k2_weak"][0]
    assert j["evidence"]["gyro"]["carries_evidence"] and j["evidence"]["v2"]["carries_evidence"]


def test_sensor_gain_is_not_identifiable_without_voltages(cosim_results):
    j = cosim_results["k1_weak_nov"][0]
    assert "sensor_gain" in j["not_identifiable"]
    assert "arm_stiffness" in j["not_identifiable"]
    assert all(r["cause"] != "sensor_gain" for r in j["ranking"])


def test_nominal_flight_residual_is_noise(cosim_results):
    j = cosim_results["nominal"][0]
    assert j["cause"] == "none"
    assert 0.8 < j["baseline"]["rmse"] < 1.2            # in noise levels: the replay explains it
    room = j["gain_room_per_output"]
    assert all(r["baseline_over_noise"] < 1.2 and r["max_gain"] < 0.2 for r in room.values()), room


def test_gain_room_names_the_outputs_a_cause_affects(cosim_results):
    """A sensor gain moves the voltages far beyond their noise and leaves the motion at noise."""
    j = cosim_results["gain_up"][0]
    room = j["gain_room_per_output"]
    assert room["v1"]["miss_beyond_noise"] > 3 and room["v1"]["max_gain"] > 0.9, room["v1"]
    assert room["x"]["miss_beyond_noise"] < 1 and room["z"]["max_gain"] < 0.3, room
    for k, r in room.items():                    # the gain reached never exceeds the room (+ noise)
        assert j["gain_per_output"][k] <= r["max_gain"] + 0.1, (k, j["gain_per_output"][k], r)
