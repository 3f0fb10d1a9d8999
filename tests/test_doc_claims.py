"""Every number the README and the diagnosis and observer pages claim is what a test asserts.

Each row of ``CLAIMS`` pairs a sentence of a page (its words, whitespace aside) with the code of
the test that asserts it (its assert, its threshold, and where the docs say so, what it is scored
against). The test fails when either side changes alone: a doc that moves its number, a test
that loosens (or renames) its assert. The thresholds of ``tests/test_diagnose_precision.py`` are
module constants, compared by value. This runs no model: it reads the files (well under a second).

``MISMATCHES`` are the places where a page says more than its test asserts and the page is not
this file's to fix (``docs/diagnosis.md``); each is a strict xfail that names the fix: when the
doc or the test is put right, it passes, and the strict xfail fails until its row is moved to
``CLAIMS``.
"""
from __future__ import annotations

import ast
import re
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"


def _words(text: str) -> str:
    return " ".join(text.split())


@lru_cache(maxsize=None)
def _doc(name: str) -> str:
    return _words((ROOT / name).read_text())


@lru_cache(maxsize=None)
def _tree(test_file: str):
    src = (TESTS / test_file).read_text()
    return src, ast.parse(src)


def _source(test_file: str, func: str) -> str:
    """The code of function ``func`` of ``tests/test_file`` (whitespace collapsed)."""
    src, tree = _tree(test_file)
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and node.name == func:
            return _words(ast.get_source_segment(src, node))
    raise AssertionError(f"tests/{test_file}: no function {func} (the page names it)")


def _constant(test_file: str, name: str):
    _, tree = _tree(test_file)
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == name for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError(f"tests/{test_file}: no module constant {name}")


PRECISION = "test_diagnose_precision.py"
INDEP = "test_flight_diagnosis_independent.py"
LATE = "test_flight_diagnosis_independent_late.py"
OBS = "test_thrust_observer.py"
CRAFTS = "test_observer_other_crafts.py"
ROTOR = "test_diagnose_rotor.py"
COSIM = "test_flight_diagnosis_cosim.py"
FLIGHT = "test_flight_diagnosis.py"

