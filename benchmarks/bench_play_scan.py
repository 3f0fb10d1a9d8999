"""Benchmark: the play operators' scan against the per-sample loop it replaced. Prints times and
ratios, asserts nothing (tests/test_play_scan.py asserts the two equal to the bit).

    python benchmarks/bench_play_scan.py            # 60001 and 12001 samples x 8 plays

Same process, interleaved repeats, the median of each; the per-sample loop is written out here
(it is no longer in src/) as the "before".
"""
from __future__ import annotations

import os
import statistics
import time

import numpy as np

from flexfmu.sensing import hysteresis as hy


def loop(u, r, w0):
    """The per-sample loop play_outputs ran before the scan (one threshold at a time, Python floats)."""
    out = np.empty((u.size, r.size))
    ul = u.tolist()
    for i, ri in enumerate(r.tolist()):
        wi = float(w0[i])
        col = [0.0] * len(ul)
        for k, uk in enumerate(ul):
            lo = uk - ri
            hi = uk + ri
            wi = hi if hi < wi else wi
            wi = lo if lo > wi else wi
            col[k] = wi
        out[:, i] = col
    return out


def main() -> int:
    rng = np.random.default_rng(0)
    print(f"load average {os.getloadavg()[0]:.2f}")
    for n in (60001, 12001):
        u = np.cumsum(rng.standard_normal(n)) * 1e-6
        r = hy.threshold_grid(8, 2e-5)
        w0 = np.full(8, u[0])
        t_loop, t_scan, t_hit = [], [], []
        for _ in range(7):
            t0 = time.perf_counter()
            a = loop(u, r, w0)
            hy.clear_play_cache()            # the scan itself, not the cache
            t1 = time.perf_counter()
            b = hy.play_outputs(u, r, w0)
            t2 = time.perf_counter()
            t_loop.append(t1 - t0)
            t_scan.append(t2 - t1)
            hy.play_outputs(u, r, w0)
            t_hit.append(time.perf_counter() - t2)
        same = a.tobytes() == b.tobytes()
        ml, ms = statistics.median(t_loop), statistics.median(t_scan)
        print(f"{n} samples x 8 plays: loop {ml * 1e3:.1f} ms, scan {ms * 1e3:.1f} ms, "
              f"scan / loop = {ms / ml:.3f} (same bits: {same}); a cached repeat "
              f"{statistics.median(t_hit) * 1e3:.1f} ms")
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
