"""Benchmarks: what the FMU boundary, the master and the workers cost.

    .venv/bin/python benchmarks/bench_cosim.py            # full size (about 5 min on 2 cores)
    .venv/bin/python benchmarks/bench_cosim.py --quick    # smoke size (tests/test_benchmarks.py)
    .venv/bin/python benchmarks/bench_cosim.py --json out/bench.json
    .venv/bin/python benchmarks/bench_cosim.py --instructions   # (a), traj3, the master: instructions per step
    .venv/bin/python benchmarks/bench_cosim.py --md5    # MD5 of (a)'s and traj3's recorded columns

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
    the library call it wraps; and a macro step of (a)'s co-simulation (``split``)
    and of traj3 with its sensors (``split_traj3``, 8 FMUs) split per FMU and FMI
    call into pythonfmu's C layer, the slave's Python glue and the model's physics,
    and the master's own part (:func:`bench_step_split`; printed as a table).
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


def bench_step_split(stop, fmu_dir, system=None):
    """Where a macro step of a co-simulation goes (default (a)'s T3, 4 FMUs; ``system``: any
    all-FMI 2.0 system at the master's step, e.g. traj3 with its 8 FMUs). In one run, timers
    (``time.perf_counter``) around:

    * each FMI call as the master's per-instance step loop makes it (each
      :class:`flexfmu.cosim.master.Instance`'s bound ctypes calls ``_set_c``, ``_do_c``,
      ``_get_c``, wrapped once the run is initialised): ``<fmu>.<call>`` = ctypes, libffi,
      pythonfmu's C++ layer and the slave's Python;
    * the slave's Python method that call reaches (``do_step``, ``get_real``, ``set_real`` of
      the :class:`flexfmu.fmu.base.FlexSlave` instance, in the same process): ``py_<call>``;
    * the model's library calls inside ``do_step`` (``model.step`` / ``outputs`` /
      ``evaluate``, the controller's ``control`` and the rotors' ``thrust_quadratic``):
      ``physics``.

    So per FMU: C layer = call - py (less one timer), slave glue = py - physics (less the
    inner timers), and the master's own part = the step loop less all calls (gathering the
    inputs, the record row, the finiteness check, the loop: everything between the end of
    :func:`~flexfmu.cosim.master.initialise` and the start of
    :func:`~flexfmu.cosim.master.terminate`). Each timer's own cost (calibrated
    on an empty call) is subtracted once per timed call. Per macro step, in microseconds; the
    timers add about 0.1 us each, so read the split, not the total."""
    import collections

    from flexfmu.fmu import base, flight_slaves

    s = flight_core(stop) if system is None else system
    clock = time.perf_counter
    acc = collections.defaultdict(float)
    cnt = collections.defaultdict(int)
    on, cur = [False], [None]

    def timed(key_fn, f):
        def wrapper(*a):
            if not on[0]:
                return f(*a)
            t0 = clock()
            out = f(*a)
            k = key_fn()
            acc[k] += clock() - t0
            cnt[k] += 1
            return out
        return wrapper

    empty = lambda *a: None                     # noqa: E731
    w_empty = timed(lambda: "calibration", empty)
    on[0] = True
    n_cal = 20000
    t0 = clock()
    for _ in range(n_cal):
        w_empty()
    per_timed = (clock() - t0) / n_cal
    t0 = clock()
    for _ in range(n_cal):
        empty()
    timer_cost = per_timed - (clock() - t0) / n_cal
    on[0] = False
    acc.clear()
    cnt.clear()

    slaves = []
    orig_init = base.FlexSlave.__init__

    def init(self, **kw):
        orig_init(self, **kw)
        slaves.append(self)

    def instrument_slaves():
        for sl in slaves:
            name = sl.instance_name
            for meth in ("do_step", "get_real", "set_real"):
                f = getattr(sl, meth)
                if meth == "do_step":
                    def f2(*a, _f=f, _n=name):
                        cur[0] = _n
                        return _f(*a)
                    f = f2
                setattr(sl, meth, timed(lambda n=name, m=meth: (n, "py_" + m), f))
            m = getattr(sl, "model", None)
            for meth in ("step", "outputs", "evaluate"):
                if m is not None and callable(getattr(m, meth, None)):
                    try:
                        setattr(m, meth, timed(lambda: (cur[0], "physics"), getattr(m, meth)))
                    except (AttributeError, TypeError):     # a frozen model: its class's method
                        pass

    orig_initialise, orig_terminate = master.initialise, master.terminate
    loop = [0.0, 0, None]            # stepping time [s], macro steps, start of the stepping

    def initialise(seq, t0):
        orig_initialise(seq, t0)
        if any(getattr(ins, "_do_c", None) is None for ins in seq):
            raise SystemExit("bench_cosim: the split needs every component an FMI 2.0 FMU "
                             "(bound ctypes calls)")
        for ins in seq:
            n = ins.name
            for call, attr in (("setReal", "_set_c"), ("doStep", "_do_c"), ("getReal", "_get_c")):
                setattr(ins, attr, timed(lambda n=n, c=call: (n, c), getattr(ins, attr)))
        instrument_slaves()
        on[0] = True
        loop[2] = clock()

    def terminate(seq, t_stop):
        if loop[2] is not None:
            loop[0] += clock() - loop[2]
            on[0] = False
        return orig_terminate(seq, t_stop)

    saved = {"control": flight_slaves.control, "thrust_quadratic": flight_slaves.thrust_quadratic}
    try:
        base.FlexSlave.__init__ = init
        master.initialise, master.terminate = initialise, terminate
        for k, f in saved.items():
            setattr(flight_slaves, k, timed(lambda: (cur[0], "physics"), f))
        master.simulate(s, fmu_dir=fmu_dir)
        loop[1] = int(round((s.stop - s.start) / s.step))
    finally:
        on[0] = False
        base.FlexSlave.__init__ = orig_init
        master.initialise, master.terminate = orig_initialise, orig_terminate
        for k, f in saved.items():
            setattr(flight_slaves, k, f)
    steps = loop[1]
    us = lambda k: acc.get(k, 0.0) / steps * 1e6                      # noqa: E731
    tc_us = lambda k: cnt.get(k, 0) / steps * timer_cost * 1e6          # noqa: E731
    rows = {}
    calls_total = 0.0
    for ins_name in dict.fromkeys(k[0] for k in acc):
        r = {}
        for call, py in (("setReal", "py_set_real"), ("doStep", "py_do_step"), ("getReal", "py_get_real")):
            outer = us((ins_name, call)) - tc_us((ins_name, call))
            inner = us((ins_name, py)) - tc_us((ins_name, py))
            calls_total += us((ins_name, call))
            phys = us((ins_name, "physics")) - tc_us((ins_name, "physics")) if call == "doStep" else 0.0
            if call == "doStep":
                inner -= tc_us((ins_name, "physics"))
            r[call] = {"call_us": outer, "c_layer_us": outer - inner - (tc_us((ins_name, py))),
                       "slave_glue_us": inner - phys, "physics_us": phys}
        rows[ins_name] = r
    step_us = loop[0] / steps * 1e6
    n_calls = sum(cnt.get((n, c), 0) for n in rows for c in ("setReal", "doStep", "getReal")) / steps
    own = step_us - calls_total - n_calls * timer_cost * 1e6
    sums = {k: sum(r[c][k] for r in rows.values() for c in r)
            for k in ("c_layer_us", "slave_glue_us", "physics_us")}
    return {"system": "T3 flight (4 FMUs)" if system is None else s.label, "steps": steps, "step_us": step_us, "fmi_calls_per_step": n_calls,
            "per_fmu": rows, "master_own_us": own, **{f"total_{k}": v for k, v in sums.items()},
            "doStep_us": sum(r["doStep"]["call_us"] for r in rows.values()),
            "getReal_us": sum(r["getReal"]["call_us"] for r in rows.values()),
            "setReal_us": sum(r["setReal"]["call_us"] for r in rows.values()),
            "timer_cost_us_per_call": timer_cost * 1e6}


def split_table(sp: dict) -> str:
    """The split of :func:`bench_step_split` as a text table (one row per FMU and call)."""
    lines = [f"{sp['system']}: {sp['step_us']:.1f} us per macro step, "
             f"{sp['fmi_calls_per_step']:.0f} FMI calls (timer {sp['timer_cost_us_per_call']:.2f} us "
             "a call subtracted)",
             f"{'FMU.call':<24}{'call':>8}{'C layer':>9}{'glue':>8}{'physics':>9}  [us per step]"]
    for n, r in sp["per_fmu"].items():
        for c, v in r.items():
            if v["call_us"] > 0:
                lines.append(f"{n + '.' + c:<24}{v['call_us']:>8.1f}{v['c_layer_us']:>9.1f}"
                             f"{v['slave_glue_us']:>8.1f}{v['physics_us']:>9.1f}")
    lines.append(f"{'all FMUs':<24}{sp['doStep_us'] + sp['getReal_us'] + sp['setReal_us']:>8.1f}"
                 f"{sp['total_c_layer_us']:>9.1f}{sp['total_slave_glue_us']:>8.1f}"
                 f"{sp['total_physics_us']:>9.1f}")
    lines.append(f"{'master own':<24}{sp['master_own_us']:>8.1f}")
    return "\n".join(lines)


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

_CGCTL = r"""
#include <valgrind/callgrind.h>
void cg_start(void) { CALLGRIND_ZERO_STATS; CALLGRIND_START_INSTRUMENTATION; }
void cg_stop(void) { CALLGRIND_STOP_INSTRUMENTATION; CALLGRIND_DUMP_STATS; }
"""


def _child_system(what: str, stop: float):
    if what in ("traj3", "traj3_master"):   # flexfmu run traj3's system: 8 FMUs with the sensors
        return scenario.configure("traj3", scenario.Options(stop=stop))
    return flight_core(stop)


def child_run(what: str, stop: float, fmu_dir, cgctl: str | None = None) -> None:
    """One process of :func:`instructions_per_step`: (a)'s co-simulation (``cosim``) or loop
    (``loop``), or traj3 (``traj3``), for ``stop`` s. ``*_master``: the same co-simulation with
    every bound FMI call replaced by ``bool`` (returns 0 or 1, an fmi2OK/fmi2Warning), so that
    only the master's own Python is left. ``cgctl``: the callgrind client-request library,
    counting switched on at the first macro step (the loop's first airframe step) and off at
    ``terminate`` (the loop's end)."""
    import ctypes

    cg = ctypes.CDLL(cgctl) if cgctl else None
    started = [False]

    def start():
        if cg is not None and not started[0]:
            started[0] = True
            cg.cg_start()

    if what == "loop":
        from flexfmu.flight import flexible
        step0 = flexible.FlexibleAirframe.step

        def step(self, *a):
            start()
            return step0(self, *a)
        flexible.FlexibleAirframe.step = step
        monolithic(flight_core(stop))
        if cg is not None:
            cg.cg_stop()
        return
    if what.startswith("direct"):
        _direct_run(what, stop, fmu_dir, start, cg)
        return
    for name in ("step", "step_multirate"):
        f = getattr(master, name)

        def wrapped(*a, _f=f):
            start()
            return _f(*a)
        setattr(master, name, wrapped)
    term = master.terminate

    def terminate(*a):
        if cg is not None:
            cg.cg_stop()
        return term(*a)
    master.terminate = terminate
    if what.endswith("_master"):
        init = master.initialise

        def initialise(seq, t0):
            init(seq, t0)
            for ins in seq:
                ins._set_c = ins._do_c = ins._get_c = bool
        master.initialise = initialise
    master.simulate(_child_system(what, stop), fmu_dir=fmu_dir)


def _direct_run(what: str, stop: float, fmu_dir, start, cg) -> None:
    """``direct`` (T3) / ``direct_traj3``: the same FMUs' Python slave classes (the wrappers of
    ``fmus/``) instantiated in this interpreter and called directly, Gauss-Seidel, in the
    order and with the value references the master uses (``master.load``): the models and
    the slaves' Python glue, with no ctypes, libffi or pythonfmu C++ layer between. With
    ``cosim`` and ``cosim_master`` it splits a macro step into the master's own Python, the C
    layer (cosim - direct - the master's part, about) and the slaves' glue (direct - loop -
    this loop's own Python, about)."""
    import importlib

    s = _child_system("traj3" if what == "direct_traj3" else "cosim", stop)
    seq = master.load(s, fmu_dir, {})
    slaves = []
    for ins in seq:
        mod = (Path(ins.unzip_dir) / "resources" / "slavemodule.txt").read_text().split()[0]
        cls = getattr(importlib.import_module(f"flexfmu.fmu.wrappers.{mod}"),
                      ins.md.coSimulation.modelIdentifier)
        sl = cls(instance_name=ins.name, resources=str(Path(ins.unzip_dir) / "resources"))
        sl.setup_experiment(s.start, s.stop, None)
        sl.enter_initialization_mode()
        for k, v in s.components[ins.name].parameters.items():
            var = ins.vars[k]
            {"Boolean": sl.set_boolean, "String": sl.set_string}.get(var.type, sl.set_real)(
                [var.valueReference], [v if var.type in ("Boolean", "String") else float(v)])
        slaves.append(sl)
    flat = seq[0].flat
    plan = [(sl, [ins.vars[n].valueReference for n in ins.in_names],
             [ins.vars[n].valueReference for n in ins.out_names], ins._gather, ins.lo, ins.hi)
            for ins, sl in zip(seq, slaves)]
    for k, (sl, ivr, ovr, gather, lo, hi) in enumerate(plan):     # initialisation, as master's
        if ivr and all(seq[i].has_values for i, _ in seq[k].in_src):
            sl.set_real(ivr, list(gather(flat)))
        sl.exit_initialization_mode()
        flat[lo:hi] = sl.get_real(ovr)
        seq[k].has_values = True
    for sl, ivr, ovr, gather, lo, hi in plan:
        if ivr:
            sl.set_real(ivr, list(gather(flat)))
        flat[lo:hi] = sl.get_real(ovr)
    h, t0 = s.step, s.start
    for n in range(int(round((s.stop - s.start) / h))):
        start()
        t = t0 + n * h
        for sl, ivr, ovr, gather, lo, hi in plan:
            if ivr:
                sl.set_real(ivr, list(gather(flat)))
            sl.do_step(t, h)
            if ovr:
                flat[lo:hi] = sl.get_real(ovr)
    if cg is not None:
        cg.cg_stop()
    return seq, flat


def instructions_per_step(fmu_dir, stops=(0.02, 0.12),
                          kinds=("cosim", "loop", "traj3", "cosim_master", "traj3_master")) -> dict:
    """Machine instructions per macro step of (a)'s co-simulation and loop, of ``flexfmu run
    traj3``'s system (8 FMUs with the arm sensors and readouts), and of the master's own Python
    in each co-simulation (``*_master``: the FMI calls replaced by ``bool``), and, with
    ``kinds`` naming them, of the same FMUs' slave classes called directly in Python
    (``direct``, ``direct_traj3``: :func:`_direct_run`, no C layer), counted by
    valgrind (callgrind) over the stepping only: callgrind starts with instrumentation off
    and a two-function C library of its client requests (built here with gcc) switches it on
    at the first macro step and off at ``terminate``; for each kind, two processes running
    ``stops[0]`` and ``stops[1]`` s, their difference over the steps between. A count, not a
    time: it does not depend on the machine's load (about 2 min per kind on a quiet machine).
    Without gcc or valgrind/callgrind.h, the whole processes are counted (imports, loading
    and initialisation cancel in the difference, at 0.2 and 0.6 s)."""
    import re
    import shutil as _sh

    h = flight_core(1.0).step
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        lib = None
        if _sh.which("gcc") and Path("/usr/include/valgrind/callgrind.h").is_file():
            (Path(tmp) / "cgctl.c").write_text(_CGCTL)
            r = subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-o", f"{tmp}/cgctl.so",
                                f"{tmp}/cgctl.c"], capture_output=True, text=True)
            lib = f"{tmp}/cgctl.so" if r.returncode == 0 else None
        if lib is None:
            stops = (0.2, 0.6)
            kinds = tuple(k for k in kinds if not k.endswith("_master"))
            print("bench_cosim: no gcc or valgrind/callgrind.h: counting whole processes",
                  file=sys.stderr)
        n = int(round((stops[1] - stops[0]) / h))
        out["steps"] = n
        out["counted"] = "stepping only" if lib else "whole processes"
        for what in kinds:
            counts = []
            for stop in stops:
                cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/cg.out"]
                cmd += ["--instr-atstart=no"] if lib else []
                cmd += [sys.executable, str(Path(__file__).resolve()), "--child-run", what, str(stop),
                        "--fmu-dir", str(fmu_dir)] + (["--cgctl", lib] if lib else [])
                r = subprocess.run(cmd, capture_output=True, text=True)
                m = re.search(r"(?:Collected :|refs:)\s+([\d,]+)", r.stderr)
                if r.returncode != 0 or m is None:
                    sys.exit(f"bench_cosim: valgrind {what} {stop} s failed: {r.stderr.strip()[-300:]}")
                counts.append(int(m.group(1).replace(",", "")))
            out[f"{what}_instructions_per_step"] = (counts[1] - counts[0]) / n
    if "cosim_instructions_per_step" in out and "loop_instructions_per_step" in out:
        out["ratio_cosim_over_loop"] = out["cosim_instructions_per_step"] / out["loop_instructions_per_step"]
    return out


