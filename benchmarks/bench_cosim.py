"""Benchmarks: what the FMU boundary, the master and the workers cost.

    .venv/bin/python benchmarks/bench_cosim.py            # full size (about 5 min on 2 cores)
    .venv/bin/python benchmarks/bench_cosim.py --quick    # smoke size (tests/test_benchmarks.py)
    .venv/bin/python benchmarks/bench_cosim.py --json out/bench.json
    .venv/bin/python benchmarks/bench_cosim.py --instructions   # (a) in instructions per step (valgrind)

It prints a table of wall times and ratios (not pass/fail; the aims are
printed next to them):

(a) T3 flexible (Trajectory -> Controller -> Rotors -> FlexibleAirframe, the
    flight loop of orchestration/systems/traj3.toml without its sensor and
    readout components) on the project's master, Gauss-Seidel, h = 1 ms,
    against the same library models (flexfmu.flight.trajectory, controller, rotors,
    flexible) called in one Python loop with no FMU boundary, with the same
    Gauss-Seidel data flow. The two agree to round-off (checked).
    Aim: co-simulation <= 1.3x the loop.
(b) the same four FMUs exported as one .ssp, run end to end (load,
    initialise, run) on the project's master (Jacobi), in libcosim and in
    fmpy.ssp.simulate_ssp and in Ecos (ecospy) at the same step, all in one run.
    Aim: the project's master fastest.
(c) one FMU call through fmpy's ctypes API on the Rotors FMU: fmi2DoStep,
    fmi2GetReal (2 outputs), fmi2SetReal (2 inputs), in microseconds, next to
    the library call it wraps; and (a)'s co-simulation split per macro step into
    each FMU's doStep, getReal and setReal and the master's own part (the step
    loop less those calls and the timer's calibrated cost; ``split``).
(d) a sweep (flexfmu.sweep.runner.run_sweep) of N points (16 x 2 s) of T3 as in
    the system file (with its sensors and readouts) on 1 and on 2 worker
    processes, end to end (spawning the workers included: each worker's first
    point pays ~1-2 s of imports and first FMU loads). Aim: > 1.9x on 2 workers.

Times of (a) and (b) are the best of ``--repeat`` interleaved rounds
(default 2); all are wall-clock, so other load on the machine shows: the
load average at the start is printed with the machine.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from flexfmu.cosim import loader, master, scenario, ssp, system
from flexfmu.fmu.build import build_all, default_out, fmu_path

FLIGHT = ("trajectory", "controller", "rotors", "airframe")


# -- systems ------------------------------------------------------------------------

def flight_core(stop: float, algorithm: str = "gauss-seidel") -> system.System:
    """T3 with the flexible airframe, only the four flight components."""
    s = scenario.configure("traj3", scenario.Options(airframe="flexible", stop=stop,
                                                     algorithm=algorithm))
    s.components = {n: c for n, c in s.components.items() if n in FLIGHT}
    s.connections = [c for c in s.connections if c[0] in FLIGHT and c[2] in FLIGHT]
    s.record = {k: v for k, v in s.record.items() if v[0] in FLIGHT}
    s.order = None
    return s


def monolithic(s: system.System):
    """The flight of ``s`` as one Python loop over the library models, with the
    master's Gauss-Seidel data flow (trajectory, controller, rotors, airframe;
    each sees the outputs its predecessors just computed, the airframe's state
    of the previous point). Returns (x, z, wall time [s])."""
    from flexfmu.flight.controller import control
    from flexfmu.flight.flexible import FlexibleAirframe
    from flexfmu.flight.params import ControllerGains, ControllerParams, FlexibleParams
    from flexfmu.flight.rotors import C_F, thrust_quadratic
    from flexfmu.flight.trajectory import Trajectory

    t0w = time.perf_counter()
    P = {n: c.parameters for n, c in s.components.items()}
    traj = Trajectory(**{k: float(v) for k, v in P["trajectory"].items()})
    cp = P["controller"]
    d, g = ControllerParams(), ControllerGains()
    ctrl = ControllerParams(m=cp.get("m", d.m), J=cp.get("J", d.J), L=cp.get("L", d.L),
                            c_f=cp.get("c_f", d.c_f), g=d.g, u_min=d.u_min, u_max=d.u_max,
                            gains=g)
    c_f = P["rotors"].get("c_f", C_F)
    fp = FlexibleParams(**{k: float(v) for k, v in P["airframe"].items()
                           if k in FlexibleParams.__dataclass_fields__})
    ap = P["airframe"]
    af = FlexibleAirframe(fp, x0=ap.get("x0", 1.0), z0=ap.get("z0", 1.0), phi0=ap.get("phi0", 0.0))
    h, n = s.step, int(round((s.stop - s.start) / s.step))
    keys = ("x", "z", "phi", "vx", "vz", "omega")
    # initial propagation, as the master does it (outputs from the initial inputs)
    ref = [float(v) for v in traj.evaluate(s.start)]
    o = af.outputs()
    u1, u2, _, _ = control(ref, [o[k] for k in keys], ctrl)
    f1, f2 = float(thrust_quadratic(u1, c_f)), float(thrust_quadratic(u2, c_f))
    o = af.outputs(f1, f2)
    xs, zs = np.empty(n + 1), np.empty(n + 1)
    xs[0], zs[0] = o["x"], o["z"]
    for i in range(n):
        t = s.start + i * h
        ref = [float(v) for v in traj.evaluate(t + h)]
        u1, u2, _, _ = control(ref, [o[k] for k in keys], ctrl)
        f1, f2 = float(thrust_quadratic(u1, c_f)), float(thrust_quadratic(u2, c_f))
        af.step(f1, f2, h, t)
        o = af.outputs(f1, f2)
        if not all(math.isfinite(v) for v in o.values()):
            raise RuntimeError(f"monolithic loop diverged at t = {t}")
        xs[i + 1], zs[i + 1] = o["x"], o["z"]
    return xs, zs, time.perf_counter() - t0w


def best(fn, repeat: int):
    out, times = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, min(times)


def interleaved(fns: dict, repeat: int):
    """Run each of ``fns`` once per round, ``repeat`` rounds (so that a change of
    load on the machine hits all alike); returns ({name: result}, {name: best time})."""
    outs, times = {}, {k: math.inf for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            outs[k] = fn()
            times[k] = min(times[k], time.perf_counter() - t0)
    return outs, times


# -- (a) ------------------------------------------------------------------------------

def bench_monolithic(stop, repeat, fmu_dir):
    s = flight_core(stop)
    one = flight_core(s.step)     # fixed cost of a run (unzip 4 FMUs, load, initialise): 1 step
    outs, tm = interleaved({"cosim": lambda: master.simulate(s, fmu_dir=fmu_dir),
                            "loop": lambda: monolithic(s),
                            "cosim1": lambda: master.simulate(one, fmu_dir=fmu_dir),
                            "loop1": lambda: monolithic(one)}, repeat)
    res, (xs, zs, _) = outs["cosim"], outs["loop"]
    t_cosim, t_loop, t_setup, t_loop_setup = tm["cosim"], tm["loop"], tm["cosim1"], tm["loop1"]
    diff = float(max(np.max(np.abs(xs - res["x"])), np.max(np.abs(zs - res["z"]))))
    steps = int(round(stop / s.step))
    per_cosim = (t_cosim - t_setup) / (steps - 1)
    per_loop = (t_loop - t_loop_setup) / (steps - 1)
    return {"stop_s": stop, "step_s": s.step, "cosim_s": t_cosim, "loop_s": t_loop,
            "ratio_cosim_over_loop": t_cosim / t_loop, "max_abs_xz_diff_m": diff,
            "cosim_setup_s": t_setup, "cosim_step_us": per_cosim * 1e6,
            "loop_step_us": per_loop * 1e6, "ratio_per_step": per_cosim / per_loop}


# -- (b) ------------------------------------------------------------------------------

def bench_masters(stop, repeat, fmu_dir, tmp: Path):
    from fmpy.ssp.simulation import simulate_ssp

    from flexfmu.cosim import ecos
    from flexfmu.cosim.libcosim import run_libcosim

    s = flight_core(stop, "jacobi")
    path = ssp.export_ssp(s, tmp / "t3_flight.ssp", fmu_dir=fmu_dir)
    loaded = loader.load(path)
    loaded.stop, loaded.algorithm = stop, "jacobi"
    params = ssp.ssp_parameter_set(loaded)
    fns = {"project": lambda: master.simulate(loaded),
           "libcosim": lambda: run_libcosim(path, stop=stop, record={"x": "airframe.x"}),
           "fmpy_ssp": lambda: simulate_ssp(str(path), stop_time=stop, step_size=s.step,
                                            parameter_set=params),
           "ecos": lambda: ecos.run_ecos(path, stop=stop, record={"x": "airframe.x"})}
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        del fns["libcosim"]
    if ecos.available():
        del fns["ecos"]
    outs, tm = interleaved(fns, repeat)
    ref, t_proj = outs["project"], tm["project"]
    out = {"stop_s": stop, "step_s": s.step, "project_jacobi_s": t_proj, "libcosim_s": None}
    if "libcosim" in outs:
        lc = outs["libcosim"]
        out["libcosim_s"] = tm["libcosim"]
        span = np.ptp(ref["x"]) or 1.0
        out["libcosim_max_rel_x"] = float(np.max(np.abs(lc["x"] - ref["x"])) / span)
        out["ratio_libcosim_over_project"] = tm["libcosim"] / t_proj
    out["fmpy_ssp_s"] = tm["fmpy_ssp"]
    out["ratio_fmpy_ssp_over_project"] = tm["fmpy_ssp"] / t_proj
    out["ecos_s"] = None
    if "ecos" in outs:
        ec = outs["ecos"]
        out["ecos_s"] = tm["ecos"]
        out["ecos_max_rel_x"] = float(np.max(np.abs(ec["x"] - ref["x"])) / (np.ptp(ref["x"]) or 1.0))
        out["ratio_ecos_over_project"] = tm["ecos"] / t_proj
    return out


# -- (c) ------------------------------------------------------------------------------

def bench_calls(n_calls, fmu_dir):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

    from flexfmu.flight.rotors import thrust_quadratic

    path = fmu_path("Rotors", fmu_dir)
    md = read_model_description(str(path))
    d = extract(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        c = fmu.component
        out_vr = (fmi2ValueReference * 2)(vr["f1"], vr["f2"])
        in_vr = (fmi2ValueReference * 2)(vr["u1"], vr["u2"])
        buf = (fmi2Real * 2)()
        ins = (fmi2Real * 2)(1800.0, 1800.0)
        h = 1e-3

        def per_call(fn):
            t0 = time.perf_counter()
            for i in range(n_calls):
                fn(i)
            return (time.perf_counter() - t0) / n_calls * 1e6

        us_step = per_call(lambda i: fmu.fmi2DoStep(c, i * h, h, 1))
        us_get = per_call(lambda i: fmu.fmi2GetReal(c, out_vr, 2, buf))
        us_set = per_call(lambda i: fmu.fmi2SetReal(c, in_vr, 2, ins))
        us_lib = per_call(lambda i: (float(thrust_quadratic(1800.0)), float(thrust_quadratic(1800.0))))
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)
    return {"calls": n_calls, "doStep_us": us_step, "getReal_2_us": us_get,
            "setReal_2_us": us_set, "library_call_us": us_lib}


def bench_step_split(stop, fmu_dir):
    """Where a macro step of (a)'s co-simulation goes: the master run with its three FMI calls
    per instance (``Instance.do_step`` = fmi2DoStep, ``read`` = fmi2GetReal of all outputs,
    ``write`` = fmi2SetReal of all inputs, as :meth:`master.Instance.bind` binds them) timed one by one; the master's own part is the step
    loop's time less those calls and less the timer's own cost (calibrated on an empty call).
    Per macro step, in microseconds."""
    import collections

    s = flight_core(stop)
    one = flight_core(s.step)
    inst = master.Instance
    # the FMI 2.0 calls an instance binds once instantiated (master.Instance.bind)
    attrs = {"do_step": "_do_step2", "read": "_read2", "write": "_write2"}
    orig = {k: getattr(inst, a) for k, a in attrs.items()}
    acc = collections.defaultdict(float)
    cnt = collections.defaultdict(int)
    clock = time.perf_counter

    def timed(kind):
        f = orig[kind]

        def wrapper(self, *a):
            t0 = clock()
            out = f(self, *a)
            acc[self.name, kind] += clock() - t0
            cnt[self.name, kind] += 1
            return out
        return wrapper

    def empty(self, *a):
        return None
    orig["_empty"] = empty
    wrapped_empty = timed("_empty")
    dummy = type("Dummy", (), {"name": "calibration"})()
    n_cal = 20000
    t0 = clock()
    for _ in range(n_cal):
        wrapped_empty(dummy)
    per_timed_call = (clock() - t0) / n_cal            # a timed empty call, the timer included
    t0 = clock()
    for _ in range(n_cal):
        empty(dummy)
    per_plain_call = (clock() - t0) / n_cal
    timer_cost = per_timed_call - per_plain_call         # what timing one call adds
    try:
        for k, a in attrs.items():
            setattr(inst, a, timed(k))
        master.simulate(one, fmu_dir=fmu_dir)             # load and unzip once
        acc.clear()
        cnt.clear()
        t0 = clock()
        master.simulate(one, fmu_dir=fmu_dir)
        t_setup = clock() - t0
        acc_setup = dict(acc)
        cnt_setup = dict(cnt)
        acc.clear()
        cnt.clear()
        t0 = clock()
        master.simulate(s, fmu_dir=fmu_dir)
        t_run = clock() - t0
    finally:
        for k, a in attrs.items():
            setattr(inst, a, orig[k])
    steps = int(round(stop / s.step))
    # the stepping part: the run less a one-step run (load, initialise, first step)
    calls = {k: acc[k] - acc_setup.get(k, 0.0) for k in acc}
    ncalls = {k: cnt[k] - cnt_setup.get(k, 0) for k in cnt}
    per = {f"{n}.{kind}": calls[n, kind] / (steps - 1) * 1e6 for (n, kind) in calls}
    total_calls = sum(calls.values())
    n_total = sum(ncalls.values())
    loop = t_run - t_setup
    own = loop - total_calls - n_total * timer_cost
    return {"steps": steps, "step_us": loop / (steps - 1) * 1e6,
            "fmi_calls_per_step": n_total / (steps - 1),
            "per_step_us": per,
            "doStep_us": sum(v for k, v in per.items() if k.endswith("do_step")),
            "getReal_us": sum(v for k, v in per.items() if k.endswith("read")),
            "setReal_us": sum(v for k, v in per.items() if k.endswith("write")),
            "master_own_us": own / (steps - 1) * 1e6,
            "timer_cost_us_per_call": timer_cost * 1e6}


# -- (d) ------------------------------------------------------------------------------

def bench_sweep(n_points, stop, fmu_dir, tmp: Path):
    from flexfmu.sweep.runner import run_sweep

    values = ",".join(repr(float(v)) for v in np.linspace(40.0, 120.0, n_points))
    out = {"points": n_points, "stop_s": stop}
    for w in (1, 2):
        d = tmp / f"sweep{w}"
        r = run_sweep("traj3", [f"airframe.K={values}"], d, stop=stop, workers=w,
                      fmu_dir=fmu_dir, progress=False, plot=False)
        assert r.computed == n_points, r
        out[f"workers{w}_s"] = r.wall_time
        out[f"workers{w}_statuses"] = r.counts()
        out[f"point_mean_s_w{w}"] = float(np.mean([float(x["wall_time_s"]) for x in r.rows]))
    out["speedup_2_over_1"] = out["workers1_s"] / out["workers2_s"]
    return out


# -- instructions -----------------------------------------------------------------------

def child_run(what: str, stop: float, fmu_dir) -> None:
    """One process of :func:`instructions_per_step`: (a)'s co-simulation or loop for ``stop`` s."""
    s = flight_core(stop)
    if what == "cosim":
        master.simulate(s, fmu_dir=fmu_dir)
    else:
        monolithic(s)


