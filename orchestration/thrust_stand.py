"""Diagnose every real thrust-stand record as a rotor measurement.

For each ``<motor><prop>_<battery>.csv`` of the data folder (default
``../shared/data/thrust-stand``, RC Benchmark 1520 stand, MIT licence) this
writes a rig file (setup ``rotor``: speed ``Motor Electrical Speed (RPM)`` in
rpm, thrust ``Thrust (gf)`` in gram-force), runs ``flexfmu diagnose`` on it
(replay through PlaybackCommand -> Rotors / PropellerRotors FMUs) and
collects the leave-one-out errors of the quadratic through the origin (Eq.
3.26, c_f fitted) and of the extended curve (Eq. 5.7 form), the rows the
data-quality checks excluded, the cause and, for ``none``, why, into
``DIR/table.md`` and ``DIR/table.csv``; each file's diagnosis is in
``DIR/<name>/``.

Each verdict is checked against :func:`reference`, an independent
leave-one-out comparison written here with numpy and scipy only (none of the
diagnosis' code): its own usable-row rule, ``np.polyfit`` for the curve, and
a one-sided Wilcoxon signed-rank test (5 %) that the curve's squared
left-out errors are smaller than the quadratic's. The table gives the
agreement, and also the agreement with the bare comparison "the curve's
leave-one-out rmse is lower".

Usage: python orchestration/thrust_stand.py [--data DIR] --out DIR [--only a1_11 ...]
"""
from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_DATA = ROOT.parent / "shared" / "data" / "thrust-stand"
MOTORS = {"a": "EMAX RS2205S 2600kv", "b": "Lumenier 1806-13 2500kv", "c": "Lumenier MX2206-9 2450kv",
          "d": "Lumenier RX2204-14 2300kv", "e": "Lumenier RX2205-12 2400kv", "f": "Lumenier RX2206-11 2350kv"}
PROPS = {"1": "Cyclone T5040C 3-blade", "2": "Cyclone T5045C 3-blade", "3": "Gemfan 5x4.5 3-blade",
         "4": "Gemfan 5x4 2-blade", "5": "HQProp 5x4 4-blade", "6": "Lumenier 5x4.5 2-blade",
         "7": "Lumenier 5x4 3-blade", "8": "Lumenier 5x5.3 3-blade"}
RIG = """# Static thrust stand (RC Benchmark 1520), StrawsonDesign/motor_propeller_testing rawdata (MIT)
setup = "rotor"

[columns]
time = "Time (s)"
speed = "Motor Electrical Speed (RPM)"
thrust = "Thrust (gf)"
command = "ESC signal (µs)"
voltage = "Voltage (V)"
current = "Current (A)"

[units]
speed = "rpm"
thrust = "gf"
"""


def _loo_squared_errors(speed, thrust, esc=None):
    """The independent check's leave-one-out squared errors (quadratic, curve) on its usable rows,
    or None when fewer than 6 rows are usable.

    Usable rows: a motor at rest (|thrust| within 1 % of the top thrust) or a speed of at least
    10 % of the top speed, and a speed not below an earlier row's at a higher ESC signal (a
    ramp that stalls at the current limit). Each usable row is predicted by c n^2 and by
    np.polyfit(n, f, 2) fitted on the others."""
    import numpy as np
    n = np.asarray(speed, float) / 60.0
    f = np.asarray(thrust, float)
    esc = np.arange(n.size, dtype=float) if esc is None else np.asarray(esc, float)
    top_n, top_f = n.max(), np.abs(f).max()
    idx = [i for i in range(n.size) if (abs(f[i]) <= 0.01 * top_f or n[i] >= 0.1 * top_n)
           and not any(n[i] < 0.99 * n[j] and esc[i] > esc[j] for j in range(i))]
    if len(idx) < 6:
        return None, len(idx)
    e_q, e_c = [], []
    for i in idx:
        o = [j for j in idx if j != i]
        c = float(np.sum(n[o] ** 2 * f[o]) / np.sum(n[o] ** 4))
        e_q.append(f[i] - c * n[i] ** 2)
        e_c.append(f[i] - np.polyval(np.polyfit(n[o], f[o], 2), n[i]))
    return (np.array(e_q) ** 2, np.array(e_c) ** 2), len(idx)


