"""The generated closed-form solve of the flexible airframe (flexfmu.flight.derive._solve_lines on
reduced_matrix, the weights as -g on z'') against an independent solve of M q'' = h + B f + Q_ext
with numpy, and the step-end pair accelerations_end / accelerations_resolve against a fresh
evaluation (docs/flight-integrator.md, "The closed-form solve")."""
import random

import numpy as np

from flexfmu.flight import _flexible_eom as eom
from flexfmu.flight.flexible import stage_functions
from flexfmu.flight.params import FlexibleParams

PARAMS = (FlexibleParams(), FlexibleParams(K=1.71, c=0.0), FlexibleParams(K=120.0, c=1.0))


def _states(n, seed):
    rng = random.Random(seed)
    for _ in range(n):
        yield ([rng.uniform(-1, 1) for _ in range(6)] + [rng.uniform(0, 5), rng.uniform(0, 5)]
               + [rng.uniform(-1, 1) for _ in range(3)])


def _numpy_solve(a, pt):
    """q'' by numpy's LU on the generated mass matrix, bias (with the weights) and thrust map."""
    phi, b1, b2, pd, b1d, b2d, f1, f2, fx, fz, mx = a
    q = (0.0, 0.0, phi, b1, b2)
    M = np.array(eom.mass_matrix(*q, *pt), dtype=float)
    r = (np.array(eom.bias(*q, 0.0, 0.0, pd, b1d, b2d, *pt), dtype=float)
         + np.array(eom.thrust_map(*q, *pt), dtype=float) @ [f1, f2] + [fx, fz, mx, 0.0, 0.0])
    return np.linalg.solve(M, r)


def test_closed_form_solve_agrees_with_a_general_solve():
    """On 300 random states per parameter set (angles and rates up to 1, thrusts up to 5 N, a
    load up to 1), within 1e-11 of 1 + |q''| of numpy's solve; a wrong sign of g, a dropped
    cos(beta1 + beta2) or a wrong reduced entry would be off by far more."""
    for p in PARAMS:
        pt = p.as_tuple()
        acc = stage_functions(pt)[0]
        for a in _states(300, 1):
            ref = _numpy_solve(a, pt)
            got = np.array(acc(*a))
            assert np.max(np.abs(got - ref) / (1 + np.abs(ref))) < 1e-11, (p, a)


def test_step_end_pair_is_the_fresh_evaluation():
    """accelerations_end gives accelerations' q'' to the bit; accelerations_resolve(S, g1, g2) is
    q'' at the thrusts f1 + g1, f2 + g2 within 1e-11 of 1 + |q''| of a fresh evaluation there."""
    rng = random.Random(2)
    for p in PARAMS:
        acc, end, resolve = stage_functions(p.as_tuple())
        for a in _states(300, 3):
            e = end(*a)
            assert tuple(e[:5]) == tuple(acc(*a))
            g1, g2 = rng.uniform(-1, 1), rng.uniform(-1, 1)
            b = list(a)
            b[6] += g1
            b[7] += g2
            ref = np.array(acc(*b))
            got = np.array(resolve(e[5], g1, g2))
            assert np.max(np.abs(got - ref) / (1 + np.abs(ref))) < 1e-11, (p, a, g1, g2)
