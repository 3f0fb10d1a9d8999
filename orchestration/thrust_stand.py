"""Diagnose every real thrust-stand record as a rotor measurement (issue 4, item 8).

For each ``<motor><prop>_<battery>.csv`` of the data folder (default
``../shared/data/thrust-stand``, RC Benchmark 1520 stand, MIT licence) this
writes a rig file (setup ``rotor``: speed ``Motor Electrical Speed (RPM)`` in
rpm, thrust ``Thrust (gf)`` in gram-force), runs ``flexfmu diagnose`` on it
(replay through PlaybackCommand -> Rotors / PropellerRotors FMUs) and
collects the held-out errors of the quadratic through the origin (Eq. 3.26,
c_f fitted) and of the extended curve (Eq. 5.7 form) into ``DIR/table.md``
and ``DIR/table.csv``; each file's diagnosis is in ``DIR/<name>/``.

Usage: python orchestration/thrust_stand.py [--data DIR] --out DIR [--only a1_11 ...]
"""
from __future__ import annotations

import argparse
import csv
import sys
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

[units]
speed = "rpm"
thrust = "gf"
"""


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

    from flexfmu.diagnosis.diagnose import run_diagnosis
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
        rows.append({"file": f.stem, "motor": MOTORS.get(f.stem[0], "?"), "propeller": PROPS.get(f.stem[1], "?"),
                     "battery_V": {"7": 7.4, "11": 11.1}.get(f.stem.split("_")[1], ""),
                     "rows": len(d.measurement.t), "cause": j["cause"], "confidence": j["confidence"],
                     "baseline_rmse_N": j["baseline"]["rmse"], "curve_rmse_N": curve_rmse(j),
                     "curve_gain": 1.0 - curve_rmse(j) / j["baseline"]["rmse"], "gain": j["gain"]})
    with open(args.out / "table.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    n_curve = sum(r["cause"] == "thrust_curve" for r in rows)
    lines = ["| file | motor | propeller | V | held-out rmse, quadratic [N] | held-out rmse, curve [N] | "
             "curve gain | cause |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['file']} | {r['motor']} | {r['propeller']} | {r['battery_V']} | "
                     f"{r['baseline_rmse_N']:.4f} | {r['curve_rmse_N']:.4f} | {r['curve_gain']:.2f} | "
                     f"{r['cause']} |")
    cg = sorted(r["curve_gain"] for r in rows)
    summary = (f"{len(rows)} records: cause thrust_curve in {n_curve}, none in {len(rows) - n_curve} "
               f"(the curve's held-out gain is not above what the noise explains); held-out gain of the "
               f"curve: median {cg[len(cg) // 2]:.2f}, range {cg[0]:.2f} to {cg[-1]:.2f}.")
    (args.out / "table.md").write_text("\n".join(lines) + "\n\n" + summary + "\n")
    print(summary)
    print(f"wrote {args.out / 'table.md'} and {args.out / 'table.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
