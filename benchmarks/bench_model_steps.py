"""Instructions per macro step of each model of T3's flight loop, alone, on T3's recorded inputs.

    .venv/bin/python benchmarks/bench_model_steps.py                 # the table (valgrind, ~2 min)
    .venv/bin/python benchmarks/bench_model_steps.py --steps 1000 --json out/model_steps.json

The four models of T3 (trajectory, controller, rotors, flexible airframe; h = 1 ms) as the loop of
``benchmarks/bench_cosim.py`` (``monolithic``) calls them. First, without valgrind, one 10 s loop
records each model's inputs at every step: the time, the references and measured state the
controller sees, the rotor commands, the thrusts. Then one process under valgrind's callgrind
(``--instr-atstart=no``) replays them: per model, 200 warm-up steps, then callgrind's client
requests (a two-line C library built here with gcc) count the next ``--steps`` steps alone:

* ``trajectory``: ``Trajectory.evaluate(t)`` (the FMU converts the 6 values with ``float``);
* ``controller``: ``control(ref, state, params)``;
* ``rotors``: ``float(thrust_quadratic(u, c_f))`` for both rotors (what the Rotors FMU does);
* ``airframe``: ``FlexibleAirframe.step(f1, f2, h, t)`` then ``outputs(f1, f2)``, on the
  recorded thrusts (its own state evolves as in the flight: the same inputs, the same code);
* ``replay``: the replay loop with no model call (subtracted from the others);
* and the whole loop, ``bench_cosim.monolithic`` (setup included), its run of 0.2 s + ``--steps``
  steps less its run of 0.2 s: what the four models and the loop's own glue cost together.

A count of instructions, not a time: it does not depend on the machine's load. Prints the table
(per macro step) and, with ``--json``, writes it. ``--md5`` prints the MD5 of the recorded columns
of T3's loop and co-simulation (10 s) instead: the check that a change is only code.
``--pieces`` counts instead the airframe's pieces per call, on one state near the hover (each
1,000 calls between the client requests, a bare call subtracted): ``accelerations``,
``accelerations_end``, ``accelerations_resolve``, the ETDRK4 closure (its own arithmetic: less
three ``accelerations``), ``outputs``, and ``step`` + ``outputs`` with unchanged thrusts.
``--against COMMIT`` flies tests/test_flight_integrator.py's closed-loop flights (every (K, c) of its
grid, ETDRK4 and RK4) with this code and with COMMIT's and prints their largest differences
(hinge angles [rad] / position [m] / pitch [rad]) as a table.
"""
from __future__ import annotations

import argparse
import json
import os
import pickle
import re
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODELS = ("replay", "trajectory", "controller", "rotors", "airframe")
#: the whole loop (bench_cosim.monolithic), counted as its 1.2 s run less its 0.2 s run
LOOP = ("loop_short", "loop_long")
WARM = 200

_CGCTL = r"""
#include <valgrind/callgrind.h>
void cg_start(void) { CALLGRIND_ZERO_STATS; CALLGRIND_START_INSTRUMENTATION; }
void cg_stop(void) { CALLGRIND_STOP_INSTRUMENTATION; CALLGRIND_DUMP_STATS; }
"""


def record(stop: float = 10.0) -> dict:
    """T3's loop (``bench_cosim.monolithic``'s data flow) for ``stop`` s, recording each model's
    inputs per step."""
    sys.path.insert(0, str(HERE))
    import bench_cosim as b
    from flexfmu.flight.airframe import OUTPUTS
    from flexfmu.flight.controller import control
    from flexfmu.flight.rotors import thrust_quadratic

    s = b.flight_core(stop)
    traj, ctrl, c_f, af, fp, start = _models(s)
    h, n = s.step, int(round((s.stop - s.start) / s.step))
    keys = ("x", "z", "phi", "vx", "vz", "omega")
    rec = {"h": h, "c_f": c_f, "times": [], "refs": [], "states": [], "u": [], "f": [], "t": [], "out": []}
    ref = [float(v) for v in traj.evaluate(s.start)]
    o = af.outputs()
    u1, u2, _, _ = control(ref, [o[k] for k in keys], ctrl)
    f1, f2 = float(thrust_quadratic(u1, c_f)), float(thrust_quadratic(u2, c_f))
    o = af.outputs(f1, f2)
    for i in range(n):
        t = s.start + i * h
        rec["times"].append(t + h)
        ref = [float(v) for v in traj.evaluate(t + h)]
        st = [o[k] for k in keys]
        rec["refs"].append(ref)
        rec["states"].append(st)
        u1, u2, _, _ = control(ref, st, ctrl)
        rec["u"].append((u1, u2))
        f1, f2 = float(thrust_quadratic(u1, c_f)), float(thrust_quadratic(u2, c_f))
        rec["f"].append((f1, f2))
        rec["t"].append(t)
        af.step(f1, f2, h, t)
        o = af.outputs(f1, f2)
        rec["out"].append([o[k] for k in OUTPUTS])
    return rec


