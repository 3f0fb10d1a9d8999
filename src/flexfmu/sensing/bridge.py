"""Readout electronics: half Wheatstone bridge, amplifier, sampling, ADC, noise.

Circuit (thesis Fig. 5.1, Sec. 5.1)
-----------------------------------
The two gauges form one half of the bridge: ``R_top`` from +V_ex to the mid
node, ``R_bottom`` from the mid node to ground, so the gauge node sits at

    V_g = V_ex * R_b / (R_t + R_b),   R_t = R_t0 (1 + dr_top),  R_b = R_b0 (1 + dr_bottom)

The other half is the 200 kOhm balancing potentiometer (R1, R2 of Fig. 5.1)
whose wiper sits at the fraction ``k`` of V_ex; it is set before a
measurement so that V_o = 0 at zero load, ``k = R_b0 / (R_t0 + R_b0)``. The
bridge output is

    V_o = V_g - k V_ex                                     (exact bridge)

With the gauges' own base resistances (Table 4.5, design 2: bottom 84.5 kOhm,
top 108.5 kOhm) and opposite changes ``dr_bottom = -dr_top`` its slope at
zero load is ``R_t0 R_b0/(R_t0+R_b0)^2 = 0.2461`` per unit ``-dr_top`` instead
of the 1/4 of equal resistances. For equal base resistances and
``dr_bottom = -dr_top`` the exact bridge is *exactly* linear and equals the
thesis' Eq. 5.2:

    V_o / V_ex = -(Delta R/R) / 2 = -GF eps / 2,   Delta R/R = dr_top     (Eq. 5.2)

(general linearisation: ``V_o/V_ex = (dr_bottom - dr_top)/4``). The sign
convention of ``dr_top``/``dr_bottom`` is in :mod:`flexfmu.sensing.gauge`: positive
thrust gives a positive voltage with GF < 0.

Recording chain
---------------
``v_bridge`` is the noiseless bridge output. The recorded ``v_out`` is

    v_out = ADC( gain * (L[v_bridge](t - delay) + offset + D(t) + n) )  sampled and held

    D(t) = drift (t - t0)                                  (drift_tau = 0: linear)
    D(t) = drift drift_tau (1 - exp(-(t - t0) / drift_tau))  (an exponential, thermal drift)

* ``n``: white Gaussian noise referred to the bridge output, one independent
  draw per sample, rms ``sqrt(10**(noise_db/10))``. The noise level is a
  power in dB re 1 V^2: ``noise_db = 10*log10(V_rms^2) = 20*log10(V_rms)``;
  the default -104.8 dB (Fig. 5.11, 60 s quiet record on the Keithley) is
  5.75 uV rms. :func:`flexfmu.sensing.characterise.noise_power_db` uses the same
  convention.
* sampling: samples at ``t0 + n/sample_rate`` (``t0`` the first time seen).
  A sample is taken at the first time point at or after each sampling
  instant; between samples the output holds (sample-and-hold). On a grid
  coarser than the sample period every time point is a sample.
* ``offset`` [V], ``drift`` [V/s]: an imbalance of the bridge and its slow
  thermal drift, referred to the bridge output (zero in the baseline; the
  ``offset_drift`` extension of the diagnosis unlocks them).
* ``drift_tau`` [s]: the drift's time constant (0, the default: linear; the
  ``offset_drift`` extension's exponential form): ``drift`` is then the initial
  rate, and the imbalance settles at ``offset + drift drift_tau``.
* ``lag`` [s]: a first-order lag ``L`` of the bridge output, ``lag dl/dt = v - l``
  (0: none; the ``delay`` extension's lag-plus-delay form), from rest at the first value,
  solved exactly for the input linear between the time points (first-order hold, the
  same interpolation as the delay's): with ``x = (t_k - t_{k-1})/lag``,
  ``l_k = l_{k-1} + (1 - e^-x) (v_{k-1} - l_{k-1}) + (1 - (1 - e^-x)/x) (v_k - v_{k-1})``
  (:func:`lag_coefficients`, :func:`lag_step`; derivation in :func:`lag_coefficients`);
  then the delay.
* ``delay`` [s]: a transport delay of the acquisition (zero in the
  baseline; the ``delay`` extension): the sample at t shows the bridge
  output at ``t - delay``, linearly interpolated between the bridge values
  at the time points seen so far, held at the first value before ``t0``
  (:func:`delayed`).
* ADC: mid-tread quantiser with step ``2*adc_range/2**adc_bits``, clipped to
  ``+-adc_range`` (range at the ADC input, after the gain).

Reproducibility: the noise comes from ``numpy.random.default_rng(seed)``; the
vectorised :func:`record` and the stepper :class:`ReadoutStepper` draw the
same numbers in the same order, so on the same grid and seed they give
identical output.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, replace
from math import isfinite

import numpy as np

from flexfmu import _checks, thesis
from flexfmu.errors import FlexError
from flexfmu.sensing.array_cache import ArrayCache

_SAMPLE_TOL = 1e-9  # [sample periods] tolerance when deciding a sampling instant is reached


@dataclass(frozen=True)
class ReadoutParams:
    """Parameters of the readout chain (defaults: Arduino 5 V + Keithley 2000, Sec. 5.2).

    ``sample_rate`` None: sample every time point; ``adc_bits`` None: no quantisation;
    ``noise_db`` None: no noise (dB re 1 V^2 at the bridge output); ``pot_setting`` None:
    balanced (V_o = 0 at zero load). Units, ranges and the FMI stand-ins of None on each field."""

    excitation: float = _checks.param(5.0, "V", "bridge excitation (5 V Arduino, 2 V oscilloscope)", positive=True)
    gain: float = _checks.param(1.0, "1", "amplifier gain (1, or 50 on the oscilloscope)", positive=True)
    sample_rate: float | None = _checks.param(
        50.0, "Hz", "sample rate (50 Keithley, 10e3 scope); 0 = every step", none=0.0, positive=True)
    adc_bits: int | None = _checks.param(21, "1", "ADC resolution [bit]; 0 = no quantisation",
                                         integer=True, none=0.0, lo=1, hi=32)
    adc_range: float = _checks.param(0.1, "V", "ADC full scale +- at the ADC input", positive=True)
    noise_db: float | None = _checks.param(
        thesis.NOISE_DB, "dB", "white noise power 10 log10(V_rms^2) at the bridge; <= -300 = off", none=-300.0, hi=0.0)
    r_top: float = _checks.param(108.5e3, "Ohm", "base resistance of the top gauge (Table 4.5)", positive=True)
    r_bottom: float = _checks.param(84.5e3, "Ohm", "base resistance of the bottom gauge (Table 4.5)", positive=True)
    r_pot: float = _checks.param(200e3, "Ohm", "balancing potentiometer", positive=True)
    pot_setting: float | None = _checks.param(None, "1", "wiper fraction of V_ex; < 0 = balanced",
                                              none=-1.0, none_below=0.0, lo=0.0, hi=1.0)
    linearised: bool = _checks.param(False, "1", "use Eq. 5.2 instead of the exact bridge")
    offset: float = _checks.param(0.0, "V", "bridge imbalance referred to the bridge output")
    drift: float = _checks.param(0.0, "V/s", "drift of the imbalance from the first time point")
    delay: float = _checks.param(0.0, "s", "transport delay of the acquisition (0..10 s)", nonneg=True, hi=10.0)
    seed: int = _checks.param(0, "1", "noise seed (non-negative integer)", integer=True, lo=0)
    drift_tau: float = _checks.param(
        0.0, "s", "time constant of an exponential (thermal) drift: the imbalance moves by drift drift_tau "
        "(1 - exp(-(t - t0)/drift_tau)); 0 = linear drift", nonneg=True)
    lag: float = _checks.param(0.0, "s", "time constant of a first-order lag of the acquisition, before the "
                               "delay (0..10 s); 0 = none", nonneg=True, hi=10.0)

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field

    @property
    def wiper(self) -> float:
        """Potentiometer wiper fraction k [-] (balanced unless ``pot_setting`` is given)."""
        if self.pot_setting is not None:
            return float(self.pot_setting)
        return self.r_bottom / (self.r_top + self.r_bottom)

    @property
    def noise_rms(self) -> float:
        """Noise rms [V] at the bridge output from ``noise_db`` (0 if off)."""
        return 0.0 if self.noise_db is None else math.sqrt(10.0 ** (self.noise_db / 10.0))

    @property
    def lsb(self) -> float:
        """ADC step [V] at the ADC input (0 if no quantisation)."""
        return 0.0 if self.adc_bits is None else 2.0 * self.adc_range / 2.0 ** int(self.adc_bits)

    def replace(self, **changes) -> "ReadoutParams":
        return replace(self, **changes)


#: Presets: the thesis' two acquisition set-ups.
READOUT_PRESETS: dict[str, ReadoutParams] = {
    # Sec. 5.2: Arduino UNO 5 V excitation, Keithley 2000 (0.1 uV resolution, 50 Hz)
    "keithley": ReadoutParams(),
    # Sec. 5.3: TiePie HS5, 2 V supply, x50 analog gain, 10 kHz (16 bit, +-0.8 V assumed)
    "oscilloscope": ReadoutParams(excitation=2.0, gain=50.0, sample_rate=10e3, adc_bits=16, adc_range=0.8),
}


def readout_preset(name: str, **overrides) -> ReadoutParams:
    """A copy of a preset (``keithley``, ``oscilloscope``) with fields replaced."""
    if name not in READOUT_PRESETS:
        raise FlexError(f"readout preset {name!r} unknown; choose from {', '.join(READOUT_PRESETS)}")
    return READOUT_PRESETS[name].replace(**overrides)


def linearised_output(dr_top, dr_bottom, excitation: float):
    """Linearised half-bridge output [V] (Eq. 5.2): ``V_ex (dr_bottom - dr_top)/4``.

    With ``dr_bottom = -dr_top = -GF eps`` this is ``-V_ex GF eps / 2`` (Eq. 5.2).
    """
    ex = _checks.scalar("excitation", excitation, positive=True)
    return ex * (np.asarray(dr_bottom, float) - np.asarray(dr_top, float)) / 4.0


def bridge_output(dr_top, dr_bottom, readout: ReadoutParams):
    """Noiseless bridge output V_o [V] for the given resistance changes.

    Exact half-bridge equation with the base resistances and the potentiometer
    of ``readout`` (module docstring), or Eq. 5.2 if ``readout.linearised``.
    """
    dt_ = _checks.array("dr_top", dr_top)
    db_ = _checks.array("dr_bottom", dr_bottom)
    if readout.linearised:
        return linearised_output(dt_, db_, readout.excitation)
    if np.any(dt_ <= -1) or np.any(db_ <= -1):
        raise FlexError("dr_top/dr_bottom must be > -1 (a gauge resistance would be <= 0)")
    rt = readout.r_top * (1.0 + dt_)
    rb = readout.r_bottom * (1.0 + db_)
    return readout.excitation * (rb / (rt + rb) - readout.wiper)


def _adc(v: np.ndarray | float, readout: ReadoutParams):
    """Clip to the ADC range and quantise (mid-tread)."""
    r = readout.adc_range
    v = np.clip(v, -r, r)
    if readout.adc_bits is None:
        return v
    q = readout.lsb
    top = 2 ** (int(readout.adc_bits) - 1)
    return np.clip(np.round(v / q), -top, top - 1) * q


def _sample_index(t, t0: float, readout: ReadoutParams):
    return np.floor((np.asarray(t, float) - t0) * readout.sample_rate + _SAMPLE_TOL)


def delayed(t, v, tq):
    """Value of the series (t, v) at the times ``tq`` [s]: linear interpolation.

    ``t`` strictly increasing where it matters (repeated times keep the last
    value); before ``t[0]`` the first value, after ``t[-1]`` the last. The
    formula ``v_i + (v_{i+1} - v_i) * ((tq - t_i) / (t_{i+1} - t_i))`` is the
    one :class:`ReadoutStepper` evaluates per step, so both agree bit for bit.
    """
    t = np.asarray(t, float)
    v = np.asarray(v, float)
    tq = np.asarray(tq, float)
    i = np.searchsorted(t, tq, side="right") - 1
    inside = (i >= 0) & (i < t.size - 1)
    out = np.where(i < 0, v[0], v[np.clip(i, 0, t.size - 1)])
    j = np.clip(i, 0, t.size - 2)
    if t.size > 1:
        frac = (tq - t[j]) / np.where(inside, t[j + 1] - t[j], 1.0)
        out = np.where(inside, v[j] + (v[j + 1] - v[j]) * frac, out)
    return out


#: below this dt/lag the ramp coefficient is its Taylor series (1 - (1 - e^-x)/x cancels there)
_LAG_SERIES_X = 1e-2


def lag_coefficients(dt, lag: float):
    """``(c_hold, c_ramp)`` of one step of the first-order lag ``lag dl/dt = v - l`` over a step
    ``dt`` [s] (>= 0) whose input is linear between the step's ends (first-order hold): the exact
    solution is ``l_k = l_{k-1} + c_hold (v_{k-1} - l_{k-1}) + c_ramp (v_k - v_{k-1})``
    (:func:`lag_step`), with ``x = dt / lag``,

        c_hold = 1 - e^-x,        c_ramp = 1 - (1 - e^-x) / x.

    Derivation: on the step, ``v(s) = v_{k-1} + r s`` with ``r = (v_k - v_{k-1}) / dt``; the ODE's
    solution is ``l(s) = v(s) - r lag + C e^(-s/lag)``, ``C = l_{k-1} - v_{k-1} + r lag`` from
    ``l(0) = l_{k-1}``, so ``l_k = v_k - r lag + (l_{k-1} - v_{k-1} + r lag) e^-x``, which is the
    form above (``tests/test_readout_lag.py`` checks it in sympy). Properties: DC gain 1 (a
    constant input stays: the step is ``l_prev + c_hold (v - l_prev)`` then), ``dt = 0`` leaves
    ``l`` unchanged (``c_hold = c_ramp = 0``), so a step of the input at a time point (the time
    given twice, the old value then the new) gives ``1 - e^(-(t - t_j)/lag)`` of it exactly at
    every later point, and a ramp-then-hold input its exact response. The input held over the
    step at its end value (zero-order hold, ``l_k = l_{k-1} + c_hold (v_k - l_{k-1})``, the form
    before) leads the continuous lag of a smooth input by half a step; this form has no lead
    (docs/sensor-chain.md). ``c_ramp`` is its Taylor series ``x/2 - x^2/6 + ...`` for ``x`` <
    ``_LAG_SERIES_X`` (relative error below 1e-15 there; the closed form loses ``eps / x`` to
    cancellation). Floats (``math``): the stepper calls it once a step."""
    x = dt / lag
    c_hold = -math.expm1(-x)
    if x < _LAG_SERIES_X:
        return c_hold, x * (0.5 - x * (1 / 6 - x * (1 / 24 - x * (1 / 120 - x * (1 / 720 - x / 5040)))))
    return c_hold, 1.0 - c_hold / x


def lag_step(l_prev, v_prev, v, c_hold, c_ramp):
    """One exact first-order-hold step of the lag (coefficients of :func:`lag_coefficients`):
    ``l_prev + c_hold (v_prev - l_prev) + c_ramp (v - v_prev)``. The one place the step is written:
    :func:`lagged` (off a uniform grid) and :class:`ReadoutStepper` call it, so the two agree bit
    for bit there."""
    return l_prev + c_hold * (v_prev - l_prev) + c_ramp * (v - v_prev)


def lagged(t, v, lag: float):
    """First-order lag ``lag dl/dt = v - l`` of the series (t, v) with time constant ``lag`` [s], the
    input linear between the time points, from rest at the first value: :func:`lag_step` with
    :func:`lag_coefficients` per step (the per-step form :class:`ReadoutStepper` evaluates). On a
    uniform grid the same recursion ``l_k = e^-x l_{k-1} + c_ramp v_k + (1 - e^-x - c_ramp) v_{k-1}``
    by ``scipy.signal.lfilter``, equal to it to rounding. Repeated first times (a re-evaluation
    at ``t[0]``) each restart from their own value, as the stepper does."""
    t = np.asarray(t, float)
    v = np.asarray(v, float)
    if v.size < 2:
        return v.copy()
    dt = np.diff(t)
    if dt[0] > 0 and np.allclose(dt, dt[0], rtol=1e-9, atol=0.0):
        from scipy.signal import lfilter
        a = math.exp(-float(dt[0]) / lag)
        cr = lag_coefficients(float(dt[0]), lag)[1]
        c1 = (1.0 - a) - cr             # c_hold - c_ramp, summing with c_ramp to 1 - a: DC gain 1
        rest = lfilter([cr, c1], [1.0, -a], v[1:], zi=[c1 * v[0] + a * v[0]])[0]
        return np.concatenate(([v[0]], rest))
    out = v.tolist()                    # the leading repeats of t[0] keep their own values
    vs = v.tolist()
    n0 = int(np.searchsorted(t, t[0], side="right"))
    for k, h in enumerate(dt[n0 - 1:].tolist(), start=n0):
        out[k] = lag_step(out[k - 1], vs[k - 1], vs[k], *lag_coefficients(h, lag))
    return np.array(out)


def drift_term(t, t0: float, readout: ReadoutParams):
    """The imbalance's change since ``t0`` [V]: linear, or exponential for ``drift_tau`` > 0."""
    dt = np.asarray(t, float) - t0
    if readout.drift_tau > 0:
        return readout.drift * readout.drift_tau * -np.expm1(-dt / readout.drift_tau)
    return readout.drift * dt


