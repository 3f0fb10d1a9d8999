"""The strain sensor of one arm: hinge moment -> gauge strain -> relative resistance changes.

Chain (ports of interfaces.md, StrainSensor)
--------------------------------------------
inputs ``beta`` [rad] and ``moment`` [N m] of the hinge; outputs ``dr_top``,
``dr_bottom`` [-] and ``strain`` [-].

1. Elastic strain from the moment (:func:`flexfmu.sensing.beam.moment_to_strain`):
   ``eps0 = strain_per_newton * moment / lever``, Eq. 3.12 for design 2
   (the thesis' strain model by default). With the measured K = 83.9 N m/rad
   the extra compliance sits outside the gauge section (Sec. 5.2.2), so the
   gauge strain follows the moment, not the angle; ``beta`` is accepted (the
   port contract) and checked, but not used. The same moment gives the same
   strain from the bench rig or the flexible airframe.
2. Variant:

   * ``linear``: ``eps = eps0`` (baseline).
   * ``creep``: ``eps = Prony[eps0]`` (:mod:`flexfmu.sensing.creep`), unity DC gain,
     ``G = 1 - sum c_i``: viscoelastic creep of the printed material.
   * ``hysteresis``: ``eps = PI[eps0]`` (:mod:`flexfmu.sensing.hysteresis`), unity
     branch gain: rate-independent hysteresis of the printed gauge.
   * ``hysteresis_creep``: ``eps = PI[Prony[eps0]]``: the material creeps
     under the load (a linear time-dependent map from load to strain) and
     the gauge reads that strain with its rate-independent hysteresis.

   Both operators start relaxed at the first input (Prony states at rest,
   plays centred, so a sensor starting under load, e.g. in hover, shows no
   spurious offset).
3. Static nonlinearity of the printed gauge (zero in the baseline; the
   ``nonlinearity`` extension of the diagnosis unlocks it): the strain the
   gauges respond to is ``eps (1 + n2 s + n3 s^2)`` with ``s = eps /
   strain_ref`` the strain as a fraction of full scale
   (:func:`static_nonlinearity`). A single-valued curve, the same on loading
   and unloading.
4. Gauges (Eq. 5.1, :mod:`flexfmu.sensing.gauge`): ``dr_top = GF eps``,
   ``dr_bottom = -GF eps``; GF = -4.6741 (design 2). ``strain`` reports eps,
   the strain the gauges respond to (Eq. 5.1 holds between the ports).

Defaults (realistic magnitudes for the printed sensor): hysteresis share
0.1 on thresholds up to 0.3 of the 12 N strain, so a 0-12 N cycle opens by
about 3 % of full scale; creep amplitude 3 % with tau = 2 s.

Time semantics: ``step(t, dt, beta, moment)`` advances from t to t + dt
with the inputs held over the step and returns the outputs at t + dt. The
vectorised :func:`StrainSensor.simulate` on a grid t_0..t_N equals
``step(t_0, 0, ., m_0)`` followed by ``step(t_{k-1}, t_k - t_{k-1}, ., m_k)``.
"""
from __future__ import annotations

import dataclasses
from math import isfinite
from dataclasses import dataclass, field, replace

import numpy as np

from flexfmu import _checks
from flexfmu.errors import FlexError
from flexfmu.sensing import beam, creep, hysteresis
from flexfmu.sensing.gauge import gauge_resistance_change

VARIANTS = ("linear", "hysteresis", "creep", "hysteresis_creep")
#: Prony terms a creep FMU takes beyond its first (ports ``creep_amplitude2..``, ``creep_tau2..``,
#: declared after the old ports): two time constants, or a power law (Findley) as a spectrum of terms
EXTRA_CREEP_TERMS = 7


def _extra_creep_fields() -> list:
    out = []
    for i in range(2, EXTRA_CREEP_TERMS + 2):
        out.append((f"creep_amplitude{i}", float, _checks.param(0.0, "1", f"Prony amplitude c_{i} (0 = no term {i})")))
        out.append((f"creep_tau{i}", float, _checks.param(1.0, "s", f"Prony time constant tau_{i}", positive=True)))
    return out


#: The creep StrainSensors' Prony terms 2 .. EXTRA_CREEP_TERMS + 1 (Eq. 5.4 with more terms), FMU
#: ports declared after the older ones: ``creep_amplitude<i>`` (0 = no term ``i``), ``creep_tau<i>``.
ExtraCreepTerms = dataclasses.make_dataclass("ExtraCreepTerms", _extra_creep_fields(), frozen=True,
                                            namespace={"__post_init__": _checks.check_params})
