"""Benchmark of the 3D craft: a 10 s hexarotor flight with its six arm sensors on the fmpy master.

    .venv/bin/python benchmarks/bench_hexarotor.py            # 10 s flights, best of 2
    .venv/bin/python benchmarks/bench_hexarotor.py --quick    # 1 s flights, one round
    .venv/bin/python benchmarks/bench_hexarotor.py --json out/bench_hexarotor.json

It prints wall and CPU seconds (not pass/fail; the aim is printed next to them) of

(a) ``orchestration/systems/hexarotor.toml`` with the RigidHexarotor airframe (PoseTrajectory,
    HexarotorController, HexarotorRotors, the airframe and six StrainSensor + Readout pairs:
    16 FMUs, 5 ms step) on the project's master (Gauss-Seidel). Aim: <= 5 s for 10 s of
    flight on 2 cores; when the file as shipped flies another airframe (the flexible one),
    that flight is timed too (row ``shipped_<airframe>``);
(b) the same without the sensors and readouts (4 FMUs);
(c) the same flight loop (trajectory, controller, rotors, rigid airframe) as library calls
    in one Python loop, no FMU boundary and no sensors: what the models themselves cost.

and the ratios a/c and b/c (the price of the FMU boundary and of the sensors). Each time is
the best of ``--repeat`` interleaved rounds; wall times show other load on the machine, so
the load average is printed at the start and the end, and CPU time (this process) beside.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from _timing import best_of, load, print_best

from flexfmu.cosim import loader, master, scenario
from flexfmu.flight import controller3d as c3
from flexfmu.flight import multirotor as mr
from flexfmu.flight import trajectory3d as t3
from flexfmu.flight.rigid3d import RigidMultirotor
from flexfmu.flight.rotors import thrust_quadratic
from flexfmu.fmu.build import build_all, default_out

AIM_S = 5.0


def fmpy_flight(stop: float, sensors: bool, airframe: str | None = "RigidHexarotor"):
    s = loader.load("hexarotor")
    if airframe:
        s.set_fmu("airframe", airframe)
    if not sensors:
        s = scenario.without_sensors(s)
    s.stop = stop
    return master.simulate(s)


def library_loop(stop: float, step: float):
    """The flight loop of hexarotor.toml without the FMU boundary (same models, same step)."""
    s = loader.load("hexarotor")
    tr = t3.PoseTrajectory(**{k: float(v) for k, v in s.components["trajectory"].parameters.items()})
    p = mr.FIBERTHEX
    ctl = c3.PoseController(c3.PoseControllerParams(craft=p))
    air = RigidMultirotor(p, position=(0.0, 0.0, 1.0))
    n = int(round(stop / step))
    for i in range(n):
        st = air.state
        u, _ = ctl.control(tr.as_ref(i * step), (st[0:3], st[3:6], st[6:10], st[10:13]))
        f = thrust_quadratic(u, p.c_f)
        air.step(f, step, i * step)
        air.outputs(f)
    return air.state


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 s flights, one round")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    stop, rounds = (1.0, 1) if a.quick else (10.0, a.repeat)
    build_all(default_out())
    step = loader.load("hexarotor").step
    load0 = load()
    shipped = loader.load("hexarotor").components["airframe"].fmu
    fmpy_flight(0.1, True)                       # warm-up: unzip, imports
    fmpy_flight(0.1, True, None)
    runs = [("a_fmpy_sensors", lambda: fmpy_flight(stop, True)),
            ("b_fmpy_no_sensors", lambda: fmpy_flight(stop, False)),
            ("c_library_loop", lambda: library_loop(stop, step))]
    if shipped != "RigidHexarotor":
        runs.insert(0, (f"shipped_{shipped}", lambda: fmpy_flight(stop, True, None)))
    best = best_of(runs, rounds)
    load1 = load()
    print_best(f"hexarotor flight of {stop:g} s at a {step * 1e3:g} ms step", best, rounds, load0, load1)
    wa, wb, wc = (best[k][0] for k in ("a_fmpy_sensors", "b_fmpy_no_sensors", "c_library_loop"))
    print(f"a / c = {wa / wc:.2f}   b / c = {wb / wc:.2f}   a / b = {wa / wb:.2f}")
    scaled = wa * 10.0 / stop
    print(f"(a) scaled to a 10 s flight: {scaled:.2f} s wall (aim <= {AIM_S:g} s)")
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"stop_s": stop, "step_s": step, "load_start": load0,
                                      "load_end": load1,
                                      **{k: {"wall_s": w, "cpu_s": c} for k, (w, c) in best.items()}},
                                     indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
