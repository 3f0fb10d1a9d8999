"""Benchmark: time to diagnose a bench record. Prints times and ratios, asserts nothing.

A record of ``--length`` seconds at ``--rate`` Hz (default 60 s at 1 kHz) with a
creep effect on the thesis' stair is made with the library chain, written in the measured-data
format, and diagnosed like ``flexfmu diagnose`` does: read, vectorised fits of every candidate,
baseline and extended co-simulation through the FMUs, plots and report. Each phase is timed.

    python benchmarks/bench_diagnose.py            # 60 s at 1 kHz
    python benchmarks/bench_diagnose.py --quick    # 10 s at 500 Hz (CI smoke size)
    python benchmarks/bench_diagnose.py --length 160 --rate 10000   # 1.6 M samples
    python benchmarks/bench_diagnose.py --pair     # hysteresis + creep: the pair search runs in full
    python benchmarks/bench_diagnose.py --pair --kfold-cost   # also: the share of the fit time
                                                              # spent in the blocked 5-fold refits

It also prints the time per record second and per sample: a long, fast record is decimated to
the rig's bandwidth (``flexfmu.diagnosis.bench.rule.decimate``), so the time follows the record's
length, not the logger's rate.

Pairs are considered in every run; they are fitted only when the best single cause leaves more
than the significance threshold (the creep record: it does not).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--length", type=float, default=60.0, help="record length [s] (default 60)")
    ap.add_argument("--rate", type=float, default=1000.0, help="sample rate [Hz] (default 1000)")
    ap.add_argument("--quick", action="store_true", help="10 s at 500 Hz")
    ap.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    ap.add_argument("--pair", action="store_true",
                    help="hysteresis and creep in the record (the pair search runs in full)")
    ap.add_argument("--kfold-cost", action="store_true",
                    help="time the blocked 5-fold refits (rule.refit) inside the diagnosis: every physical "
                         "single candidate and every physical pair tried is ranked on them")
    args = ap.parse_args(argv)
    if args.quick:
        args.length, args.rate = 10.0, 500.0
    from flexfmu.diagnosis.bench import rule as D
    from flexfmu.diagnosis import report
    from flexfmu.diagnosis.bench.candidates import BenchChain, Config
    from flexfmu.diagnosis.residuals import diagnostics
    from flexfmu.fmu.build import build_all
    from flexfmu.sensing import beam
    from flexfmu.sensing import rig as bench
    from flexfmu.sensing.measurement import read, write_bench

    build_all()                                  # FMU builds are not part of the diagnosis time
    t = np.arange(int(args.length * args.rate) + 1) / args.rate
    f = bench.stair(t, dwell=min(5.0, args.length / 11))
    truth = Config(sensor_variant="creep", sensor={"creep_amplitude": 0.04, "creep_tau": 2.5})
    if args.pair:
        truth = Config(sensor_variant="hysteresis_creep",
                       sensor={"creep_amplitude": 0.04, "creep_tau": 2.5, "hysteresis_fraction": 0.1,
                               "hysteresis_span": 0.2})
    y = BenchChain(t, f, beam.PRESETS["design2"]).voltage(truth)
    y = y + np.random.default_rng(0).standard_normal(t.size) * 5.75e-6
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        csv = write_bench(tmp, "bench_record", t, f, y)
        refits = RefitTimer(D) if args.kfold_cost else None
        c0 = time.process_time()
        t0 = time.perf_counter()
        m = read(csv)
        t1 = time.perf_counter()
        d = D.diagnose(m)
        m = d.measurement                        # decimated if the record is long and fast
        t2 = time.perf_counter()
        from flexfmu.diagnosis import replay
        sb, se = D.write_systems(d, Path(tmp))
        fb = replay.run(sb, d.grid, "voltage")
        fe = replay.run(se, d.grid, "voltage")
        t3 = time.perf_counter()
        diag = diagnostics(m.t, m.u, m.y, fb, noise_rms=d.noise, y_ext=fe)
        t3d = time.perf_counter()
        pngs = report.plot_residuals(m.t, m.u, m.y, fb, fe, Path(tmp), "force", "voltage", diag)
        report.write_report(Path(tmp) / "report.md", d.as_json(), diag, pngs, m.name)
        t4 = time.perf_counter()
        c4 = time.process_time()
    kfold = refits.result(d) if refits else None
    out = {"samples": int(t.size), "length_s": args.length, "rate_hz": args.rate, "cause": d.cause,
           "read_s": t1 - t0, "fit_s": t2 - t1, "fmu_runs_s": t3 - t2, "report_s": t4 - t3, "total_s": t4 - t0,
           "residuals_s": t3d - t3, "cpu_s": c4 - c0,
           "fmu_steps": int(d.grid.t.size - 1), "decimation": d.extras.get("decimation"), "machine": f"{platform.processor() or platform.machine()}, "
           f"{os.cpu_count()} cpus, Python {platform.python_version()}"}
    print(f"diagnose a {args.length:g} s record at {args.rate:g} Hz ({t.size} samples) -> {d.cause}")
    for k in ("read_s", "fit_s", "fmu_runs_s", "report_s", "total_s"):
        print(f"  {k[:-2]:>9s}: {out[k]:7.2f} s   ({out[k] / out['total_s']:.0%})")
    print(f"  CPU of this process over the total: {out['cpu_s']:.2f} s (a wall time on a loaded machine "
          f"is mostly the load's)")
    print(f"  FMU co-simulation: 2 runs x {out['fmu_steps']} steps x 4 FMUs, "
          f"{out['fmu_runs_s'] / (2 * out['fmu_steps']) * 1e6:.0f} us per macro step")
    print(f"  residual diagnostics (part of report): {out['residuals_s']:.2f} s "
          f"(target under 1 s on one core -> ratio {out['residuals_s']:.2f})")
    aim = 30.0 if args.pair else 60.0       # a 60 s, 1 kHz record with pairs: under 30 s
    print(f"  target: under {aim:.0f} s on this 2-core machine -> ratio total / {aim:.0f} s = "
          f"{out['total_s'] / aim:.2f}")
    out["s_per_record_second"] = out["total_s"] / args.length
    out["us_per_sample"] = out["total_s"] / t.size * 1e6
    dec = out["decimation"]
    print(f"  time per record: {out['s_per_record_second']:.3f} s per record second, "
          f"{out['us_per_sample']:.1f} us per sample "
          + (f"(decimated x{dec['factor']} to {dec['rate_used_hz']:g} Hz, {dec['samples_used']} samples: "
             f"the rig's bandwidth)" if dec else "(not decimated: at most "
             f"{D.DECIMATE_SAMPLES} samples or {2 * D.DECIMATE_RATE:g} Hz)"))
    if kfold:
        out["kfold_cost"] = kfold
        print(f"  blocked {kfold['k']}-fold refits inside the fit (the ranking of every candidate): "
              f"{kfold['refits']} refits, {kfold['total_s']:.2f} s of the fit time of {out['fit_s']:.2f} s "
              f"(ratio {kfold['total_s'] / out['fit_s']:.2f})")
        for c, v in kfold["per_candidate_s"].items():
            print(f"    {c:>28s}: {v:6.2f} s")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


class RefitTimer:
    """Wraps ``rule.refit`` (every fold refit of the diagnosis goes through it) and times each call,
    per candidate (its spec keys: "creep", "output_map+hysteresis", "hysteresis+creep", ...)."""

    def __init__(self, D):
        self.D, self.inner, self.per, self.calls = D, D.refit, {}, 0

        def timed(chain, y, train, parts, *a, **kw):
            t0 = time.perf_counter()
            try:
                return self.inner(chain, y, train, parts, *a, **kw)
            finally:
                key = "+".join(parts)
                self.per[key] = self.per.get(key, 0.0) + time.perf_counter() - t0
                self.calls += 1
        D.refit = timed

    def result(self, d) -> dict:
        self.D.refit = self.inner
        return {"k": int(d.extras.get("ranking_basis", {}).get("k", 5)), "refits": self.calls,
                "per_candidate_s": dict(sorted(self.per.items(), key=lambda kv: -kv[1])),
                "total_s": float(sum(self.per.values()))}


if __name__ == "__main__":
    raise SystemExit(main())
