"""The bench diagnosis on records made elsewhere: a confusion table truth x answer, with
precision and recall per cause. Prints, asserts nothing (the asserts are in
``tests/test_diagnose_precision.py``, whose generator this uses: effects in forms other than
the candidates' and ``tests/independent_bench.py``'s, two bridge conventions, the thesis rig's
noise and gains 1 and 50).

    python benchmarks/bench_diagnose_causes.py [--only singles|pairs] [--seeds 0] [--json F]

A record's answer is the set of named causes (``none`` and ``unexplained`` name none). Per
cause: precision = records where it was named and is there / records where it was named;
recall = records where it was named and is there / records where it is there. "Wrong" counts
records with any named cause that is not there (the precision the issue asks for: at most 1 in
24 singles, 1 in 8 pairs).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CAUSES = ["gain", "offset_drift", "delay", "nonlinearity", "hysteresis", "creep", "resonance"]


def confusion(rows, title):
    """Print truth x answer (each named cause, or none) and precision/recall per cause."""
    cols = CAUSES + ["(none)"]
    table = {c: {k: 0 for k in cols} for c in CAUSES + ["(none)"]}
    for r in rows:
        truths = sorted(r["truth"]) or ["(none)"]
        named = sorted(r["named"]) or ["(none)"]
        for t in truths:
            for a in named:
                table[t][a] += 1
    print(f"\n{title}: rows truth, columns answer (a record counts once per true x named cause)")
    print(f"{'':14s}" + "".join(f"{c[:12]:>13s}" for c in cols))
    for t in CAUSES + ["(none)"]:
        if any(table[t].values()):
            print(f"{t[:14]:14s}" + "".join(f"{table[t][a]:13d}" for a in cols))
    print(f"{'cause':14s}{'precision':>11s}{'recall':>9s}{'named':>7s}{'there':>7s}")
    for c in CAUSES:
        named = sum(c in r["named"] for r in rows)
        there = sum(c in r["truth"] for r in rows)
        hit = sum(c in r["named"] and c in r["truth"] for r in rows)
        if named or there:
            p = f"{hit / named:.2f}" if named else "  -"
            rc = f"{hit / there:.2f}" if there else "  -"
            print(f"{c:14s}{p:>11s}{rc:>9s}{named:7d}{there:7d}")
    wrong = sum(bool(r["named"] - r["truth"]) for r in rows)
    exact = sum(r["named"] == r["truth"] for r in rows)
    print(f"{title}: {exact}/{len(rows)} exactly right, {wrong}/{len(rows)} with a cause that is not there; "
          f"median held-out gain on effect records "
          f"{float(np.median([r['gain'] for r in rows if r['truth']] or [float('nan')])):.3f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", choices=["singles", "pairs"])
    ap.add_argument("--seeds", default="0", help="comma-separated seeds (one set of records each)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "tests"))
    import test_diagnose_precision as gen

    from flexfmu.diagnosis.api import fit
    from flexfmu.sensing.measurement import read
    groups = {"singles": gen.SINGLES, "pairs": gen.PAIRS}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, specs in groups.items():
            if args.only and name != args.only:
                continue
            rows = []
            for seed in (int(s) for s in args.seeds.split(",")):
                for spec in specs:
                    csv, truth = gen.make(Path(tmp), spec, seed=seed)
                    t0 = time.perf_counter()
                    j = fit(read(csv)).as_json()
                    named = set() if j["cause"] in ("none", "unexplained") else set(j["cause"].split("+"))
                    rows.append({"record": spec[0], "seed": seed, "truth": truth, "named": named,
                                 "cause": j["cause"], "gain": j["gain"],
                                 "calibration": j.get("calibration", {}).get("sensitivity"),
                                 "seconds": time.perf_counter() - t0})
                    flag = "ok" if named == truth else ("WRONG" if named - truth else "missed")
                    print(f"{spec[0]:24s} seed {seed}: truth {'+'.join(sorted(truth)) or 'none':24s} -> "
                          f"{j['cause']:24s} gain {j['gain']:.3f} sensitivity "
                          f"{rows[-1]['calibration']:.4f} {flag} ({rows[-1]['seconds']:.1f} s)", flush=True)
            confusion(rows, name)
            out[name] = rows
    if args.json:
        args.json.write_text(json.dumps({k: [{**r, "truth": sorted(r["truth"]), "named": sorted(r["named"])}
                                             for r in v] for k, v in out.items()}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
