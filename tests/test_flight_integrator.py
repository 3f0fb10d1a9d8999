"""The flexible airframe's exponential integrator (ETDRK4, the default) against the reference
RK4 (``integrator="rk4"``), docs/flight-integrator.md.

Closed-loop flights of a shortened T3 (the diagonal move to (2, 2), started at 0.2 s and done
in 1 s, 1.5 s in all, so that the manoeuvre and its hinge response are in the record) at every
stiffness and damping the project's runs use: the chapter 6 bisections (K down to its limit
1.71 at c = 0.606, c down to 0.0017 at K = 83.9), the consistent damping 0.0218, the sweeps of
the README and the benchmarks (K 0.5 .. 120, c 0.001 .. 1; the soft and undamped corner K = 0.5,
c = 0.001 is left out: there the craft tumbles and both integrators diverge chaotically from any
perturbation, so they agree on no trajectory). Library models in one loop with
the master's Gauss-Seidel data flow (trajectory -> controller -> rotors -> airframe), h = 1 ms.
Running this file prints the table of the docs page (with each integrator's error against RK4
at 8 times its substeps).
"""
from __future__ import annotations


import numpy as np
import pytest

from flexfmu.flight.controller import control
from flexfmu.flight.flexible import FlexibleAirframe
from flexfmu.flight.params import ControllerParams, FlexibleParams
from flexfmu.flight.rotors import C_F, thrust_quadratic
from flexfmu.flight.trajectory import SCENARIOS, Trajectory

H = 1e-3
#: (K [N m/rad], c [N m s/rad]) of the project's runs (module docstring)
GRID = [(83.9, 0.606), (83.9, 0.18), (83.9, 0.0218), (83.9, 0.0017), (83.9, 0.001),
        (120.0, 0.606), (40.0, 0.606), (10.0, 0.606), (1.71, 0.606), (0.5, 0.606), (120.0, 1.0)]


def flight(K, c, integrator, refine=1, T=1.5):
    """States (n, 10) of the shortened T3 at h = 1 ms; ``refine`` multiplies RK4's substeps."""
    tr = Trajectory(**SCENARIOS["traj3"], t_start=0.2, duration=1.0)
    cp = ControllerParams()
    af = FlexibleAirframe(FlexibleParams(K=K, c=c), h=H, integrator=integrator)
    if refine > 1:
        af.substeps *= refine
        af.set_step = lambda h: None
    keys = ("x", "z", "phi", "vx", "vz", "omega")
    o = af.outputs()
    n = int(round(T / H))
    out = np.empty((n + 1, 10))
    out[0] = af.state
    for i in range(n):
        t = i * H
        ref = tr.evaluate(t + H)
        u1, u2, _, _ = control(ref, [o[k] for k in keys], cp)
        f1, f2 = float(thrust_quadratic(u1, C_F)), float(thrust_quadratic(u2, C_F))
        af.step(f1, f2, H, t)
        o = af.outputs(f1, f2)
        out[i + 1] = af.state
    return out


def differences(a, b):
    """Largest |a - b| of the hinge angles [rad], the position [m] and the pitch [rad]."""
    return (float(np.max(np.abs(a[:, 3:5] - b[:, 3:5]))), float(np.max(np.abs(a[:, :2] - b[:, :2]))),
            float(np.max(np.abs(a[:, 2] - b[:, 2]))))


@pytest.mark.parametrize("K, c", GRID)
def test_exponential_integrator_agrees_with_rk4(K, c):
    """ETDRK4 and RK4 on the same flight: hinge angles within 1e-7 rad and 1e-4 of the hinges'
    own motion, position within 1e-6 m, pitch within 1e-6 rad (measured: 7e-8 rad at c = 0.001,
    5e-7 m and 6e-7 rad at K = 0.5, where RK4 itself is as far from a reference at 8 times its
    substeps; docs/flight-integrator.md), and the flight really moves the hinges and the craft."""
    e, r = flight(K, c, "etdrk4"), flight(K, c, "rk4")
    d_beta, d_pos, d_phi = differences(e, r)
    motion = float(np.ptp(r[:, 3]))
    assert motion > 1e-3, motion                           # the manoeuvre moves the hinges
    assert r[-1, 0] > 1.5 and r[-1, 1] > 1.5               # ... and the craft, toward (2, 2)
    assert d_beta < 1e-7 and d_beta < 1e-4 * motion, (d_beta, motion)
    assert d_pos < 1e-6, d_pos
    assert d_phi < 1e-6, d_phi


def test_exponential_integrator_is_exact_for_the_linear_hinge():
    """A craft at rest in the hover (thrusts held) stays there to round-off under ETDRK4: the
    linearisation is about the hover, so L w = 0 and N = 0 there (a Lawson-type split would not
    keep the fixed point: docs/flight-integrator.md)."""
    from flexfmu.flight.flexible import hover_equilibrium
    p = FlexibleParams()
    f, b = hover_equilibrium(p)
    a = FlexibleAirframe(p, h=H)
    for _ in range(1000):
        a.step(f, f, H)
    assert max(abs(v - w) for v, w in zip(a.state, [1.0, 1.0, 0.0, b, b, 0, 0, 0, 0, 0])) < 1e-12


def test_unknown_integrator_is_a_clear_error():
    from flexfmu.errors import FlexError
    with pytest.raises(FlexError, match="unknown integrator 'euler'; known: etdrk4, rk4"):
        FlexibleAirframe(FlexibleParams(), integrator="euler")


if __name__ == "__main__":                                  # the docs page's table
    print("| K | c | ETDRK4 vs RK4: beta / x,z / phi | ETDRK4 vs fine RK4 | RK4 vs fine RK4 | hinge motion | RK4 substeps |")
    print("|---|---|---|---|---|---|---|")
    for K, c in GRID:
        r, e = flight(K, c, "rk4"), flight(K, c, "etdrk4")
        fine = flight(K, c, "rk4", refine=8)
        sub = FlexibleAirframe(FlexibleParams(K=K, c=c), h=H, integrator="rk4").substeps
        fmt = lambda d: " / ".join(f"{v:.1e}" for v in d)  # noqa: E731
        print(f"| {K:g} | {c:g} | {fmt(differences(e, r))} | {fmt(differences(e, fine))} | "
              f"{fmt(differences(r, fine))} | {np.ptp(r[:, 3]):.1e} rad | {sub} |")