def md5s(stop: float = 10.0, cosim: bool = True) -> dict:
    """MD5 of the columns T3's loop records (every model's outputs at every step, as float64
    bytes) and, with ``cosim``, of the co-simulation's recorded columns (4 FMUs, the project's
    master): equal before and after a change that is only code."""
    import hashlib

    import numpy as np

    rec = record(stop)
    cols = {"refs": rec["refs"], "states": rec["states"], "u": rec["u"], "f": rec["f"],
            "airframe_outputs": rec["out"]}
    out = {f"loop.{k}": hashlib.md5(np.asarray(v, dtype=np.float64).tobytes()).hexdigest()
           for k, v in cols.items()}
    if cosim:
        sys.path.insert(0, str(HERE))
        import bench_cosim as b

        fmu_dir = b.default_out()
        b.build_all(fmu_dir)
        res = b.master.simulate(b.flight_core(stop), fmu_dir=fmu_dir)
        for k in sorted(res.columns):
            out[f"cosim.{k}"] = hashlib.md5(np.ascontiguousarray(res[k], dtype=np.float64).tobytes()).hexdigest()
    return out


def _grid_flights(out: str) -> None:
    """In one tree's process: tests/test_flight_integrator.py's closed-loop flights (this
    checkout's test file, the tree's flexfmu) at every (K, c) of its grid, ETDRK4 and RK4, saved."""
    import importlib.util

    import numpy as np

    spec = importlib.util.spec_from_file_location("fi", HERE.parent / "tests" / "test_flight_integrator.py")
    fi = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fi)
    np.savez(out, **{f"{K}_{c}_{i}": fi.flight(K, c, i) for K, c in fi.GRID for i in ("etdrk4", "rk4")})


def against(commit: str) -> list:
    """The flights of tests/test_flight_integrator.py in this checkout and in ``commit``'s code
    (``git archive``; ``PYTHONPATH`` on it): per (K, c), the largest differences of this code
    from that code (ETDRK4 and RK4) and of this code's ETDRK4 from its RK4 (what the test
    bounds), as hinge angles [rad] / position [m] / pitch [rad]."""
    import numpy as np

    sys.path.insert(0, str(HERE))
    import bench_flight_speed as bfs

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        old = bfs._tree(commit, tmp)
        res = {}
        for name, src in (("old", old / "src"), ("new", HERE.parent / "src")):
            path = tmp / f"{name}.npz"
            r = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--grid-flights", str(path)],
                               env=dict(os.environ, PYTHONPATH=str(src)), capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit(f"bench_model_steps: the flights of {name} failed: {r.stderr.strip()[-300:]}")
            res[name] = dict(np.load(path))

    def diff(a, b):
        return (float(np.max(np.abs(a[:, 3:5] - b[:, 3:5]))), float(np.max(np.abs(a[:, :2] - b[:, :2]))),
                float(np.max(np.abs(a[:, 2] - b[:, 2]))))
    rows = []
    for key in sorted({k.rsplit("_", 1)[0] for k in res["new"]}, key=lambda k: [-float(v) for v in k.split("_")]):
        K, c = key.split("_")
        rows.append({"K": float(K), "c": float(c),
                     "etdrk4_new_vs_old": diff(res["new"][key + "_etdrk4"], res["old"][key + "_etdrk4"]),
                     "rk4_new_vs_old": diff(res["new"][key + "_rk4"], res["old"][key + "_rk4"]),
                     "etdrk4_vs_rk4_new": diff(res["new"][key + "_etdrk4"], res["new"][key + "_rk4"]),
                     "etdrk4_vs_rk4_old": diff(res["old"][key + "_etdrk4"], res["old"][key + "_rk4"])})
    return rows


def _models(s):
    """The library models of ``s``'s four flight components, built as ``monolithic`` builds them."""
    from flexfmu.flight.flexible import FlexibleAirframe
    from flexfmu.flight.params import ControllerGains, ControllerParams, FlexibleParams
    from flexfmu.flight.rotors import C_F
    from flexfmu.flight.trajectory import Trajectory

    P = {n: c.parameters for n, c in s.components.items()}
    traj = Trajectory(**{k: float(v) for k, v in P["trajectory"].items()})
    cp = P["controller"]
    d, g = ControllerParams(), ControllerGains()
    ctrl = ControllerParams(m=cp.get("m", d.m), J=cp.get("J", d.J), L=cp.get("L", d.L),
                            c_f=cp.get("c_f", d.c_f), g=d.g, u_min=d.u_min, u_max=d.u_max, gains=g)
    c_f = P["rotors"].get("c_f", C_F)
    fp = FlexibleParams(**{k: float(v) for k, v in P["airframe"].items()
                           if k in FlexibleParams.__dataclass_fields__})
    ap = P["airframe"]
    af = FlexibleAirframe(fp, x0=ap.get("x0", 1.0), z0=ap.get("z0", 1.0), phi0=ap.get("phi0", 0.0))
    return traj, ctrl, c_f, af, fp, s.start


