"""Time the flight diagnosis of a 10 s flight recorded at 1 kHz (aim: under 60 s on 2 cores).

Prints the breakdown: making the record (the co-simulation, not part of the diagnosis),
reading it, the baseline replay with its start-state sensitivities, each candidate's fit,
the second-cause search, and writing the outputs with plots.
Run: ``python benchmarks/bench_flight_diagnosis.py [--stop 10]``.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from flexfmu.analysis.recorded_flight import record_flight
from flexfmu.diagnosis.flights import rule as F
from flexfmu.sensing.records import read


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stop", type=float, default=10.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        p = record_flight(Path(d), "bench", "traj3", effects={"k2": 0.85}, stop=args.stop, seed=1)
        t1 = time.perf_counter()
        rec = read(p)
        t2 = time.perf_counter()
        marks = []
        d_ = F.diagnose_flight(rec, progress=lambda c, f: marks.append((c, time.perf_counter())))
        t3 = time.perf_counter()
        out = Path(d) / "o"
        out.mkdir()
        F.write_outputs(d_, out)
        t4 = time.perf_counter()
    print(f"record: {len(rec.t)} samples ({args.stop:g} s at 1 kHz), {len(rec.outputs)} outputs")
    print(f"  co-simulated flight (not diagnosis)  {t1 - t0:7.2f} s")
    print(f"  read                                 {t2 - t1:7.2f} s")
    prev, last = t2, None
    for c, tm in marks:
        label = ("baseline + start-state sensitivities" if prev == t2 else
                 f"fit {last} + second-cause search" if c == "done" else f"fit {last}")
        print(f"  {label:36s} {tm - prev:7.2f} s")
        prev, last = tm, c
    print(f"  outputs and plots                    {t4 - t3:7.2f} s")
    print(f"diagnosis total                        {t4 - t1:7.2f} s (aim < 60 s): cause {d_.cause}")


if __name__ == "__main__":
    main()
