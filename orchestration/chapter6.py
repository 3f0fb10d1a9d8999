"""Reproduce thesis chapter 6 on the fmpy co-simulation and write a report.

    python orchestration/chapter6.py --out out/chapter6 [--quick]

Runs T1-T3 with the rigid and the flexible airframe, reports the hover
thrust sum, the largest position and thrust differences flexible vs rigid,
bisects the lowest K (c = 0.606) and the lowest c (K = 83.9) at which T3
still converges, fits the thrust-from-joint-angle map of Eqs. 6.2-6.6 on T2
and scores it on T1 and T3, and flies T3 with the damping consistent with
the measured 21.3 Hz and decrement 0.1094 (inconsistency b). Writes
``chapter6.json``, ``report.md`` and PNG plots into the output folder.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from flexfmu.analysis import flight_metrics as flight
from flexfmu.analysis import plots
from flexfmu.cosim.scenario import Options, run, try_run
from flexfmu.flight.flexible import hover_equilibrium
from flexfmu.flight.params import C_CONSISTENT, C_THESIS, FlexibleParams
from flexfmu.thesis import K_MEASURED

THESIS = {"hover_thrust_sum_N": 4.5126, "K_min": 0.4, "c_min": 0.18,
          "thrust_map_error_percent": 0.5, "max_position_diff_percent": 0.01,
          "max_thrust_diff_percent": 0.1}


def bisect(ok, lo, hi, iters, label):
    """Smallest value in [lo, hi] with ok(value) True, assuming ok(hi) and
    monotonicity; geometric bisection (the values span decades)."""
    bar = tqdm(total=iters, desc=label, file=sys.stderr, leave=False)
    runs = {}
    for _ in range(iters):
        mid = float(np.sqrt(lo * hi)) if lo > 0 else 0.5 * hi
        good, res = ok(mid)
        runs[mid] = res
        if good:
            hi = mid
        else:
            lo = mid
        bar.update()
    bar.close()
    return hi, lo, runs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/chapter6"), help="output folder")
    ap.add_argument("--quick", action="store_true", help="fewer bisection steps (smoke test)")
    ap.add_argument("--stop", type=float, default=10.0, help="flight duration [s]")
    args = ap.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    iters = 4 if args.quick else 12
    res, summ = {}, {}
    for name in ("traj1", "traj2", "traj3"):
        for af in ("rigid", "flexible"):
            res[name, af] = run(name, Options(airframe=af, stop=args.stop))
        summ[name] = flight.summary(res[name, "flexible"], res[name, "rigid"])
        f, g = res[name, "flexible"], res[name, "rigid"]
        plots.trajectory_errors({"rigid": g, "flexible": f}, out / f"{name}_errors.png", name)
        plots.flexible_vs_rigid(f, g, out / f"{name}_flexible_vs_rigid.png", name)
        plots.thrust_difference(f, g, out / f"{name}_thrust_difference.png", name)
        plots.thrust_vs_joint_angle(f, out / f"{name}_thrust_vs_joint_angle.png", name)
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
        r, err = try_run("traj3", Options(airframe="flexible", stop=args.stop, **kw))
        return flight.converged(r), r

    k_min, k_fail, k_runs = bisect(lambda K: t3_ok(K=K, c=C_THESIS), 0.05, K_MEASURED, iters, "K bisection")
    c_min, c_fail, c_runs = bisect(lambda c: t3_ok(K=K_MEASURED, c=c), 1e-5, C_THESIS, iters, "c bisection")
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
    for n in ("traj1", "traj2", "traj3"):
        r = res[n, "flexible"]
        scores[n] = flight.score_thrust_map(m, r)
        f1, f2 = flight.apply_thrust_map(m, r["beta1"], r["beta2"])
        curves[n] = (r.time, flight.rel_percent(f1, r["f1"]), flight.rel_percent(f2, r["f2"]))
    plots.thrust_map_errors(curves, out / "thrust_map_errors.png")
    report["thrust_map"] = {"fitted_on": "traj2", "coefficients": m, "scores": scores,
                            "thesis": {"a": 1.19e3, "b": 5.28e-2, "c": 9.97e3, "d": -1.29e-5,
                                       "max_error_percent": 0.5}}

    # inconsistency (b): the damping consistent with 21.3 Hz and decrement 0.1094
    rc, err = try_run("traj3", Options(airframe="flexible", stop=args.stop, c=C_CONSISTENT))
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
