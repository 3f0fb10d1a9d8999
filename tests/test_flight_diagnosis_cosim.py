"""Diagnosis of recorded flights (issue 13), the co-simulated part: effects hidden in closed-loop
co-simulated flights (T3, take-offs from 12 cm for the ground effect, hovers with gusts, a T2;
controller in the loop) must be named and measured. The rest of the flight diagnosis' tests
(open-loop multisine flights, the independent rigid and flexible simulators, bad files, the
command) are in ``test_flight_diagnosis.py``; this file's flights are one
``xdist_group`` (tests/conftest.py), apart from that file's, so they run side by side under
``--dist loadgroup``.

Every flight is counted (none is skipped). The gains are scored twice: on the noisy record (the
diagnosis' own ``gain``, the medians docs/diagnosis.md prints) and against the generator's
noise-free truth: each flight with an effect is flown a second time with the same commands and
the noise scaled by 1e-9 (the controller reads the airframe's states, so the commands are the
same: asserted), and the diagnosis' pooled held-out predictions are compared with that clean
copy (:func:`against_truth`)."""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu.analysis.recorded_flight import flight_system, record_flight
from flexfmu.cosim import master
from flexfmu.diagnosis.flights.rule import diagnose_flight
from flexfmu.sensing.records import read

#: the noise scale of the clean copy of a flight (0 is not a level in dB)
CLEAN = 1e-9
#: the median, over the flights with an effect, of the fraction of the baseline's held-out error
#: against the noise-free truth that the diagnosed model removes (docs/diagnosis.md)
MIN_MEDIAN_TRUTH_GAIN = 0.5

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


def against_truth(dg, rec, scenario, eff, seed, heights=None):
    """The diagnosis ``dg`` of record ``rec`` scored against the generator's noise-free truth: the
    same flight flown again with the noise scaled by :data:`CLEAN` (same commands, asserted).
    Returns {"baseline", "extended": rms error [noise levels, rms over the record's outputs] of
    the pooled held-out (out-of-fold) prediction against the clean outputs, "gain": 1 -
    extended / baseline (the fraction of the baseline's error against the truth removed)}."""
    r = master.simulate(flight_system(scenario, eff, CLEAN, seed, 5.0, "flexible", heights))
    for u in ("u1", "u2"):          # the same flight: the controller reads the airframe, not the sensors
        np.testing.assert_allclose(np.asarray(r[u]), rec.inputs[u], rtol=1e-9, atol=1e-9, err_msg=u)
    h = dg.heldout_mask
    err = {kind: float(np.sqrt(np.mean([np.mean(((pred[k] - np.asarray(r[k]))[h] / dg.noise[k]) ** 2)
                                        for k in rec.outputs])))
           for kind, pred in (("baseline", dg.baseline_cv), ("extended", dg.extended_cv))}
    err["gain"] = 1.0 - err["extended"] / err["baseline"]
    return err


@pytest.fixture(scope="module")
def cosim_results(tmp_path_factory, fmu_dir):
    """name -> (diagnosis.json, expected cause, {parameter: truth}, scores against the noise-free
    truth (:func:`against_truth`; None for the flights without an effect))."""
    d = tmp_path_factory.mktemp("flights")
    out = {}
    for i, (name, eff, ns, v, cause, truth) in enumerate(COSIM):
        low = name.startswith("ground")          # a take-off from 12 cm (T1 shape) for the ground effect
        sc, heights = ("traj1", (0.12, 0.7)) if low else ("traj3", None)
        rec = read(record_flight(d, name, sc, effects=eff, noise_scale=ns, voltages=v,
                                 stop=5.0, seed=i, heights=heights))
        dg = diagnose_flight(rec)
        out[name] = (dg.as_json(), cause, truth, against_truth(dg, rec, sc, eff, i, heights) if eff else None)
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
    """As :func:`cosim_results` (scored against the truth where a cause is expected)."""
    d = tmp_path_factory.mktemp("flights_extra")
    out = {}
    for i, (name, sc, eff, ns, v, cause, truth) in enumerate(EXTRA):
        rec = read(record_flight(d, name, sc, effects=eff, noise_scale=ns, voltages=v,
                                 stop=5.0, seed=40 + i))
        dg = diagnose_flight(rec)
        out[name] = (dg.as_json(), cause, truth, against_truth(dg, rec, sc, eff, 40 + i) if cause else None)
    return out


