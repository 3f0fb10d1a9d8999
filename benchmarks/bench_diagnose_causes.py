"""Hit rates of `diagnose` on independent-generator records (issue 10 items 2-4). Prints, asserts nothing.

Every single cause (gain, offset_drift, delay, nonlinearity, hysteresis, creep), every pair a bench
profile can show (hysteresis+creep on the stair, gain+delay on the sweep, offset_drift+hysteresis
on the sine, nonlinearity+creep on the stair) and three unexplained records (a 3.7 Hz
disturbance, a dead band, a rate-dependent loop), each at ``--seeds`` random parameters (odd
seeds at 1e-3 noise, even ones at 3e-3, of the span), at gain 1 (5 V) and gain 50 (2 V), from
``tests/independent_bench.py`` (200 Hz). A pair counts as right in either order.

    python benchmarks/bench_diagnose_causes.py              # 3 seeds
    python benchmarks/bench_diagnose_causes.py --seeds 1,2,3,4 --json out.json
    python benchmarks/bench_diagnose_causes.py --only pairs       # or singles, unexplained, a cause
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SINGLES = ["gain", "offset_drift", "delay", "nonlinearity", "hysteresis", "creep"]
PAIRS = ["hysteresis+creep", "gain+delay", "offset_drift+hysteresis", "nonlinearity+creep"]
UNEXPLAINED = ["periodic", "dead_band", "rate"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--verbose", action="store_true", help="print the pair search of each record")
    ap.add_argument("--only", help="singles, pairs, unexplained, or comma-separated record names "
                    "(e.g. hysteresis+creep)")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "tests"))
    import independent_bench as ib

    from flexfmu.diagnosis.api import fit as diagnose
    from flexfmu.sensing.measurement import read
    groups = {"singles": SINGLES, "pairs": PAIRS, "unexplained": UNEXPLAINED}
    wanted = SINGLES + PAIRS + UNEXPLAINED
    if args.only:
        wanted = [w for k in args.only.split(",") for w in groups.get(k, [k])]
        unknown = [w for w in wanted if w not in SINGLES + PAIRS + UNEXPLAINED]
        if unknown:
            ap.error(f"--only: unknown record {unknown[0]!r}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for want in wanted:
            causes = want.split("+")
            for seed in (int(s) for s in args.seeds.split(",")):
                for setup in (1, 50):
                    csv, _ = ib.make_record(Path(tmp), f"{want}_{seed}_{setup}".replace("+", "_"), causes,
                                            setup=setup, seed=seed, noise_rel=1e-3 if seed % 2 else 3e-3)
                    j = diagnose(read(csv)).as_json()
                    if want in UNEXPLAINED:
                        ok = j["cause"] == "unexplained"
                    else:
                        ok = set(j["cause"].split("+")) == set(causes) and j["cause"].count("+") == want.count("+")
                    rows.append({"want": want, "seed": seed, "setup": setup, "got": j["cause"], "ok": ok,
                                 "gain": j["gain"]})
                    print(f"{want:24s} seed {seed} gain {setup:2d}: {j['cause']:24s} held-out gain "
                          f"{j['gain']:.3f} {'ok' if ok else 'WRONG'}", flush=True)
                    if args.verbose:
                        print(f"    best single {j.get('best_single')}, signatures "
                              f"{ {k: j['signatures'].get(k) for k in ('prefer', 'banned', 'relaxing')} }, "
                              f"pairs tried {(j.get('pair_search') or {}).get('tried')}", flush=True)
    for name, group in (("single", SINGLES), ("pair", PAIRS), ("unexplained", UNEXPLAINED)):
        sel = [r for r in rows if r["want"] in group]
        if not sel:
            continue
        wrong = sum(not r["ok"] for r in sel)
        print(f"{name:12s}: {len(sel) - wrong}/{len(sel)} right")
    gains = [r["gain"] for r in rows if r["want"] not in UNEXPLAINED]
    if gains:
        print(f"median held-out gain on effect records: {float(np.median(gains)):.3f}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