def child(rec_path: str, lib: str, steps: int) -> None:
    """Under valgrind: each model's replay, counting ``steps`` steps after :data:`WARM`."""
    import ctypes

    from flexfmu.flight.controller import control
    from flexfmu.flight.rotors import thrust_quadratic

    cg = ctypes.CDLL(lib)
    with open(rec_path, "rb") as fh:
        rec = pickle.load(fh)
    sys.path.insert(0, str(HERE))
    import bench_cosim as b

    s = b.flight_core(10.0)
    h, c_f = rec["h"], rec["c_f"]
    n = WARM + steps

    def replay_loop(body, model_state):
        """``body(i)`` for the first WARM steps, then counted for ``steps`` more."""
        for i in range(WARM):
            body(i)
        cg.cg_start()
        for i in range(WARM, n):
            body(i)
        cg.cg_stop()

    for name in MODELS:
        traj, ctrl, _, af, _, _ = _models(s)
        times, refs, states, us, fs, ts = (rec[k] for k in ("times", "refs", "states", "u", "f", "t"))
        if name == "replay":
            def body(i):
                t, f = ts[i], fs[i]
        elif name == "trajectory":
            def body(i):
                traj.evaluate(times[i])
        elif name == "controller":
            def body(i):
                control(refs[i], states[i], ctrl)
        elif name == "rotors":
            def body(i):
                u1, u2 = us[i]
                float(thrust_quadratic(u1, c_f)), float(thrust_quadratic(u2, c_f))
        else:
            af.outputs()
            f1, f2 = fs[0]
            af.outputs(f1, f2)

            def body(i):
                f1, f2 = fs[i]
                af.step(f1, f2, h, ts[i])
                af.outputs(f1, f2)
        replay_loop(body, None)
    for stop in (0.2, 0.2 + steps * h):
        flight = b.flight_core(stop)
        cg.cg_start()
        b.monolithic(flight)
        cg.cg_stop()


PIECES = ("bare", "accelerations", "accelerations_end", "accelerations_resolve", "etdrk4_closure",
          "outputs", "step_and_outputs")


def pieces_child(lib: str, calls: int = 1000) -> None:
    """Under valgrind: the airframe's pieces (:data:`PIECES`), ``calls`` calls each."""
    import ctypes

    from flexfmu.flight.flexible import FlexibleAirframe
    from flexfmu.flight.params import FlexibleParams

    cg = ctypes.CDLL(lib)
    af = FlexibleAirframe(FlexibleParams(), h=1e-3)
    f1, f2 = 2.6, 2.7
    for i in range(50):
        af.step(f1 + 1e-3 * i, f2, 1e-3, 0.0)
        af.outputs(f1, f2)
    y = af.state
    acc, end, res, st = af._acc, af._acc_end, af._acc_resolve, af._etdrk4
    args = (y[2], y[3], y[4], y[7], y[8], y[9], f1, f2, 0.0, 0.0, 0.0)
    a, S = acc(*args), end(*args)[5]

    def step_and_outputs():
        af.step(f1, f2, 1e-3, 0.0)
        af.outputs(f1, f2)
    bodies = {"bare": lambda: None, "accelerations": lambda: acc(*args),
              "accelerations_end": lambda: end(*args),
              "accelerations_resolve": lambda: res(S, 0.01, -0.02),
              "etdrk4_closure": lambda: st(y, f1, f2, 0.0, 0.0, 0.0, a),
              "outputs": lambda: af.outputs(f1, f2), "step_and_outputs": step_and_outputs}
    for name in PIECES:
        body = bodies[name]
        for _ in range(50):
            body()
        cg.cg_start()
        for _ in range(calls):
            body()
        cg.cg_stop()


def _cgctl(tmp: Path) -> Path:
    """callgrind's client requests as a shared library built with gcc in ``tmp``."""
    src = tmp / "cgctl.c"
    src.write_text(_CGCTL)
    lib = tmp / "cgctl.so"
    r = subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-o", str(lib), str(src)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"bench_model_steps: building callgrind's client requests failed: {r.stderr.strip()}")
    return lib


def _dump_counts(tmp: Path) -> list:
    """The totals of callgrind's dumps in ``tmp`` (cg.out.N), in the order they were written."""
    dumps = sorted(tmp.glob("cg.out*"), key=lambda p: int(p.name.rsplit(".", 1)[-1])
                   if p.name.rsplit(".", 1)[-1].isdigit() else 0)
    counts = []
    for p in dumps:
        m = re.search(r"^totals:\s+(\d+)", p.read_text(), re.M)
        if m:
            counts.append(int(m.group(1)))
    return counts