def instructions_per_step(fmu_dir, stops=(0.2, 0.6)) -> dict:
    """Machine instructions per macro step of (a)'s co-simulation and loop, counted by valgrind
    (callgrind): for each, two processes running ``stops[0]`` and ``stops[1]`` s, their
    difference over the steps between (imports, loading and initialisation cancel). A count,
    not a time: it does not depend on the machine's load (about 5 min under valgrind)."""
    import re

    h = flight_core(1.0).step
    n = int(round((stops[1] - stops[0]) / h))
    out = {"steps": n}
    with tempfile.TemporaryDirectory() as tmp:
        for what in ("cosim", "loop"):
            counts = []
            for stop in stops:
                r = subprocess.run(["valgrind", "--tool=callgrind",
                                    f"--callgrind-out-file={tmp}/cg.out", sys.executable,
                                    str(Path(__file__).resolve()), "--child-run", what, str(stop),
                                    "--fmu-dir", str(fmu_dir)], capture_output=True, text=True)
                m = re.search(r"refs:\s+([\d,]+)", r.stderr)
                if r.returncode != 0 or m is None:
                    sys.exit(f"bench_cosim: valgrind {what} {stop} s failed: {r.stderr.strip()[-300:]}")
                counts.append(int(m.group(1).replace(",", "")))
            out[f"{what}_instructions_per_step"] = (counts[1] - counts[0]) / n
    out["ratio_cosim_over_loop"] = out["cosim_instructions_per_step"] / out["loop_instructions_per_step"]
    return out


