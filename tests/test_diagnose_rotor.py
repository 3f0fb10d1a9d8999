"""Rotor (thrust-stand) diagnosis: data-quality findings and leave-one-out scoring (issue 10, item 5).

* The vendored real files (``tests/data/thrust-stand``) get their defect rows found and excluded.
* Synthetic static records from a generator written here (a curve f = p2 n^2 + p1 n + p0 with
  noise, a row whose speed reads ~0 while the motor spins, rows at the current limit where the
  speed falls while the ESC command rises and the thrust has not settled), several seeds: the
  rows are found, the curve is named, and p2, p1, p0 are within four standard errors of the truth
  (the errors the noise allows on the usable rows); a pure quadratic through the origin gets
  ``none``.
* The paired leave-one-out test (one-sided 5 %) names the curve on at most 8 of 100 quadratics
  through the origin and on at least 90 (constant noise) or 60 (noise growing with the thrust) of
  100 curves with a 0.1 N offset.
* On the 96 real files (``shared/data/thrust-stand``, skipped where absent) the verdict agrees with
  an independent leave-one-out comparison written here (numpy + scipy, none of the diagnosis'
  code, one-sided Wilcoxon at 5 %) in at least 90 % of the files (87), and with the plain rule
  (the curve's leave-one-out rmse at least ``PLAIN_MARGIN`` = 10 % below the quadratic's) in at
  least 87; the data-quality counts, the causes and the median leave-one-out gain are those
  docs/diagnosis.md states.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import wilcoxon

from flexfmu.diagnosis.api import fit as diagnose
from flexfmu.diagnosis.api import run_diagnosis
from flexfmu.errors import FlexError
from flexfmu.sensing.measurement import read

DATA = Path(__file__).parent / "data" / "thrust-stand"
#: the shared data beside the checkout (or beside the folder of worktrees it sits in)
SHARED = next((p / "shared" / "data" / "thrust-stand" for p in Path(__file__).resolve().parents[2:4]
               if (p / "shared" / "data" / "thrust-stand").is_dir()),
              Path(__file__).resolve().parents[2] / "shared" / "data" / "thrust-stand")
#: the plain rule's margin, fixed before looking at the data: the curve's leave-one-out rmse at
#: least 10 % below the quadratic's
PLAIN_MARGIN = 0.10
RIG = ('setup = "rotor"\n[columns]\ntime = "t"\nspeed = "rpm"\nthrust = "gf"\n{aux}'
       '[units]\nspeed = "rpm"\nthrust = "gf"\n')
AUX = 'command = "esc"\nvoltage = "V"\ncurrent = "A"\n'
GF = 9.80665e-3


# ------------------------------------------------------------------ generator

def synthetic(seed: int, p=(4.0e-5, 4.0e-3, 0.004), noise=0.012, n_rows=11, zero_rows=(1,),
              limit_rows=2, curve=True, noise_rel=0.0):
    """A static thrust-stand record: ESC steps 1000..2000 us, speed n [Hz] rising with the command,
    thrust [N] on the curve p (or c n^2 through the origin when ``curve`` is False) plus white noise.
    ``zero_rows`` (0-based) read a speed of ~0 rpm while the motor spins; the last ``limit_rows``
    are at the current limit: the speed falls while the command rises, the voltage sags, and the
    thrust is 8 % short of the curve at that speed (not settled). ``noise_rel`` adds noise in
    proportion to the thrust (vibration grows with the speed)."""
    rng = np.random.default_rng(seed)
    esc = np.linspace(1000, 2000, n_rows)
    top = rng.uniform(260, 320)                                     # top speed [Hz]
    n = top * ((esc - 1000) / 1000) ** 0.75
    n[0] = 0.0                                                      # first row: at rest
    f_true = (p[0] * n ** 2 + p[1] * n + p[2]) if curve else p[0] * n ** 2
    f_true[0] = p[2] if curve else 0.0
    f = f_true + rng.normal(0, 1, n_rows) * (noise + noise_rel * np.abs(f_true))
    current = 0.05 + 0.012 * np.maximum(f_true, 0) ** 1.5 * 40
    volt = 11.1 - 0.02 * current
    limit = list(range(n_rows - limit_rows, n_rows))
    if limit:
        k0 = limit[0] - 1                                           # last row below the limit
        i_lim = current[k0] * 1.15
        for j, k in enumerate(limit):
            n[k] = n[k0] * (0.97 - 0.03 * j)
            fk = (p[0] * n[k] ** 2 + p[1] * n[k] + p[2]) if curve else p[0] * n[k] ** 2
            f[k] = 0.92 * fk + rng.normal(0, noise)
            current[k] = i_lim * (1 + 1e-3 * j)
            volt[k] = volt[k0] - 1.2 * (j + 1)
    rpm = n * 60.0
    for k in zero_rows:
        rpm[k] = rng.choice([0.0, 13.0])
    truth = {"p": p, "zero": [k + 1 for k in zero_rows], "limit": [k + 1 for k in limit], "n": n}
    return esc, rpm, f / GF, volt, current, truth


def write(tmp_path, name, esc, rpm, gf, volt, cur, aux=True):
    t = np.arange(esc.size) * 2.0
    lines = ["t,esc,rpm,gf,V,A"] + [f"{a},{b},{c},{d},{e},{g}" for a, b, c, d, e, g in
                                      zip(t, esc, rpm, gf, volt, cur)]
    (tmp_path / f"{name}.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / f"{name}.toml").write_text(RIG.format(aux=AUX if aux else ""))
    return tmp_path / f"{name}.csv"


def standard_errors(n_hz, f, rows, p_fit):
    """Least-squares standard errors of (p2, p1, p0) on ``rows`` from their own residual."""
    X = np.column_stack([n_hz ** 2, n_hz, np.ones_like(n_hz)])[rows]
    r = f[rows] - X @ np.asarray(p_fit)
    s2 = float(r @ r) / (len(rows) - 3)
    return np.sqrt(np.diag(np.linalg.inv(X.T @ X)) * s2)


# ------------------------------------------------------------------ synthetic records

@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5])
def test_synthetic_curve_with_outlier_rows(tmp_path, seed):
    esc, rpm, gf, volt, cur, truth = synthetic(seed, zero_rows=(1,) if seed % 2 else (1, 2))
    zero = truth["zero"] if seed % 2 else [2, 3]
    j = diagnose(read(write(tmp_path, f"s{seed}", esc, rpm, gf, volt, cur))).as_json()
    kinds = {f["rows"][0]: f["kind"] for f in j["findings"]}
    assert kinds == {**{r: "zero_speed" for r in zero}, **{r: "current_limit" for r in truth["limit"]}}
    assert all("excluded" in f["treated"] for f in j["findings"])
    assert j["excluded_rows"] == sorted(kinds)
    usable = [r for r in range(1, 12) if r not in kinds]
    assert j["heldout_rows"] == usable                       # every usable row is scored (leave-one-out)
    assert j["cause"] == "thrust_curve" and j["gain"] > 0.3
    # parameters within what the noise allows: four standard errors of the fit on the usable rows
    rows = [r - 1 for r in usable]
    p_fit = [j["parameters"][k] for k in ("p2", "p1", "p0")]
    se = standard_errors(truth["n"], gf * GF, rows, p_fit)
    assert np.all(np.abs(np.array(p_fit) - np.array(truth["p"])) < 4 * se), (p_fit, truth["p"], se)


@pytest.mark.parametrize("seed", [10, 11, 12, 13])
def test_synthetic_quadratic_through_origin_is_none(tmp_path, seed):
    esc, rpm, gf, volt, cur, truth = synthetic(seed, p=(4.5e-5, 0.0, 0.0), curve=False)
    j = diagnose(read(write(tmp_path, f"q{seed}", esc, rpm, gf, volt, cur))).as_json()
    assert sorted(f["rows"][0] for f in j["findings"]) == truth["zero"] + truth["limit"]
    assert j["cause"] == "none" and j["none_reason"].startswith("curve")
    assert j["baseline_parameters"]["c_f"] * (2 * math.pi) ** 2 == pytest.approx(4.5e-5, rel=0.05)


@pytest.mark.parametrize("noise, noise_rel, min_hits", [(0.012, 0.0, 90), (0.004, 0.015, 60)])
def test_paired_test_false_alarms_and_power(tmp_path, noise, noise_rel, min_hits):
    """The paired leave-one-out test at its one-sided 5 % level: on 100 quadratics through the
    origin (the nested model, 11 rows with a zero-speed row and two current-limit rows) it names
    the curve at most 8 times (5 % and the binomial's spread), with noise constant or growing with
    the thrust (measured: 1 and 0); on 100 curves with an offset p0 = 0.1 N (p1 = 0; the real
    files' fitted p0 is up to 0.21 N) it names the curve at least 90 times with constant noise
    (measured 96) and 60 times with noise growing with the thrust (measured 67: the top rows carry
    0.06 N of noise)."""
    false, hits = 0, 0
    for s in range(100):
        args = dict(noise=noise, noise_rel=noise_rel, zero_rows=(1,), limit_rows=2)
        esc, rpm, gf, volt, cur, _ = synthetic(1000 + s, p=(4.5e-5, 0.0, 0.0), curve=False, **args)
        j = diagnose(read(write(tmp_path, "n", esc, rpm, gf, volt, cur))).as_json()
        false += j["cause"] != "none"
        assert j["significance_test"]["alpha"] == 0.05
        esc, rpm, gf, volt, cur, _ = synthetic(2000 + s, p=(4.0e-5, 0.0, 0.1), **args)
        j = diagnose(read(write(tmp_path, "c", esc, rpm, gf, volt, cur))).as_json()
        hits += j["cause"] == "thrust_curve"
    assert false <= 8 and hits >= min_hits, (false, hits)


def test_outlier_rows_would_hide_the_curve_without_the_checks(tmp_path):
    """What the rows cost when they stay in: the same record without the command and current
    columns keeps its current-limit rows (they cannot be told from a down-ramp), and they raise
    the noise level the significance threshold is measured in."""
    esc, rpm, gf, volt, cur, truth = synthetic(3)
    m = read(write(tmp_path, "with", esc, rpm, gf, volt, cur))
    j = diagnose(m).as_json()
    assert j["excluded_rows"] == truth["zero"] + truth["limit"]
    # without the aux columns the zero-speed row is still found (speed and thrust suffice) ...
    j2 = diagnose(read(write(tmp_path, "noaux", esc, rpm, gf, volt, cur, aux=False))).as_json()
    assert j2["excluded_rows"] == truth["zero"]
    # ... but the current-limit rows are not, and they raise the noise level
    assert j2["noise_rms"] > 1.5 * j["noise_rms"]


@pytest.mark.parametrize("n_rows, zero_rows, limit_rows", [(8, (1, 2), 2), (4, (), 0)])
def test_too_few_points_is_a_one_line_error_not_none(tmp_path, n_rows, zero_rows, limit_rows):
    """4 usable operating points (8 rows less 4 excluded, or a file of 4): "cannot tell" is a
    one-line error that says how many points are needed, and nothing is written."""
    esc, rpm, gf, volt, cur, truth = synthetic(7, n_rows=n_rows, zero_rows=zero_rows, limit_rows=limit_rows)
    m = read(write(tmp_path, "few", esc, rpm, gf, volt, cur))
    with pytest.raises(FlexError) as e:
        diagnose(m)
    msg = str(e.value)
    assert "\n" not in msg and "few.csv" in msg and "4 usable operating points" in msg and "at least 6" in msg
    with pytest.raises(FlexError):
        run_diagnosis(m, tmp_path / "out")
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ vendored real files

def test_real_a1_11_current_limit_rows_and_the_full_outputs(tmp_path, fmu_dir):
    m = read(DATA / "a1_11.csv")
    assert set(m.aux) == {"command", "voltage", "current"}
    d, j = run_diagnosis(m, tmp_path / "out", fmu_dir=fmu_dir, plots=True)
    on_disk = json.loads((tmp_path / "out" / "diagnosis.json").read_text())
    assert on_disk["findings"] == j["findings"]
    assert [f["rows"] for f in j["findings"]] == [[10], [11]]
    assert all(f["kind"] == "current_limit" and "ESC command rises" in f["what"] and "10.9" in f["what"]
               for f in j["findings"])
    assert j["heldout_rows"] == list(range(1, 10))
    assert j["cause"] == "thrust_curve" and j["gain"] > 0.7
    assert j["fmu_vs_vectorised_max_relative"] < 1e-9
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Data quality" in report and "leave-one-out" in report
    assert (tmp_path / "out" / "thrust_curve.png").stat().st_size > 10_000


def test_real_c4_7_zero_speed_row_and_f8_11_clean():
    j = diagnose(read(DATA / "c4_7.csv")).as_json()
    assert [(f["rows"], f["kind"]) for f in j["findings"]] == [([1], "zero_speed")]
    assert "0 rpm" in j["findings"][0]["what"] and "current 0.27 A" in j["findings"][0]["what"]
    assert j["heldout_rows"] == list(range(2, 12))
    j = diagnose(read(DATA / "f8_11.csv")).as_json()
    assert j["findings"] == [] and j["heldout_rows"] == list(range(1, 12))   # row 1 at rest is kept
    assert j["cause"] == "thrust_curve"


def test_reader_refuses_a_missing_aux_column(tmp_path):
    esc, rpm, gf, volt, cur, _ = synthetic(0)
    p = write(tmp_path, "bad", esc, rpm, gf, volt, cur)
    (tmp_path / "bad.toml").write_text(RIG.format(aux='current = "amps"\n'))
    with pytest.raises(FlexError, match="'amps'.*not found"):
        read(p)


# ------------------------------------------------------------------ the 96 real files

def _independent_loo(path, plain=False):
    """Leave-one-out of c n^2 against a quadratic polynomial in n, written without the diagnosis'
    code: usable rows are at rest (|f| <= 1 % of the top) or spin at >= 10 % of the top speed, and
    do not fall below an earlier row's speed at a higher ESC signal. thrust_curve when a one-sided
    Wilcoxon signed-rank test (5 %) finds the curve's squared left-out errors smaller, or
    (``plain``) when the curve's leave-one-out rmse is at least PLAIN_MARGIN below the quadratic's."""
    import csv
    with open(path, encoding="utf-8-sig") as fh:
        rows = [r for r in csv.reader(fh) if any(c.strip() for c in r)]
    h = [c.strip() for c in rows[0]]
    get = lambda k: np.array([float(r[h.index(k)]) for r in rows[1:]])  # noqa: E731
    s, f, e = get("Motor Electrical Speed (RPM)"), get("Thrust (gf)"), get("ESC signal (µs)")
    keep = [(abs(f[i]) <= 0.01 * np.abs(f).max() or s[i] >= 0.1 * s.max())
            and not np.any((s[:i] * 0.99 > s[i]) & (e[:i] < e[i])) for i in range(s.size)]
    idx = np.flatnonzero(keep)
    if idx.size < 6:
        return "none"
    d_q, d_c = [], []
    for i in idx:
        o = idx[idx != i]
        c = np.linalg.lstsq((s[o] ** 2)[:, None], f[o], rcond=None)[0][0]
        A = np.column_stack([s[o] ** 2, s[o], np.ones(o.size)])
        q = np.linalg.lstsq(A, f[o], rcond=None)[0]
        d_q.append((f[i] - c * s[i] ** 2) ** 2)
        d_c.append((f[i] - q @ [s[i] ** 2, s[i], 1.0]) ** 2)
    if plain:
        return "thrust_curve" if math.sqrt(np.mean(d_c)) < (1 - PLAIN_MARGIN) * math.sqrt(np.mean(d_q)) else "none"
    return "thrust_curve" if wilcoxon(d_q, d_c, alternative="greater").pvalue < 0.05 else "none"


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared/data/thrust-stand not present")
def test_96_files_agree_with_an_independent_leave_one_out(tmp_path):
    rig = tmp_path / "rig.toml"
    rig.write_text((DATA / "a1_11.toml").read_text(encoding="utf-8"), encoding="utf-8")
    files = sorted(SHARED.glob("*.csv"))
    assert len(files) == 96
    agree, plain, causes, why, rows, files_with, clean, gains = 0, 0, {}, {}, {}, {}, 0, []
    for f in files:
        j = diagnose(read(f, rig)).as_json()          # no file errors (none has too few points)
        causes[j["cause"]] = causes.get(j["cause"], 0) + 1
        if j["cause"] == "none":
            why[j["none_reason"]] = why.get(j["none_reason"], 0) + 1
        for x in j["findings"]:
            rows[x["kind"]] = rows.get(x["kind"], 0) + len(x["rows"])
            files_with.setdefault(x["kind"], set()).add(f.stem)
        clean += not j["findings"]
        gains.append(next(r["score"] for r in j["ranking"] if r["cause"] == "thrust_curve"))
        agree += j["cause"] == _independent_loo(f)
        plain += j["cause"] == _independent_loo(f, plain=True)
    # the numbers docs/diagnosis.md ("All 96 real thrust-stand records") states
    assert rows == {"zero_speed": 44, "current_limit": 40} and clean == 26, (rows, clean)
    assert {k: len(v) for k, v in files_with.items()} == {"zero_speed": 44, "current_limit": 27}
    assert causes == {"thrust_curve": 60, "none": 36}, causes
    assert why == {"curve no better on left-out points": 21,
                   "curve better on left-out points by less than the noise explains": 15}, why
    assert np.median(gains) == pytest.approx(0.45, abs=0.005) and min(gains) > -1.6 and max(gains) < 0.9
    # the Wilcoxon reference: measured 87 of 96 (90.6 %)
    assert agree >= 0.9 * len(files), (agree, causes)
    # the plain leave-one-out rule, fixed beforehand: measured 88 of 96 (91.7 %) with the paired
    # test (86 with the bench's threshold); the Wilcoxon reference 87 (docs/diagnosis.md)
    assert plain >= 87, (plain, causes)