def reference(speed, thrust, esc=None):
    """Independent leave-one-out verdict: (verdict, rmse quadratic, rmse curve, p, usable rows):
    the curve if a one-sided Wilcoxon signed-rank test on the squared errors
    (:func:`_loo_squared_errors`) gives p < 5 %."""
    import numpy as np
    from scipy.stats import wilcoxon
    errors, used = _loo_squared_errors(speed, thrust, esc)
    if errors is None:
        return "none", float("nan"), float("nan"), float("nan"), used
    e_q, e_c = errors
    p = float(wilcoxon(e_q, e_c, alternative="greater").pvalue)
    verdict = "thrust_curve" if p < 0.05 else "none"
    return verdict, float(np.sqrt(e_q.mean())), float(np.sqrt(e_c.mean())), p, used


#: the plain leave-one-out rule's margin, fixed before looking at the data: the curve is named when
#: its leave-one-out rmse is at least this fraction below the quadratic's
PLAIN_MARGIN = 0.10


def plain_rule(speed, thrust, esc=None) -> str:
    """The plain leave-one-out rule: ``thrust_curve`` if the curve's leave-one-out rmse (on the
    usable rows of :func:`_loo_squared_errors`) is at least :data:`PLAIN_MARGIN` (10 %) below the
    quadratic's, else ``none``; no test statistic, no noise estimate."""
    import numpy as np
    errors, _ = _loo_squared_errors(speed, thrust, esc)
    if errors is None:
        return "none"
    e_q, e_c = errors
    return "thrust_curve" if np.sqrt(e_c.mean()) < (1.0 - PLAIN_MARGIN) * np.sqrt(e_q.mean()) else "none"


def other_tests(speed, thrust, esc=None) -> dict:
    """The same leave-one-out squared errors judged by two other one-sided paired tests at 5 %:
    a paired t-test (assumes normal differences, which squared errors are not) and a sign test
    (uses only which error is smaller). How much the agreement depends on the test's choice."""
    from scipy.stats import binomtest, ttest_rel
    errors, _ = _loo_squared_errors(speed, thrust, esc)
    if errors is None:
        return {"t_test": "none", "sign_test": "none"}
    e_q, e_c = errors
    p_t = float(ttest_rel(e_q, e_c, alternative="greater").pvalue)
    p_s = float(binomtest(int((e_q > e_c).sum()), len(e_q), alternative="greater").pvalue)
    return {k: ("thrust_curve" if v < 0.05 else "none") for k, v in (("t_test", p_t), ("sign_test", p_s))}


def raw_columns(path):
    """Speed [rpm], thrust [gf], ESC signal [us] of an RC Benchmark CSV (csv module only)."""
    import csv as _csv
    with open(path, encoding="utf-8-sig", newline="") as fh:
        rows = [r for r in _csv.reader(fh) if any(c.strip() for c in r)]
    h = [c.strip() for c in rows[0]]
    col = lambda name: [float(r[h.index(name)]) for r in rows[1:]]  # noqa: E731
    return col("Motor Electrical Speed (RPM)"), col("Thrust (gf)"), col("ESC signal (µs)")