ExtraCreepTerms.__module__ = __name__
ExtraCreepTerms.__doc__ = ("The creep StrainSensors' Prony terms 2 .. 8 (amplitude 0: no term), after "
                           "the first term of StrainSensorParams.")


def extra_creep_ports() -> list:
    """The names of :class:`ExtraCreepTerms`' ports, in port order."""
    return [f.name for f in dataclasses.fields(ExtraCreepTerms)]


def creep_terms(values: dict) -> tuple[tuple, tuple]:
    """(amplitudes, taus) of the Prony terms in ``values`` (port names -> floats): the first term
    ``creep_amplitude``/``creep_tau`` (kept even at 0), then each ``creep_amplitude<i>`` that is
    not 0 with its ``creep_tau<i>``. The keys are removed from ``values``."""
    amps = [float(values.pop("creep_amplitude", 0.03))]
    taus = [float(values.pop("creep_tau", 2.0))]
    for i in range(2, EXTRA_CREEP_TERMS + 2):
        a, tau = values.pop(f"creep_amplitude{i}", 0.0), values.pop(f"creep_tau{i}", 1.0)
        if a != 0.0:
            amps.append(float(a))
            taus.append(float(tau))
    return tuple(amps), tuple(taus)


@dataclass(frozen=True)
class StrainSensorParams:
    """Parameters of a StrainSensor (defaults: design 2, thesis strain model)."""

    variant: str = "linear"                 # linear | hysteresis | creep | hysteresis_creep
    design: beam.SensorDesign = field(default_factory=lambda: beam.PRESETS["design2"])  # geometry, E, GF (SI)
    strain_model: str = _checks.param(
        "thesis", "1", "strain model: 0 = thesis Eq. 3.8/3.12 (default), 1 = beam e*M/(E*I), 2 = slope", choices=beam.STRAIN_MODELS)
    force_ref: float = _checks.param(
        12.0, "N", "full-scale force at the motor (hysteresis thresholds)")
    hysteresis_fraction: float = _checks.param(0.1, "1", "hysteretic share of the PI response")
    hysteresis_span: float = _checks.param(0.3, "1", "largest play threshold / full-scale strain")
    hysteresis_shape: float = _checks.param(
        0.0, "1", "spread of the hysteretic weights over the plays, p_i ~ (i/(n-1))^shape (0 = equal, < 0 = on the small thresholds)")
    hysteresis_thresholds: int = _checks.param(8, "1", "number of plays (integer)", integer=True)
    # Prony amplitudes c_i [-] (G = 1 - sum c_i)
    creep_amplitudes: tuple = _checks.param((0.03,), "1", "Prony amplitude c_1")
    # Prony time constants tau_i [s]
    creep_taus: tuple = _checks.param((2.0,), "s", "Prony time constant tau_1")
    nonlinearity2: float = _checks.param(
        0.0, "1", "quadratic term n2 of the static gauge nonlinearity eps*(1 + n2 s + n3 s^2), s = eps/full-scale strain")
    nonlinearity3: float = _checks.param(0.0, "1", "cubic term n3 of the static gauge nonlinearity")

    def __post_init__(self):
        if self.variant not in VARIANTS:
            raise FlexError(f"variant {self.variant!r} unknown; choose from {', '.join(VARIANTS)}")
        if not isinstance(self.design, beam.SensorDesign):
            raise FlexError("design must be a flexfmu.sensing.beam.SensorDesign")
        beam.check_strain_model(self.strain_model)
        _checks.scalar("force_ref", self.force_ref, positive=True)
        _checks.scalar("hysteresis_fraction", self.hysteresis_fraction)
        _checks.scalar("hysteresis_span", self.hysteresis_span, positive=True)
        _checks.scalar("hysteresis_shape", self.hysteresis_shape)
        if int(self.hysteresis_thresholds) != self.hysteresis_thresholds or self.hysteresis_thresholds < 1:
            raise FlexError(f"hysteresis_thresholds must be a positive integer, got {self.hysteresis_thresholds}")
        if len(self.creep_amplitudes) != len(self.creep_taus):
            raise FlexError("creep_amplitudes and creep_taus must have the same length")
        creep.from_creep(self.creep_amplitudes, self.creep_taus)  # validates
        _checks.scalar("nonlinearity2", self.nonlinearity2)
        _checks.scalar("nonlinearity3", self.nonlinearity3)

    @property
    def strain_ref(self) -> float:
        """Full-scale strain [-]: the strain at ``force_ref`` at the motor."""
        return beam.strain_per_newton(self.design, self.strain_model) * self.force_ref

    def replace(self, **changes) -> "StrainSensorParams":
        return replace(self, **changes)


