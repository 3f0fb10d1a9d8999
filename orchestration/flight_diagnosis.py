"""Worked example of the flight diagnosis: a T3 flight whose rotor 2 gives 15 % less thrust
than the model says, flown by the co-simulation (controller in the loop, RotorsEffects k2 =
0.85, Imu, arm sensors), recorded at the thesis' noise, then diagnosed with the library functions ``flexfmu diagnose
flight.csv --out DIR`` uses (:func:`flexfmu.sensing.records.read`, :func:`flexfmu.diagnose`).

Run: ``python orchestration/flight_diagnosis.py --out out/flight-diagnosis`` (about 30 s).
It writes ``DIR/record/t3_weak_rotor2.csv`` + ``.toml`` and the diagnosis in ``DIR/diagnosis``
(diagnosis.json, baseline.csv, extended.csv, report.md, outputs.png, residuals.png).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import flexfmu
from flexfmu.analysis.recorded_flight import record_flight
from flexfmu.errors import FlexError
from flexfmu.sensing.records import read


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/flight-diagnosis"), help="output folder")
    ap.add_argument("--stop", type=float, default=10.0, help="flight length [s] (default 10)")
    args = ap.parse_args(argv)
    rec = record_flight(args.out / "record", "t3_weak_rotor2", "traj3", effects={"k2": 0.85},
                        stop=args.stop, seed=1)
    try:
        j = flexfmu.diagnose(read(rec), out=args.out / "diagnosis")
    except FlexError as exc:
        print(f"flight_diagnosis: {exc}", file=sys.stderr)
        return 1
    print(json.dumps({k: j[k] for k in ("cause", "parameters", "gain", "window_s")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
