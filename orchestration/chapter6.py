"""Reproduce thesis chapter 6 on the fmpy co-simulation and write a report.

    python orchestration/chapter6.py --out out/chapter6 [--quick] [--workers N]

Runs T1-T3 with the rigid and the flexible airframe, reports the hover
thrust sum, the largest position and thrust differences flexible vs rigid,
bisects the lowest K (c = 0.606) and the lowest c (K = 83.9) at which T3
still converges, fits the thrust-from-joint-angle map of Eqs. 6.2-6.6 on T2
and scores it on T1 and T3, and flies T3 with the damping consistent with
the measured 21.3 Hz and decrement 0.1094 (inconsistency b). Writes
``chapter6.json``, ``report.md`` and PNG plots into the output folder.

The 31 flights (15 with ``--quick``) run on a pool of as many processes as this process may
use cores (``--workers``, default; the sweep's fork server, :func:`flexfmu.sweep.runner.make_pool`),
the other flights first, then the two bisections side by side (each a chain of flights, each
step depending on the one before); a progress bar on stderr counts them. Each flight is the
same deterministic run wherever it runs: ``--workers 1`` (in this process, one after the
other) writes the same numbers.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from flexfmu.analysis import flight_metrics as flight
from flexfmu.analysis import plots
from flexfmu.cosim.scenario import Options, configure, try_run
from flexfmu.errors import SimulationError
from flexfmu.flight.flexible import hover_equilibrium
from flexfmu.flight.params import C_CONSISTENT, C_THESIS, FlexibleParams
from flexfmu.fmu.build import fmu_path
from flexfmu.thesis import K_MEASURED

THESIS = {"hover_thrust_sum_N": 4.5126, "K_min": 0.4, "c_min": 0.18,
          "thrust_map_error_percent": 0.5, "max_position_diff_percent": 0.01,
          "max_thrust_diff_percent": 0.1}


def _fly(job):
    """One flight (in a worker of the pool, or here): ``job`` = (scenario, Options fields);
    returns (result or None, error message or None) as :func:`flexfmu.cosim.scenario.try_run`."""
    name, kw = job
    return try_run(name, Options(**kw))


class Bisection:
    """Smallest value in [lo, hi] with ``ok`` True, assuming ok(hi) and monotonicity; geometric
    bisection (the values span decades), one flight at a time: :meth:`job` is the next flight's
    value (None when done), :meth:`feed` its outcome."""

    def __init__(self, lo, hi, iters, label):
        self.lo, self.hi, self.left, self.label = lo, hi, iters, label
        self.runs = {}

    def job(self):
        if self.left <= 0:
            return None
        return float(np.sqrt(self.lo * self.hi)) if self.lo > 0 else 0.5 * self.hi

    def feed(self, mid, good, res):
        self.runs[mid] = res
        if good:
            self.hi = mid
        else:
            self.lo = mid
        self.left -= 1


def cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:                     # pragma: no cover (not Linux)
        return os.cpu_count() or 1


def fly_all(flights: dict, bisections: dict, workers: int, on_done=None) -> dict:
    """Fly ``flights`` {key: job} and run ``bisections`` {key: (Bisection, value -> job)}; returns
    {key: (result, error)} of the flights. With ``workers`` > 1 on a pool of that many processes
    forked from the sweep's fork server (:func:`flexfmu.sweep.runner.make_pool`), else here, one
    after the other. Every flight is the same deterministic run wherever it runs, so the numbers
    do not depend on ``workers``. The flights go first (so that ``on_done``'s plots are drawn
    here while the bisections fly), then the bisections side by side (each a chain of flights
    that depend on the one before), at most ``workers`` flights at a time; ``on_done(key,
    result)`` is called here as each flight of ``flights`` ends. A progress bar on stderr
    counts the flights."""
    total = len(flights) + sum(b.left for b, _ in bisections.values())
    bar = tqdm(total=total, desc="chapter 6 flights", unit="flight", file=sys.stderr, leave=False)
    queue = list(flights.items())
    done = {}

    def ready():
        """The next (tag, job): a flight if one is left (its plots are then drawn here while the
        bisections fly), else a bisection's next step."""
        if queue:
            k, job = queue.pop(0)
            return ("flight", k, None), job
        for k, (b, make) in bisections.items():
            if k not in busy:
                mid = b.job()
                if mid is not None:
                    busy.add(k)
                    return ("bisection", k, mid), make(mid)
        return None

    def finish(tag, out):
        kind, k, mid = tag
        if kind == "bisection":
            busy.discard(k)
            b = bisections[k][0]
            b.feed(mid, flight.converged(out[0]), out[0])
            bar.set_postfix_str(f"{b.label} {mid:.3g}")
        else:
            done[k] = out
            bar.set_postfix_str(k if isinstance(k, str) else " ".join(k))
            if on_done is not None:
                on_done(k, out)
        bar.update()

    busy: set = set()
    if workers <= 1:
        while (nxt := ready()) is not None:
            finish(nxt[0], _fly(nxt[1]))
        bar.close()
        return done
    from concurrent.futures import FIRST_COMPLETED, wait

    from flexfmu.sweep import runner

    saved = {k: os.environ.get(k) for k in runner.CHILD_ENV}
    os.environ.update(runner.CHILD_ENV)        # one BLAS thread per worker (the sweep's rule)
    ex = runner.make_pool(workers)
    pending = {}
    try:
        while True:
            while len(pending) < workers and (nxt := ready()) is not None:
                pending[ex.submit(_fly, nxt[1])] = nxt[0]
            if not pending:
                break
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                finish(pending.pop(f), f.result())
    finally:
        ex.shutdown(wait=True, cancel_futures=True)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        bar.close()
    return done


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/chapter6"), help="output folder")
    ap.add_argument("--quick", action="store_true", help="fewer bisection steps (smoke test)")
    ap.add_argument("--stop", type=float, default=10.0, help="flight duration [s]")
    ap.add_argument("--workers", type=int, default=None,
                    help="processes for the flights (default: the cores this process may use; "
                         "1: one after the other in this process); the numbers do not depend on it")
    args = ap.parse_args(argv)
    workers = cores() if args.workers is None else args.workers
    if workers < 1:
        ap.error(f"--workers {workers}: give a whole number >= 1")
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    iters = 4 if args.quick else 12
    names = ("traj1", "traj2", "traj3")
    t3 = {"airframe": "flexible", "stop": args.stop}
    flights = {(name, af): (name, {"airframe": af, "stop": args.stop}) for name in names
               for af in ("rigid", "flexible")}
    # inconsistency (b): the damping consistent with 21.3 Hz and decrement 0.1094
    flights["consistent"] = ("traj3", {**t3, "c": C_CONSISTENT})
    bis = {"K": (Bisection(0.05, K_MEASURED, iters, "K bisection"), lambda K: ("traj3", {**t3, "K": K, "c": C_THESIS})),
           "c": (Bisection(1e-5, C_THESIS, iters, "c bisection"), lambda c: ("traj3", {**t3, "K": K_MEASURED, "c": c}))}
    for name in names:                         # the FMUs once, here, before any worker needs them
        for af in ("rigid", "flexible"):
            s = configure(name, Options(airframe=af, stop=args.stop))
            for comp in s.components.values():
                fmu_path(comp.fmu, None, s.base)
    res, summ = {}, {}

    def plot_trajectory(key, got):
        """A trajectory's plots as soon as both its flights are in (while the others fly)."""
        r, err = got
        if key == "consistent":
            return
        if r is None:
            raise SimulationError(f"chapter 6: {key[0]} with the {key[1]} airframe failed: {err}")
        res[key] = r
        name = key[0]
        if (name, "rigid") in res and (name, "flexible") in res:
            f, g = res[name, "flexible"], res[name, "rigid"]
            summ[name] = flight.summary(f, g)
            plots.trajectory_errors({"rigid": g, "flexible": f}, out / f"{name}_errors.png", name)
            plots.flexible_vs_rigid(f, g, out / f"{name}_flexible_vs_rigid.png", name)
            plots.thrust_difference(f, g, out / f"{name}_thrust_difference.png", name)
            plots.thrust_vs_joint_angle(f, out / f"{name}_thrust_vs_joint_angle.png", name)

    got = fly_all(flights, bis, workers, on_done=plot_trajectory)
    summ = {n: summ[n] for n in names}
    f_eq, b_eq = hover_equilibrium(FlexibleParams())
    report = {
        "hover_thrust_sum_N": {"rigid_and_controller": float(res["traj1", "rigid"]["f1"][0]
                                                              + res["traj1", "rigid"]["f2"][0]),
                               "flexible_static_equilibrium": 2 * f_eq,
                               "hover_beta_rad": b_eq, "thesis": THESIS["hover_thrust_sum_N"]},
        "per_trajectory": {n: {k: summ[n][k] for k in (
            "max_abs_position_diff_m", "max_abs_position_diff_percent", "max_abs_thrust_diff_N",
            "max_abs_thrust_diff_percent", "max_abs_error_x_m", "max_abs_error_z_m", "converged",
            "wall_time_s")} for n in summ},
    }

    def t3_ok(**kw):
        r, err = _fly(("traj3", {**t3, **kw}))
        return flight.converged(r), r

    kb, cb = bis["K"][0], bis["c"][0]
    k_min, k_fail, k_runs = kb.hi, kb.lo, kb.runs
    c_min, c_fail, c_runs = cb.hi, cb.lo, cb.runs
    report["stability_T3"] = {
        "K_min_converging_at_c_0.606": k_min, "K_highest_failing": k_fail,
        "c_min_converging_at_K_83.9": c_min, "c_highest_failing": c_fail,
        "thesis": {"K_min": THESIS["K_min"], "c_min": THESIS["c_min"]},
        "note": "converged = within 1 cm of (2, 2) and |phi| < 0.05 rad over the last second; "
                "a run that fails (no hover equilibrium, divergence) counts as not converged",
    }
    plots.stability_runs({f"K = {k_min:.3g}": k_runs.get(k_min) or t3_ok(K=k_min, c=C_THESIS)[1],
                          f"K = {k_fail:.3g} (fails)": k_runs.get(k_fail)},
                         out / "traj3_lowest_K.png", "T3 at the lowest stiffness (Fig. 6.11)")
    plots.stability_runs({f"c = {c_min:.3g}": c_runs.get(c_min) or t3_ok(K=K_MEASURED, c=c_min)[1],
                          f"c = {c_fail:.3g} (fails)": c_runs.get(c_fail)},
                         out / "traj3_lowest_c.png", "T3 at the lowest damping (Fig. 6.12)")

    m = flight.fit_thrust_map(res["traj2", "flexible"])
    scores, curves = {}, {}
    for n in names:
        r = res[n, "flexible"]
        scores[n] = flight.score_thrust_map(m, r)
        f1, f2 = flight.apply_thrust_map(m, r["beta1"], r["beta2"])
        curves[n] = (r.time, flight.rel_percent(f1, r["f1"]), flight.rel_percent(f2, r["f2"]))
    plots.thrust_map_errors(curves, out / "thrust_map_errors.png")
    report["thrust_map"] = {"fitted_on": "traj2", "coefficients": m, "scores": scores,
                            "thesis": {"a": 1.19e3, "b": 5.28e-2, "c": 9.97e3, "d": -1.29e-5,
                                       "max_error_percent": 0.5}}

    rc, err = got["consistent"]
    report["consistent_damping_T3"] = {
        "c": C_CONSISTENT, "converged": flight.converged(rc), "error": err,
        **({} if rc is None else {k: v for k, v in flight.summary(rc, res["traj3", "rigid"]).items()
                                  if k.startswith("max_abs")})}
    if rc is not None:
        plots.stability_runs({f"c = {C_THESIS} (thesis)": res["traj3", "flexible"],
                              f"c = {C_CONSISTENT:.4f} (consistent)": rc},
                             out / "traj3_consistent_damping.png", "T3 with the thesis and the consistent damping")
    (out / "chapter6.json").write_text(json.dumps(report, indent=2))
    (out / "report.md").write_text(_markdown(report))
    print(_markdown(report))
    return 0


