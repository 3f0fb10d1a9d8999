"""Viscoelastic creep/relaxation: a Prony series (generalised Maxwell) linear filter.

Equations
---------
Continuous time:

    y = G u + sum_i c_i x_i,      tau_i dx_i/dt = u - x_i

A step of u from 0 to U (states at rest) gives
``y(t) = U [G + sum_i c_i (1 - exp(-t/tau_i))]``: an instantaneous part G and
parts that follow with time constants tau_i. The DC gain is ``G + sum c_i``.
With ``c_i > 0`` and ``G = 1 - sum c_i`` (:func:`from_creep`) the output
jumps to ``1 - sum c_i`` of a step and *creeps* to the full value - the
behaviour of the printed sensor after a load step (thesis Fig. 5.14: the
reading keeps falling to 2 N for 10 s after the last step). ``c_i < 0`` gives
overshoot and relaxation instead.

Discretisation (exact for a zero-order hold)
--------------------------------------------
The input ``u_k`` is held over the step ``(t_{k-1}, t_k]`` that *ends* at
``t_k`` (it is the value a master sets for the step it is about to take).
The exact solution over a step of length ``h`` is

    x_{i,k} = a_i x_{i,k-1} + (1 - a_i) u_k,      a_i = exp(-h / tau_i)
    y_k     = G u_k + sum_i c_i x_{i,k}

for any h (variable steps allowed). The states start at rest at the first
input (``x_i = u_0``, a relaxed sensor under its initial load) unless x0 is
given. The output is linear in (G, c_i) for fixed tau_i, so those are fitted
by least squares on a log grid of tau (:func:`fit`; keep the tau a decade
apart or the problem is ill-conditioned).

Rate dependence: under a sine of angular frequency w each term lags by
``atan(w tau_i)``; the input-output loop has an area proportional to
``c_i w tau_i / (1 + (w tau_i)^2)``, largest near ``f = 1/(2 pi tau_i)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexfmu import _checks
from flexfmu.errors import FlexError
from flexfmu.sensing.hysteresis import weighted_sum


@dataclass(frozen=True)
class Prony:
    """Prony-series filter: direct gain G, amplitudes c_i and time constants tau_i."""

    G: float = 0.97           # instantaneous gain [-]
    c: tuple = (0.03,)        # amplitudes c_i [-]
    tau: tuple = (2.0,)       # time constants tau_i [s]

    def __post_init__(self):
        _checks.scalar("G", self.G)
        c = _checks.array("c", self.c, ndim1=True) if len(self.c) else np.zeros(0)
        tau = _checks.array("tau", self.tau, ndim1=True) if len(self.tau) else np.zeros(0)
        if c.size != tau.size:
            raise FlexError(f"c ({c.size}) and tau ({tau.size}) must have the same length")
        if np.any(tau <= 0):
            raise FlexError("tau must be > 0 [s] everywhere")
        object.__setattr__(self, "c", tuple(float(x) for x in c))
        object.__setattr__(self, "tau", tuple(float(x) for x in tau))

    @property
    def dc_gain(self) -> float:
        return float(self.G + sum(self.c))


def from_creep(amplitudes=(0.03,), taus=(2.0,)) -> Prony:
    """Unity-DC-gain creep: ``G = 1 - sum(amplitudes)``, ``c = amplitudes``, ``tau = taus`` [s]."""
    amplitudes = tuple(float(a) for a in amplitudes)
    return Prony(G=1.0 - sum(amplitudes), c=amplitudes, tau=tuple(float(t) for t in taus))


def tau_grid(tau_min: float, tau_max: float, per_decade: int = 1) -> np.ndarray:
    """Logarithmic grid of time constants [s] from tau_min to tau_max."""
    lo = _checks.scalar("tau_min", tau_min, positive=True)
    hi = _checks.scalar("tau_max", tau_max, positive=True)
    if hi < lo:
        raise FlexError("tau_max must be >= tau_min")
    n = max(1, int(round(np.log10(hi / lo) * per_decade)) + 1)
    return np.geomspace(lo, hi, n)


def decay(h: float, tau: np.ndarray) -> np.ndarray:
    """ZOH decay factors ``a_i = exp(-h/tau_i)`` for a step of h [s]."""
    return np.exp(-h / tau)


def state_update(x: np.ndarray, u: float, a: np.ndarray) -> np.ndarray:
    """Exact ZOH update of the Prony states: ``a x + (1 - a) u``."""
    return a * x + (1.0 - a) * u


def output(model: Prony, x: np.ndarray, u):
    """``G u + sum_i c_i x_i``."""
    if not model.c:
        return model.G * u
    return model.G * u + weighted_sum(x, np.asarray(model.c))


def filter_states(t, u, tau, x0=None) -> np.ndarray:
    """States x_i(t_k) of ``tau_i x' = u - x`` on the grid (array len(t) x len(tau)).

    These are the regressors of the Prony fit; same recursion as :class:`PronyStepper`.
    """
    t = _checks.time_grid("t", t)
    u = _checks.array("u", u, ndim1=True)
    _checks.same_length(t, u=u)
    tau = np.asarray(tau, float)
    x = np.full(tau.shape, u[0]) if x0 is None else _checks.array("x0", x0).astype(float).copy()
    if x.shape != tau.shape:
        raise FlexError(f"x0 must have one value per tau ({tau.size})")
    out = np.empty((t.size, tau.size))
    out[0] = x
    if t.size > 1:
        A = decay(np.diff(t)[:, None], tau[None, :])       # a_i per step (as decay() per step)
        ul = u.tolist()
        # per tau in Python floats: the same IEEE operations as state_update
        for i in range(tau.size):
            xi = float(x[i])
            ai = A[:, i].tolist()
            col = [xi] * t.size
            for k in range(1, t.size):
                a = ai[k - 1]
                xi = a * xi + (1.0 - a) * ul[k]
                col[k] = xi
            out[:, i] = col
    return out


def simulate(model: Prony, t, u, x0=None) -> np.ndarray:
    """Filter output on a time grid; identical to :class:`PronyStepper`."""
    u = _checks.array("u", u, ndim1=True)
    X = filter_states(t, u, np.asarray(model.tau), x0)
    return output(model, X, u)


class PronyStepper:
    """Stateful Prony filter for co-simulation.

    ``step(t, dt, u) -> y``: advance from t to t + dt with u held over the
    step, return y(t + dt). The first call after construction/reset puts the
    states at rest at its u (unless x0 was given); dt = 0 is allowed.
    """

    def __init__(self, model: Prony, x0=None):
        self.model = model
        self._x0 = x0
        self.reset()

    def reset(self) -> None:
        self.state = None if self._x0 is None else np.asarray(self._x0, float).copy()

    def step(self, t: float, dt: float, u: float) -> float:
        dt = _checks.scalar("dt", dt, nonneg=True)
        u = _checks.scalar("u", u)
        tau = np.asarray(self.model.tau)
        if self.state is None:
            self.state = np.full(tau.shape, u)
        elif dt > 0:
            self.state = state_update(self.state, u, decay(dt, tau))
        return float(output(self.model, self.state, u))


def fit(t, u, y, tau) -> Prony:
    """Least-squares fit of (G, c_i) for fixed time constants tau [s] (states start at rest at u[0])."""
    t = _checks.time_grid("t", t)
    u = _checks.array("u", u, ndim1=True)
    y = _checks.array("y", y, ndim1=True)
    _checks.same_length(t, u=u, y=y)
    tau = _checks.array("tau", tau, ndim1=True)
    A = np.column_stack([u, filter_states(t, u, tau)])
    sol = np.linalg.lstsq(A, y, rcond=None)[0]
    return Prony(G=float(sol[0]), c=tuple(sol[1:]), tau=tuple(tau))
