"""Rate-independent hysteresis: the Prandtl-Ishlinskii (PI) model.

Equations
---------
A play (backlash) operator of threshold ``r >= 0`` maps an input history
u(t) to w(t); on a sampled input

    w_k = max(u_k - r, min(u_k + r, w_{k-1})),     w_{-1} = w0 (default 0)

i.e. w follows u at a distance of at most r and stays put while the input
reverses inside the dead band. The PI model is a weighted sum of plays on a
fixed threshold grid ``0 = r_0 < r_1 < ... < r_{n-1}``:

    y_k = sum_i p_i w_{i,k}                (the r_0 = 0 play is u itself)

Properties: the output depends only on the sequence of input values, not on
their timing (rate independence); it has return-point memory (a minor loop
closes where it started and wipes out its own history); on a long monotone
branch its slope is ``sum p_i``, right after a reversal it is ``p_0`` and the
slope grows back as the reversal passes each ``2 r_i``. For fixed
thresholds the output is linear in the weights, so they are fitted by
(non-negative) least squares on the matrix of play outputs (:func:`fit`).
With all ``p_i >= 0`` and ``p_0 > 0`` the model is invertible and its
inverse is again a PI model (compensation, thesis 7.3.2).

Sampling: the play is exact at the samples given; a continuous input is
represented as well as its samples catch the reversals.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from math import isfinite

import numpy as np
from scipy.optimize import nnls

from flexfmu import _checks
from flexfmu.errors import FlexError
from flexfmu.sensing.array_cache import ArrayCache


@dataclass(frozen=True)
class PrandtlIshlinskii:
    """PI model: thresholds r_i [input units] and weights p_i [output/input units]."""

    thresholds: tuple   # play thresholds r_i >= 0, strictly increasing [input units]
    weights: tuple      # weights p_i [output units / input units]

    def __post_init__(self):
        r = _checks.array("thresholds", self.thresholds, ndim1=True, nonneg=True)
        p = _checks.array("weights", self.weights, ndim1=True)
        if r.size != p.size:
            raise FlexError(f"thresholds ({r.size}) and weights ({p.size}) must have the same length")
        if r.size > 1 and np.any(np.diff(r) <= 0):
            raise FlexError("thresholds must be strictly increasing")
        object.__setattr__(self, "thresholds", tuple(float(x) for x in r))
        object.__setattr__(self, "weights", tuple(float(x) for x in p))

    @property
    def r(self) -> np.ndarray:
        return np.asarray(self.thresholds)

    @property
    def p(self) -> np.ndarray:
        return np.asarray(self.weights)

    @property
    def branch_gain(self) -> float:
        """Slope on a long monotone branch, ``sum p_i``."""
        return float(self.p.sum())


def threshold_grid(n: int, r_max: float) -> np.ndarray:
    """Uniform grid ``r_i = r_max * i / n``, i = 0..n-1 (r_0 = 0 is the linear term)."""
    if int(n) != n or n < 1:
        raise FlexError(f"n (number of thresholds) must be a positive integer, got {n}")
    r_max = _checks.scalar("r_max", r_max, positive=True)
    return r_max * np.arange(int(n)) / int(n)


def uniform_model(fraction: float, r_max: float, n: int = 8, shape: float = 0.0) -> PrandtlIshlinskii:
    """A unity-branch-gain PI model: ``p_0 = 1 - fraction``, the rest spread over n-1 plays.

    ``fraction`` [-] is the share of the response that is hysteretic; the
    loop of a 0..U cycle (U >= 2 r_max) then opens by about
    ``fraction * r_max`` (a reversal lags by up to 2 r_i on play i).
    ``shape`` [-] sets how the hysteretic share is spread: ``p_i ~ (i /
    (n - 1))**shape`` for i = 1..n-1; 0 (default) spreads it equally, a
    negative value puts it on the small thresholds (a sharp knee after a
    reversal), a positive one on the large ones. A negative ``fraction``
    (down to -1) gives negative play weights: the slope is largest right
    after a reversal and falls as the plays engage (a softening branch, as
    in a Bouc-Wen loop with beta > 0).
    """
    fraction = _checks.scalar("fraction", fraction, lo=-1.0, hi=1.0)
    shape = _checks.scalar("shape", shape, lo=-5.0, hi=5.0)
    r = threshold_grid(n, r_max)
    if r.size == 1:
        return PrandtlIshlinskii(tuple(r), (1.0,))
    if shape == 0.0:
        p = np.full(r.size, fraction / (r.size - 1))
    else:
        w = np.zeros(r.size)
        w[1:] = (np.arange(1, r.size) / (r.size - 1)) ** shape
        p = fraction * w / w[1:].sum()
    p[0] = 1.0 - fraction
    return PrandtlIshlinskii(tuple(r), tuple(p))


def play_update(w: np.ndarray, u: float, r: np.ndarray) -> np.ndarray:
    """One sample of the play operators: ``max(u - r, min(u + r, w))``."""
    return np.maximum(u - r, np.minimum(u + r, w))


def _initial(r: np.ndarray, w0) -> np.ndarray:
    if w0 is None:
        return np.zeros_like(r)
    w = _checks.array("w0", w0)
    if w.shape != r.shape:
        raise FlexError(f"w0 must have one value per threshold ({r.size}), got shape {w.shape}")
    return w.astype(float).copy()


#: samples per block of :func:`play_scan` (at most; the in-block pass is one numpy step per
#: position, over all blocks and thresholds, the pass over the blocks one step per block)
SCAN_BLOCK = 256


def play_scan(lo: np.ndarray, hi: np.ndarray, w0) -> np.ndarray:
    """The recursion ``w_k = lo_k if lo_k > v else v``, ``v = hi_k if hi_k < w_(k-1) else w_(k-1)``
    (:func:`play_update`'s clamp with its tie rule, ``lo <= hi``) from ``w_(-1) = w0``, for every
    column at once and without a loop over the samples: array (n, m) like ``lo``.

    A run of clamp steps is again one map of the same kind: applied to a state w it leaves w as
    it is if no step clamps it (w inside every band, ``max lo <= w <= min hi``), and otherwise
    gives the float the run gives a state from below (``a``: the run from -inf) or from above
    (``b``: from +inf), since once a step clamps w, w's run and that one hold the same float.
    Runs compose, so the recursion is an associative scan, done here in blocks of at most
    :data:`SCAN_BLOCK` samples: in each block the runs from its start to each of its samples (a
    and b by one numpy step per position, over all blocks and columns; the bands' running max
    and min by ``accumulate``), then the state entering each block (one step per block), then
    every sample as its run applied to its block's entering state. Only comparisons and
    selections: every output is one of the floats ``lo_k``, ``hi_k``, ``w0`` that the
    sample-by-sample recursion picks, the same to the bit, signed zeros included
    (``tests/test_play_scan.py``)."""
    n, m = lo.shape
    if n == 0:
        return np.empty((0, m))
    L = min(SCAN_BLOCK, n)
    B = -(-n // L)
    pad = B * L - n
    if pad:                                     # no-op steps after the end
        lo = np.concatenate([lo, np.full((pad, m), -np.inf)])
        hi = np.concatenate([hi, np.full((pad, m), np.inf)])
    lo3 = np.ascontiguousarray(lo.reshape(B, L, m).transpose(1, 0, 2))      # (position, block, column)
    hi3 = np.ascontiguousarray(hi.reshape(B, L, m).transpose(1, 0, 2))
    X = np.empty((L, 2, B, m))                  # [j, 0]: the run from -inf to position j; [j, 1]: from +inf
    X[0, 0], X[0, 1] = lo3[0], hi3[0]
    for j in range(1, L):
        x = X[j]
        np.copyto(x, X[j - 1])
        np.copyto(x, hi3[j], where=hi3[j] < x)
        np.copyto(x, lo3[j], where=lo3[j] > x)
    lo_max = np.maximum.accumulate(lo3, axis=0)
    hi_min = np.minimum.accumulate(hi3, axis=0)
    a_end, b_end = X[-1, 0].tolist(), X[-1, 1].tolist()
    l_end, h_end = lo_max[-1].tolist(), hi_min[-1].tolist()
    starts = np.empty((B, m))
    w = [float(v) for v in np.asarray(w0, float)]
    for i in range(B):                          # the state entering each block, in Python floats
        starts[i] = w
        ai, bi, li, hi_ = a_end[i], b_end[i], l_end[i], h_end[i]
        w = [ai[c] if wc < li[c] else (bi[c] if wc > hi_[c] else wc) for c, wc in enumerate(w)]
    s0 = starts[None]
    W = np.where(s0 < lo_max, X[:, 0], np.where(s0 > hi_min, X[:, 1], s0))
    return W.transpose(1, 0, 2).reshape(B * L, m)[:n]


#: play outputs kept by :func:`play_outputs` (the last few inputs): a fit varies the play
#: weights (fraction, shape) and the gauge factor far more often than the thresholds, and the
#: plays depend on the input and the thresholds only
PLAY_CACHE = 4
_play_cache = ArrayCache(PLAY_CACHE)       # outputs of more than 1 M cells (8 MB) are not kept


def clear_play_cache() -> None:
    """Forget the play outputs :func:`play_outputs` keeps (a benchmark of the scan itself)."""
    _play_cache.clear()


def play_outputs(u, thresholds, w0=None) -> np.ndarray:
    """Play outputs for an input sequence: array (len(u), len(thresholds)).

    This is the regressor matrix of the PI model (``y = play_outputs @ p``): the recursion
    ``w_k = max(u_k - r, min(u_k + r, w_(k-1)))`` of :func:`play_update` for every threshold,
    computed as an associative scan (:func:`play_scan`), equal bit for bit to the
    sample-by-sample form (:class:`PIStepper`). The outputs of the last :data:`PLAY_CACHE`
    inputs (the same bytes of u, thresholds and w0) are kept and returned as copies."""
    u = _checks.array("u", u, ndim1=True)
    r = _checks.array("thresholds", thresholds, ndim1=True, nonneg=True)
    w = _initial(r, w0)
    key = _play_cache.key(u.size * r.size, u, r, w)
    hit = _play_cache.get(key)
    if hit is not None:
        return hit
    return _play_cache.put(key, play_scan(u[:, None] - r[None, :], u[:, None] + r[None, :], w))


def weighted_sum(W: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``sum_i p_i W[..., i]`` in a fixed order (so stepper and vectorised forms agree bit for bit)."""
    y = p[0] * W[..., 0]
    for i in range(1, p.size):
        y = y + p[i] * W[..., i]
    return y


def simulate(model: PrandtlIshlinskii, u, w0=None) -> np.ndarray:
    """PI output for an input sequence (vectorised over thresholds); same as :class:`PIStepper`."""
    return weighted_sum(play_outputs(u, model.r, w0), model.p)


class PIStepper:
    """Stateful PI model: ``step(u) -> y``; identical to :func:`simulate` sample by sample."""

    def __init__(self, model: PrandtlIshlinskii, w0=None, relaxed: bool = False):
        self.model = model
        self._w0 = w0
        self._relaxed = bool(relaxed) and w0 is None
        self._r = [float(v) for v in model.thresholds]
        self._p = [float(v) for v in model.weights]
        self.reset()

    def reset(self) -> None:
        """The plays at ``w0`` (zero if not given), or with ``relaxed`` every play at the first
        input (a sensor settled under its first load; the state is None until then)."""
        self._w = None if self._relaxed else _initial(self.model.r, self._w0).tolist()

    @property
    def state(self) -> np.ndarray | None:
        return None if self._w is None else np.array(self._w, float)

    def step(self, u: float) -> float:
        """One sample: the plays by :func:`play_update` and the output by :func:`weighted_sum`,
        in Python floats (the same IEEE operations in the same order, as
        :func:`play_outputs`: equal bit for bit)."""
        try:
            ok = isfinite(u)
        except TypeError:
            ok = False
        if not ok:
            _checks.scalar("u", u)
        u = float(u)
        w = self._w
        if w is None:
            w = self._w = [u] * len(self._r)
        for i, ri in enumerate(self._r):
            hi = u + ri
            lo = u - ri
            wi = w[i]
            wi = hi if hi < wi else wi
            w[i] = lo if lo > wi else wi
        p = self._p
        y = p[0] * w[0]
        for i in range(1, len(p)):
            y = y + p[i] * w[i]
        return y


def fit(u, y, thresholds=None, n: int = 10, r_max: float | None = None,
        nonneg: bool = True) -> PrandtlIshlinskii:
    """Fit the PI weights to an input/output record by (non-negative) least squares.

    ``thresholds`` default to :func:`threshold_grid` (n, r_max) with
    ``r_max = (max(u) - min(u)) / 2``. ``nonneg`` uses NNLS (keeps the model
    invertible); otherwise ordinary least squares.
    """
    u = _checks.array("u", u, ndim1=True)
    y = _checks.array("y", y, ndim1=True)
    if u.shape != y.shape:
        raise FlexError(f"u and y must have the same length, got {u.size} and {y.size}")
    if thresholds is None:
        span = float(u.max() - u.min())
        if span <= 0:
            raise FlexError("u is constant; cannot fit hysteresis weights")
        thresholds = threshold_grid(n, r_max if r_max is not None else span / 2)
    A = play_outputs(u, thresholds)
    if nonneg:
        p, _ = nnls(A, y)
    else:
        p = np.linalg.lstsq(A, y, rcond=None)[0]
    return PrandtlIshlinskii(tuple(np.asarray(thresholds, float)), tuple(p))


def inverse(model: PrandtlIshlinskii) -> PrandtlIshlinskii:
    """The analytic inverse of a PI model, again a PI model (Kuhnen 2003, "Modeling,
    identification and compensation of complex hysteretic nonlinearities: a modified
    Prandtl-Ishlinskii approach", Eur. J. Control 9(4); Krejci & Kuhnen 2001):

        r'_i = sum_(j <= i) p_j (r_i - r_j)
        p'_0 = 1 / p_0,   p'_i = -p_i / ((p_0 + ... + p_i) (p_0 + ... + p_(i-1)))

    valid for p_0 > 0 and every partial sum ``p_0 + ... + p_i > 0`` (every branch rises; this
    holds for p_i >= 0 and also for negative weights that leave the partial sums positive, a
    softening loop such as the StrainSensor's negative ``hysteresis_fraction``), both from zero
    initial states: then ``simulate(inverse(m), simulate(m, u)) == u`` for any input sequence
    (tested, also with negative weights). Used to
    compensate a gauge's hysteresis before the observer (thesis 7.3.2)."""
    r, p = model.r, model.p
    cum = np.cumsum(p)
    if p[0] <= 0 or np.any(cum <= 0):
        raise FlexError("the analytic PI inverse needs p_0 > 0 and every partial sum p_0 + ... + p_i > 0 "
                        "(every branch rising; fit with nonneg=True)")
    r_inv = np.array([float(np.sum(p[:i + 1] * (r[i] - r[:i + 1]))) for i in range(r.size)])
    p_inv = np.empty(r.size)
    p_inv[0] = 1.0 / p[0]
    p_inv[1:] = -p[1:] / (cum[1:] * cum[:-1])
    keep = np.concatenate([[True], np.diff(r_inv) > 0])     # a zero weight leaves a repeated threshold
    return PrandtlIshlinskii(tuple(r_inv[keep]), tuple(p_inv[keep]))


def compensate(inverse_model: PrandtlIshlinskii, reading, relaxed: bool = True) -> np.ndarray:
    """Apply an inverse PI model (:func:`inverse`) to a sensor reading sequence. ``relaxed``
    starts every play at the first reading (a sensor that settled at its first load, as
    :class:`flexfmu.sensing.strain_sensor.StrainSensor` starts); otherwise from zero."""
    y = _checks.array("reading", reading, ndim1=True)
    w0 = np.full(inverse_model.r.shape, float(y[0])) if relaxed and y.size else None
    return simulate(inverse_model, y, w0)


@dataclass(frozen=True)
class OutputMap:
    """The static output map after the plays of a saturating loop, in the reading's units: the
    StrainSensor's nonlinearity (``strain_sensor.static_nonlinearity``, ``eps (1 + n2 s + n3
    s^2)``, ``s = eps / strain_ref``) on the plays' output ``x`` [N], plus the loop's offset:

        R = x (1 + n2 x / x_ref + n3 (x / x_ref)^2) + offset

    ``x_ref`` [N] is the full-scale force (``force_ref``: ``s = x / x_ref``); ``offset`` [N] the
    fitted readout offset over the linear calibration. The defaults are the identity."""

    n2: float = 0.0          # [1]
    n3: float = 0.0          # [1]
    x_ref: float = 12.0      # [N]
    offset: float = 0.0      # [N]

    def __post_init__(self):
        for k in ("n2", "n3", "offset"):
            _checks.scalar(k, getattr(self, k))
        _checks.scalar("x_ref", self.x_ref, positive=True)

    @property
    def identity(self) -> bool:
        return self.n2 == 0.0 and self.n3 == 0.0 and self.offset == 0.0

    def forward(self, x):
        s = np.asarray(x, float) / self.x_ref
        return np.asarray(x, float) * (1.0 + s * (self.n2 + self.n3 * s)) + self.offset

    def monotone_interval(self) -> tuple[float, float]:
        """(lo, hi) [N]: the interval around 0 on which the map rises (its slope
        1 + 2 n2 s + 3 n3 s^2 > 0; at most 10 x_ref either side)."""
        lim = 10.0 * self.x_ref
        roots = np.roots([3.0 * self.n3, 2.0 * self.n2, 1.0]) if (self.n2 or self.n3) else np.array([])
        roots = np.real(roots[np.isreal(roots)]) * self.x_ref
        lo = max([r for r in roots if r < 0] + [-lim])
        hi = min([r for r in roots if r > 0] + [lim])
        return float(lo), float(hi)

    def inverse(self, reading):
        """x with ``forward(x) = reading``, on the rising branch around 0 (bisection, to 1e-12 of
        the interval); a reading beyond what the branch reaches gets the branch's end (the
        saturated map's largest or smallest output)."""
        z = np.asarray(reading, float) - self.offset
        if self.n2 == 0.0 and self.n3 == 0.0:
            return z
        lo, hi = self.monotone_interval()
        a = np.full(z.shape, lo)
        b = np.full(z.shape, hi)
        f = lambda x: x * (1.0 + x / self.x_ref * (self.n2 + self.n3 * x / self.x_ref))   # noqa: E731
        for _ in range(60):
            mid = 0.5 * (a + b)
            up = f(mid) < z
            a = np.where(up, mid, a)
            b = np.where(up, b, mid)
        return 0.5 * (a + b)


@dataclass(frozen=True)
class HysteresisLaw:
    """The whole fitted law force -> reading [N]: the plays (a PI model, force -> x) then the
    static output map: ``R = map(PI(F))``. Its inverse (the compensation) is
    ``F = PI^-1(map^-1(R))``."""

    plays: PrandtlIshlinskii
    output_map: OutputMap = OutputMap()

    def forward(self, u, w0=None):
        return self.output_map.forward(simulate(self.plays, u, w0))


def _law(forward) -> HysteresisLaw:
    return forward if isinstance(forward, HysteresisLaw) else HysteresisLaw(forward)


#: most plays a compensator takes (the HysteresisCompensator FMU's r0..r15, p0..p15 ports)
MAX_PLAYS = 16



def _compensator_fields() -> list:
    """The fields of :class:`CompensatorParams`, in FMU port order."""
    fields = [("n_plays", float, _checks.param(1.0, "1", f"number of plays of the fitted model (1..{MAX_PLAYS})"))]
    for i in range(MAX_PLAYS):
        fields += [(f"r{i}", float, _checks.param(float(i), "N", f"threshold of play {i} of the fitted model "
                                                  "(force units, strictly increasing, r0 = 0)")),
                   (f"p{i}", float, _checks.param(1.0 if i == 0 else 0.0, "1", f"weight of play {i} of the "
                                                  "fitted model (reading per force; p0 > 0 and every partial "
                                                  "sum p0 + .. + pi > 0)"))]
    fields += [("scale_in", float, _checks.param(2.071e-3, "V/N", "linear calibration of the fit: reading = "
                                                 "v_in / scale_in (bench record)")),
               ("scale_out", float, _checks.param(2.071e-3, "V/N", "v_out = scale_out x compensated force "
                                                  "(the observer's sensitivity)")),
               ("relaxed", bool, _checks.param(True, "1", "start every play at the first reading (a settled sensor)"))]
    return fields


#: The HysteresisCompensator FMU's parameters: the fitted forward model (``n_plays`` plays
#: ``r<i>``, ``p<i>``, as :func:`to_parameters` writes them; the default, one play of weight 1,
#: passes the voltage through) and the two scales of :class:`Compensator` (thesis 7.3.2).
CompensatorParams = dataclasses.make_dataclass("CompensatorParams", _compensator_fields(), frozen=True)
CompensatorParams.__module__ = __name__
CompensatorParams.__doc__ = ("The HysteresisCompensator FMU's parameters (thesis 7.3.2): the fitted forward "
                             "PI model (n_plays, r<i>, p<i>) and the scales of Compensator.")


def compensator(params, output_map: "OutputMapParams | None" = None) -> "Compensator":
    """The :class:`Compensator` of :class:`CompensatorParams` ``params`` and the whole law's
    :class:`OutputMapParams` ``output_map`` (``None``: the identity map, plays only)."""
    values = {k: v for k, v in dataclasses.asdict(params).items() if k not in ("scale_in", "scale_out", "relaxed")}
    if output_map is not None:
        values.update(dataclasses.asdict(output_map))
    return Compensator(law_from_parameters(values), params.scale_in, params.scale_out, bool(params.relaxed))


class Compensator:
    """Hysteresis compensation of a bridge voltage in the sensing chain (thesis 7.3.2), one
    sample at a time: the reading ``v / scale_in`` [N] of a gauge whose hysteresis is the fitted
    law ``forward`` (a :class:`HysteresisLaw`, or a PI model: plays only) goes through the law's
    inverse - the output map's (:meth:`OutputMap.inverse`), then the plays' analytic inverse
    (:func:`inverse`) - and the compensated force leaves as ``scale_out`` times it [V]:

        v_out_k = scale_out * PI^-1(map^-1(v_in / scale_in))_k

    ``step(v)`` equals :func:`compensate_voltage` sample by sample (``relaxed``: every play
    starts at the first sample's output of the map's inverse, as :func:`compensate`)."""

    def __init__(self, forward, scale_in: float, scale_out: float, relaxed: bool = True):
        law = _law(forward)
        self.output_map = law.output_map
        self.inverse = inverse(law.plays)
        self.scale_in = _checks.scalar("scale_in", scale_in, positive=True)
        self.scale_out = _checks.scalar("scale_out", scale_out, positive=True)
        self.relaxed = bool(relaxed)
        self.reset()

    def reset(self) -> None:
        self._pi = None

    def step(self, v: float) -> float:
        u = _checks.scalar("v_in", v) / self.scale_in
        if not self.output_map.identity:
            u = float(self.output_map.inverse(u))
        if self._pi is None:
            self._pi = PIStepper(self.inverse, np.full(self.inverse.r.shape, u) if self.relaxed else None)
        return self.scale_out * self._pi.step(u)


def compensate_voltage(forward, v, scale_in: float, scale_out: float,
                       relaxed: bool = True) -> np.ndarray:
    """:class:`Compensator` over a voltage record (vectorised over the plays); ``forward`` a
    :class:`HysteresisLaw` or a PI model (plays only)."""
    law = _law(forward)
    scale_in = _checks.scalar("scale_in", scale_in, positive=True)
    scale_out = _checks.scalar("scale_out", scale_out, positive=True)
    x = law.output_map.inverse(_checks.array("v", v, ndim1=True) / scale_in)
    return scale_out * compensate(inverse(law.plays), x, relaxed)


@dataclass(frozen=True)
class OutputMapParams:
    """The HysteresisCompensator FMU's output-map parameters (declared after its voltage ports,
    so no older value reference moves): the static map after the plays of :class:`OutputMap`."""

    nonlinearity2: float = _checks.param(0.0, "1", "output map after the plays: R = x (1 + n2 s + n3 s^2) "
                                         "+ offset, s = x / force_ref (the StrainSensor's nonlinearity2)")
    nonlinearity3: float = _checks.param(0.0, "1", "output map's cubic coefficient n3 (the StrainSensor's "
                                         "nonlinearity3)")
    force_ref: float = _checks.param(12.0, "N", "full-scale force of the output map (s = x / force_ref)",
                                     positive=True)
    offset: float = _checks.param(0.0, "N", "offset of the fitted law's reading (the readout offset over "
                                  "scale_in)")

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field


#: the names of the output-map ports (:class:`OutputMapParams`' fields)
MAP_PORTS = tuple(f.name for f in dataclasses.fields(OutputMapParams))


def to_parameters(forward: PrandtlIshlinskii) -> dict:
    """The HysteresisCompensator FMU's play parameters of a fitted PI model: ``n_plays`` and
    ``r0..``, ``p0..`` (at most :data:`MAX_PLAYS` plays)."""
    n = forward.r.size
    if n > MAX_PLAYS:
        raise FlexError(f"a compensator takes at most {MAX_PLAYS} plays, the model has {n}")
    out = {"n_plays": float(n)}
    for i in range(n):
        out[f"r{i}"], out[f"p{i}"] = float(forward.r[i]), float(forward.p[i])
    return out


def law_to_parameters(law) -> dict:
    """:func:`to_parameters` of the plays and the output map's :data:`MAP_PORTS` of a
    :class:`HysteresisLaw` (or a PI model: the identity map)."""
    law = _law(law)
    m = law.output_map
    return {**to_parameters(law.plays), "nonlinearity2": float(m.n2), "nonlinearity3": float(m.n3),
            "force_ref": float(m.x_ref), "offset": float(m.offset)}


def law_from_parameters(values: dict) -> HysteresisLaw:
    """The :class:`HysteresisLaw` of :func:`law_to_parameters`' dictionary (the map's ports
    missing: the identity, as a compensator file written before the map had ports)."""
    return HysteresisLaw(from_parameters(values), OutputMap(
        float(values.get("nonlinearity2", 0.0)), float(values.get("nonlinearity3", 0.0)),
        float(values.get("force_ref", 12.0)), float(values.get("offset", 0.0))))


def from_parameters(values: dict) -> PrandtlIshlinskii:
    """The PI model of :func:`to_parameters`' dictionary (``n_plays`` and ``r0..``, ``p0..``)."""
    n = values["n_plays"]
    if n != round(n) or not 1 <= n <= MAX_PLAYS:
        raise FlexError(f"n_plays must be an integer in 1..{MAX_PLAYS}, got {n}")
    n = int(round(n))
    return PrandtlIshlinskii(tuple(values[f"r{i}"] for i in range(n)), tuple(values[f"p{i}"] for i in range(n)))