#: (page, its words, test file, test function, code the function must contain)
CLAIMS = [
    # ---- README.md, "What is checked"
    ("README.md", "of 24 single-effect records none is given a cause that is not there and all 24 are "
     "exactly right [0 wrong, 24 right]", PRECISION, "test_single_effect_records_get_no_cause_that_is_not_there",
     ["assert len(wrong) <= MAX_WRONG_SINGLES", "assert len(exact) >= MIN_EXACT_SINGLES"]),
    ("README.md", "of 8 two-effect records none is given a cause that is not there [0], 5 name both causes "
     "[at least 5] and the other 3 one of their two [all 8 name at least one]", PRECISION,
     "test_two_effect_records_get_no_cause_that_is_not_there",
     ["assert len(wrong) <= MAX_WRONG_PAIRS",
      "assert len(exact) >= MIN_EXACT_PAIRS and len(one) >= MIN_ONE_TRUE_PAIRS"]),
    ("README.md", "median held-out gain on the noisy record 0.95 singles, 0.92 pairs [at least 0.5]", PRECISION,
     "test_two_effect_records_get_no_cause_that_is_not_there",
     ['assert float(np.median([j["gain"] for _, j in pairs.values()])) >= MIN_MEDIAN_GAIN']),
    ("README.md", "median held-out gain on the noisy record 0.95 singles", PRECISION,
     "test_single_effect_records_get_no_cause_that_is_not_there",
     ['assert float(np.median([j["gain"] for tr, j in singles.values() if tr])) >= MIN_MEDIAN_GAIN']),
    ("README.md", "a sensitivity within the thesis' calibration scatter (1.73 %) is a calibration note, "
     "not a cause", PRECISION, "test_calibration_level_differences_are_notes_not_causes",
     ['assert j["cause"] == "none"', 'cal["tolerance"] == pytest.approx(0.0173)']),
    ("README.md", "16 of 16 named right [none wrong]", INDEP, "check_none_wrong",
     ["assert len(results) == 8", "assert not wrong, wrong"]),
    ("README.md", "16 of 16 named right [none wrong]", INDEP, "test_none_of_the_8_early_flights_wrong",
     ["check_none_wrong(results)"]),
    ("README.md", "16 of 16 named right [none wrong]", LATE, "test_none_of_the_8_late_flights_wrong",
     ["check_none_wrong(results)"]),
    ("README.md", "median held-out gain 0.88 [at least 0.5 in each half of 8]", INDEP, "check_median_gain",
     ["np.median(gains) >= 0.5"]),
    ("README.md", "every diagnosed model closer to the generator's noise-free outputs than the baseline "
     "[on every flight with an effect]", INDEP, "check_closer_to_the_truth",
     ['c != "none" and not err["extended"] < err["baseline"]', "assert not worse"]),
    ("README.md", "every diagnosed model closer to the generator's noise-free outputs", LATE,
     "test_late_flights_diagnosed_closer_to_the_noise_free_truth", ["check_closer_to_the_truth(results)"]),
    ("README.md", "drag within 3 %", INDEP, "test_drag_with_the_gain_calibration_refitted_jointly",
     ['j["parameters"]["drag"] == pytest.approx(0.4, rel=0.03)']),
    ("README.md", "at least halves the held-out force error on every saturating-loop record made elsewhere "
     "(sines and sweeps at both rig gains) [error with at most half the error without; measured 0.38 -> 0.025 N]",
     "test_compensator_whole_law.py", "test_the_compensator_halves_the_held_out_force_error",
     ['assert d.cause == "hysteresis"', "held = t > t[0] + 0.7 * (t[-1] - t[0])",
      "assert 2.0 * e_comp <= e_raw"]),
    ("README.md", "Wilcoxon reference in 87 of 96 [at least 90 %] and with a plain leave-one-out rule fixed "
     "in advance in 88 of 96 [at least 87]", ROTOR, "test_96_files_agree_with_an_independent_leave_one_out",
     ["assert len(files) == 96", "assert agree >= 0.9 * len(files)", "assert plain >= 87"]),
    ("README.md", "at most 5 % of each rotor's thrust change and under 20 ms [<= 5 %, < 20 ms; T1 <= 0.9 %, "
     "the gust flight <= 1.6 %]", OBS, "test_observer_on_t2_meets_the_bound",
     ['a["observer_rms_percent"] <= 5.0', 'a["observer_latency_s"] < 0.020']),
    ("README.md", "[<= 5 %, < 20 ms;", OBS, "test_observer_on_t3_meets_the_bounds",
     ['a["observer_rms_percent"] <= 5.0', 'a["observer_latency_s"] < 0.020']),
    ("README.md", "T1 <= 0.9 %", OBS, "test_t1_and_its_validation_flight_meet_the_numbers_docs_state",
     ['a["observer_rms_percent"] <= 0.9', 'a["observer_latency_s"] <= 0.008']),
    ("README.md", "the gust flight <= 1.6 %", OBS, "test_observer_on_the_gust_validation_flight",
     ['a["observer_rms_percent"] <= 1.6', 'a["observer_latency_s"] <= 0.008']),
    ("README.md", "K, c and body mass are 10 % off, with a 15 % payload, 1.35-1.53 % [<= 2 %, <= 18 ms]",
     CRAFTS, "test_observer_meets_the_goal_on_crafts_that_are_not_its_model",
     ['r[i]["rms_percent"] <= 2.0', 'r[i]["latency_s"] <= 0.018']),
    ("README.md", "two gauges that differ by 2 % still leave 5.8-7.0 %, over the 5 % goal", CRAFTS,
     "test_unequal_gauges_keep_half_their_difference", ['r[i]["rms_percent"] > 5.0']),
    ("README.md", "a 10 % arm-mass or 3 % gauge error is a hover bias of 17-94 % of the thrust change", CRAFTS,
     "test_arm_mass_and_sensitivity_errors_are_a_hover_bias",
     ['r[i]["rms_percent"] > (50.0 if CRAFTS[name][0].m_a != BASE.m_a else 5.0)']),
    ("README.md", "differ by at most 4.7e-4 % in position (thesis: within 0.01 %) [x and z together within 1 mm]",
     "test_scenarios.py", "test_flexible_differs_little_from_rigid",
     ['d = np.abs(f["x"] - g["x"]).max() + np.abs(f["z"] - g["z"]).max()', "assert 0 < d < 1e-3"]),
    ("README.md", "follows RotorPy to 2.6e-13 m over 2 s [1e-10 m]", "test_multirotor_rotorpy.py", "_compare",
     ["np.testing.assert_allclose(ours[:, 0:3], theirs[:, 0:3], rtol=0, atol=1e-10)"]),
    ("README.md", "equals its FMI 2.0 twin [1e-12]", "test_fmi3.py",
     "test_every_twin_validates_declares_and_matches_its_fmi2_twin", ["assert max(worst.values()) <= 1e-12"]),
    # ---- docs/thrust-observer.md, "Observer numbers and the tests that assert them"
    ("docs/thrust-observer.md", "`test_external_load_is_not_read_as_thrust` | < 1 mN; load within 0.03 N; > 20 mN "
     "without", OBS, "test_external_load_is_not_read_as_thrust",
     ["((True, 0.0, 1e-3), (False, 0.02, np.inf))", 'd[1] == pytest.approx(-0.3, abs=0.03)']),
    ("docs/thrust-observer.md", "rms < 0.6 mN, mean < 0.2 mN, transient probability < 0.05", OBS,
     "test_noise_floor_at_hover_from_independent_noise",
     ["** 2)) < 0.6e-3", "< 0.2e-3", "o.mode_probability < 0.05"]),
    ("docs/thrust-observer.md", "(10 s, slow) | <= 0.9 %, <= 8 ms, < 0.1 x static", OBS,
     "test_t1_and_its_validation_flight_meet_the_numbers_docs_state",
     ["assert s.stop == 10.0", 'a["observer_rms_percent"] < 0.1 * a["static_rms_percent"]']),
    ("docs/thrust-observer.md", "(6 s) | <= 5 %, < 20 ms, < 0.3 x static", OBS, "test_observer_on_t2_meets_the_bound",
     ['a["observer_rms_percent"] < 0.3 * a["static_rms_percent"]']),
    ("docs/thrust-observer.md", "(3.5 s, 5 flights) | <= 5 %, < 20 ms, < 0.5 x static", OBS,
     "test_observer_on_t3_meets_the_bounds", ['a["observer_rms_percent"] < 0.5 * a["static_rms_percent"]']),
    ("docs/thrust-observer.md", "<= 1.6 %, <= 8 ms, < 0.5 x static; in the gusts < 5 % of the change and < 0.5 x "
     "static; outside < 1.5 % and < 0.5 x static; hinge balance < 1.5 mN; without load states > 2 x the error",
     OBS, "test_observer_on_the_gust_validation_flight",
     ['g["observer_in_gusts_rms_N"] < 0.05 * a["thrust_change_N"]',
      'g["observer_in_gusts_rms_N"] < 0.5 * g["static_in_gusts_rms_N"]',
      'g["observer_outside_rms_N"] < 0.015 * a["thrust_change_N"]',
      'g["observer_outside_rms_N"] < g["static_outside_rms_N"] / 2', "hb[i - 1] < 1.5e-3",
      'old_rms > 2 * a["observer_rms_N"]']),
    ("docs/thrust-observer.md", "nonzero, < 4 sigma / sqrt(2000)", OBS, "test_observer_offsets_are_a_rest_calibration",
     ["k = 4 / np.sqrt(2000)", "0 < abs(par[key] - true) < k * std"]),
    ("docs/thrust-observer.md", "`test_change_from_hover_meets_the_goal_on_every_craft` | <= 3.5 %, <= 18 ms",
     CRAFTS, "test_change_from_hover_meets_the_goal_on_every_craft",
     ['r[i]["change_from_hover_rms_percent"] <= 3.5', 'r[i]["latency_s"] <= 0.018']),
    ("docs/thrust-observer.md", "`test_payload_is_estimated_in_flight` | 5 % or 2 g; mirror within 1 g", CRAFTS,
     "test_payload_is_estimated_in_flight", ["abs=max(0.05 * abs(truth), 2e-3)", "abs=1e-3"]),
    ("docs/thrust-observer.md", "bias within 5 % of the prediction; rms > 50 % (m_a off), > 5 % (gauges off)",
     CRAFTS, "test_arm_mass_and_sensitivity_errors_are_a_hover_bias", ["pytest.approx(pred[i - 1], rel=0.05)"]),
    ("docs/thrust-observer.md", "<= 2 %, <= 18 ms, <= 4 mN, < 5 % of the bias without; m_a_hat within 0.5 g",
     CRAFTS, "test_weighed_total_mass_meets_the_goal_on_every_craft",
     ['r[i]["rms_percent"] <= 2.0', 'abs(r[i]["hover_bias_N"]) <= 4e-3',
      'abs(r[i]["hover_bias_N"]) < 0.05 * abs(r0[i]["hover_bias_N"])', "abs=5e-4"]),
    ("docs/thrust-observer.md", "`test_a_wrong_total_mass_is_a_hover_bias` | within 5 %; 12-17 %; <= 5 % at +-0.25 %",
     CRAFTS, "test_a_wrong_total_mass_is_a_hover_bias",
     ["pytest.approx(pred, rel=0.05)", '12.0 <= r[i]["rms_percent"] <= 17.0', "assert rms <= 5.0"]),
    ("docs/thrust-observer.md", "bias within 10 % of -+(e1 - e2) M / (2 l_a); rms > 5 %", CRAFTS,
     "test_unequal_gauges_keep_half_their_difference", ["pytest.approx(pred, rel=0.1)", 'r[i]["rms_percent"] > 5.0']),
    ("docs/thrust-observer.md", "asserts the gain on the filter without load states and both within 3 % with them",
     "test_hysteresis_compensation.py", "test_compensator_in_flight_lowers_the_observer_error",
     ['< 0.6 * e[False, False][rot]["observer_rms_N"]', '["observer_rms_percent"] < 3.0']),
    ("docs/thrust-observer.md", "(asserted: the loop at least 10 times narrower and the rms error 3 times smaller)",
     "test_diagnose_compensator.py", "test_diagnose_writes_a_compensator_that_shrinks_a_held_out_loop",
     ["assert w_comp * LOOP_FACTOR < w_lin", "assert rms(comp - F) * 3 < rms(lin - F)"]),
    # ---- docs/diagnosis.md (read here, edited by its owners): the claims that hold
    ("docs/diagnosis.md", "Each test asserts the named cause, a held-out gain above 0.3, a confidence above 0.5",
     "test_diagnose.py", "test_hidden_effect_is_found",
     ['assert j["cause"] == cause', 'assert j["gain"] > 0.3', 'assert 0.5 < j["confidence"] <= 1.0']),
    ("docs/diagnosis.md", "in at least 90 % (87 of 96; measured: 87)", ROTOR,
     "test_96_files_agree_with_an_independent_leave_one_out", ["assert agree >= 0.9 * len(files)"]),
    ("docs/diagnosis.md", "in at least 87 of 96 (measured: 88, 91.7 %)", ROTOR,
     "test_96_files_agree_with_an_independent_leave_one_out", ["assert plain >= 87"]),
    ("docs/diagnosis.md", "the median leave-one-out gain (0.45) are asserted", ROTOR,
     "test_96_files_agree_with_an_independent_leave_one_out",
     ["np.median(gains) == pytest.approx(0.45, abs=0.005)", 'causes == {"thrust_curve": 60, "none": 36}']),
    ("docs/diagnosis.md", "its `amplitude` (the creep after a load held 30 s) within 10 % of the truth's c 3^n and "
     "its `exponent` within 0.03 of n", PRECISION, "test_findley_creep_is_named_creep_in_its_power_law_form",
     ['(30.0 / d["T"]) ** d["n"], rel=0.1)', 'pytest.approx(d["n"], abs=0.03)']),
    ("docs/diagnosis.md", "lag + delay within 3 ms of the truth's and the lag within a factor 2 of it", PRECISION,
     "test_a_lag_plus_delay_is_named_in_its_lag_delay_form",
     ['pytest.approx(d["delay"] + d["lag"], abs=3e-3)', '0.5 * d["lag"] < p["lag"] < 2.0 * d["lag"]']),
    ("docs/diagnosis.md", "its extension removes at least 90 % of the baseline's error against the generator's "
     "noise-free record and is within 2 noise rms of it", PRECISION,
     "test_a_tanh_saturation_is_named_nonlinearity_in_its_offset_form",
     ['t = j["against_truth"]', 't["gain"] >= 0.9 and t["rmse_noise"] <= 2.0']),
    ("docs/diagnosis.md", "(every single is scored against that record too: `against_truth`; on every single "
     "with an effect the extension is asserted closer to it than the baseline)", PRECISION,
     "test_single_effect_records_get_no_cause_that_is_not_there", ['j["against_truth"]["gain"] > 0']),
    ("docs/diagnosis.md", "(`tests/test_diagnose_other_models.py` asserts tau within 30 % of 15 s)",
     "test_diagnose_other_models.py", "test_other_model_of_the_effect",
     ['j["parameters"]["form"] == "exponential"', 'j["parameters"]["tau"] == pytest.approx(15.0, rel=0.3)']),
    ("docs/diagnosis.md", "false alarms at most 8 of 100 asserted (measured 1 with constant 0.012 N noise, 0 with "
     "0.004 N plus 1.5 % of the thrust), curves named at least 90 of 100 (measured 96) and 60 of 100", ROTOR,
     "test_paired_test_false_alarms_and_power",
     ["assert false <= 8 and hits >= min_hits"]),
    ("docs/diagnosis.md", "Measured: **16 of 16 right** (asserted: none of the 8 wrong in each file)", INDEP,
     "check_none_wrong", ["assert not wrong, wrong"]),
    ("docs/diagnosis.md", "The test asserts lag within 25 %, the thrust factors, mass and gain within 1-2 %, K "
     "within 3 %, and drag within 3 %", INDEP, "check_parameters",
     ['assert j["parameters"][k] == pytest.approx(v, rel=rel)']),
    ("docs/diagnosis.md", "The test asserts each of these medians is at least 0.5", COSIM,
     "test_cosim_flights_causes_right", ["assert all(m >= 0.5 for m, _ in aff.values())"]),
    ("docs/diagnosis.md", "All 19 get the right cause (14 of 14 with voltages; asserted: none wrong, every flight "
     "counted)", COSIM, "test_cosim_flights_causes_right",
     ["assert len(allr) == 19 and len(volt) == 14", "assert not wrong, wrong"]),
    ("docs/diagnosis.md", "every flight counted)", COSIM, "test_cosim_flights_parameters_and_gains",
     ['assert j["cause"] == cause, (name, j["cause"], cause)']),
    ("docs/diagnosis.md", "the diagnosed model's pooled held-out prediction is closer to that truth than the "
     "baseline's on all 17 flights with an effect (asserted), and the median fraction of the baseline's error "
     "against the truth it removes is 0.97 (asserted: at least 0.5)", COSIM, "test_cosim_flights_closer_to_the_noise_free_truth",
     ["assert len(err) == 17", "assert not worse, worse", "assert np.median(gains) >= MIN_MEDIAN_TRUTH_GAIN"]),
    ("docs/diagnosis.md", "the same flight flown again with the noise scaled by 1e-9 (the same commands, "
     "asserted)", COSIM, "against_truth",
     ["flight_system(scenario, eff, CLEAN, seed, 5.0", "np.testing.assert_allclose(np.asarray(r[u]), rec.inputs[u]",
      "pred[k] - np.asarray(r[k]))[h]", "dg.baseline_cv), (\"extended\", dg.extended_cv)",
      'err["gain"] = 1.0 - err["extended"] / err["baseline"]']),
    ("docs/diagnosis.md", "the result is `unexplained` (the gusts; asserted)", COSIM,
     "test_gust_only_flight_is_not_a_physical_cause", ['assert j["cause"] == "unexplained"']),
    ("docs/diagnosis.md", "two sideways gusts (`unexplained`). All are named right (asserted: each its cause, "
     "the gusts `unexplained`)", FLIGHT, "test_independent_gust_flight_is_not_blamed_on_a_physical_cause",
     ['assert j["cause"] == "unexplained"']),
    ("docs/diagnosis.md", "All are named right (asserted: each its cause", FLIGHT, "test_independent_rigid_flights",
     ['assert j["cause"] == cause']),
    ("docs/diagnosis.md", "the diagnosed model's pooled held-out error against the simulator's noise-free outputs "
     "is under half the baseline's (asserted)", FLIGHT, "test_independent_rigid_flights",
     ['if cause not in ("none", "unexplained"):', "pred[k] - clean[k])[h]",
      'assert err["extended"] < 0.5 * err["baseline"], err']),
    ("docs/diagnosis.md", "K = 54.8 (truth 55; asserted within 3 %)", FLIGHT,
     "test_arm_stiffness_found_where_the_flight_excites_the_hinges",
     ['assert j["cause"] == "arm_stiffness"', 'j["parameters"]["K"] == pytest.approx(55.0, rel=0.03)']),
    ("docs/diagnosis.md", "tau_m = 0.0384 (4 % low; asserted within 10 %)", FLIGHT, "test_rotor_lag_on_an_excited_flight",
     ['j["parameters"]["tau_m"] == pytest.approx(0.04, rel=0.1)']),
    ("docs/diagnosis.md", "(asserted: the median over the outputs that carried the evidence at least 0.5)", FLIGHT,
     "test_rotor_lag_on_an_excited_flight",
     ['carried = [k for k, e in j["evidence"].items() if e["carries_evidence"]]',
      'np.median([j["gain_per_output"][k] for k in carried]) >= 0.5']),
    ("docs/diagnosis.md", "`test_independent_bench_bouc_wen_runs_clockwise_and_is_not_hysteresis` now asserts that "
     "the same loop on the same sine is not `hysteresis`", "test_diagnose_pairs.py",
     "test_independent_bench_bouc_wen_runs_clockwise_and_is_not_hysteresis",
     ["ib.bouc_wen_clockwise(x, xs, *args)", "seed=21, prof=prof",
      'assert "hysteresis" not in j["cause"].split("+")']),
]