def static_nonlinearity(eps, strain_ref: float, n2: float, n3: float):
    """``eps (1 + n2 s + n3 s^2)``, ``s = eps / strain_ref`` (module docstring, step 3)."""
    s = eps / strain_ref
    return eps * (1.0 + s * (n2 + n3 * s))


class StrainSensor:
    """One arm's strain sensor: stateful ``step`` and vectorised ``simulate`` (module docstring)."""

    def __init__(self, params: StrainSensorParams | None = None, **overrides):
        params = params or StrainSensorParams()
        self.params = params.replace(**overrides) if overrides else params
        p = self.params
        self.has_creep = p.variant in ("creep", "hysteresis_creep")
        self.has_hysteresis = p.variant in ("hysteresis", "hysteresis_creep")
        self.prony = creep.from_creep(p.creep_amplitudes, p.creep_taus)
        self.pi = hysteresis.uniform_model(p.hysteresis_fraction, p.hysteresis_span * abs(p.strain_ref),
                                           int(p.hysteresis_thresholds), p.hysteresis_shape)
        self._gain = beam.strain_per_newton(p.design, p.strain_model) / beam.lever_arm(p.design)
        self._nonlinear = p.nonlinearity2 != 0.0 or p.nonlinearity3 != 0.0
        self._strain_ref = p.strain_ref
        self.reset()

    def reset(self) -> None:
        self._creep = creep.PronyStepper(self.prony)
        self._plays = hysteresis.PIStepper(self.pi, relaxed=True)
        self._t_last: float | None = None
        self._gf = float(self.params.design.GF)
        _checks.scalar("GF", self._gf, nonzero=True)

    def _elastic(self, moment):
        return self._gain * moment  # beam.moment_to_strain, with its constant factor cached

    def step(self, t: float, dt: float, beta: float, moment: float) -> tuple[float, float, float]:
        """Advance t -> t + dt with (beta, moment) held; return (dr_top, dr_bottom, strain) at t + dt.

        Per-step form of :meth:`simulate` in Python floats (the same IEEE operations in the
        same order: equal bit for bit): the Prony terms by :class:`flexfmu.sensing.creep.PronyStepper`,
        the plays by :class:`flexfmu.sensing.hysteresis.PIStepper`, the gauges Eq. 5.1."""
        try:                                # one check of the four inputs (finite, dt >= 0)
            ok = isfinite(t) and isfinite(dt) and dt >= 0 and isfinite(beta) and isfinite(moment)
        except TypeError:
            ok = False
        if not ok:                          # name the bad input (raises)
            _checks.scalar("t", t)
            _checks.scalar("dt", dt, nonneg=True)
            _checks.scalar("beta", beta)
            _checks.scalar("moment", moment)
        eps = self._gain * float(moment)
        if self.has_creep:
            eps = self._creep.step(t, float(dt), eps)
        if self.has_hysteresis:
            eps = self._plays.step(eps)
        if self._nonlinear:
            s = eps / self._strain_ref      # static_nonlinearity, in floats
            eps = eps * (1.0 + s * (self.params.nonlinearity2 + self.params.nonlinearity3 * s))
        top = self._gf * eps                # gauge_resistance_change (Eq. 5.1)
        if not isfinite(top):
            _checks.scalar("strain", eps)
        return top, -top, eps

    def simulate(self, t, moment, beta=None):
        """Vectorised run over a grid (does not touch the stepper state).

        t [s] 1-D non-decreasing; moment [N m] same length; beta [rad] optional.
        Returns ``(dr_top, dr_bottom, strain)`` arrays.
        """
        t = _checks.time_grid("t", t)
        m = _checks.array("moment", moment, ndim1=True)
        _checks.same_length(t, moment=m)
        if beta is not None:
            _checks.same_length(t, beta=_checks.array("beta", beta, ndim1=True))
        eps = self._elastic(m)
        if self.has_creep:
            eps = creep.simulate(self.prony, t, eps)
        if self.has_hysteresis:
            eps = hysteresis.simulate(self.pi, eps, w0=np.full(self.pi.r.shape, eps[0]))
        if self._nonlinear:
            eps = static_nonlinearity(eps, self._strain_ref, self.params.nonlinearity2, self.params.nonlinearity3)
        top, bottom = gauge_resistance_change(eps, self.params.design.GF)
        return top, bottom, eps