def acquired(t, v_bridge, readout: ReadoutParams):
    """The voltage reaching the amplifier [V]: lag, delay, offset and drift applied (module docstring)."""
    t = np.asarray(t, float)
    v = np.asarray(v_bridge, float)
    if readout.lag > 0:
        v = lagged(t, v, readout.lag)
    if readout.delay > 0:
        v = delayed(t, v, t - readout.delay)
    if readout.offset != 0.0 or readout.drift != 0.0:
        v = v + (readout.offset + drift_term(t, t[0], readout))
    return v


def record(t, dr_top, dr_bottom, readout: ReadoutParams | None = None):
    """Vectorised readout over a time grid.

    t : 1-D non-decreasing [s]; dr_top, dr_bottom : same shape [-].
    Returns ``(v_bridge, v_out)`` [V]: the noiseless bridge output and the
    recorded voltage (noise, gain, sample-and-hold, ADC; module docstring).
    Identical to :class:`ReadoutStepper` on the same grid and seed.
    """
    readout = readout or ReadoutParams()
    t = _checks.time_grid("t", t)
    dtop = _checks.array("dr_top", dr_top)
    dbot = _checks.array("dr_bottom", dr_bottom)
    _checks.same_length(t, dr_top=dtop, dr_bottom=dbot)
    v_bridge = bridge_output(dtop, dbot, readout)
    idx, which = _sampling(t, readout)
    v_acq = acquired(t, v_bridge, readout)
    x = v_acq if idx is None else v_acq[idx]
    rms = readout.noise_rms
    rng = np.random.default_rng(readout.seed)
    if rms != 0.0:
        x = x + rng.standard_normal(x.size) * rms          # one draw per sample
    else:
        # the noise off: the draws times 0 are signed zeros, which leave every sample as it is
        # but an exact zero (-0 + +0 = +0); so only the draws up to the last zero are made (the
        # generator's stream is the same in any block size) and added where the sample is 0
        z = np.flatnonzero(x == 0.0)
        if z.size:
            x = x.copy()
            x[z] = x[z] + rng.standard_normal(int(z[-1]) + 1)[z] * rms
    samples = np.asarray(_adc(readout.gain * x, readout))
    # hold: each time point shows the latest sample taken at or before it
    return v_bridge, samples if which is None else samples[which]