#: the thresholds of the precision test, by value (README and docs/diagnosis.md quote them)
PRECISION_CONSTANTS = {"MAX_WRONG_SINGLES": 0, "MIN_EXACT_SINGLES": 24, "MAX_WRONG_PAIRS": 0,
                       "MIN_EXACT_PAIRS": 5, "MIN_ONE_TRUE_PAIRS": 8, "MIN_MEDIAN_GAIN": 0.5}


def _id(row):
    return f"{Path(row[0]).name}:{row[3]}:{row[1][:40]}"


@pytest.mark.parametrize("row", CLAIMS, ids=[_id(r) for r in CLAIMS])
def test_the_page_states_what_the_test_asserts(row):
    page, words, test_file, func, code = row
    assert _words(words) in _doc(page), f"{page} no longer says: {words!r} (update CLAIMS with the page)"
    src = _source(test_file, func)
    missing = [c for c in code if _words(c) not in src]
    assert not missing, f"tests/{test_file}::{func} no longer asserts {missing} ({page}: {words!r})"


def test_the_flight_truth_threshold_is_the_pages():
    assert _constant(COSIM, "MIN_MEDIAN_TRUTH_GAIN") == 0.5
    assert _constant(COSIM, "CLEAN") == 1e-9


def test_the_precision_thresholds_are_the_numbers_the_pages_quote():
    got = {k: _constant(PRECISION, k) for k in PRECISION_CONSTANTS}
    assert got == PRECISION_CONSTANTS
    d = _doc("docs/diagnosis.md")
    for phrase in ("none (`MAX_WRONG_SINGLES` = 0)", "all 24 (`MIN_EXACT_SINGLES`) are exactly right",
                   "none (`MAX_WRONG_PAIRS` = 0)", "at least 5 (`MIN_EXACT_PAIRS`)",
                   "all 8 (`MIN_ONE_TRUE_PAIRS`)", ">= 0.5 (`MIN_MEDIAN_GAIN`)"):
        assert phrase in d, phrase


