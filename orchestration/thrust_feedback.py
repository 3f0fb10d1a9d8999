"""Thrust feedback in flight: T3 with and without the inner loop on the observed thrust.

    python orchestration/thrust_feedback.py --out out/thrust-feedback [--stop 10] [--jobs 2]

Flies ``traj3_observer`` with the Controller (open loop on thrust) and with the
ControllerThrustFeedback (PI on f_hat from the ThrustObserver, flexfmu.flight.thrust_feedback),
nominal and under three rotor faults (RotorsEffects): the left rotor 15 % weak, motor lag
0.08 s, ground effect at a take-off from 5 cm, and all three at once. Reports the peak and rms position error,
the peak-error ratio (without / with) and the excess over the nominal peak. Goal: >= 3x less
peak error under each fault, nominal no worse than 10 % above the open-loop nominal. Writes
``thrust_feedback.json``, ``report.md`` and ``<fault>_position_error.png``.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

FAULTS = ("nominal", "weak", "lag", "ground", "all")
LABELS = {"nominal": "nominal", "weak": "left rotor 15 % weak", "lag": "motor lag 0.08 s",
          "ground": "ground effect, take-off from 5 cm",
          "all": "all three (weak rotor, motor lag, ground effect at take-off)"}


def fly(args):
    fault, feedback, stop = args
    import flexfmu
    from flexfmu.analysis import observer
    r = flexfmu.simulate(observer.flight_system(3, fault, feedback, stop=stop))
    e = np.hypot(np.asarray(r["x"]) - r["x_ref"], np.asarray(r["z"]) - r["z_ref"])
    return fault, feedback, np.asarray(r.time), e, observer.position_error(r)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/thrust-feedback"))
    ap.add_argument("--stop", type=float, default=10.0, help="flight duration [s]")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    from flexfmu.fmu.build import build_all
    build_all()
    a.out.mkdir(parents=True, exist_ok=True)
    jobs = [(f, fb, a.stop) for f in FAULTS for fb in (False, True)]
    with ProcessPoolExecutor(a.jobs, mp_context=multiprocessing.get_context("spawn")) as ex:
        runs = {(f, fb): (t, e, pe) for f, fb, t, e, pe in ex.map(fly, jobs)}
    from flexfmu.plotting import pyplot
    plt = pyplot()
    nominal = runs["nominal", False][2]["peak_m"]
    report, rows = {"open_loop_nominal_peak_m": nominal, "faults": {}}, []
    for f in FAULTS:
        (t0, e0, p0), (t1, e1, p1) = runs[f, False], runs[f, True]
        d = {"without": p0, "with": p1, "peak_ratio": p0["peak_m"] / p1["peak_m"],
             "excess_over_nominal_without_m": p0["peak_m"] - nominal,
             "excess_over_nominal_with_m": p1["peak_m"] - nominal}
        d["goal_met"] = (p1["peak_m"] <= 1.1 * nominal) if f == "nominal" else d["peak_ratio"] >= 3.0
        report["faults"][f] = d
        rows.append(f"| {LABELS[f]} | {p0['peak_m'] * 1e3:.1f} | {p1['peak_m'] * 1e3:.1f} | {d['peak_ratio']:.1f} "
                    f"| {p0['rms_m'] * 1e3:.1f} | {p1['rms_m'] * 1e3:.1f} "
                    f"| {d['excess_over_nominal_without_m'] * 1e3:.1f} | {d['excess_over_nominal_with_m'] * 1e3:.1f} "
                    f"| {'yes' if d['goal_met'] else 'no'} |")
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t0, e0 * 1e3, "C3", label="without thrust feedback")
        ax.plot(t1, e1 * 1e3, "C0", label="with thrust feedback")
        ax.set_xlabel("t [s]"), ax.set_ylabel("position error [mm]"), ax.set_title(f"T3, {LABELS[f]}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(a.out / f"{f}_position_error.png", dpi=120)
        plt.close(fig)
    (a.out / "thrust_feedback.json").write_text(json.dumps(report, indent=2))
    md = ["| T3 | peak error without [mm] | with [mm] | ratio | rms without [mm] | rms with [mm] "
          "| peak excess over nominal without [mm] | with [mm] | goal |",
          "|---|---|---|---|---|---|---|---|---|", *rows, "",
          "goal: >= 3x less peak error under each fault; nominal with feedback <= 1.1x nominal without"]
    (a.out / "report.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