def md5s(fmu_dir) -> dict:
    """MD5 of every recorded column (``time`` first, each as float64 bytes, in the record's
    order) of (a)'s co-simulation over 10 s and of ``flexfmu run traj3``'s system (8 FMUs with
    the arm sensors) over 3 s, Gauss-Seidel and Jacobi: (number of columns, MD5). Equal MD5s
    before and after a change to the master or the FMUs' glue: the same results bit for bit."""
    import hashlib

    def digest(res):
        m = hashlib.md5()
        for k in res.columns:
            m.update(np.ascontiguousarray(res.columns[k], dtype=np.float64).tobytes())
        return [len(res.columns), m.hexdigest()]
    out = {"a_10s": digest(master.simulate(flight_core(10.0), fmu_dir=fmu_dir))}
    for alg in ("gauss-seidel", "jacobi"):
        s = scenario.configure("traj3", scenario.Options(stop=3.0, algorithm=alg))
        out[f"traj3_3s_{alg}"] = digest(master.simulate(s, fmu_dir=fmu_dir))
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
    ap.add_argument("--kinds", help="--instructions: which counts, comma-separated (default "
                                    "cosim,loop,traj3,cosim_master,traj3_master)")
    ap.add_argument("--md5", action="store_true",
                    help="only print the MD5 of the recorded columns of (a) (10 s) and traj3 (3 s, "
                         "Gauss-Seidel and Jacobi)")
    ap.add_argument("--child-run", nargs=2, metavar=("WHAT", "STOP"), help=argparse.SUPPRESS)
    ap.add_argument("--cgctl", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child_run:
        child_run(args.child_run[0], float(args.child_run[1]), args.fmu_dir, args.cgctl)
        return 0
    if args.md5:
        build_all(args.fmu_dir)
        print(json.dumps(md5s(args.fmu_dir)))
        return 0
    if args.instructions:
        build_all(args.fmu_dir)
        kw = {"kinds": tuple(args.kinds.split(","))} if args.kinds else {}
        print(json.dumps(instructions_per_step(args.fmu_dir, **kw), indent=1))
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
            r["c"]["split_traj3"] = bench_step_split(0.3 if q else 10.0, args.fmu_dir, scenario.configure(
                "traj3", scenario.Options(stop=0.3 if q else 10.0)))
            print(split_table(r["c"]["split"]) + "\n\n" + split_table(r["c"]["split_traj3"]) + "\n")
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