# -- report -----------------------------------------------------------------------------

def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        txt = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in txt.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {"cpu": cpu, "nproc": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "loadavg_at_start": load}


def table(r: dict) -> str:
    a, b, c, d = r["a"], r["b"], r["c"], r["d"]
    f = lambda v: "n/a" if v is None else f"{v:.3f}"
    rows = [
        ("(a) T3 flexible, co-simulation (GS, 4 FMUs)", f"{a['cosim_s']:.3f} s", ""),
        ("(a) same models, one Python loop", f"{a['loop_s']:.3f} s", ""),
        ("(a) ratio co-simulation / loop", f"{a['ratio_cosim_over_loop']:.2f}x", "aim <= 1.3x"),
        ("(a) max |x, z| difference [m]", f"{a['max_abs_xz_diff_m']:.1e}", "same flight"),
        ("(a) co-simulation fixed cost (1-step run)", f"{a['cosim_setup_s']:.3f} s", ""),
        ("(a) per step: co-simulation / loop",
         f"{a['cosim_step_us']:.0f} / {a['loop_step_us']:.0f} us", f"{a['ratio_per_step']:.2f}x"),
        ("(b) project master, Jacobi (.ssp)", f"{b['project_jacobi_s']:.3f} s", ""),
        ("(b) libcosim", f"{f(b.get('libcosim_s'))} s", ""),
        ("(b) fmpy.ssp.simulate_ssp", f"{b['fmpy_ssp_s']:.3f} s", ""),
        ("(b) Ecos (ecospy)", f"{f(b.get('ecos_s'))} s", ""),
        ("(b) ratio libcosim / project",
         f"{b['ratio_libcosim_over_project']:.2f}x" if b.get("libcosim_s") else "n/a",
         "aim > 1 (project faster)"),
        ("(b) ratio fmpy.ssp / project", f"{b['ratio_fmpy_ssp_over_project']:.2f}x",
         "aim > 1 (project faster)"),
        ("(b) ratio Ecos / project",
         f"{b['ratio_ecos_over_project']:.2f}x" if b.get("ecos_s") else "n/a", ""),
        ("(c) fmi2DoStep (Rotors)", f"{c['doStep_us']:.1f} us", ""),
        ("(c) fmi2GetReal, 2 values", f"{c['getReal_2_us']:.1f} us", ""),
        ("(c) fmi2SetReal, 2 values", f"{c['setReal_2_us']:.1f} us", ""),
        ("(c) the library call it wraps", f"{c['library_call_us']:.1f} us", ""),
        ("(c) (a)'s macro step: doStep / getReal / setReal, 4 FMUs",
         f"{c['split']['doStep_us']:.0f} / {c['split']['getReal_us']:.0f} / {c['split']['setReal_us']:.0f} us",
         f"of {c['split']['step_us']:.0f} us"),
        ("(c) (a)'s macro step: the master's own part", f"{c['split']['master_own_us']:.1f} us",
         f"{c['split']['fmi_calls_per_step']:.0f} FMI calls a step"),
        (f"(d) sweep {d['points']} points x {d['stop_s']:g} s, 1 worker", f"{d['workers1_s']:.2f} s", ""),
        ("(d) same, 2 workers", f"{d['workers2_s']:.2f} s", ""),
        ("(d) speedup 2 / 1 workers", f"{d['speedup_2_over_1']:.2f}x", "aim > 1.9x"),
        ("(d) mean time of a point, 1 / 2 workers",
         f"{d['point_mean_s_w1']:.2f} / {d['point_mean_s_w2']:.2f} s", "equal if 2 free cores"),
    ]
    w = max(len(x[0]) for x in rows)
    m = r["machine"]
    lines = [f"machine: {m['cpu']}, {m['nproc']} CPUs, Python {m['python']}, "
             f"load average at start {m['loadavg_at_start']}",
             f"mode: {r['mode']} (a, b: {a['stop_s']:g} s at h = {a['step_s']:g} s)", ""]
    lines += [f"{x[0]:<{w}}  {x[1]:>12}  {x[2]}" for x in rows]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smoke size (a few seconds per part)")
    ap.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    ap.add_argument("--repeat", type=int, help="best of N interleaved runs for (a) and (b) "
                                               "(default 2, --quick 1)")
    ap.add_argument("--fmu-dir", type=Path, default=default_out(), help="FMU folder (default build/fmus)")
    ap.add_argument("--only", choices=list("abcd"), action="append",
                    help="run only these parts (repeatable)")
    ap.add_argument("--sweep-points", type=int, help="(d): points (default 16, --quick 2)")
    ap.add_argument("--sweep-stop", type=float, help="(d): stop time of a point [s] "
                                                     "(default 2, --quick 0.05)")
    ap.add_argument("--instructions", action="store_true",
                    help="only count (a)'s instructions per macro step under valgrind (load-independent)")
    ap.add_argument("--child-run", nargs=2, metavar=("WHAT", "STOP"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child_run:
        child_run(args.child_run[0], float(args.child_run[1]), args.fmu_dir)
        return 0
    if args.instructions:
        build_all(args.fmu_dir)
        print(json.dumps(instructions_per_step(args.fmu_dir), indent=1))
        return 0
    q = args.quick
    if args.repeat is None:
        args.repeat = 1 if q else 2
    stop = 0.3 if q else 10.0
    parts = set(args.only or "abcd")
    build_all(args.fmu_dir)
    tmp = Path(tempfile.mkdtemp(prefix="flexfmu_bench_"))
    r = {"mode": "quick" if q else "full", "machine": machine()}
    try:
        if "a" in parts:
            r["a"] = bench_monolithic(stop, args.repeat, args.fmu_dir)
        if "b" in parts:
            r["b"] = bench_masters(stop, args.repeat, args.fmu_dir, tmp)
        if "c" in parts:
            r["c"] = bench_calls(2000 if q else 50000, args.fmu_dir)
            r["c"]["split"] = bench_step_split(0.3 if q else 10.0, args.fmu_dir)
        if "d" in parts:
            r["d"] = bench_sweep(args.sweep_points or (2 if q else 16),
                                 args.sweep_stop or (0.05 if q else 2.0), args.fmu_dir, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if parts == set("abcd"):
        print(table(r))
    else:
        print(json.dumps(r, indent=1, default=str))
    ratios = {
        "cosim_over_loop": r.get("a", {}).get("ratio_cosim_over_loop"),
        "cosim_over_loop_per_step": r.get("a", {}).get("ratio_per_step"),
        "libcosim_over_project": r.get("b", {}).get("ratio_libcosim_over_project"),
        "fmpy_ssp_over_project": r.get("b", {}).get("ratio_fmpy_ssp_over_project"),
        "ecos_over_project": r.get("b", {}).get("ratio_ecos_over_project"),
        "sweep_speedup_2_workers": r.get("d", {}).get("speedup_2_over_1"),
    }
    r["ratios"] = ratios
    print("RATIOS " + json.dumps(ratios))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(r, indent=1, default=str) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
