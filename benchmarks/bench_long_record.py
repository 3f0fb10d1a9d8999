"""Benchmark: ``flexfmu diagnose`` of a 27-minute bench record at 1 kHz.

The record (1 620 001 rows, about 59 MB of CSV) repeats the 60 s thesis stair of
``benchmarks/bench_diagnose.py`` (creep on the stair, the library chain, the quiet record's
noise) 27 times; its first 60 s are also written as a record of their own. Both are diagnosed
as ``flexfmu diagnose`` does (a subprocess, progress on stderr), timed, and their verdicts
compared. Prints the times, the ratio to the 90 s aim and whether the verdicts agree; asserts
nothing.

    python benchmarks/bench_long_record.py                 # 27 min at 1 kHz
    python benchmarks/bench_long_record.py --minutes 5     # a shorter one
    python benchmarks/bench_long_record.py --read-only     # only the CSV reader, old and new
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def make(tmp: Path, minutes: float, rate: float = 1000.0):
    from flexfmu.diagnosis.bench.candidates import BenchChain, Config
    from flexfmu.sensing import beam
    from flexfmu.sensing import rig as bench
    from flexfmu.sensing.measurement import write_bench
    t60 = np.arange(int(60 * rate)) / rate
    f60 = bench.stair(t60, dwell=5.0)
    n = int(minutes * 60 * rate) + 1
    t = np.arange(n) / rate
    f = np.resize(f60, n)
    truth = Config(sensor_variant="creep", sensor={"creep_amplitude": 0.04, "creep_tau": 2.5})
    y = BenchChain(t, f, beam.PRESETS["design2"]).voltage(truth)
    y = y + np.random.default_rng(0).standard_normal(n) * 5.75e-6
    k = int(60 * rate) + 1
    return write_bench(tmp, "long", t, f, y), write_bench(tmp, "first60", t[:k], f[:k], y[:k])


def diagnose(csv: Path, out: Path) -> tuple[float, dict, str]:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "flexfmu.cli", "diagnose", str(csv), "--out", str(out)],
                       capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if p.returncode:
        raise SystemExit(f"diagnose {csv.name} failed: {p.stderr.strip().splitlines()[-1:]}")
    return dt, json.loads((out / "diagnosis.json").read_text()), p.stderr


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=27.0)
    ap.add_argument("--read-only", action="store_true")
    args = ap.parse_args(argv)
    from flexfmu.fmu.build import build_all
    from flexfmu.sensing.measurement import read
    build_all()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        long, first = make(tmp, args.minutes)
        print(f"made {long.name}: {sum(1 for _ in open(long)) - 1} rows, {long.stat().st_size / 1e6:.1f} MB "
              f"in {time.perf_counter() - t0:.1f} s; load {os.getloadavg()[0]:.2f}", flush=True)
        t0 = time.perf_counter()
        read(long)
        print(f"read: {time.perf_counter() - t0:.2f} s", flush=True)
        if args.read_only:
            return 0
        t_f, j_f, _ = diagnose(first, tmp / "o60")
        print(f"first 60 s: {t_f:.1f} s -> {j_f['cause']} (gain {j_f.get('gain', float('nan')):.3f})", flush=True)
        t_l, j_l, err = diagnose(long, tmp / "olong")
        print(f"{args.minutes:g} min: {t_l:.1f} s -> {j_l['cause']} (gain {j_l.get('gain', float('nan')):.3f}); "
              f"ratio to the 90 s aim {t_l / 90:.2f}; verdict the same as on the first 60 s: "
              f"{j_l['cause'] == j_f['cause']}; load {os.getloadavg()[0]:.2f}")
        print("stderr stages:", [ln for ln in err.splitlines() if ln.startswith("flexfmu:")][:12])
        for k in ("subset", "decimation"):
            if k in j_l:
                print(f"{k}: {j_l[k]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