def _named_tests(text: str) -> set[str]:
    names = set(re.findall(r"\btest_[a-z0-9_]+\b", text))
    return {n for n in names if not (TESTS / f"{n}.py").exists() and not n.endswith("_py")}


@lru_cache(maxsize=None)
def _defined() -> frozenset[str]:
    out = set()
    for f in TESTS.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.FunctionDef):
                out.add(node.name)
    return frozenset(out)


#: a test a page names that no longer exists: (page, test name, the fix); none today
DANGLING: dict = {}


@pytest.mark.parametrize("page", ["README.md", *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))])
def test_every_test_a_page_names_exists(page):
    named = _named_tests((ROOT / page).read_text())
    dangling = sorted(n for n in named if n not in _defined() and (page, n) not in DANGLING)
    assert not dangling, f"{page} names tests that do not exist: {dangling}"


@pytest.mark.xfail(strict=True, reason="; ".join(f"{p}: {n}: {why}" for (p, n), why in DANGLING.items()))
@pytest.mark.parametrize("key", sorted(DANGLING), ids=lambda k: k[1])
def test_known_dangling_test_names_are_still_dangling(key):
    """Strict xfail: passes (and so fails) once the page stops naming the missing test."""
    page, name = key
    assert name not in _named_tests((ROOT / page).read_text()) or name in _defined()


