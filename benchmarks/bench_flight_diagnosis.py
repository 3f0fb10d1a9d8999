"""Time the flight diagnosis of a 10 s flight recorded at 1 kHz (aim: under 60 s on 2 cores).

Prints the breakdown: making the record (the co-simulation, not part of the diagnosis),
reading it, the baseline replay with its start-state sensitivities, each candidate's fit,
the second-cause search, and writing the outputs with plots.
Run: ``python benchmarks/bench_flight_diagnosis.py [--stop 10]``.

``--confusion`` instead prints the flights' part of the diagnosis' confusion table (the bench's is
``benchmarks/bench_diagnose_causes.py``): the 16 flights of the independent flexible simulator of
``tests/test_flight_diagnosis_independent.py`` and its ``_late`` half (one effect each, the manoeuvre early or late,
rotor lag 20-60 ms), truth x answer, with precision and recall per cause and the median held-out
gain of the flights with an effect (about 1.5 min of CPU).
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from flexfmu.analysis.recorded_flight import record_flight
from flexfmu.diagnosis.flights import rule as F
from flexfmu.sensing.records import read


def confusion() -> int:
    """Truth x answer over the independent flexible flights, precision and recall per cause."""
    import sys

    import numpy as np
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import test_flight_diagnosis_independent as T
    from flexfmu.sensing.flight_record import write_flight
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        for name, (_, cause, _) in T.FLIGHTS.items():
            _, outs, cmds, t = T.simulate(name)
            p = write_flight(Path(d), name, t, cmds, outs, airframe="flexible")
            j = F.diagnose_flight(read(p)).as_json()
            rows.append((name, cause, j["cause"], j["gain"]))
            print(f"  {name:24s} truth {cause:20s} answer {j['cause']:24s} gain {j['gain']:.3f}", flush=True)
    truths = sorted({r[1] for r in rows})
    answers = sorted({r[2] for r in rows} | set(truths))
    print("\ntruth \\ answer | " + " | ".join(answers))
    for tr in truths:
        print(f"{tr} | " + " | ".join(str(sum(1 for r in rows if r[1] == tr and r[2] == a)) for a in answers))
    print("\ncause | precision | recall")
    for c in answers:
        named = [r for r in rows if r[2] == c]
        true = [r for r in rows if r[1] == c]
        prec = sum(r[1] == c for r in named) / len(named) if named else float("nan")
        rec_ = sum(r[2] == c for r in true) / len(true) if true else float("nan")
        print(f"{c} | {prec:.2f} | {rec_:.2f}")
    wrong = sum(r[1] != r[2] for r in rows)
    gains = [r[3] for r in rows if r[1] != "none"]
    print(f"\nright {len(rows) - wrong} of {len(rows)} (aim: at most 1 in 16 wrong); median held-out gain of "
          f"the {len(gains)} flights with an effect {np.median(gains):.3f} (aim >= 0.5); "
          f"{time.perf_counter() - t0:.0f} s")
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stop", type=float, default=10.0)
    ap.add_argument("--confusion", action="store_true", help="the independent flights' confusion table")
    args = ap.parse_args()
    if args.confusion:
        return confusion()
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
