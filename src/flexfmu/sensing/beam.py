"""Sensor design calculations: Euler-Bernoulli beams with strain gauges (thesis 3.1-3.3, 4.1, 5.1, 7.1).

Two designs (thesis 3.1):

* **design 1**, a cantilever of length ``L`` with the gauges (length ``Ls``)
  at the clamped base, force at the free end (Eqs. 3.2-3.5, 3.9);
* **design 2**, a flexible section of length ``Ls`` (the gauges) followed by
  a rigid carbon rod of length ``Lc`` that carries the motor (Eqs. 3.10-3.13),
  modelled as a hinge at ``x_joint`` (Eq. 3.17) with rotational stiffness
  ``K`` (Eq. 3.20).

SI units everywhere (m, N, Pa). Every equation is implemented once; other
modules (sensor, FMU wrappers, fitting) call these functions.

Strain models (``strain_model``)
--------------------------------
``"thesis"`` (default) - the thesis' gauge strain, Eq. 3.9 (design 1) and
Eq. 3.12 *as printed* (design 2). It takes the strain as ``e*beta(x)/x``
(Eq. 3.8: the slope over x, i.e. the *average* curvature between the clamp and
x) rather than the local curvature. It reproduces the thesis' gauge factor
and sensitivities (design 2 at 5 V: 2.104 mV/N).

``"beam"`` - Euler-Bernoulli: ``eps(x) = e*M(x)/(E*I)``, averaged over the
gauge: ``e*mean(M)/(E I)`` with ``M(x) = F (x_F - x)``. Design 2:
``e F (4 Ls + 8 Lc)/(8 E I)`` (+1.57 % vs Eq. 3.12); design 1:
``e F (2L - Ls)/(2 E I)`` (-1.57 % full size, -4.85 % mini vs Eq. 3.9).

``"slope"`` - the exact average of the thesis' own Eq. 3.8 integrand
``e*beta(x)/x`` over the gauge (numerical Gauss quadrature of Eqs. 3.4/3.11).
For design 1 it equals Eq. 3.9. For design 2 it gives
``e F (6 Ls + 8 Lc)/(8 E I)``: **Eq. 3.12 as printed (3 Ls + 8 Lc) has an
integration slip** ((1/Ls) int_0^Ls (2Ls + 2Lc - x) dx = (3Ls + 4Lc)/2), worth
+4.70 % for design 2.

Thesis numbers that do not follow from its own equations
--------------------------------------------------------
(see ``docs/sensor-design.md``; :func:`flexfmu.sensing.design_checks.thesis_checks` computes all of them)

(a) SNR path of Sec. 7.1 (25 dB over -104.8 dB -> Delta R/R = 1.94e-4).
    Every printed number is reproduced by the *natural* exponential
    ``V = exp(dB/10)`` instead of ``V = 10**(dB/20)``: 12.2 = e^2.5 (not
    10^(25/20) = 17.8), 3.67e-4 = e^-7.91 (from the mistyped -79.1 dB;
    25 - 104.8 = -79.8), and 4.84e-4 = sqrt(2) e^-7.98 (so the -79.8 was used
    downstream). The same slip gives Sec. 5.2.2's "15.4 mV or -41.7 dB"
    (10 ln 0.0154 = -41.7; 20 log10 0.0154 = -36.2). With the convention
    ``dB = 10 log10(V_rms^2)`` and the rms of a 0..Fmax sine (AC part,
    amplitude V_max/2) against the rms noise, 25 dB needs
    Delta R/R = 1.16e-4 at Fmax, i.e. b = 57.7 mm (thesis' sqrt(2)-peak
    convention with correct dB: 5.79e-5, b = 72.6 mm).
(b) Table 4.1 heights: Eq. 3.5a with E = 2.3 GPa, 4 mm at 14 N, L = 308 mm
    gives d = 23.9 mm (b = 13 mm) and 20.5 mm (square), not 30.1 and 24.4.
    The table needs twice the second moment of area in both cases (1.99
    from the rounded heights), so one factor 2 explains both: equivalently E = 1.15 GPa,
    a 2 mm deflection limit, or 28 N. The mini heights (8.5, 6.9 mm) follow
    from the *table's* full heights by the equal-strain rule with e = d/2
    (not with e = b/2 of Sec. 4.1.1, which gives 13.0 and 10.5 mm). The
    presets keep e = b/2 as printed; for the square mini that puts the gauge
    12.2 mm from the neutral axis of a 6.9 mm beam - override e for physics.
(c) K = 6209 N m/rad "for b = 49 mm": Eq. 3.20 with b = d = 49 mm gives
    5.82e4 (the 48.5 mm of Eq. 7.1: 5.61e4). Eq. 3.20 with b = d = **28.0 mm** gives
    6209.1: the printed K belongs to a 28 mm square section (hypothesis; no
    single slip in Eq. 7.1 we tried yields 28 mm: dropping GF gives 29.0 mm).
(d) Eq. 3.8 slope-over-x versus e*M/(E*I): see strain models above.
Also: Eq. 5.3 prints (4L + Ls) where Eq. 3.9 combined with Eq. 5.2 gives
(4L - Ls); this module uses Eq. 3.9 (+3.1 % full size, +9.7 % mini vs 5.3).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from flexfmu import _checks
from flexfmu.errors import FlexError
from flexfmu.sensing.bridge import linearised_output
from flexfmu.sensing.gauge import gauge_resistance_change

STRAIN_MODELS = ("thesis", "beam", "slope")

# Gauss-Legendre nodes on [0, 1] (4 points: exact for polynomials up to degree 7)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


@dataclass(frozen=True)
class SensorDesign:
    """Geometry and material of a sensor arm (thesis Tables 4.1, 4.2).

    ``L`` set -> design 1 (cantilever, force at x = L); ``L`` None ->
    design 2 (flexible section Ls + rigid rod Lc, force at x = Ls + Lc).
    """

    name: str = "custom"
    Ls: float = _checks.param(0.019, "m", "gauge (flexible section) length")
    # rigid rod from the end of the flexible section to the motor [m] (design 2; unused for design 1)
    Lc: float = _checks.param(0.1445, "m", "rigid rod from the flexible section to the motor")
    b: float = _checks.param(0.013, "m", "width of the section")
    d: float = _checks.param(0.013, "m", "height of the section")
    e: float = _checks.param(0.0065, "m", "gauge to neutral axis")
    E: float = _checks.param(2.3e9, "Pa", "Young's modulus")
    GF: float = _checks.param(-4.6741, "1", "gauge factor (Eq. 5.1)")
    L: float | None = None   # cantilever length [m] (design 1 only)

    def __post_init__(self):
        for k in ("Ls", "b", "d", "e", "E"):
            _checks.scalar(k, getattr(self, k), positive=True)
        _checks.scalar("GF", self.GF, nonzero=True)
        if self.L is None:
            _checks.scalar("Lc", self.Lc, positive=True)
        else:
            _checks.scalar("Lc", self.Lc, nonneg=True)
            L = _checks.scalar("L", self.L, positive=True)
            if self.Ls > L:
                raise FlexError(f"Ls ({self.Ls:g} m) must not exceed the cantilever length L ({L:g} m)")

    @property
    def kind(self) -> str:
        """``"cantilever"`` (design 1) or ``"hinge"`` (design 2)."""
        return "hinge" if self.L is None else "cantilever"

    @property
    def I(self) -> float:  # noqa: E743 - the thesis' symbol
        """Second moment of area [m^4] (Eq. 3.3)."""
        return second_moment(self.b, self.d)

    @property
    def x_end(self) -> float:
        """End of the flexible part [m]: L (design 1) or Ls (design 2)."""
        return self.L if self.L is not None else self.Ls

    @property
    def x_force(self) -> float:
        """Position of the force (motor) along the arm [m]: L or Ls + Lc."""
        return self.L if self.L is not None else self.Ls + self.Lc

    def replace(self, **changes) -> "SensorDesign":
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return asdict(self)


def _design1(name, b, d, L, GF):
    # Sec. 4.1.1: "the parameter e is set to be e = b/2" (as printed; see module docstring (b))
    return SensorDesign(name=name, Ls=0.019, Lc=0.0, b=b, d=d, e=b / 2, E=2.3e9, GF=GF, L=L)


#: Presets: Table 4.1 (design 1, GF of the minis from Sec. 5.2.1) and Table 4.2 (design 2).
PRESETS: dict[str, SensorDesign] = {
    "design1-tall": _design1("design1-tall", 0.013, 0.0301, 0.308, -4.7101),
    "design1-square": _design1("design1-square", 0.0244, 0.0244, 0.308, -4.8303),
    "design1-tall-mini": _design1("design1-tall-mini", 0.013, 0.0085, 0.10267, -4.7101),
    "design1-square-mini": _design1("design1-square-mini", 0.0244, 0.0069, 0.10267, -4.8303),
    "design2": SensorDesign(name="design2", Ls=0.019, Lc=0.1445, b=0.013, d=0.013, e=0.0065,
                            E=2.3e9, GF=-4.6741, L=None),
}

#: Numbers printed in the thesis, for comparison.
THESIS = {
    "table41_height_tall": 0.0301, "table41_height_square": 0.0244,
    "table41_height_tall_mini": 0.0085, "table41_height_square_mini": 0.0069,
    "K_design2": 288.48, "K_required": 6209.0, "b_required": 0.049,
    "dr_required": 1.94e-4, "snr_db": 25.0, "noise_db": -104.8,
    "K_measured": 83.9, "f_n": 21.3, "log_decrement": 0.1094, "zeta": 0.0174,
    "c_thesis": 0.606, "m_arm": 0.13, "lever_table61": 0.1542,
}


def design(name: str = "design2", **overrides) -> SensorDesign:
    """A preset (``PRESETS``) with any field replaced (SI units)."""
    if name not in PRESETS:
        raise FlexError(f"sensor {name!r} unknown; choose from {', '.join(PRESETS)}")
    overrides = {k: v for k, v in overrides.items() if v is not None}
    return PRESETS[name].replace(**overrides) if overrides else PRESETS[name]


def _strain_model(strain_model: str) -> str:
    if strain_model not in STRAIN_MODELS:
        raise FlexError(f"strain_model {strain_model!r} unknown; choose from {', '.join(STRAIN_MODELS)}")
    return strain_model


# ---------------------------------------------------------------- beam theory

def second_moment(b, d):
    """Second moment of area of a b x d rectangle [m^4]: ``b d^3 / 12`` (Eq. 3.3)."""
    return np.asarray(b, float) * np.asarray(d, float) ** 3 / 12.0


def cantilever_deflection(x, F, L, E, I):
    """Cantilever deflection [m] at x, force F at the free end (Eq. 3.2): ``F x^2 (3L - x)/(6EI)``."""
    x = np.asarray(x, float)
    return np.asarray(F, float) * x**2 * (3.0 * L - x) / (6.0 * E * I)


def cantilever_slope(x, F, L, E, I):
    """Cantilever slope [rad] at x (Eq. 3.4): ``F x (2L - x)/(2EI)``."""
    x = np.asarray(x, float)
    return np.asarray(F, float) * x * (2.0 * L - x) / (2.0 * E * I)


def cantilever_tip(F, L, E, I):
    """Tip deflection [m] and slope [rad] (Eqs. 3.5a, 3.5b): ``FL^3/(3EI)``, ``FL^2/(2EI)``.

    Evaluated as Eqs. 3.2 and 3.4 at x = L.
    """
    return cantilever_deflection(L, F, L, E, I), cantilever_slope(L, F, L, E, I)


def hinge_slope(x, F, Ls, Lc, E, I):
    """Slope [rad] along the flexible section of design 2, 0 <= x <= Ls (Eq. 3.11a).

    ``F x (2 Ls + 2 Lc - x) / (2 E I)``.
    """
    x = np.asarray(x, float)
    return np.asarray(F, float) * x * (2.0 * Ls + 2.0 * Lc - x) / (2.0 * E * I)


def hinge_deflection(x, F, Ls, Lc, E, I):
    """Deflection [m] along the flexible section of design 2 (Eq. 3.11b).

    ``F x^2 (3 Ls + 3 Lc - x) / (6 E I)``.
    """
    x = np.asarray(x, float)
    return np.asarray(F, float) * x**2 * (3.0 * Ls + 3.0 * Lc - x) / (6.0 * E * I)


def hinge_end(F, Ls, Lc, E, I):
    """Slope [rad] and deflection [m] at the end of the flexible section (Eqs. 3.13a, 3.13b).

    Eq. 3.11 at x = Ls: ``F Ls (Ls + 2Lc)/(2EI)`` and ``F Ls^2 (2Ls + 3Lc)/(6EI)``.
    """
    return hinge_slope(Ls, F, Ls, Lc, E, I), hinge_deflection(Ls, F, Ls, Lc, E, I)


def slope_along(x, F, design: SensorDesign):
    """Slope [rad] at x along the flexible part of a design (Eq. 3.4 or 3.11a)."""
    if design.kind == "cantilever":
        return cantilever_slope(x, F, design.L, design.E, design.I)
    return hinge_slope(x, F, design.Ls, design.Lc, design.E, design.I)


def end_state(F, design: SensorDesign):
    """Slope [rad] and deflection [m] at the end of the flexible part (Eq. 3.5 or 3.13)."""
    if design.kind == "cantilever":
        d, s = cantilever_tip(F, design.L, design.E, design.I)
        return s, d
    return hinge_end(F, design.Ls, design.Lc, design.E, design.I)


def tip_deflection(F, design: SensorDesign):
    """Deflection [m] at the force (motor) position.

    Design 1: Eq. 3.5a. Design 2: Eq. 3.13b plus the rigid rod turned by
    Eq. 3.13a, ``delta(Ls) + beta(Ls) Lc`` (the line of Eq. 3.16 at Ls + Lc).
    """
    slope, defl = end_state(F, design)
    return defl + slope * (design.x_force - design.x_end)


def tip_slope(F, design: SensorDesign):
    """Slope [rad] at the force position (Eq. 3.5b; design 2: Eq. 3.13a, the rod is rigid)."""
    return end_state(F, design)[0]


def hinge_location(design: SensorDesign) -> float:
    """Position of the equivalent hinge x_joint [m] (Eqs. 3.14-3.17).

    Where the line along the rigid part (slope beta_end through
    delta_end, Eq. 3.16) crosses delta = 0: ``x_end - delta_end/beta_end``.
    Design 2: Eq. 3.17, ``(Ls + 3Lc) Ls / (3Ls + 6Lc)`` = 9.31 mm. Design 1
    (extension, not in the thesis): the tip tangent crosses at L/3.
    """
    slope, defl = end_state(1.0, design)
    return float(design.x_end - defl / slope)


def lever_arm(design: SensorDesign) -> float:
    """Hinge-to-force distance [m] (Eq. 3.19): ``Ls + Lc - x_joint`` = 154.2 mm for design 2 (Table 6.1)."""
    return float(design.x_force - hinge_location(design))


def rotational_stiffness(design: SensorDesign) -> float:
    """Rotational stiffness of the equivalent hinge K [N m/rad] (Eq. 3.20).

    ``K = tau / beta_end = F (Ls + Lc - x_joint) / beta(Ls)`` (Eqs. 3.18, 3.19,
    3.13a); design 2: 288.48 N m/rad. Design 1 (extension): the same
    construction at the tip, ``F (2L/3) / beta(L) = 4EI/(3L)``.
    """
    return float(lever_arm(design) / end_state(1.0, design)[0])


# ---------------------------------------------------------------- gauge strain

def strain_per_newton(design: SensorDesign, strain_model: str = "thesis") -> float:
    """Mean gauge strain per newton at the force position [1/N].

    ``"thesis"``: Eq. 3.9 ``e (4L - Ls)/(4EI)`` (design 1), Eq. 3.12
    ``e (3Ls + 8Lc)/(8EI)`` (design 2, as printed). ``"beam"``:
    ``e mean(M)/(EI)`` with ``mean(M) = F (x_F - Ls/2)``. ``"slope"``: the
    exact mean of ``e beta(x)/x`` (Eq. 3.8) by quadrature. See the module
    docstring.
    """
    m = _strain_model(strain_model)
    e, E, I, Ls = design.e, design.E, design.I, design.Ls
    if m == "beam":
        return float(e * (design.x_force - Ls / 2.0) / (E * I))
    if m == "slope":
        x = _GL_X * Ls
        return float(np.sum(_GL_W * e * slope_along(x, 1.0, design) / x))
    if design.kind == "cantilever":
        return float(e * (4.0 * design.L - Ls) / (4.0 * E * I))          # Eq. 3.9
    return float(e * (3.0 * Ls + 8.0 * design.Lc) / (8.0 * E * I))        # Eq. 3.12 (as printed)


def mean_strain(force, design: SensorDesign, strain_model: str = "thesis"):
    """Mean gauge strain [-] for a force [N] at the motor (Eq. 3.9 / 3.12 times F)."""
    return strain_per_newton(design, strain_model) * _checks.array("force", force)


def moment_to_strain(moment, design: SensorDesign, strain_model: str = "thesis"):
    """Mean gauge strain [-] from the hinge bending moment [N m].

    With the measured K = 83.9 N m/rad the extra compliance sits outside the
    gauge section (Sec. 5.2.2), so the gauge strain follows the moment the
    hinge carries: ``strain = strain_per_newton * moment / lever_arm``
    (a static force F at the motor gives ``moment = F * lever_arm``). The same
    moment gives the same strain whether it comes from the bench or flight.
    """
    m = _checks.array("moment", moment)
    return strain_per_newton(design, strain_model) / lever_arm(design) * m


def sensitivity(design: SensorDesign, excitation: float = 5.0, strain_model: str = "thesis") -> float:
    """Bridge output per newton at the motor [V/N] (Eqs. 5.3, 5.4 solved for V_o/F).

    Eq. 5.1 (gauges) and the linearised bridge Eq. 5.2 applied to the strain
    per newton: ``-GF * strain_per_newton * V_ex / 2``. Design 2 at 5 V:
    2.104 mV/N (25.2 mV at 12 N; the thesis measured a 24.55 mV peak).
    """
    top, bottom = gauge_resistance_change(strain_per_newton(design, strain_model), design.GF)
    return float(linearised_output(top, bottom, excitation))


def _dr_per_volt(excitation: float) -> float:
    """|Delta R/R| (= |dr_top|) per volt of bridge output, from Eq. 5.2."""
    return 1.0 / abs(float(linearised_output(1.0, -1.0, excitation)))


# ---------------------------------------------------------------- design rules

def height_for_deflection(L: float, F: float = 14.0, deflection: float = 0.004, E: float = 2.3e9,
                          b: float | None = None) -> float:
    """Design-1 height d [m] so the tip deflects ``deflection`` at ``F`` (Eq. 3.5a, Sec. 4.1.1).

    ``b`` given: d = (12 I / b)^(1/3); ``b`` None: square section b = d, d = (12 I)^(1/4),
    with ``I = F L^3 / (3 E delta)``. Thesis rule: 4 mm at 14 N, L = 308 mm.
    """
    L = _checks.scalar("L", L, positive=True)
    F = _checks.scalar("F", F, positive=True)
    deflection = _checks.scalar("deflection", deflection, positive=True)
    E = _checks.scalar("E", E, positive=True)
    I_req = float(cantilever_tip(F, L, E, 1.0)[0]) / deflection
    if b is None:
        return (12.0 * I_req) ** 0.25
    b = _checks.scalar("b", b, positive=True)
    return (12.0 * I_req / b) ** (1.0 / 3.0)


def mini_height(full: SensorDesign, L_mini: float = 0.10267, force_ratio: float = 0.25,
                b_mini: float | None = None, e_rule: str = "d/2") -> float:
    """Height [m] of a miniature design 1 that sees the full-size strain at ``force_ratio`` F (Sec. 4.1.1).

    Solves ``strain_per_newton(mini) * force_ratio = strain_per_newton(full)``
    (Eq. 3.9) for d with ``e = d/2`` (gauge on the faces; reproduces Table
    4.1's 8.5 / 6.9 mm) or ``e = b/2`` (Sec. 4.1.1 as printed).
    """
    if full.kind != "cantilever":
        raise FlexError("mini_height needs a design-1 (cantilever) design")
    if e_rule not in ("d/2", "b/2"):
        raise FlexError(f"e_rule must be 'd/2' or 'b/2', got {e_rule!r}")
    b_m = full.b if b_mini is None else _checks.scalar("b_mini", b_mini, positive=True)

    def with_e(des):  # the same e rule on the full-size and the mini design
        return des.replace(e=des.d / 2 if e_rule == "d/2" else des.b / 2)

    target = strain_per_newton(with_e(full)) / _checks.scalar("force_ratio", force_ratio, positive=True)

    def mini(d):
        return with_e(full.replace(L=L_mini, b=b_m, d=d))

    # strain per newton is a power law in d (e/I ~ d^-2 or d^-3): solve in log space
    d0 = full.d
    p = math.log(strain_per_newton(mini(2 * d0)) / strain_per_newton(mini(d0))) / math.log(2.0)
    return d0 * (target / strain_per_newton(mini(d0))) ** (1.0 / p)


def width_for_dr(dr: float, force: float = 12.0, template: SensorDesign | None = None,
                 strain_model: str = "thesis") -> float:
    """Square width b = d [m] (e = b/2) giving |Delta R/R| = ``dr`` at ``force`` (Eq. 7.1).

    Eqs. 3.12, 3.3, 5.1 with b = d, e = b/2 (strain ~ b^-3):
    ``b = (-3 GF (3Ls + 8Lc) F / (4 E dr))^(1/3)``; 1.94e-4 at 12 N -> 48.6 mm.
    """
    template = template or PRESETS["design2"]
    dr = _checks.scalar("dr", dr, positive=True)
    force = _checks.scalar("force", force, positive=True)
    dr0 = abs(template.GF) * strain_per_newton(template.replace(d=template.b, e=template.b / 2), strain_model) * force
    return template.b * (dr0 / dr) ** (1.0 / 3.0)


def stiffness_for_width(b: float, template: SensorDesign | None = None) -> float:
    """Eq. 3.20 for a square section b = d [m] (e = b/2) on the template's lengths [N m/rad]."""
    template = template or PRESETS["design2"]
    b = _checks.scalar("b", b, positive=True)
    return rotational_stiffness(template.replace(b=b, d=b, e=b / 2))


SNR_CONVENTIONS = ("zero_to_peak", "peak", "thesis")


def dr_for_snr(snr_db: float = 25.0, noise_db: float = -104.8, excitation: float = 5.0,
               convention: str = "zero_to_peak") -> dict:
    """|Delta R/R| at the maximum force needed for a target SNR over a noise level (Sec. 7.1).

    Levels are powers in dB re 1 V^2 (``10 log10(V_rms^2)``), as in
    :mod:`flexfmu.sensing.bridge`. The signal rms is that of the bridge output under
    a sinusoidal load:

    * ``"zero_to_peak"`` (default): a 0..Fmax sine; its AC part has amplitude
      V_max/2, rms ``V_max / (2 sqrt 2)`` (DC excluded, as MATLAB's snr()).
    * ``"peak"``: a zero-mean sine of amplitude V_max, rms ``V_max/sqrt 2``
      (the thesis' sqrt(2) step, with correct dB).
    * ``"thesis"``: the thesis' own arithmetic, ``V = exp(dB/10)`` then
      ``V_max = sqrt(2) V_rms`` (reproduces 4.84e-4 V and 1.94e-4).

    Returns a dict: ``v_ratio``, ``signal_db``, ``v_rms``, ``v_max`` [V], ``dr``.
    """
    if convention not in SNR_CONVENTIONS:
        raise FlexError(f"convention {convention!r} unknown; choose from {', '.join(SNR_CONVENTIONS)}")
    snr_db = _checks.scalar("snr_db", snr_db)
    noise_db = _checks.scalar("noise_db", noise_db)
    signal_db = snr_db + noise_db
    if convention == "thesis":
        v_ratio = math.exp(snr_db / 10.0)
        v_rms = math.exp(signal_db / 10.0)
        v_max = math.sqrt(2.0) * v_rms
    else:
        v_ratio = 10.0 ** (snr_db / 20.0)
        v_rms = 10.0 ** (signal_db / 20.0)
        v_max = (2.0 * math.sqrt(2.0) if convention == "zero_to_peak" else math.sqrt(2.0)) * v_rms
    return {"convention": convention, "v_ratio": v_ratio, "signal_db": signal_db, "v_rms": v_rms,
            "v_max": v_max, "dr": v_max * _dr_per_volt(excitation)}


def design_for_snr(snr_db: float = 25.0, noise_db: float = -104.8, excitation: float = 5.0,
                   force: float = 12.0, convention: str = "zero_to_peak",
                   template: SensorDesign | None = None) -> dict:
    """Width b [m] and stiffness K [N m/rad] of the square design 2 reaching ``snr_db`` (Sec. 7.1)."""
    out = dr_for_snr(snr_db, noise_db, excitation, convention)
    b = width_for_dr(out["dr"], force, template)
    out.update(b=b, stiffness=stiffness_for_width(b, template))
    return out


# ---------------------------------------------------------------- damping (3.3)

def natural_angular_frequency(f_n):
    """omega_n [rad/s] from f_n [Hz] (Eq. 3.24)."""
    return 2.0 * math.pi * np.asarray(f_n, float)


def damping_ratio(log_decrement):
    """Damping ratio zeta [-] from the logarithmic decrement (Eq. 3.25); 0.1094 -> 0.0174."""
    d = _checks.array("log_decrement", log_decrement, nonneg=True)
    return d / np.sqrt(d**2 + (2.0 * math.pi) ** 2)


def log_decrement_from_ratio(zeta):
    """Inverse of Eq. 3.25: delta = 2 pi zeta / sqrt(1 - zeta^2)."""
    z = _checks.array("zeta", zeta, nonneg=True)
    if np.any(z >= 1):
        raise FlexError("zeta must be < 1 for a logarithmic decrement")
    return 2.0 * math.pi * z / np.sqrt(1.0 - z**2)


def damping_coefficient(zeta, omega_n, inertia):
    """Damping coefficient c = zeta * c_c = 2 zeta omega_n I (Eqs. 3.22, 3.23).

    ``inertia`` is what multiplies the acceleration: a moment of inertia
    [kg m^2] for the rotational hinge (c in N m s/rad), or a mass [kg] for a
    translational oscillator (c in N s/m). The thesis (Sec. 5.3) inserts the
    arm's *mass* 0.13 kg: 2 * 0.0174 * 2 pi 21.3 * 0.13 = 0.606, which is not
    a rotational damping. Consistent with K = 83.9 N m/rad and 21.3 Hz, the
    inertia about the hinge is K/omega_n^2 = 4.68e-3 kg m^2 and
    c = 2 zeta K/omega_n = 0.0218 N m s/rad (:func:`thesis_damping`).
    """
    zeta = _checks.scalar("zeta", zeta, nonneg=True)
    omega_n = _checks.scalar("omega_n", omega_n, positive=True)
    inertia = _checks.scalar("inertia", inertia, positive=True)
    return 2.0 * zeta * omega_n * inertia


def inertia_from_stiffness(K: float, omega_n: float) -> float:
    """Moment of inertia [kg m^2] implied by a stiffness and a natural angular frequency: K/omega_n^2."""
    K = _checks.scalar("K", K, positive=True)
    omega_n = _checks.scalar("omega_n", omega_n, positive=True)
    return K / omega_n**2


def thesis_damping(K: float = 83.9, f_n: float = 21.3, log_decrement: float = 0.1094,
                   mass: float = 0.13) -> dict:
    """Both damping numbers of Sec. 5.3: the thesis' c = 2 zeta omega_n m and the consistent one."""
    zeta = float(damping_ratio(log_decrement))
    wn = float(natural_angular_frequency(f_n))
    inertia = inertia_from_stiffness(K, wn)
    return {"zeta": zeta, "omega_n": wn,
            "c_thesis": damping_coefficient(zeta, wn, mass),          # 0.606 (mass, not inertia)
            "inertia": inertia,                                        # K / omega_n^2
            "c_consistent": damping_coefficient(zeta, wn, inertia),    # = 2 zeta K / omega_n
            "inertia_point_mass": mass * THESIS["lever_table61"] ** 2}  # m l^2 for comparison


# ---------------------------------------------------------------- thesis checks