#: where docs/diagnosis.md says more than its test asserts (the page is not this file's to edit):
#: (its words, test file, function, the code the test would need, the fix proposed)
MISMATCHES = []


@pytest.mark.xfail(strict=True, reason="docs/diagnosis.md says more than the test asserts (MISMATCHES)")
@pytest.mark.parametrize("row", MISMATCHES, ids=[r[2] for r in MISMATCHES])
def test_diagnosis_page_claims_its_tests_do_not_assert(row):
    words, test_file, func, code, fix = row
    assert _words(words) not in _doc("docs/diagnosis.md") or _words(code) in _source(test_file, func), fix


def test_independent_flights_tolerances_are_the_pages():
    """docs/diagnosis.md: lag within 25 %, thrust factors and mass 2 %, gain 1 % ("1-2 %"), K 3 %,
    drag 3 %: the relative tolerances of every flight in the test's FLIGHTS table."""
    src, tree = _tree(INDEP)
    node = next(n for n in tree.body if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "FLIGHTS")
    seg = ast.get_source_segment(src, node)
    tol = {}
    for k, rel in re.findall(r'"(\w+)": \((?:[^()]|\([^()]*\))*?, ([\d.]+)\)', seg):
        if k != "k":                      # the generator's thrust factors (k1, k2), not a tolerance
            tol.setdefault(k, set()).add(float(rel))
    assert tol == {"tau_m": {0.25}, "k1": {0.02}, "k2": {0.02}, "mass": {0.02}, "drag": {0.03},
                   "sensor_gain": {0.01}, "K": {0.03}}, tol