def pieces() -> dict:
    """Instructions per call of the airframe's pieces (:func:`pieces_child` under callgrind)."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        lib = _cgctl(tmp)
        r = subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no",
                            f"--callgrind-out-file={tmp / 'cg.out'}", sys.executable,
                            str(Path(__file__).resolve()), "--pieces-child", str(lib)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"bench_model_steps: valgrind failed: {r.stderr.strip()[-400:]}")
        counts = _dump_counts(tmp)[-len(PIECES):]
    if len(counts) != len(PIECES):
        sys.exit(f"bench_model_steps: expected {len(PIECES)} callgrind dumps, found {len(counts)}")
    per = {n: c / 1000 for n, c in zip(PIECES, counts)}
    out = {n: per[n] - per["bare"] for n in PIECES[1:]}
    out["etdrk4_closure"] -= 3 * out["accelerations"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=1000, help="counted steps per model (default 1000)")
    ap.add_argument("--json", type=Path, help="also write the table as JSON")
    ap.add_argument("--md5", action="store_true",
                    help="print the MD5 of the loop's and the co-simulation's recorded columns (10 s) instead")
    ap.add_argument("--against", metavar="COMMIT",
                    help="instead: tests/test_flight_integrator.py's flights, this code against COMMIT's")
    ap.add_argument("--pieces", action="store_true",
                    help="instead: instructions per call of the airframe's pieces (one state)")
    ap.add_argument("--pieces-child", help=argparse.SUPPRESS)
    ap.add_argument("--grid-flights", help=argparse.SUPPRESS)
    ap.add_argument("--child", nargs=2, metavar=("RECORD", "LIB"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child[0], args.child[1], args.steps)
        return 0
    if args.pieces_child:
        pieces_child(args.pieces_child)
        return 0
    if args.pieces:
        print("instructions per call (callgrind, 1,000 calls, a bare call subtracted; the ETDRK4 "
              "closure less three accelerations)")
        for k, v in pieces().items():
            print(f"  {k:<28}{v:>12,.0f}")
        return 0
    if args.grid_flights:
        _grid_flights(args.grid_flights)
        return 0
    if args.against:
        fmt = lambda v: " / ".join(f"{x:.1e}" for x in v)          # noqa: E731
        print("| K | c | ETDRK4 this vs " + args.against + " | RK4 this vs " + args.against
              + " | ETDRK4 vs RK4, this | ETDRK4 vs RK4, " + args.against + " |\n|---|---|---|---|---|---|")
        for r in against(args.against):
            print(f"| {r['K']:g} | {r['c']:g} | {fmt(r['etdrk4_new_vs_old'])} | {fmt(r['rk4_new_vs_old'])} | "
                  f"{fmt(r['etdrk4_vs_rk4_new'])} | {fmt(r['etdrk4_vs_rk4_old'])} |")
        return 0
    if args.md5:
        print(json.dumps(md5s(), indent=1))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        lib = _cgctl(tmp)
        rec = record(max(10.0, (WARM + args.steps) * 1e-3 + 0.01))
        with open(tmp / "rec.pkl", "wb") as fh:
            pickle.dump(rec, fh)
        out = tmp / "cg.out"
        r = subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no",
                            f"--callgrind-out-file={out}", sys.executable, str(Path(__file__).resolve()),
                            "--steps", str(args.steps), "--child", str(tmp / "rec.pkl"), str(lib)],
                           capture_output=True, text=True, env=dict(os.environ))
        if r.returncode != 0:
            sys.exit(f"bench_model_steps: valgrind failed: {r.stderr.strip()[-400:]}")
        counts = _dump_counts(tmp)
        names = MODELS + LOOP
        counts = counts[-len(names):]
        if len(counts) != len(names):
            sys.exit(f"bench_model_steps: expected {len(names)} callgrind dumps, found {len(counts)}")
    per = {m: c / args.steps for m, c in zip(names, counts)}
    table = {m: per[m] - per["replay"] for m in MODELS[1:]}
    table["sum of the models"] = sum(table.values())
    table["replay loop (subtracted)"] = per["replay"]
    table["T3's loop (bench_cosim.monolithic)"] = per["loop_long"] - per["loop_short"]
    table["loop less the models"] = table["T3's loop (bench_cosim.monolithic)"] - table["sum of the models"]
    print(f"instructions per macro step (callgrind, {args.steps} steps after {WARM}, T3's recorded inputs)")
    for k, v in table.items():
        print(f"  {k:<28}{v:>12,.0f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"steps": args.steps, "per_step": table}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
