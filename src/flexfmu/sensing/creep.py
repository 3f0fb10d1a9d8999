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
from math import isfinite

import numpy as np

from flexfmu import _checks
from flexfmu.errors import FlexError
from flexfmu.sensing.array_cache import ArrayCache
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


#: filter states kept by :func:`filter_states` (the last few inputs): a fit varies the amplitudes
#: and the gauge factor more often than the time constants, and the states depend on t, u and
#: tau only
STATES_CACHE = 4
_states_cache = ArrayCache(STATES_CACHE)   # states of more than 1 M cells (8 MB) are not kept


def filter_states(t, u, tau, x0=None) -> np.ndarray:
    """States x_i(t_k) of ``tau_i x' = u - x`` on the grid (array len(t) x len(tau)).

    These are the regressors of the Prony fit; same recursion as :class:`PronyStepper`. The
    states of the last :data:`STATES_CACHE` inputs (the same bytes of t, u, tau and x0) are kept
    and returned as copies.
    """
    t = _checks.time_grid("t", t)
    u = _checks.array("u", u, ndim1=True)
    _checks.same_length(t, u=u)
    tau = np.asarray(tau, float)
    x = np.full(tau.shape, u[0]) if x0 is None else _checks.array("x0", x0).astype(float).copy()
    if x.shape != tau.shape:
        raise FlexError(f"x0 must have one value per tau ({tau.size})")
    key = _states_cache.key(t.size * tau.size, t, u, tau, x)
    hit = _states_cache.get(key)
    if hit is not None:
        return hit
    return _states_cache.put(key, _filter_states(t, u, tau, x))


def _filter_states(t, u, tau, x) -> np.ndarray:
    """:func:`filter_states` from the checked arrays (the per-sample recursion)."""
    out = np.empty((t.size, tau.size))
    out[0] = x
    if t.size > 1:
        A = decay(np.diff(t)[:, None], tau[None, :])       # a_i per step (as decay() per step)
        C = (1.0 - A) * u[1:, None]                        # (1 - a_i) u_k: the same two roundings
        # per tau in Python floats, x = a x + (1 - a) u: the same IEEE operations as state_update
        # (a recursion in numpy or scipy.signal.lfilter would take one decay for all steps, or
        # round the sum differently)
        for i in range(tau.size):
            xi = float(x[i])
            out[1:, i] = [xi := a * xi + c for a, c in zip(A[:, i].tolist(), C[:, i].tolist())]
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
        tau = np.asarray(model.tau, float)
        # the terms that reach the output: a zero amplitude adds c_i x_i = +-0 to the sum
        # (the output is unchanged as a number), so its state is not kept
        self._live = [i for i, c in enumerate(model.c) if c != 0.0]
        self._tau = tau[self._live]
        self._c = [model.c[i] for i in self._live]
        self._dt = None                     # the step of the cached decay factors
        self.reset()

    def reset(self) -> None:
        self._x = None if self._x0 is None else [float(v) for v in
                                                np.asarray(self._x0, float)[self._live]]

    @property
    def state(self) -> np.ndarray | None:
        """The states x_i of the terms with a non-zero amplitude (None before the first step)."""
        return None if self._x is None else np.array(self._x, float)

    def step(self, t: float, dt: float, u: float) -> float:
        """Per-step form of :func:`simulate` in Python floats: ``x_i = a_i x_i + (1 - a_i) u``
        with ``a_i = decay(dt, tau)`` (numpy's exp, computed once per step size), ``y = G u +
        sum_i c_i x_i`` summed in the order of :func:`weighted_sum`; equal to :func:`simulate`
        bit for bit except that a zero-amplitude term is skipped (it adds a signed zero)."""
        try:
            ok = isfinite(u) and isfinite(dt) and dt >= 0
        except TypeError:
            ok = False
        if not ok:
            _checks.scalar("dt", dt, nonneg=True)
            _checks.scalar("u", u)
        u = float(u)
        x = self._x
        if x is None:
            x = self._x = [u] * len(self._c)
        elif dt > 0 and x:
            if dt != self._dt:
                self._a = decay(float(dt), self._tau).tolist()
                self._dt = dt
            for i, a in enumerate(self._a):
                x[i] = a * x[i] + (1.0 - a) * u
        if not x:
            return self.model.G * u
        c = self._c
        y = c[0] * x[0]
        for i in range(1, len(c)):
            y = y + c[i] * x[i]
        return self.model.G * u + y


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
