"""Issue 17, recorded flights: the flight diagnosis on 16 flights of the independent flexible
simulator (tests/independent_flight.py: Newton-Euler written apart from the project's Lagrangian,
its own PD controller, its own rotor lag, frame drag, thrust factors and payload; a 5-30 Hz
multisine on the commands, the recorder's noise drawn here), one effect each, the manoeuvre early
(0.3-1.8 s) or late (2.2-3.7 s) in a 4 s record, rotor lags of 20-60 ms (the thesis' motors and the
field notes' 33-62 ms). The 16 flights are split over two files so that ``pytest -n 2 --dist
loadgroup`` runs them side by side: this file the 8 with the manoeuvre early, and
``test_flight_diagnosis_independent_late.py`` the 8 with it late; each file asserts on its own 8
(so together at least as much as on all 16). Every flight is counted (no flight is skipped): none
of the 8 wrong in each file; median held-out gain over each file's flights with an effect >= 0.5;
each flight named right gives its parameters within the stated tolerance; on every flight with an
effect the diagnosed model's pooled held-out prediction is closer to the generator's noise-free
outputs than the baseline's. docs/diagnosis.md ("Recorded flights from the independent flexible
simulator") states the same counts."""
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
    "drag_early": ({"drag": 0.4}, "drag", {"drag": (0.4, 0.03)}),
    "drag_late": ({"drag": 0.4, "t_move": LATE}, "drag", {"drag": (0.4, 0.03)}),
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


EARLY_FLIGHTS = tuple(n for n, (kw, _, _) in FLIGHTS.items() if "t_move" not in kw)
LATE_FLIGHTS = tuple(n for n in FLIGHTS if n not in EARLY_FLIGHTS)


def simulate(name):
    """The flight ``name`` of :data:`FLIGHTS`: (noise-free outputs of the generator, the recorded
    outputs with the recorder's noise, the commands, the time grid)."""
    i = list(FLIGHTS).index(name)
    kw = {"t_move": EARLY, **FLIGHTS[name][0]}
    fl = flex_flight(T=4.0, sub=2, seed=60 + i, dither=50.0, move=MOVE, climb=CLIMB, d_move=1.5, smooth=True, **kw)
    noise = _noise()
    rng = np.random.default_rng(80 + i)
    clean = {k: fl[k] for k in OUT}
    outs = {k: clean[k] + rng.normal(0.0, noise[k], fl["t"].shape) for k in OUT}
    return clean, outs, {"u1": fl["u1"], "u2": fl["u2"]}, fl["t"]


def diagnosed(names, d):
    """name -> (diagnosis.json, expected cause, truths, {"baseline", "extended": rms error [noise
    levels] of the pooled held-out prediction against the generator's noise-free outputs}) for the
    flights ``names``, each recorded into the folder ``d`` and diagnosed."""
    noise = _noise()
    out = {}
    for name in names:
        _, cause, truth = FLIGHTS[name]
        clean, outs, cmds, t = simulate(name)
        dg = diagnose_flight(read(write_flight(d, name, t, cmds, outs, airframe="flexible")))
        h = dg.heldout_mask
        err = {kind: float(np.sqrt(np.mean([np.mean(((pred[k] - clean[k])[h] / noise[k]) ** 2) for k in OUT])))
               for kind, pred in (("baseline", dg.baseline_cv), ("extended", dg.extended_cv))}
        out[name] = (dg.as_json(), cause, truth, err)
    for name, (j, cause, _, err) in out.items():
        print(f"{name}: {j['cause']} (expected {cause}), gain {j['gain']:.3f}, "
              f"{ {k: round(v, 4) for k, v in j['parameters'].items()} }, fold gains "
              f"{[round(f['gain'], 2) for f in j['folds']]}, calibration "
              f"{ {c: round(v.get('ratio', float('nan')), 4) for c, v in j['calibration'].items()} }, "
              f"held-out error against the noise-free truth {err['baseline']:.3f} -> {err['extended']:.3f}")
    return out


def check_none_wrong(results):
    wrong = [(n, j["cause"], c) for n, (j, c, _, _) in results.items() if j["cause"] != c]
    print(f"independent flexible flights: {len(results) - len(wrong)} of {len(results)} right; wrong: {wrong}")
    assert len(results) == 8
    assert not wrong, wrong


def check_median_gain(results, n_effect):
    gains = [j["gain"] for j, c, _, _ in results.values() if c != "none"]
    print("held-out gains of the flights with an effect:", sorted(round(g, 3) for g in gains))
    assert len(gains) == n_effect and np.median(gains) >= 0.5, gains


def check_parameters(results):
    """Every flight (all are named right, check_none_wrong) gives its parameters within the
    stated tolerance: lag 25 %, thrust factors, mass and sensor gain 1-2 %, K 3 %, drag 3 %."""
    for name, (j, cause, truth, _) in results.items():
        assert j["cause"] == cause, (name, j["cause"])
        for k, (v, rel) in truth.items():
            assert j["parameters"][k] == pytest.approx(v, rel=rel), (name, k, j["parameters"])


def check_closer_to_the_truth(results):
    """Scored against the generator's noise-free outputs, not against the noisy record the fits
    saw: on every flight with an effect, the pooled held-out prediction of the diagnosed model is
    closer to the truth (rms over the outputs, in noise levels) than the baseline's."""
    worse = {n: err for n, (_, c, _, err) in results.items() if c != "none" and not err["extended"] < err["baseline"]}
    print("held-out rms error against the noise-free truth (baseline -> diagnosed), noise levels:",
          {n: f"{e['baseline']:.3f} -> {e['extended']:.3f}" for n, (_, _, _, e) in results.items()})
    assert not worse, worse


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return diagnosed(EARLY_FLIGHTS, tmp_path_factory.mktemp("flex_indep_early"))


@pytest.mark.slow
def test_none_of_the_8_early_flights_wrong(results):
    check_none_wrong(results)


@pytest.mark.slow
def test_median_heldout_gain_on_early_flights_with_an_effect(results):
    check_median_gain(results, 6)


@pytest.mark.slow
def test_parameters_of_the_early_flights(results):
    check_parameters(results)


@pytest.mark.slow
def test_early_flights_diagnosed_closer_to_the_noise_free_truth(results):
    check_closer_to_the_truth(results)


@pytest.mark.slow
def test_calibration_level_gain_is_a_note(results):
    j = results["gain_calibration_early"][0]
    note = j["calibration"]["sensor_gain"]
    assert note["within_tolerance"] and note["applied"] and note["ratio"] == pytest.approx(1.012, abs=0.004), note
    assert all(r["cause"] != "sensor_gain" for r in j["ranking"][1:] if r.get("significant"))


@pytest.mark.slow
def test_drag_with_the_gain_calibration_refitted_jointly(results):
    """The drag flight's sensor-gain calibration (fitted before any cause: 1.0087) is refitted
    with the drag (1.000, the truth), so it does not keep part of the drag's voltage signature."""
    j = results["drag_early"][0]
    cal = j["calibration"]["sensor_gain"]
    assert cal["applied"] and cal["with_cause"]["ratio"] == pytest.approx(1.0, abs=0.003), cal
    assert j["parameters"]["drag"] == pytest.approx(0.4, rel=0.03), j["parameters"]