def curve_rmse(j: dict) -> float:
    """Held-out rmse of the fitted thrust curve, whether or not it was chosen."""
    return next(r["rmse"] for r in j["ranking"] if r["cause"] == "thrust_curve")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="folder of the thrust-stand CSVs")
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--only", nargs="*", help="file names (without .csv) to diagnose")
    args = ap.parse_args(argv)
    from tqdm import tqdm

    from flexfmu.diagnosis.api import run_diagnosis
    from flexfmu.errors import FlexError
    from flexfmu.sensing.measurement import read

    files = sorted(p for p in args.data.glob("*.csv") if not args.only or p.stem in args.only)
    if not files:
        print(f"thrust_stand: no CSV files in {args.data}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for f in tqdm(files, desc="thrust-stand records", unit="file"):
        rig = args.out / "rigs" / f"{f.stem}.toml"
        rig.parent.mkdir(exist_ok=True)
        rig.write_text(RIG)
        try:
            d, j = run_diagnosis(read(f, rig), args.out / f.stem, plots=True)
        except FlexError as exc:
            print(f"thrust_stand: {exc}", file=sys.stderr)
            return 2
        raw = raw_columns(f)
        ref, ref_q, ref_c, ref_p, ref_n = reference(*raw)
        rows.append({"file": f.stem, "motor": MOTORS.get(f.stem[0], "?"), "propeller": PROPS.get(f.stem[1], "?"),
                     "battery_V": {"7": 7.4, "11": 11.1}.get(f.stem.split("_")[1], ""),
                     "rows": len(d.measurement.t), "scored": len(j.get("heldout_rows", [])),
                     "excluded_rows": " ".join(str(r) for r in j.get("excluded_rows", [])),
                     "cause": j["cause"], "why": j.get("none_reason", ""), "confidence": j["confidence"],
                     "baseline_rmse_N": j["baseline"]["rmse"], "curve_rmse_N": curve_rmse(j),
                     "curve_gain": 1.0 - curve_rmse(j) / j["baseline"]["rmse"], "gain": j["gain"],
                     "reference": ref, "reference_p": ref_p, "reference_rmse_quadratic_N": ref_q * 9.80665e-3,
                     "reference_rmse_curve_N": ref_c * 9.80665e-3, "agrees": ref == j["cause"],
                     "lower_loo_rmse": bool(ref_c < ref_q),
                     "agrees_plain_rule": plain_rule(*raw) == j["cause"],
                     **{f"agrees_{k}": v == j["cause"] for k, v in other_tests(*raw).items()}})
    with open(args.out / "table.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = ["| file | motor | propeller | V | excluded rows | scored | LOO rmse, quadratic [N] | "
             "LOO rmse, curve [N] | curve gain | cause | why none | reference (p) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mark = "" if r["agrees"] else " **differs**"
        lines.append(f"| {r['file']} | {r['motor']} | {r['propeller']} | {r['battery_V']} | "
                     f"{r['excluded_rows'] or '-'} | {r['scored']} | "
                     f"{r['baseline_rmse_N']:.4f} | {r['curve_rmse_N']:.4f} | {r['curve_gain']:.2f} | "
                     f"{r['cause']} | {r['why'] or '-'} | {r['reference']} ({r['reference_p']:.3f}){mark} |")
    count = Counter(r["cause"] for r in rows)
    why = Counter(r["why"] for r in rows if r["cause"] == "none")
    agree = sum(r["agrees"] for r in rows)
    lower = sum((r["cause"] == "thrust_curve") == r["lower_loo_rmse"] for r in rows)
    agree_t = sum(r["agrees_t_test"] for r in rows)
    agree_s = sum(r["agrees_sign_test"] for r in rows)
    agree_p = sum(r["agrees_plain_rule"] for r in rows)
    cg = sorted(r["curve_gain"] for r in rows)
    summary = (f"{len(rows)} records: cause " + ", ".join(f"{c} in {k}" for c, k in sorted(count.items())) +
               ". none because: " + (", ".join(f"{w} ({k})" for w, k in sorted(why.items())) or "-") +
               f". Leave-one-out gain of the curve: median {cg[len(cg) // 2]:.2f}, range {cg[0]:.2f} to "
               f"{cg[-1]:.2f}. The verdict agrees with the independent reference (leave-one-out, Wilcoxon "
               f"5 %) in {agree} of {len(rows)} ({100 * agree / len(rows):.0f} %), and with the bare "
               f"\"curve's leave-one-out rmse is lower\" in {lower} ({100 * lower / len(rows):.0f} %). With "
               f"the same leave-one-out errors judged by a paired t-test instead of the Wilcoxon test: "
               f"{agree_t} ({100 * agree_t / len(rows):.0f} %); by a sign test: {agree_s} "
               f"({100 * agree_s / len(rows):.0f} %). With the plain leave-one-out rule fixed before looking "
               f"at the data (the curve's leave-one-out rmse at least {PLAIN_MARGIN:.0%} below the quadratic's): "
               f"{agree_p} ({100 * agree_p / len(rows):.0f} %).")
    (args.out / "table.md").write_text("\n".join(lines) + "\n\n" + summary + "\n")
    print(summary)
    print(f"wrote {args.out / 'table.md'} and {args.out / 'table.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