def _markdown(r):
    h = r["hover_thrust_sum_N"]
    lines = ["# Thesis chapter 6 on the flexfmu co-simulation", "",
             "| quantity | flexfmu | thesis |", "|---|---|---|",
             f"| hover thrust sum, rigid / controller [N] | {h['rigid_and_controller']:.4f} | 4.5126 |",
             f"| hover thrust sum, flexible equilibrium [N] | {h['flexible_static_equilibrium']:.7f} | - |"]
    for n, s in r["per_trajectory"].items():
        lines.append(f"| {n}: max position diff flexible vs rigid x / z [%] | "
                     f"{s['max_abs_position_diff_percent']['x']:.2e} / "
                     f"{s['max_abs_position_diff_percent']['z']:.2e} | <= 0.01 |")
        lines.append(f"| {n}: max thrust diff flexible vs rigid f1 / f2 [%] | "
                     f"{s['max_abs_thrust_diff_percent']['f1']:.2e} / "
                     f"{s['max_abs_thrust_diff_percent']['f2']:.2e} | <= 0.1 (T1 3e-4) |")
    st = r["stability_T3"]
    lines += [f"| T3 lowest converging K at c = 0.606 [N m/rad] | {st['K_min_converging_at_c_0.606']:.3g}"
              f" (fails at {st['K_highest_failing']:.3g}) | 0.4 |",
              f"| T3 lowest converging c at K = 83.9 [N m s/rad] | {st['c_min_converging_at_K_83.9']:.3g}"
              f" (fails at {st['c_highest_failing']:.3g}) | 0.18 |"]
    for n, s in r["thrust_map"]["scores"].items():
        lines.append(f"| thrust map (Eqs. 6.2-6.6, fitted on T2) max error on {n} [%] | "
                     f"{s['max_error_percent']:.3g} | 0.5 |")
    cd = r["consistent_damping_T3"]
    lines += [f"| T3 with consistent c = {cd['c']:.4f} converges | {cd['converged']} | - |", "",
              "Coefficients of the thrust map: " + ", ".join(
                  f"{k} = {v:.4g}" for k, v in r["thrust_map"]["coefficients"].items()), ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
