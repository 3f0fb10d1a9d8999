"""Why flexfmu.flight.rigid3d is written in plain floats: one derivative evaluation of the rigid
6-DOF multirotor (rigid3d.rates) against the same equations in a numpy form, in one process.

    .venv/bin/python benchmarks/bench_rigid3d_forms.py

The numpy form below exists only for this comparison (it is checked equal to rates to 1e-15
first); it prints microseconds per evaluation (best of 5 repeats) and the ratio, with the load.
"""
from __future__ import annotations

import os
import timeit

import numpy as np

from flexfmu.flight import multirotor as mr
from flexfmu.flight import rigid3d


def main():
    p = mr.FIBERTHEX
    J = p.J
    Ji = np.linalg.inv(J)
    y = [0.1, 0.2, 1.0, 0.1, 0.0, 0.2, *mr.euler_to_quat(0.1, 0.2, 0.3), 0.3, -0.2, 0.5]
    wr = list(mr.allocation_matrix(p) @ mr.hover_thrusts(p))

    def rates_numpy(y, wr):
        y = np.asarray(y)
        q, w = y[6:10], y[10:13]
        a = mr.quat_to_rot(q) @ wr[:3] / p.m - np.array([0.0, 0.0, p.g])
        qw, qx, qy, qz = q
        G = np.array([[-qx, -qy, -qz], [qw, -qz, qy], [qz, qw, -qx], [-qy, qx, qw]])
        wd = Ji @ (wr[3:] - np.cross(w, J @ w))
        return np.concatenate([y[3:6], a, 0.5 * G @ w, wd])

    wa = np.array(wr)
    assert np.max(np.abs(rates_numpy(y, wa) - np.array(rigid3d.rates(y, wr, p)))) < 1e-15
    n = 20000
    load = os.getloadavg()[0]
    tf = min(timeit.repeat(lambda: rigid3d.rates(y, wr, p), number=n, repeat=5)) / n * 1e6
    tn = min(timeit.repeat(lambda: rates_numpy(y, wa), number=n, repeat=5)) / n * 1e6
    print(f"load average {load:.2f}: plain floats {tf:.2f} us, numpy {tn:.2f} us per evaluation, "
          f"numpy / floats = {tn / tf:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
