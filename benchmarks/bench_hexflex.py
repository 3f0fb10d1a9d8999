"""Benchmark of the flexible hexarotor: the 10 s hexarotor flight (hexarotor.toml: the
full-pose manoeuvre, six StrainSensor + Readout pairs, 5 ms step) on the fmpy master with the
FlexibleHexarotor airframe, beside the same system with the RigidHexarotor swapped in.

    .venv/bin/python benchmarks/bench_hexflex.py                 # both, interleaved, best of 2
    .venv/bin/python benchmarks/bench_hexflex.py --airframe flexible --rounds 1   # one flight
    .venv/bin/python benchmarks/bench_hexflex.py --quick         # 1 s flights

Prints wall and CPU seconds of each (not pass/fail; the aim, <= 5 s for 10 s of flight on this
2-core machine, is printed beside), the flexible / rigid ratio (the price of the hinges) and
the load average at the start and the end. ``--airframe`` runs one kind only (to pair whole
processes with an external timer).
"""
from __future__ import annotations

import argparse

from _timing import best_of, load, print_best

from flexfmu.cosim import loader, master
from flexfmu.fmu.build import build_all, default_out

AIM_S = 5.0
AIRFRAMES = {"flexible": "FlexibleHexarotor", "rigid": "RigidHexarotor"}


def flight(kind: str, stop: float):
    s = loader.load("hexarotor")
    s.components["airframe"].fmu = AIRFRAMES[kind]
    s.stop = stop
    return master.simulate(s)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--airframe", choices=("both",) + tuple(AIRFRAMES), default="both")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="1 s flights")
    a = ap.parse_args(argv)
    stop = 1.0 if a.quick else 10.0
    kinds = tuple(AIRFRAMES) if a.airframe == "both" else (a.airframe,)
    build_all(default_out())
    load0 = load()
    for k in kinds:
        flight(k, 0.05)                                   # warm-up: unzip, imports

    def check(kind, r):
        assert len(r["time"]) > 1, kind

    best = best_of([(k, lambda k=k: flight(k, stop)) for k in kinds], a.rounds, check)
    print_best(f"hexarotor.toml, {stop:g} s of flight, six arm sensors, fmpy master", best, a.rounds,
               load0, load(), label="airframe")
    if len(best) == 2:
        print(f"flexible / rigid: wall {best['flexible'][0] / best['rigid'][0]:.2f}, "
              f"cpu {best['flexible'][1] / best['rigid'][1]:.2f}")
    if "flexible" in best:
        print(f"flexible, scaled to a 10 s flight: {best['flexible'][0] * 10 / stop:.2f} s wall, "
              f"{best['flexible'][1] * 10 / stop:.2f} s cpu (aim <= {AIM_S:g} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
