"""Candidate model extensions and their fit, on the vectorised form of the replay system.

The replay system of a bench measurement is ``Playback -> ClampedArm ->
StrainSensor -> Readout`` (:mod:`flexfmu.diagnosis.bench.replay`). :class:`BenchChain`
is the same chain called as library functions (``bench.ClampedArm.simulate``,
``strain_sensor.StrainSensor.simulate``, ``bridge.record``) on the master's
grid, so a candidate fitted here runs unchanged through the FMUs: each
candidate is a *configuration* (which StrainSensor FMU, which parameters of
``arm``, ``sensor`` and ``readout`` are unlocked) that the extended system
file takes as it is.

Candidates (bench setup)
------------------------
============  =======================================================  ==========
cause         change of the system                                     parameters
============  =======================================================  ==========
gain          ``sensor.GF`` scaled by ``gain``                          1
offset_drift  ``readout.offset`` [V] and ``readout.drift`` [V/s]        2
delay         ``readout.delay`` [s] (transport delay)                   1
nonlinearity  ``sensor.GF`` scale and ``sensor.nonlinearity2/3``        3
              (through zero); form ``with_offset``: the same map with    4
              ``readout.offset`` and |n2|, |n3| <= MAP_BOUND (a map
              about the record's own range, e.g. a tanh saturation
              about mid-span, is a cubic with a constant term)
hysteresis    StrainSensorHysteresis: ``hysteresis_fraction`` (0..1:    5
              the play weights are >= 0, a passive loop that runs
              counter-clockwise), ``hysteresis_span``,
              ``hysteresis_shape`` (Prandtl-Ishlinskii, 8 plays), its
              branch gain (``sensor.GF``) and the loop's offset
              (``readout.offset``: the plays' state at the start of a
              record is not known). With ``nonlinearity`` as its
              pair: play operators with a nonlinear output map (a
              saturating centre line), named ``hysteresis``
creep         StrainSensorCreep: ``creep_amplitude``, ``creep_tau``     2
              (one Prony term)
resonance     ``arm.f_d`` [Hz], ``arm.log_decrement`` of the rig         2
============  =======================================================  ==========

``nonlinearity`` and ``hysteresis`` contain ``gain`` (nested); the others are not nested.

Pairs (:func:`fit_pair`): two candidates at once, their changes merged into one configuration
(hysteresis and creep: StrainSensorHysteresisCreep; two GF scales multiply), fitted jointly
from the two single fits' parameters.

Fitting: least squares of the simulated output against the measured one on
the fitting part of the record (:func:`fit`): a coarse grid over the
nonlinear parameters, then ``scipy.optimize.least_squares`` (bounded, from
the best grid point). Every evaluation is a full vectorised run of the
chain; the arm's response is cached (only ``resonance`` changes it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from flexfmu.fmu import codec
from flexfmu.sensing import beam, bridge, gauge, strain_sensor
from flexfmu.sensing import rig as bench
from flexfmu.sensing.beam import SensorDesign

#: StrainSensor variant -> FMU name
SENSOR_FMUS = {"linear": "StrainSensor", "hysteresis": "StrainSensorHysteresis",
               "creep": "StrainSensorCreep", "hysteresis_creep": "StrainSensorHysteresisCreep"}

BENCH_CAUSES = ("gain", "offset_drift", "delay", "nonlinearity", "hysteresis", "creep", "resonance")
#: cause -> causes it contains (an extension that can reproduce the other exactly)
NESTED = {"nonlinearity": ("gain",), "hysteresis": ("gain",)}
#: causes diagnosed alone: the rig's mode is identified from the ringing after sharp steps; as a
#: second effect it only took up the modal mismatch of records made without the rig's arm
_ALONE = {"resonance"}
#: |n2|, |n3| of the output map of a saturating loop (``nonlinearity`` paired with ``hysteresis``):
#: a centre line that saturates towards both ends of the span is a cubic about mid-span, whose
#: coefficients about zero strain are n2 = -3 m n3 at mid-span m ~ 0.5 (the nonlinearity through zero:
#: 0.5; its ``with_offset`` form, a map about the record's own range, takes this bound too)
MAP_BOUND = 5.0
PAIR_GRID = 24   # at most this many grid points of the second candidate, with the first held
#: pairs that are one model twice (a gain inside a gain): not tried as pairs
_NO_PAIR = {frozenset(("gain", "nonlinearity")), frozenset(("gain", "hysteresis"))}


@dataclass
class Config:
    """What the extended system changes: sensor variant and parameters per instance."""

    sensor_variant: str = "linear"
    arm: dict = field(default_factory=dict)       # ClampedArm FMU parameters
    sensor: dict = field(default_factory=dict)    # StrainSensor FMU parameters
    readout: dict = field(default_factory=dict)   # Readout FMU parameters

    @property
    def sensor_fmu(self) -> str:
        return SENSOR_FMUS[self.sensor_variant]

    def system_parameters(self) -> dict:
        """``{"instance.variable": value}`` for the extended system file."""
        out = {}
        for inst in ("arm", "sensor", "readout"):
            out.update({f"{inst}.{k}": float(v) for k, v in getattr(self, inst).items()})
        return out


class BenchChain:
    """Vectorised replay of a bench record: force -> arm -> sensor -> readout voltage [V].

    ``t``: the master's grid (uniform, step h); ``force`` [N] on it. The
    readout is the replay readout: no noise (the baseline predicts the
    noiseless voltage), the record's acquisition otherwise (``adc_range``,
    ``adc_bits``, ``sample_rate``: :func:`flexfmu.diagnosis.bench.replay.bench_readout`;
    the defaults are the Readout's +-0.1 V range, every grid point sampled, no
    quantisation). The fit calls :meth:`voltage` with ``quantise=False``.
    """

    def __init__(self, t, force, design: SensorDesign, excitation: float = 5.0, gain: float = 1.0,
                 every: int = 1, bridge_fields: dict | None = None, adc_range: float | None = None,
                 adc_bits: int | None = None, sample_rate: float | None = None):
        self.bridge_fields = dict(bridge_fields or {})   # r_top, r_bottom, r_pot of the rig [ohm]
        # the replay's acquisition, held once: the Readout's parameters without noise (the record's
        # range, bits and rate, or the Readout's defaults: +-0.1 V, every grid point, no quantisation)
        self.acquisition = bridge.ReadoutParams(
            excitation=float(excitation), gain=float(gain), noise_db=None,
            sample_rate=None if sample_rate is None else float(sample_rate),
            adc_bits=None if adc_bits is None else int(adc_bits),
            **({} if adc_range is None else {"adc_range": float(adc_range)}), **self.bridge_fields)
        self.every = int(every)      # grid points per record sample (coarse evaluation, see voltage)
        self.t = np.asarray(t, float)
        self.force = np.asarray(force, float)
        self.design = design
        self.lever = beam.lever_arm(design)
        self._arm_cache: dict = {}
        self._strain_cache: dict = {}
        self._params_cache: dict = {}
        self.evaluations = 0
        self.strain_cache_hits = 0

    excitation = property(lambda self: self.acquisition.excitation)      # [V]
    gain = property(lambda self: self.acquisition.gain)
    adc_range = property(lambda self: self.acquisition.adc_range)        # +- [V] at the ADC input
    adc_bits = property(lambda self: self.acquisition.adc_bits)          # None: no quantisation
    sample_rate = property(lambda self: self.acquisition.sample_rate)    # [Hz]; None: every grid point

    def replay_readout(self, quantise: bool = False, **changes) -> bridge.ReadoutParams:
        return self.acquisition.replace(adc_bits=self.adc_bits if quantise else None, **changes)

    def moment(self, arm: dict) -> np.ndarray:
        key = tuple(sorted(arm.items()))
        m = self._arm_cache.get(key)
        if m is None:
            model = bench.ClampedArm(bench.ClampedArmParams(lever=self.lever, **arm))
            m = model.simulate(self.t, self.force)["moment"]
            if len(self._arm_cache) > 8:
                self._arm_cache.clear()
            self._arm_cache[key] = m
        return m

    #: sensor parameters kept by :meth:`sensor_params` (the last few configurations' sensors)
    PARAMS_CACHE = 32

    def sensor_params(self, cfg: Config) -> strain_sensor.StrainSensorParams:
        """The sensor of ``cfg`` (StrainSensor port names and values) on the chain's design.

        The parameters are frozen and a function of the variant and the values: those of the last
        :data:`PARAMS_CACHE` configurations are kept (a fit asks for each one at every evaluation)."""
        # the sign with each value: -0.0 == 0.0 as a key, but not always as a parameter
        key = (cfg.sensor_variant, tuple(sorted(
            (k, v, math.copysign(1.0, v) if isinstance(v, float) else 0.0) for k, v in cfg.sensor.items())))
        cache = self._params_cache
        p = cache.get(key)
        if p is None:
            p = codec.strain_sensor_params(cfg.sensor_variant, cfg.sensor, self.design)
            if len(cache) >= self.PARAMS_CACHE:
                cache.pop(next(iter(cache)))
            cache[key] = p
        return p

    def voltage(self, cfg: Config, coarse: bool = False, quantise: bool = True, stride: int = 1) -> np.ndarray:
        """Recorded voltage [V] on the grid for the configuration ``cfg``.

        ``quantise=False``: no ADC step (the fit: a quantised output is not
        differentiable; clipping at the range stays).

        ``coarse``: the arm on the grid, sensor and readout only at every
        ``every``-th point (the record's samples): what fitting uses. The
        sensor's filters then see the moment at the record's samples
        instead of every grid point, a small approximation; the reported
        prediction and the FMU run use the full grid.

        ``stride``: sensor and readout at every ``stride``-th of those points only (with
        ``coarse``: every ``stride``-th record sample): the pair search's decimated fits
        (:func:`fit_pair`).
        """
        self.evaluations += 1
        m = self.moment(cfg.arm)
        t = self.t
        step = (self.every if coarse else 1) * max(int(stride), 1)
        if step > 1:
            t, m = t[::step], m[::step]
        top, bot = self._gauges(self.sensor_params(cfg), cfg.arm, step, t, m)
        _, v = bridge.record(t, top, bot, self.replay_readout(quantise, **cfg.readout))
        return v

    #: sensor strains kept by :meth:`_gauges` (the last few configurations' strains)
    STRAIN_CACHE = 12

    def _gauges(self, params: strain_sensor.StrainSensorParams, arm: dict, step: int, t, m):
        """The gauges' resistance changes of the sensor ``params`` on the moment ``m`` at ``t``.

        The sensor's strain (creep, plays, output map) does not depend on the gauge factor, which
        only scales it into resistance (Eq. 5.1, ``gauge.gauge_resistance_change``): the strain of
        a configuration that differs from a recent one only in ``GF`` or the readout (a fit's
        finite differences in a branch gain, a sensitivity, an offset) is taken from a cache of the
        last :data:`STRAIN_CACHE`, and the gauges are computed from it by the same function as
        ``StrainSensor.simulate`` does, so the voltage is the same to the bit."""
        key = (repr(params.replace(design=params.design.replace(GF=1.0))), tuple(sorted(arm.items())), step)
        eps = self._strain_cache.get(key)
        if eps is None:
            eps = strain_sensor.StrainSensor(params).simulate(t, m)[2]
            if len(self._strain_cache) >= self.STRAIN_CACHE:
                self._strain_cache.pop(next(iter(self._strain_cache)))
            self._strain_cache[key] = eps
        else:
            self.strain_cache_hits += 1
        return gauge.gauge_resistance_change(eps, params.design.GF)


@dataclass
class Fit:
    """A fitted candidate: its configuration, parameters and prediction on the grid."""

    cause: str
    n_params: int
    parameters: dict            # short names, the ones reported (e.g. tau, amplitude)
    config: Config
    prediction: np.ndarray      # on the grid
    train_rmse: float = math.nan
    theta: tuple = ()           # the fitted parameter vector (the start of a pair's fit)
    parts: tuple = ()           # a pair: the two causes, larger contribution first
    form: str = ""              # the spec key of the form fitted (e.g. "offset_drift:exponential"); "" = cause
    part_keys: tuple = ()       # a pair: the spec keys of its two parts
    forms: dict = field(default_factory=dict, repr=False)   # the other forms fitted (spec key -> Fit)
    ok: bool = True
    message: str = ""


@dataclass
class _Spec:
    cause: str
    names: tuple                       # parameter vector names
    bounds: tuple                      # (lo array, hi array)
    grid: list                         # starting points
    to_config: object                  # theta -> Config
    report: object                     # theta -> parameters dict


def _specs(chain: BenchChain, h: float, duration: float, hints: dict) -> dict:
    GF = chain.design.GF
    fs = 1.0 / h
    # the bridge output at full-scale strain [V] (Eq. 5.2): the unit of a static map's offset
    v_fs = 0.5 * chain.excitation * abs(GF * chain.sensor_params(Config()).strain_ref)
    d_max = max(2 * h, min(1.0, 0.2 * duration))
    dur = max(duration, 10 * h)
    lag_max = max(4 * h, min(1.0, 0.1 * duration))      # a lag [s] longer than this is a creep or a drift
    taus5 = list(np.geomspace(max(3 * h, 0.02), max(4 * h, duration), 5))
    findley_taus = np.geomspace(max(3 * h, 0.02), max(4 * h, 2.0 * duration), FINDLEY_TERMS)
    specs = {
        "gain": _Spec(
            "gain", ("gain",), ([0.2], [5.0]), [[1.0]],
            lambda th: Config(sensor={"GF": GF * th[0]}),
            lambda th: {"gain": th[0], "GF": GF * th[0]}),
        "offset_drift": _Spec(
            "offset_drift", ("offset", "drift"), ([-1.0, -1.0], [1.0, 1.0]), [[0.0, 0.0]],        # [V], [V/s]
            lambda th: Config(readout={"offset": th[0], "drift": th[1]}),
            lambda th: {"offset": th[0], "drift": th[1]}),
        "offset_drift:exponential": _Spec(
            "offset_drift", ("offset", "drift", "log10_tau"),                  # [V], [V/s], log10 [s]
            ([-1.0, -1.0, math.log10(0.05 * dur)], [1.0, 1.0, math.log10(20.0 * dur)]),
            [[0.0, 0.0, math.log10(tau)] for tau in np.geomspace(0.1 * dur, 3.0 * dur, 5)],
            lambda th: Config(readout={"offset": th[0], "drift": th[1], "drift_tau": 10.0 ** th[2]}),
            lambda th: {"offset": th[0], "drift": th[1], "tau": 10.0 ** th[2],
                        "settles_by": th[1] * 10.0 ** th[2]}),
        "delay": _Spec(
            "delay", ("delay",), ([0.0], [d_max]),
            [[d] for d in np.unique(np.concatenate(([0.0], np.geomspace(h, d_max, 24))))],
            lambda th: Config(readout={"delay": max(0.0, th[0])}),
            lambda th: {"delay": max(0.0, th[0])}),
        "delay:lag": _Spec(
            "delay", ("delay", "log10_lag"), ([0.0, math.log10(h)], [d_max, math.log10(lag_max)]),
            [[d, math.log10(lag)] for d in np.unique(np.concatenate(([0.0], np.geomspace(h, d_max, 8))))
             for lag in np.geomspace(2 * h, lag_max, 6)],
            lambda th: Config(readout={"delay": max(0.0, th[0]), "lag": 10.0 ** th[1]}),
            lambda th: {"delay": max(0.0, th[0]), "lag": 10.0 ** th[1]}),
        "nonlinearity": _Spec(
            "nonlinearity", ("gain", "n2", "n3"), ([0.2, -0.5, -0.5], [5.0, 0.5, 0.5]), [[1.0, 0.0, 0.0]],
            lambda th: Config(sensor={"GF": GF * th[0], "nonlinearity2": th[1], "nonlinearity3": th[2]}),
            lambda th: {"gain": th[0], "GF": GF * th[0], "n2": th[1], "n3": th[2]}),
        "nonlinearity:offset": _Spec(
            "nonlinearity", ("gain", "n2", "n3", "offset"),          # offset in full-scale bridge outputs
            ([0.2, -MAP_BOUND, -MAP_BOUND, -1.0], [5.0, MAP_BOUND, MAP_BOUND, 1.0]),
            [[1.0, 0.0, 0.0, 0.0]],                                   # and _map_starts (linear, fit_form)
            lambda th: Config(sensor={"GF": GF * th[0], "nonlinearity2": th[1], "nonlinearity3": th[2]},
                              readout={"offset": th[3] * v_fs}),
            lambda th: {"gain": th[0], "GF": GF * th[0], "n2": th[1], "n3": th[2], "offset": th[3] * v_fs}),
        "output_map": _Spec(
            "nonlinearity", ("gain", "n2", "n3"), ([0.2, -MAP_BOUND, -MAP_BOUND], [5.0, MAP_BOUND, MAP_BOUND]),
            [[1.0, 0.0, 0.0]],
            lambda th: Config(sensor={"GF": GF * th[0], "nonlinearity2": th[1], "nonlinearity3": th[2]}),
            lambda th: {"gain": th[0], "GF": GF * th[0], "n2": th[1], "n3": th[2]}),
        "hysteresis": _Spec(
            "hysteresis", ("fraction", "span", "shape", "branch_gain", "offset"),
            ([0.0, 0.005, -3.0, 0.2, -1.0], [1.0, 2.0, 3.0, 5.0, 1.0]),
            [[f, s, q, 1.0, 0.0] for s in (0.03, 0.1, 0.3, 0.8) for f in (0.02, 0.05, 0.2) for q in (0.0, -1.5)],
            lambda th: Config(sensor_variant="hysteresis",
                              sensor={"hysteresis_fraction": th[0], "hysteresis_span": th[1],
                                      "hysteresis_shape": th[2], "GF": GF * th[3]},
                              readout={"offset": th[4]}),
            lambda th: {"fraction": th[0], "span": th[1], "shape": th[2], "branch_gain": th[3],
                        "offset": th[4]}),
        "creep": _Spec(
            "creep", ("amplitude", "log10_tau"),
            ([-0.5, math.log10(2 * h)], [0.9, math.log10(max(4 * h, 2.0 * duration))]),
            [[a, math.log10(tau)] for tau in np.geomspace(max(3 * h, 0.02), max(4 * h, duration), 10)
             for a in (0.03,)],
            lambda th: Config(sensor_variant="creep",
                              sensor={"creep_amplitude": th[0], "creep_tau": 10.0 ** th[1]}),
            lambda th: {"amplitude": th[0], "tau": 10.0 ** th[1]}),
        "creep:two": _Spec(
            "creep", ("amplitude", "log10_tau", "amplitude2", "log10_tau2"),
            ([-0.5, math.log10(2 * h), -0.5, math.log10(2 * h)],
             [0.9, math.log10(max(4 * h, 2.0 * duration)), 0.9, math.log10(max(4 * h, 2.0 * duration))]),
            [[0.02, math.log10(t1), 0.02, math.log10(t2)]
             for i, t1 in enumerate(taus5) for t2 in taus5[i + 1:]],
            lambda th: Config(sensor_variant="creep",
                              sensor={"creep_amplitude": th[0], "creep_tau": 10.0 ** th[1],
                                      "creep_amplitude2": th[2], "creep_tau2": 10.0 ** th[3]}),
            lambda th: {"amplitude": th[0], "tau": 10.0 ** th[1], "amplitude2": th[2], "tau2": 10.0 ** th[3]}),
        "creep:findley": _Spec(
            "creep", ("amplitude", "exponent"), ([-0.3, 0.05], [0.9, 0.95]),
            [[a, n] for a in (0.03, 0.1) for n in (0.15, 0.3, 0.5)],
            lambda th: findley_config(th[0], th[1], findley_taus, dur, GF, _initial_bridge_voltage(chain)),
            lambda th: {"amplitude": th[0], "exponent": th[1]}),
        "resonance": _Spec(
            "resonance", ("f_d", "log_decrement"), ([0.3, 0.003], [fs / 2.5, 3.0]),
            [[f, d] for f in np.unique(np.concatenate((np.geomspace(0.5, min(200.0, fs / 3.0), 32),
                                                       [x for x in hints.get("frequencies", ())
                                                        if 0.3 < x < fs / 2.5])))
             for d in (0.05, 0.25, 0.8)],
            lambda th: Config(arm={"f_d": th[0], "log_decrement": th[1]}),
            lambda th: {"f_d": th[0], "log_decrement": th[1],
                        "zeta": float(th[1] / math.sqrt(4 * math.pi**2 + th[1] ** 2))}),
    }
    tol = float(hints.get("sensitivity_tolerance") or 0.0)
    if tol > 0:                        # the record's calibration, a nuisance inside its tolerance
        for key, spec in list(specs.items()):
            if spec.cause in CALIBRATED:
                specs[key] = _calibrated(spec, GF, tol)
    return specs


def _map_starts(spec: _Spec, y, simulate) -> list:
    """The start of a static map with an offset (``nonlinearity:offset``), by linear least squares:
    the bridge is linear in the strain to a few 1e-4 of full scale, so the output is about
    g (v1 + n2 v2 + n3 v3) + c, with v1 the output of the plain gauge and v2, v3 what n2 = 1 and
    n3 = 1 add (three evaluations); (g, g n2, g n3, c) from y, clipped to the bounds."""
    try:
        v1 = simulate(spec.to_config([1.0, 0.0, 0.0, 0.0]))
        v2 = simulate(spec.to_config([1.0, 1.0, 0.0, 0.0])) - v1
        v3 = simulate(spec.to_config([1.0, 0.0, 1.0, 0.0])) - v1
        c1 = simulate(spec.to_config([1.0, 0.0, 0.0, 1.0])) - v1          # one full-scale offset
        X = np.column_stack([v1, v2, v3, c1])
        a = np.linalg.lstsq(X, np.asarray(y, float), rcond=None)[0]
    except Exception:  # noqa: BLE001 - a map the model rejects: the plain start stands
        return []
    if not np.all(np.isfinite(a)) or abs(a[0]) < 1e-9:
        return []
    return [[float(a[0]), float(a[1] / a[0]), float(a[2] / a[0]), float(a[3])]]


def _initial_bridge_voltage(chain: "BenchChain") -> float:
    """The baseline's bridge output at the record's first sample [V] (computed once per chain)."""
    v = chain.__dict__.get("_v0")
    if v is None:
        v = chain._v0 = float(chain.voltage(Config(), quantise=False)[0]) / chain.gain
    return v


#: Prony terms of the power-law (Findley) creep form, log-spaced from 3 steps to twice the record
FINDLEY_TERMS = 1 + strain_sensor.EXTRA_CREEP_TERMS


def findley_weights(exponent: float, taus, t_ref: float) -> np.ndarray:
    """Prony amplitudes w_i >= 0 on the time constants ``taus`` [s] whose creep
    sum_i w_i (1 - exp(-t/tau_i)) follows Findley's (t / t_ref)^n from the first tau to ``t_ref``
    [s] (non-negative least squares in relative error on 48 log-spaced times: a monotone creep,
    a compliance spectrum >= 0). The continuous spectrum tau^n (int (1 - exp(-t/tau)) tau^n dtau/tau
    = t^n Gamma(1-n)/n) truncated at the grid's ends bends away from t^n near the record's end."""
    from scipy.optimize import nnls
    taus = np.asarray(taus, float)
    tt = np.geomspace(taus[0], float(t_ref), 48)
    target = (tt / float(t_ref)) ** float(exponent)
    A = -np.expm1(-tt[:, None] / taus[None, :]) / target[:, None]
    try:
        return nnls(A, np.ones_like(tt), maxiter=50 * taus.size)[0]
    except RuntimeError:                              # not converged: the plain spectrum tau^n
        w = taus ** float(exponent)
        return w / float(A[-1] @ w)


def findley_config(amplitude: float, exponent: float, taus, t_ref: float, GF: float, v0: float) -> Config:
    """The creep sensor's configuration of Findley's power law: strain = eps0 (1 + a (t/t_ref)^n)
    after a load step eps0 (Eq. 5.4's Prony series with :func:`findley_weights`), ``a`` =
    ``amplitude``, the creep reached after a load held for ``t_ref`` (the record's duration) as a
    share of the instantaneous response.

    A power law never settles, so the calibration is the *instantaneous* response (unlike the
    exponential forms, whose calibration is the settled one: unity DC gain): the creep sensor's
    unity-DC Prony series (G = 1 - sum c_i) is scaled by 1 + sum c_i (``sensor.GF``) so that G = 1,
    and the load at the record's start is taken as held long before it (its creep has no rate
    left, its reading is the calibration's): ``readout.offset`` = -(sum c_i) ``v0``, ``v0`` the
    baseline's bridge voltage at the first sample."""
    c = float(amplitude) * findley_weights(exponent, taus, t_ref)
    C = float(np.sum(c))
    k = 1.0 + C                                        # > 0: amplitude >= -0.3, sum(w) <~ 2.5
    sensor = {"GF": GF * k, "creep_amplitude": float(c[0] / k), "creep_tau": float(taus[0])}
    for i in range(1, len(taus)):
        sensor[f"creep_amplitude{i + 1}"] = float(c[i] / k)
        sensor[f"creep_tau{i + 1}"] = float(taus[i])
    return Config(sensor_variant="creep", sensor=sensor, readout={"offset": -C * v0})


#: the forms physics gives a cause (spec keys, the simplest first) and their names in ``parameters["form"]``.
#: A richer form replaces the simpler one only if it beats it by the nested F test on the fitting part
#: (:func:`choose_form`); each carries its own parameter count.
FORMS = {"offset_drift": ("offset_drift", "offset_drift:exponential"),
         "delay": ("delay", "delay:lag"),
         "creep": ("creep", "creep:findley", "creep:two"),
         "nonlinearity": ("nonlinearity", "nonlinearity:offset")}
FORM_NAMES = {"offset_drift": "linear", "offset_drift:exponential": "exponential",
              "delay": "pure", "delay:lag": "lag_delay",
              "nonlinearity": "through_zero", "nonlinearity:offset": "with_offset",
              "creep": "one_time_constant", "creep:two": "two_time_constants", "creep:findley": "power_law", "hysteresis": "straight", "output_map+hysteresis": "saturating"}


#: candidates without a scale of their own: they carry the record's sensitivity as a nuisance
#: parameter bounded to the calibration tolerance (``sensitivity``, 1 = the rig's calibration)
CALIBRATED = ("offset_drift", "delay", "creep", "resonance")


def _calibrated(spec: _Spec, GF: float, tol: float) -> _Spec:
    def to_config(th, f=spec.to_config):
        cfg = f(th[:-1])
        cfg.sensor["GF"] = cfg.sensor.get("GF", GF) * th[-1]
        return cfg
    return _Spec(spec.cause, spec.names + ("sensitivity",),
                 (list(spec.bounds[0]) + [1.0 - tol], list(spec.bounds[1]) + [1.0 + tol]),
                 [list(g) + [1.0] for g in spec.grid], to_config,
                 lambda th, f=spec.report: {**f(th[:-1]), "sensitivity": th[-1]})


#: candidates whose sensor operator runs sample by sample (play operators, Prony filters): their
#: single fits take the ``stride`` of :func:`fit`; the others are vectorised and fitted on every sample
STRIDED = ("hysteresis", "creep")


def _fit_samples(chain: BenchChain, y_record, train, to_record, stride: int):
    """(measured samples fitted, their mask, cfg -> simulated samples) for every ``stride``-th
    record sample of ``train`` (the sensor and readout run on those samples only, the arm on the
    full grid; ``stride`` > 1 needs a grid on the record's samples)."""
    coarse = chain.every > 1
    k = max(int(stride), 1)
    train = np.asarray(train, bool)
    sel = train[::k]
    y = np.asarray(y_record, float)[::k][sel]

    def simulate(cfg):
        if k > 1:
            return chain.voltage(cfg, coarse=coarse, quantise=False, stride=k)[sel]
        if coarse:
            return chain.voltage(cfg, coarse=True, quantise=False)[train]
        return to_record(chain.voltage(cfg, quantise=False))[train]
    return y, sel, simulate


def specs(chain: BenchChain, hints: dict | None = None) -> dict:
    """Every candidate form's search (spec key -> bounds, grid, configuration) for ``chain``'s grid."""
    return _specs(chain, float(chain.t[1] - chain.t[0]), float(chain.t[-1] - chain.t[0]), hints or {})


def fit_samples(chain: BenchChain, y_record, train, to_record, stride: int):
    """Public form of :func:`_fit_samples` (the samples a fit uses and the simulation of them)."""
    return _fit_samples(chain, y_record, train, to_record, stride)


def fit(chain: BenchChain, y_record, train, cause: str, to_record=None, hints: dict | None = None,
        stride: int = 1) -> Fit:
    """Fit the candidate ``cause`` on the record samples ``train`` (bool mask on the record): every
    form of :data:`FORMS` (a cause with one form: that one; a spec key ``"cause:form"``: that form),
    the form chosen by :func:`choose_form`. Arguments as :func:`fit_form`."""
    keys = FORMS.get(cause, (cause,))
    fits = [fit_form(chain, y_record, train, k, to_record, hints, stride) for k in keys]
    return choose_form(fits, y_record, train, to_record, chain, hints)


def choose_form(fits: list, y_record, train, to_record=None, chain=None, hints=None) -> Fit:
    """The simplest form (``fits[0]``) unless a richer one beats the best so far by the nested F
    test (:func:`flexfmu.diagnosis.selection.nested_f_test`, alpha ``NESTED_ALPHA``) on the fitting
    part, with each form's own parameter count (a form of equal count, e.g. power-law creep
    against one time constant: the same test with one degree of freedom); a richer form with a
    parameter on a bound of its search (:func:`at_bounds`, given ``chain``) or one the record
    cannot resolve (:func:`form_unresolved`: a lag) is not taken. The tests
    are in ``Fit.message`` when a richer form was tried."""
    from flexfmu.diagnosis.selection import nested_f_test
    to_record = to_record or (lambda v: v)
    train = np.asarray(train, bool)
    y = np.asarray(y_record, float)[train]
    best = fits[0]
    notes = []
    for f in fits[1:]:
        r = to_record(f.prediction)[train] - y
        t = nested_f_test(best.train_rmse ** 2, f.train_rmse ** 2, best.n_params, f.n_params, r)
        walls = at_bounds(chain, f, hints) if chain is not None else []
        unresolved = form_unresolved(f, best, y_record, train, to_record)
        notes.append(f"{f.parameters.get('form')} against {best.parameters.get('form')}: F test p = {t['p']:.3g}"
                     + (f", at a bound: {', '.join(walls)}" if walls else "")
                     + (f", {unresolved}" if unresolved else ""))
        if t["passes"] and f.train_rmse < best.train_rmse and not walls and not unresolved:
            best = f
    if notes:
        best.message = "; ".join([best.message] * bool(best.message) + notes)
    best.forms = {(f.form or f.cause): f for f in fits if f is not best}
    return best


#: a lag plus delay is named only if it removes at least this share of what the pure delay leaves
#: beyond noise, on the rms (``selection.excess_gain``; the pairs' ``PAIR_MIN_GAIN``)
LAG_MIN_EXCESS_GAIN = 0.2


def form_unresolved(f: Fit, simpler: Fit, y_record, train, to_record=None) -> str:
    """Why the record cannot resolve the richer form ``f`` against ``simpler`` ("" if it can).

    Lag plus delay (``delay:lag``) against the pure delay: on a slow input a first-order lag of
    tau delays by tau and lowers the amplitude at f by only (2 pi f tau)^2 / 2, so a small lag
    passes the F test on whatever model error the pure delay leaves (a replay that is not the
    record's generator: the precision test's pure FFT delay at 100 Hz took a 1.3 ms lag, 3.3e-5
    of the 1 Hz amplitude, 0.07 noise rms). The lag is resolvable only if it removes at least
    :data:`LAG_MIN_EXCESS_GAIN` of the pure delay's error beyond noise on the fitting part
    (``selection.excess_gain`` of the two train mean squares, the noise the robust
    :func:`flexfmu.diagnosis.statistics.noise_rms` of the pure delay's residual there)."""
    if (f.form or f.cause) != "delay:lag" or (simpler.form or simpler.cause) != "delay":
        return ""
    g = lag_excess_gain(f, simpler, y_record, train, to_record)
    if g >= LAG_MIN_EXCESS_GAIN:
        return ""
    return (f"lag {f.parameters.get('lag', 0.0) * 1e3:.3g} ms not resolvable: removes {g:.2g} of the pure "
            f"delay's error beyond noise (needs {LAG_MIN_EXCESS_GAIN:g})")


def lag_excess_gain(lagged: Fit, pure: Fit, y_record, train, to_record=None) -> float:
    """``selection.excess_gain`` of the lag-plus-delay fit ``lagged`` over the pure delay ``pure``
    on the fitting part ``train``: 1 - sqrt((MSE_lag - s^2) / (MSE_pure - s^2)), s the robust noise
    rms (:func:`flexfmu.diagnosis.statistics.noise_rms`) of the pure delay's residual there."""
    from flexfmu.diagnosis.selection import excess_gain
    from flexfmu.diagnosis.statistics import noise_rms
    to_record = to_record or (lambda v: v)
    train = np.asarray(train, bool)
    r = to_record(pure.prediction)[train] - np.asarray(y_record, float)[train]
    return float(excess_gain(lagged.train_rmse ** 2, pure.train_rmse ** 2, noise_rms(r) ** 2))


def form_fit(f: Fit, key: str) -> Fit:
    """The fit of ``f``'s cause in the form ``key`` (``f`` itself, or one of the other forms fitted
    beside it, :func:`choose_form`); ``f`` if that form was not fitted."""
    return f if (f.form or f.cause) == key else f.forms.get(key, f)


def scaled_residual(simulate, config, y, scale: float):
    """The least-squares residual of a candidate: ``theta -> (simulate(config(theta)) - y) / scale``,
    with 1e3 where the model rejects the parameters or gives a non-finite value (so a fit is
    pushed back, never handed a NaN)."""
    def residual(th):
        try:
            v = simulate(config(th))
        except Exception:  # noqa: BLE001 - a parameter the model rejects: a large residual
            return np.full(y.size, 1e3)
        r = (v - y) / scale
        return np.where(np.isfinite(r), r, 1e3)
    return residual


def fit_form(chain: BenchChain, y_record, train, cause: str, to_record=None, hints: dict | None = None,
             stride: int = 1) -> Fit:
    """Fit the candidate form ``cause`` (a spec key) on the record samples ``train`` (bool mask on the record).

    ``to_record`` maps a prediction on the chain's grid to the record's
    samples (identity if the grid is the record's). ``hints``:
    ``{"frequencies": [...]}`` spectral peaks of the baseline residual [Hz],
    added to the resonance grid (the misfit of a ringing is very
    oscillatory in the frequency).

    ``stride``: for the causes in :data:`STRIDED`, the fit uses every ``stride``-th record
    sample of ``train`` (:func:`_fit_samples`); the prediction is on the full grid.
    """
    to_record = to_record or (lambda v: v)
    coarse = chain.every > 1
    h = float(chain.t[1] - chain.t[0])
    key = cause
    spec = _specs(chain, h, float(chain.t[-1] - chain.t[0]), hints or {})[key]
    cause = spec.cause
    k = max(int(stride), 1) if cause in STRIDED else 1
    y, sel, simulate = _fit_samples(chain, y_record, train, to_record, k)
    lo, hi = np.asarray(spec.bounds[0], float), np.asarray(spec.bounds[1], float)
    scale = max(float(np.std(y)), 1e-12)

    residual = scaled_residual(simulate, spec.to_config, y, scale)

    best, best_cost = None, math.inf
    grid = (spec.grid if cause != "hysteresis" else
            _hysteresis_starts(chain, y, sel if k > 1 else train, coarse, to_record, stride=k))
    if key == "nonlinearity:offset":
        grid = list(grid) + _map_starts(spec, y, simulate)
    for g in grid:
        th = np.clip(np.asarray(g, float), lo, hi)
        c = float(np.sum(residual(th) ** 2))
        if c < best_cost:
            best, best_cost = th, c
    x_scale = np.maximum(np.abs(hi - lo) / 20.0, 1e-9)
    if cause == "offset_drift":
        # offset and drift are referred to the bridge output: the recorded scale over the gain
        x_scale[:2] = np.array([scale, scale / max(chain.t[-1] - chain.t[0], 1e-9)]) / chain.gain
    if cause == "hysteresis":
        x_scale[4] = scale / chain.gain
    try:
        res = least_squares(residual, best, bounds=(lo, hi), x_scale=x_scale, method="trf",
                            max_nfev=(12 if cause == "hysteresis" else 25) * len(best), xtol=1e-8, ftol=1e-10)
        th = res.x if float(np.sum(res.fun ** 2)) <= best_cost else best
        ok, msg = True, ""
    except Exception as exc:  # noqa: BLE001
        th, ok, msg = best, False, str(exc)
    cfg = spec.to_config(th)
    pred = chain.voltage(cfg)
    rmse = float(np.sqrt(np.mean((to_record(pred)[train] - np.asarray(y_record, float)[train]) ** 2)))
    params = {n: float(v) for n, v in spec.report(th).items()}
    if key in FORM_NAMES:
        params["form"] = FORM_NAMES[key]
    return Fit(cause, len(spec.names), params, cfg, pred, rmse, ok=ok, message=msg, theta=tuple(float(v) for v in th),
               form=key if key != cause else "")


def _hysteresis_starts(chain: BenchChain, y, train, coarse: bool, to_record, n_best: int = 2,
                       stride: int = 1) -> list:
    """Good starting points for the hysteresis fit, cheaply.

    The play outputs depend on the span only, the weights' shape only
    reweights them, and the output is nearly linear in the fraction. So the
    plays are computed once per span of a log grid (``hysteresis.play_outputs``
    on the elastic strain, the sensor's own operator), every shape of a grid
    is tried by reweighting, and the fraction comes from a linear fit of the
    voltage between fraction 0 and 0.1 (exact voltages from the chain's
    gauges and bridge). The ``n_best`` best (fraction, span, shape) are
    returned for the full evaluations and the refinement. ``stride`` (``train`` then a mask on
    the record decimated by it): every ``stride``-th sample only, as :func:`fit_pair`.
    """
    from flexfmu.sensing import gauge, hysteresis
    params = chain.sensor_params(Config(sensor_variant="hysteresis"))
    model = strain_sensor.StrainSensor(params)
    t = chain.t
    m = chain.moment({})
    step = (chain.every if coarse else 1) * max(int(stride), 1)
    if step > 1:
        t, m = t[::step], m[::step]
    eps = model._elastic(m)
    ro = chain.replay_readout()

    def volts(e):
        top, bot = gauge.gauge_resistance_change(e, params.design.GF)
        v = bridge.record(t, top, bot, ro)[1]
        return (v if coarse or stride > 1 else to_record(v))[train]

    v0 = volts(eps)
    scored = []
    n = int(params.hysteresis_thresholds)
    for span in (0.01, 0.02, 0.04, 0.07, 0.12, 0.2, 0.3, 0.45, 0.7, 1.0, 1.5):
        r = hysteresis.threshold_grid(n, span * abs(params.strain_ref))
        W = hysteresis.play_outputs(eps, r, np.full(r.shape, eps[0]))
        for shape in (-2.0, -1.0, 0.0, 1.0, 2.0):
            p = np.asarray(hysteresis.uniform_model(1.0, r[-1] * n / (n - 1) if n > 1 else 1.0, n, shape).p)
            H = hysteresis.weighted_sum(W, p)                   # the fully hysteretic strain
            dv = (volts(0.9 * eps + 0.1 * H) - v0) / 0.1
            # the fraction and the branch gain, linearly: y - v0 ~ f dv + (g - 1) v0
            # and the offset of the loop (the play states at the start are not known): a constant
            X = np.column_stack([dv, v0, np.ones_like(v0)])
            if float(dv @ dv) <= 0:
                continue
            (f, g1, c), *_ = np.linalg.lstsq(X, y - v0, rcond=None)
            f, g = float(np.clip(f, 0.0, 1.0)), float(np.clip(1.0 + g1, 0.2, 5.0))
            cost = float(np.sum((y - v0 - f * dv - (g - 1.0) * v0 - c) ** 2))
            scored.append((cost, [f, span, shape, g, float(np.clip(c / chain.gain, -1.0, 1.0))]))
    scored.sort(key=lambda c: c[0])
    return [x for _, x in scored[:n_best]] or [[0.05, 0.1, 0.0, 1.0, 0.0]]


def spec_key(f: "Fit", other: str = "") -> str:
    """The spec of ``f``'s form; the nonlinearity paired with hysteresis is the loop's output map
    (:data:`MAP_BOUND`)."""
    if f.cause == "nonlinearity" and other == "hysteresis":
        return "output_map"
    return f.form or f.cause


def pair_part(f: "Fit", other: str) -> "Fit":
    """The fit of ``f``'s cause that a pair with ``other`` starts from: ``f``, except the
    nonlinearity beside hysteresis, which is the loop's output map (:func:`spec_key`) and starts
    from the nonlinearity's form through zero (the loop has an offset of its own: a map's offset
    beside it would be the same parameter twice, and its vector does not fit the map's)."""
    if f.cause == "nonlinearity" and other == "hysteresis":
        return form_fit(f, "nonlinearity")
    return f


def fit_key(f: "Fit") -> str:
    """The spec keys of ``f`` joined by "+" ("a", "a:form", "a+b"): what a refit of the same
    form takes (:func:`flexfmu.diagnosis.bench.rule.refit` looks each part up in ``_specs``)."""
    return "+".join(f.part_keys) if f.part_keys else (f.form or f.cause)


def can_pair(a: str, b: str) -> bool:
    """True if ``a`` and ``b`` are two different effects (not one containing the other)."""
    return a != b and frozenset((a, b)) not in _NO_PAIR and not {a, b} & _ALONE


def merge_configs(a: Config, b: Config, GF0: float) -> Config:
    """One configuration with the changes of both (hysteresis + creep: the HysteresisCreep sensor)."""
    variants = {a.sensor_variant, b.sensor_variant} - {"linear"}
    if variants == {"hysteresis", "creep"} or "hysteresis_creep" in variants:
        variant = "hysteresis_creep"
    else:
        variant = variants.pop() if variants else "linear"
    sensor = {**a.sensor, **b.sensor}
    if "GF" in a.sensor and "GF" in b.sensor:            # two scale factors of the gauge factor
        sensor["GF"] = a.sensor["GF"] * b.sensor["GF"] / GF0
    readout = {**a.readout, **b.readout}
    if "offset" in a.readout and "offset" in b.readout:   # two offsets add
        readout["offset"] = a.readout["offset"] + b.readout["offset"]
    return Config(variant, {**a.arm, **b.arm}, sensor, readout)


def fit_pair(chain: BenchChain, y_record, train, first: Fit, second: Fit, to_record=None,
             hints: dict | None = None, max_nfev: int = 6, stride: int = 1) -> Fit:
    """Fit the two candidates of ``first`` and ``second`` together, from their single fits.

    The parameter vector is the two single vectors side by side; bounded
    least squares refines them jointly (``max_nfev`` evaluations per
    parameter). Returns a Fit named ``"a+b"`` (first's cause first) with
    ``parts`` = (a, b) and the parameters of both (a name both have is
    prefixed with its cause).

    ``stride``: the fit uses every ``stride``-th record sample of ``train`` (the sensor and
    readout run on those samples only; the arm on the full grid), the prediction is on the
    full grid. Only for a grid on the record's samples (``to_record`` a plain subsampling).
    """
    to_record = to_record or (lambda v: v)
    coarse = chain.every > 1
    k = max(int(stride), 1)
    h = float(chain.t[1] - chain.t[0])
    specs = _specs(chain, h, float(chain.t[-1] - chain.t[0]), hints or {})
    sa, sb = specs[spec_key(first, second.cause)], specs[spec_key(second, first.cause)]
    na = len(sa.names)
    GF0 = chain.design.GF
    train = np.asarray(train, bool)
    y_full = np.asarray(y_record, float)
    y, sel, simulate = _fit_samples(chain, y_record, train, to_record, k)
    lo = np.concatenate([sa.bounds[0], sb.bounds[0]]).astype(float)
    hi = np.concatenate([sa.bounds[1], sb.bounds[1]]).astype(float)
    scale = max(float(np.std(y)), 1e-12)

    def config(th):
        return merge_configs(sa.to_config(th[:na]), sb.to_config(th[na:]), GF0)

    residual = scaled_residual(simulate, config, y, scale)

    th0 = np.clip(np.concatenate([first.theta, second.theta]), lo, hi)
    best, best_cost = th0, float(np.sum(residual(th0) ** 2))
    # the second given the first: its grid with the first held at its single fit (the second's
    # single fit explained part of the first's share too). Hysteresis: its cheap starts on the
    # data less what the first changes.
    if second.cause == "hysteresis":
        v0 = simulate(Config())
        v1 = to_record(first.prediction)[::k][sel]
        g2 = [np.concatenate([_g, [0.0]])[:len(sb.names)]
              for _g in _hysteresis_starts(chain, y - (v1 - v0), sel if k > 1 else train, coarse, to_record,
                                           n_best=3, stride=k)]
    else:
        g2 = list(sb.grid)
        if len(g2) > PAIR_GRID:
            g2 = [g2[i] for i in np.unique(np.linspace(0, len(g2) - 1, PAIR_GRID).astype(int))]
    for g in g2:
        th = th0.copy()
        th[na:] = np.clip(np.asarray(g, float), lo[na:], hi[na:])
        c = float(np.sum(residual(th) ** 2))
        if c < best_cost:
            best, best_cost = th, c
    x_scale = np.maximum(np.abs(hi - lo) / 20.0, 1e-9)
    for i, c in ((0, first.cause), (na, second.cause)):
        if c == "offset_drift":
            x_scale[i:i + 2] = np.array([scale, scale / max(chain.t[-1] - chain.t[0], 1e-9)]) / chain.gain
        if c == "hysteresis":
            x_scale[i + 4] = scale / chain.gain
    ok, msg = True, ""
    try:
        res = least_squares(residual, best, bounds=(lo, hi), x_scale=x_scale, method="trf",
                            max_nfev=max_nfev * len(best), xtol=1e-8, ftol=1e-10)
        th = res.x if float(np.sum(res.fun ** 2)) <= best_cost else best
    except Exception as exc:  # noqa: BLE001
        th, ok, msg = best, False, str(exc)
    cfg = config(th)
    pred = chain.voltage(cfg)
    rmse = float(np.sqrt(np.mean((to_record(pred)[train] - y_full[train]) ** 2)))
    ka, kb = spec_key(first, second.cause), spec_key(second, first.cause)
    pa, pb = sa.report(th[:na]), sb.report(th[na:])
    for p, key in ((pa, ka), (pb, kb)):
        if key in FORM_NAMES and key != "output_map":
            p["form"] = FORM_NAMES[key]
    params = {}
    for cause, p, other in ((first.cause, pa, pb), (second.cause, pb, pa)):
        for k, v in p.items():
            params[f"{cause}.{k}" if k in other else k] = v if isinstance(v, str) else float(v)
    if "output_map" in (ka, kb):                 # plays with a nonlinear output map: one saturating loop
        params["form"] = FORM_NAMES["output_map+hysteresis"]
    return Fit(f"{first.cause}+{second.cause}", na + len(sb.names), params, cfg, pred, rmse, ok=ok, message=msg,
               theta=tuple(float(v) for v in th), parts=(first.cause, second.cause),
               part_keys=(spec_key(first, second.cause), spec_key(second, first.cause)))


#: the largest distance (root sum of squares of the relative differences of frequency and decrement)
#: between a fitted resonance and the record's own ringing (:func:`resonance_unseen`)
RINGING_MISMATCH = 0.5


def resonance_unseen(fit_: Fit, t, u, y, sigma: float) -> str | None:
    """Why the ``resonance`` fit ``fit_`` is not the mode the record ``(t, u, y)`` shows, or None.

    A resonance is a finding only if its mode is excited and seen. Where the input holds still
    after moving (a stair's steps), the record rings freely at its own mode however it was
    excited: :func:`flexfmu.diagnosis.residuals.record_ringing` measures that frequency and
    decrement on the record itself (noise ``sigma`` [V]). Not physical:

    * the record has such still stretches but nothing rings above 4 noise rms after any of them
      (the mode is not excited, or not seen);
    * it rings, and its ringing is at least as close to the rig's own mode (``ClampedArmParams``:
      the thesis' 21.3 Hz, decrement 0.1094) as to the fitted one, distance the root sum of
      squares of the relative differences of frequency and decrement: the fit took up something
      else (the timing of the steps, a creep's tail), not a mode the record shows;
    * it rings, and the fitted mode is more than :data:`RINGING_MISMATCH` (that distance) off it.

    A record without still stretches after moving (a sine, a sweep) shows no free ringing: None
    (the fit is judged by the selection alone)."""
    if fit_.cause != "resonance":
        return None
    from flexfmu.diagnosis.residuals import record_ringing
    ring = record_ringing(t, u, y, max(float(sigma), 1e-300))
    if not ring["n_events"]:
        return None
    f_c, d_c = float(fit_.parameters["f_d"]), float(fit_.parameters["log_decrement"])
    if not ring["n_ringing"]:
        return (f"the record shows no ringing above 4 noise rms after any of its {ring['n_events']} "
                f"still stretches: its mode is not excited or not seen, so the fitted {f_c:.4g} Hz "
                f"(decrement {d_c:.3g}) is not a finding")
    rig_ = bench.ClampedArmParams()
    f_m, d_m = float(ring["frequency"]), float(ring["log_decrement"])

    def dist(f, d):
        return math.hypot((f - f_m) / f_m, (d - d_m) / max(abs(d_m), 1e-3))
    if dist(rig_.f_d, rig_.log_decrement) <= dist(f_c, d_c):
        return (f"the record rings at {f_m:.4g} Hz, decrement {d_m:.3g} after {ring['n_ringing']} of its "
                f"steps: the rig's own mode ({rig_.f_d:.4g} Hz, {rig_.log_decrement:.4g}) is as close "
                f"to it as the fitted {f_c:.4g} Hz, {d_c:.3g}, which takes up something else")
    if dist(f_c, d_c) > RINGING_MISMATCH:
        return (f"the record rings at {f_m:.4g} Hz, decrement {d_m:.3g} after {ring['n_ringing']} of its "
                f"steps, the fitted mode {f_c:.4g} Hz, {d_c:.3g} is {dist(f_c, d_c):.2g} off it "
                f"(at most {RINGING_MISMATCH:g}): not the mode the record shows")
    return None


#: A ``creep`` whose slowest time constant is at most this many times the decay time of the
#: record's own ringing (``creep_within_ringing``) settles no slower than the ringing dies out.
RINGING_SETTLE = 1.2


def creep_within_ringing(fit_: Fit, t, u, y, sigma: float) -> str | None:
    """Why the ``creep`` fit ``fit_`` is also a rate-independent loop's answer to the ringing, or None.

    A rate-independent loop moves only while its input moves. During a stair's hold the only
    motion is the arm's free ringing, whose amplitude decays as exp(-t / tau_r), tau_r = 1 / (f_d
    delta) (Eq. 3.25: delta = ln(x_1 / x_2), the log of two successive peaks, one period apart): a loop
    whose slope is bounded changes after t by at most its slope times the input's remaining total
    variation, which decays with tau_r. So a settling that ends with the ringing can be a loop
    whose minor loops do not close (a Bouc-Wen loop loses its memory to a decaying ringing, as a
    core is demagnetised) as well as creep; one that goes on after the ringing has died cannot.
    :func:`flexfmu.diagnosis.residuals.record_ringing` measures f_d and delta on the record (noise
    ``sigma`` [V]). A note (the record cannot tell the two apart) when the record rings after its
    steps and the creep's slowest time constant (``tau``, ``tau2``) is at most
    :data:`RINGING_SETTLE` x tau_r; None for another cause, a power-law creep (no time constant),
    or a record without free ringing (a sine, a sweep, slow ramps)."""
    if fit_.cause != "creep" or "tau" not in fit_.parameters:
        return None
    from flexfmu.diagnosis.residuals import record_ringing
    ring = record_ringing(t, u, y, max(float(sigma), 1e-300))
    if not ring["n_ringing"]:
        return None
    f_m, d_m = float(ring["frequency"]), float(ring["log_decrement"])
    if not (f_m > 0 and d_m > 0):
        return None
    tau_r = 1.0 / (f_m * d_m)
    taus = [float(fit_.parameters[k]) for k in ("tau", "tau2") if fit_.parameters.get(k) is not None]
    slow = max(taus)
    if slow > RINGING_SETTLE * tau_r:
        return None
    return (f"the creep's slowest time constant {slow:.3g} s is within {RINGING_SETTLE:g} x the decay "
            f"time {tau_r:.3g} s of the ringing the record shows after {ring['n_ringing']} of its steps "
            f"({f_m:.4g} Hz, decrement {d_m:.3g}): its settling ends with the ringing, so a "
            f"rate-independent loop driven by the ringing (hysteresis) could explain it as well")


def at_bounds(chain: BenchChain, fit_: Fit, hints: dict | None = None) -> list:
    """The nonlinear parameters of ``fit_`` (a single or a pair) that sit on a bound of their
    search (within 0.1 % of the range): a fit that ran into a wall is degenerate, not a finding.
    Linear parameters (gain, offset, drift) and a zero delay are not counted."""
    h = float(chain.t[1] - chain.t[0])
    dur = float(chain.t[-1] - chain.t[0])
    specs = _specs(chain, h, dur, hints or {})
    keys = fit_.part_keys or (fit_.form or fit_.cause,)
    th = np.asarray(fit_.theta, float)
    out, i = [], 0
    for key in keys:
        s = specs[key]
        c = s.cause
        k = len(s.names)
        lo, hi = np.asarray(s.bounds[0], float), np.asarray(s.bounds[1], float)
        for j, name in enumerate(s.names):
            if name in ("gain", "branch_gain", "offset", "drift", "shape", "sensitivity") or c in ("gain", "offset_drift"):
                continue                                  # linear, or a spread whose limit is no wall
            if c == "delay":
                continue                                  # 0 is "no delay"; the upper bound is 20 % of the record
            v = th[i + j] if i + j < th.size else math.nan
            tol = 1e-3 * (hi[j] - lo[j])
            if (v <= lo[j] + tol and name != "fraction") or v >= hi[j] - tol:   # fraction 0: no loop
                out.append(f"{c}.{name}" if len(keys) > 1 else name)
        i += k
    return out