def _summary(results):
    """Causes right, and per cause the median held-out gain of each output that carried the
    evidence (issue 13's numbers), printed for the README."""
    per = {}
    for n, (j, c, *_) in results.items():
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
    for n, (j, c, *_) in results.items():
        if c and j["cause"] == c and c != "none":
            for k, g in j["gain_per_output"].items():
                if j["gain_room_per_output"][k]["miss_beyond_noise"] > miss:
                    per.setdefault(c, []).append(g)
    return {c: (round(float(np.median(v)), 3), len(v)) for c, v in per.items()}


def test_cosim_flights_causes_right(cosim_results, extra_results):
    allr = {**cosim_results, **{n: r for n, r in extra_results.items() if r[1]}}
    wrong = [(n, j["cause"], c) for n, (j, c, *_) in allr.items() if j["cause"] != c]
    print({n: (j["cause"], round(j["gain"], 3)) for n, (j, *_) in allr.items()})
    volt = [n for n, (j, *_) in allr.items() if "v1" in j["noise_rms"]]
    print(f"causes right: {len(allr) - len(wrong)} of {len(allr)} "
          f"({sum(n not in dict((w[0], 1) for w in wrong) for n in volt)} of {len(volt)} with voltages); "
          f"median held-out gain per cause and evidence-carrying output: {_summary(allr)}")
    aff = _summary_affected(allr)
    print(f"median held-out gain per cause over outputs missed by > 3 noise levels (median, pairs): {aff}")
    assert all(m >= 0.5 for m, _ in aff.values()), aff
    assert len(allr) == 19 and len(volt) == 14
    assert not wrong, wrong


def test_gust_hover_and_t2_parameters(extra_results):
    for name, (j, cause, truth, _) in extra_results.items():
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
    assert j["cause"] == "unexplained", (j["cause"], j["confidence"])


def test_soft_hinge_on_a_gust_hover_is_reported_not_identifiable(extra_results):
    j = extra_results["gust_soft_hinge"][0]
    print("gust + soft hinge:", j["cause"], round(j["confidence"], 3), j["hinge_excitation"])
    why = j["not_identifiable"]["arm_stiffness"]
    assert "not identifiable from this record" in why and "significance threshold" in why
    assert j["hinge_excitation"]["K x 0.5"]["heldout_mse_change"] < 0.1
    assert all(r["cause"] != "arm_stiffness" for r in j["ranking"])


def test_cosim_flights_parameters_and_gains(cosim_results):
    """Every flight (all are named right: test_cosim_flights_causes_right) gives its parameters
    within tolerance; the flights without an effect none."""
    gains = []
    for name, (j, cause, truth, _) in cosim_results.items():
        assert j["cause"] == cause, (name, j["cause"], cause)
        if cause == "none":
            assert not j["parameters"], (name, j["parameters"])
            continue
        gains.append(j["gain"])
        for k, v in truth.items():
            # lag: weakly excited by T3's smooth commands; ground effect: R from a 4 % thrust change
            tol = 0.25 * v if k == "tau_m" else 0.03 * v if k == "R" else 0.01 * abs(v)
            assert j["parameters"][k] == pytest.approx(v, abs=tol), (name, k, j["parameters"])
    assert np.median(gains) >= 0.5, gains


def test_cosim_flights_closer_to_the_noise_free_truth(cosim_results, extra_results):
    """Scored against the generator's noise-free outputs, not the noisy record the fits saw: on
    every one of the 19 flights with an effect, the diagnosed model's pooled held-out prediction
    is closer to the truth than the baseline's, and the median fraction of the baseline's error
    against the truth that it removes is at least MIN_MEDIAN_TRUTH_GAIN."""
    allr = {**cosim_results, **{n: r for n, r in extra_results.items() if r[1]}}
    err = {n: e for n, (_, c, _, e) in allr.items() if c != "none"}
    print("held-out rms error against the noise-free truth (baseline -> diagnosed, noise levels; gain):",
          {n: f"{e['baseline']:.3f} -> {e['extended']:.3f} ({e['gain']:.3f})" for n, e in err.items()})
    gains = [e["gain"] for e in err.values()]
    print(f"median gain against the truth {np.median(gains):.3f}, lowest {min(gains):.3f}")
    assert len(err) == 17
    worse = {n: e for n, e in err.items() if not e["extended"] < e["baseline"]}
    assert not worse, worse
    assert np.median(gains) >= MIN_MEDIAN_TRUTH_GAIN, gains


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