#: sampling patterns kept by :func:`_sampling` (the last few grids and rates): a fit reads out
#: many strains on one grid
SAMPLING_CACHE = 4
_sampling_cache = ArrayCache(SAMPLING_CACHE)   # grids of more than 500 000 points are not kept


def _sampling(t, readout: ReadoutParams):
    """``(idx, which)`` of :func:`record` on the grid ``t``: the indices of the time points where
    a sample is taken, and for every time point the sample it holds (the latest taken at or before
    it); ``(None, None)`` when every point is sampled. Kept for the last :data:`SAMPLING_CACHE`
    grids and rates, handed out as copies."""
    if readout.sample_rate is None:
        return None, None
    key = _sampling_cache.key(2 * t.size, t, np.array([readout.sample_rate]))
    hit = _sampling_cache.get(key)
    if hit is not None:
        return hit if hit[0].size < t.size else (None, None)
    n = _sample_index(t, t[0], readout)
    prev = np.concatenate(([-1.0], np.maximum.accumulate(n)[:-1]))
    taken = n > prev
    idx, which = np.flatnonzero(taken), np.cumsum(taken) - 1
    _sampling_cache.put(key, (idx, which))
    return (idx, which) if idx.size < t.size else (None, None)


class ReadoutStepper:
    """Stateful readout for co-simulation; same output as :func:`record`.

    ``step(t, dr_top, dr_bottom) -> (v_out, v_bridge)`` at time ``t`` [s]
    (times must not decrease). The first call fixes the sampling origin t0.
    ``reset()`` restarts the noise generator and the sample-and-hold.
    """

    def __init__(self, readout: ReadoutParams | None = None):
        self.readout = readout or ReadoutParams()
        self.reset()

    #: noise draws taken from the generator at a time (the same stream as one per sample)
    NOISE_BLOCK = 1024

    def reset(self) -> None:
        self._wiper = self.readout.wiper
        self._lsb = self.readout.lsb
        self._top = None if self.readout.adc_bits is None else 2 ** (int(self.readout.adc_bits) - 1)
        self._noise_rms = self.readout.noise_rms      # a property (sqrt of 10^(dB/10)): once
        self._rng = np.random.default_rng(self.readout.seed)
        self._noise: list[float] = []       # drawn ahead, used from the end (reversed block)
        self._t0: float | None = None
        self._t_last = -math.inf
        self._n_last = -1.0
        self._held = 0.0
        self._hist_t: list[float] = []
        self._hist_v: list[float] = []
        self._lag: float | None = None     # the lag's state and its input at the last time
        self._lag_in = 0.0

    def step(self, t: float, dr_top: float, dr_bottom: float) -> tuple[float, float]:
        r = self.readout
        try:                                # one check of the three inputs
            ok = isfinite(t) and isfinite(dr_top) and isfinite(dr_bottom)
        except TypeError:
            ok = False
        if not ok:                          # name the bad one (raises)
            _checks.scalar("t", t)
            _checks.scalar("dr_top", dr_top)
            _checks.scalar("dr_bottom", dr_bottom)
        t, a, b = float(t), float(dr_top), float(dr_bottom)
        if t < self._t_last:
            raise FlexError(f"t must not decrease: {t:g} after {self._t_last:g}")
        # scalar form of bridge_output / _adc / _sample_index: the same IEEE
        # operations in the same order, so the result equals record() bit for bit
        if r.linearised:
            v_bridge = r.excitation * (b - a) / 4.0
        else:
            if a <= -1 or b <= -1:
                raise FlexError("dr_top/dr_bottom must be > -1 (a gauge resistance would be <= 0)")
            rt = r.r_top * (1.0 + a)
            rb = r.r_bottom * (1.0 + b)
            v_bridge = r.excitation * (rb / (rt + rb) - self._wiper)
        if self._t0 is None:
            self._t0 = t
        v_acq = v_bridge
        if r.lag > 0:
            if self._lag is None or t == self._t0:
                self._lag = v_bridge
            elif t > self._t_last:
                self._lag = lag_step(self._lag, self._lag_in, v_bridge, *lag_coefficients(t - self._t_last, r.lag))
            self._lag_in = v_bridge             # the input at the step's end: the next ramp's start
            v_acq = self._lag
        if r.delay > 0:
            if self._hist_t and t == self._hist_t[-1]:
                self._hist_v[-1] = v_acq
            else:
                self._hist_t.append(t)
                self._hist_v.append(v_acq)
            v_acq = self._delayed(t - r.delay)
        if r.offset != 0.0 or r.drift != 0.0:
            v_acq = v_acq + (r.offset + float(drift_term(t, self._t0, r)))
        if r.sample_rate is None:
            take = True
        else:
            n = float(math.floor((t - self._t0) * r.sample_rate + _SAMPLE_TOL))
            take = n > self._n_last
            if take:
                self._n_last = n
        if take:
            if not self._noise:             # the next NOISE_BLOCK draws, in the generator's order
                self._noise = self._rng.standard_normal(self.NOISE_BLOCK).tolist()[::-1]
            noise = self._noise.pop() * self._noise_rms
            v = min(max(r.gain * (v_acq + noise), -r.adc_range), r.adc_range)
            if self._top is not None:
                top = self._top
                v = min(max(float(round(v / self._lsb)), -top), top - 1) * self._lsb
            self._held = float(v)
        self._t_last = t
        return self._held, v_bridge

    def _delayed(self, tq: float) -> float:
        """Scalar form of :func:`delayed` on the history seen so far."""
        ts, vs = self._hist_t, self._hist_v
        i = bisect.bisect_right(ts, tq) - 1
        if i < 0:
            return vs[0]
        if i >= len(ts) - 1:
            return vs[-1]
        frac = (tq - ts[i]) / (ts[i + 1] - ts[i])
        return vs[i] + (vs[i + 1] - vs[i]) * frac
