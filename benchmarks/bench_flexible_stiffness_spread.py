"""Spread of the fitted hinge stiffness from noise alone. Prints, asserts nothing.

One dithered flight of the independent flexible simulator in ``tests/test_flight_diagnosis.py``
(K = 0.6 x 83.9, the test's soft flight), recorded ``--seeds`` times with fresh noise of the
recorder's levels and diagnosed each time: the cause and K per seed, the mean and the rms
spread of K (what the test's tolerance on K is set from).

    python benchmarks/bench_flexible_stiffness_spread.py            # 6 seeds, ~1.5 min
    python benchmarks/bench_flexible_stiffness_spread.py --seeds 3
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6)
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "tests"))
    import test_flight_diagnosis as tf

    from flexfmu.diagnosis.flights.rule import diagnose_flight
    from flexfmu.sensing.flight_record import write_flight
    from flexfmu.sensing.records import read

    K = 0.6 * 83.9
    fl = tf._flex_flight(K, seed=12)
    noise = tf._flex_noise()
    Ks = []
    with tempfile.TemporaryDirectory() as d:
        for s in range(a.seeds):
            rng = np.random.default_rng(100 + s)
            outs = {k: fl[k] + rng.normal(0.0, noise[k], fl["t"].shape) for k in tf.FLEX_OUT}
            p = write_flight(d, f"s{s}", fl["t"], {"u1": fl["u1"], "u2": fl["u2"]}, outs, airframe="flexible")
            j = diagnose_flight(read(p)).as_json()
            Ks.append(j["parameters"].get("K", float("nan")))
            print(f"seed {s}: {j['cause']}, K = {Ks[-1]:.3f}")
    Ks = np.array(Ks)
    print(f"truth K = {K:.3f}; mean {Ks.mean():.3f} ({Ks.mean() / K - 1:+.2%}), "
          f"rms spread {Ks.std(ddof=1):.3f} ({Ks.std(ddof=1) / K:.2%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
