"""The benchmarks' one timing printout: best-of-rounds wall and CPU seconds of interleaved runs,
with the load average at the start and the end (wall times show other load on the machine)."""
from __future__ import annotations

import os
import time


def timed(fn):
    """(wall [s], CPU of this process [s], result) of ``fn()``."""
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w, time.process_time() - c, out


def load() -> float:
    """The one-minute load average."""
    return os.getloadavg()[0]


def best_of(runs, rounds: int, check=None) -> dict:
    """key -> (wall, cpu) of the fastest of ``rounds`` interleaved rounds of ``runs`` (key, fn)
    (each round runs every fn once, in order); ``check(key, result)`` is called after each run."""
    best = {}
    for _ in range(rounds):
        for key, fn in runs:
            w, c, out = timed(fn)
            if check is not None:
                check(key, out)
            if key not in best or w < best[key][0]:
                best[key] = (w, c)
    return best


def print_best(title: str, best: dict, rounds: int, load_start: float, load_end: float,
               label: str = "run") -> None:
    """The title line (with the rounds and the loads) and one row of wall and CPU seconds per run."""
    width = max([len(label) + 2, 12] + [len(k) + 2 for k in best])
    print(f"{title}, best of {rounds}; load average {load_start:.2f} at the start, {load_end:.2f} at the end")
    print(f"{label:<{width}}{'wall [s]':>10}{'cpu [s]':>10}")
    for k, (w, c) in best.items():
        print(f"{k:<{width}}{w:>10.3f}{c:>10.3f}")
