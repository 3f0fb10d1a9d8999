"""Parameter sets of the two airframes (thesis Table 6.1) and the controller.

Two inconsistencies of Table 6.1 are made explicit here (see
``docs/thesis-inconsistencies.md``):

(a) The rigid inertia 0.0146 kg m2 is Eq. 6.1 for a uniform 0.46 kg, 616 mm
    beam. The flexible model puts 0.13 kg at each motor, 308 mm from the
    centre, so its inertia about the centre of mass in the undeformed pose is
    ``J_b + 2 (J_a + m_a (l_h + l_a)^2) = 0.02678 kg m2``.
    :data:`THESIS_RIGID` keeps the thesis value, :func:`equivalent_rigid`
    gives the rigid body with the flexible model's mass distribution (the
    rigid limit K -> inf of the flexible airframe). The rigid-vs-flexible
    comparison uses the equivalent set, so the difference it shows is the
    flexibility and nothing else.

(b) Section 5.3 computes c = 2 zeta omega_n m = 0.606 with the arm *mass*
    (kg). A rotational hinge needs the inertia about the hinge:
    c = 2 zeta sqrt(K I) with I = K / omega_n^2 from the measured 21.3 Hz,
    i.e. c = 2 zeta K / omega_n = 0.0218 N m s/rad.
    :data:`C_THESIS` is the default, :data:`C_CONSISTENT` the consistent one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from flexfmu import _checks, thesis
from flexfmu.errors import FlexError
from flexfmu.flight.rotors import C_F
from flexfmu.thesis import FN_MEASURED, K_MEASURED, LOGDEC_MEASURED, G  # noqa: F401 (5.2.2, 5.3, Table 6.1)


def zeta_from_logdec(delta: float) -> float:
    """Damping ratio from a logarithmic decrement, Eq. 3.25."""
    return delta / math.sqrt(delta**2 + (2 * math.pi) ** 2)


ZETA_MEASURED = zeta_from_logdec(LOGDEC_MEASURED)  # 0.0174
_OMEGA_N = 2 * math.pi * FN_MEASURED                # Eq. 3.24
#: thesis damping (5.3): 2 zeta omega_n m with m = 0.13 kg [reported as N m s/rad]
C_THESIS = thesis.C_PRINTED
#: damping consistent with K, f_n and the log decrement: 2 zeta K / omega_n [N m s/rad]
C_CONSISTENT = 2 * ZETA_MEASURED * K_MEASURED / _OMEGA_N


@dataclass(frozen=True)
class RigidParams:
    """Rigid 2D multirotor, Eq. 3.36."""

    m: float = _checks.param(0.46, "kg", "total mass", positive=True)
    J: float = _checks.param(0.0146, "kg.m2", "inertia about the centre of mass", positive=True)
    # centre to motor (half of 616 mm) [m]
    L: float = _checks.param(0.308, "m", "centre-to-motor distance", positive=True)
    g: float = _checks.param(G, "m/s2", "gravitational acceleration", positive=True)

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field


def hover_thrust(p: RigidParams = RigidParams()) -> float:
    """Thrust of each rotor [N] that holds the rigid craft level (Eq. 3.36 at rest): m g / 2."""
    return p.m * p.g / 2.0


@dataclass(frozen=True)
class FlexibleParams:
    """Flexible 2D multirotor with elastic hinges, Eqs. 3.37-3.45, Table 6.1."""

    m_b: float = _checks.param(0.2, "kg", "body mass at the body centre", positive=True)
    J_b: float = _checks.param(0.0016, "kg.m2", "body inertia about its centre", positive=True)
    m_a: float = _checks.param(thesis.M_ARM, "kg", "arm mass lumped at the motor", positive=True)
    J_a: float = _checks.param(0.00026, "kg.m2", "arm inertia about the motor point", nonneg=True)
    l_h: float = _checks.param(0.1538, "m", "body centre to hinge", positive=True)
    l_a: float = _checks.param(thesis.LEVER_TABLE61, "m", "hinge to motor", positive=True)
    K: float = _checks.param(K_MEASURED, "N.m/rad", thesis.description("K_MEASURED"), positive=True)
    c: float = _checks.param(
        C_THESIS, "N.m.s/rad", "hinge damping (thesis 0.606; consistent with 21.3 Hz and decrement 0.1094: 0.0218)", nonneg=True)
    g: float = _checks.param(G, "m/s2", "gravitational acceleration", positive=True)

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field

    def as_tuple(self) -> tuple:
        """Parameters in the order of ``_flexible_eom.PARAMS``."""
        return (self.m_b, self.J_b, self.m_a, self.J_a, self.l_h, self.l_a, self.K, self.c, self.g)

    @property
    def total_mass(self) -> float:
        return self.m_b + 2 * self.m_a

    def with_(self, **kw) -> "FlexibleParams":
        return replace(self, **kw)


@dataclass(frozen=True)
class AirframeStart:
    """The initial pose and velocity of either planar airframe (Eq. 3.36, 3.4.2) and the
    multiple-shooting restarts (``restarts_file``: empty, none)."""

    x0: float = _checks.param(1.0, "m", "initial x")
    z0: float = _checks.param(1.0, "m", "initial z")
    phi0: float = _checks.param(0.0, "rad", "initial pitch angle")
    vx0: float = _checks.param(0.0, "m/s", "initial velocity x")
    vz0: float = _checks.param(0.0, "m/s", "initial velocity z")
    omega0: float = _checks.param(0.0, "rad/s", "initial angular velocity")
    restarts_file: str = _checks.param(
        "", "1", "multiple shooting: CSV with columns time, x, z, phi, vx, vz, omega; at the end of a step "
        "reaching a listed time the body is put at that pose and velocity (hinges kept). Empty (default): "
        "no restarts")

    def __post_init__(self):
        _checks.check_params(self)          # finite numbers

    @property
    def state(self) -> dict:
        """The initial state as the airframe models take it (x0 .. omega0)."""
        return {k: getattr(self, k) for k in ("x0", "z0", "phi0", "vx0", "vz0", "omega0")}


@dataclass(frozen=True)
class HingeStart:
    """Initial hinge angles of the flexible airframe (thesis 3.4.2): the static hover
    deflection, or the two given angles."""

    start_at_hover: bool = _checks.param(True, "1", "start the hinges at the static hover deflection "
                                         "(else at beta1_0, beta2_0)")
    beta1_0: float = _checks.param(0.0, "rad", "initial hinge angle 1 if not start_at_hover")
    beta2_0: float = _checks.param(0.0, "rad", "initial hinge angle 2 if not start_at_hover")

    def __post_init__(self):
        _checks.check_params(self)          # finite angles

    @property
    def angles(self) -> tuple:
        """(beta1_0, beta2_0) as :class:`flexfmu.flight.flexible.FlexibleAirframe` takes them
        (``None``: the hover deflection)."""
        return (None, None) if self.start_at_hover else (self.beta1_0, self.beta2_0)


#: integrators of the planar flexible airframe (docs/flight-integrator.md; the choices of
#: :class:`FlexibleOptions`; :mod:`flexfmu.flight.flexible` imports this one list)
INTEGRATORS = ("etdrk4", "rk4")


@dataclass(frozen=True)
class FlexibleOptions:
    """How the planar flexible airframe is integrated (a model option, not a physical parameter)."""

    integrator: str = _checks.param(
        "etdrk4", "1", "etdrk4 (default: exponential RK4, the linear hinge dynamics exact, 1 ms substeps) "
        "or rk4 (the reference: RK4, substeps sized for the fastest hinge mode)",
        choices=INTEGRATORS, as_text=True)


@dataclass(frozen=True)
class Pose3DStart:
    """Initial pose and velocity of a 3D airframe (rigid or flexible): position, ZYX Euler
    angles, world velocity, body angular velocity."""

    x0: float = _checks.param(0.0, "m", "initial position x")
    y0: float = _checks.param(0.0, "m", "initial position y")
    z0: float = _checks.param(1.0, "m", "initial position z")
    roll0: float = _checks.param(0.0, "rad", "initial roll (ZYX)")
    pitch0: float = _checks.param(0.0, "rad", "initial pitch (ZYX)")
    yaw0: float = _checks.param(0.0, "rad", "initial yaw (ZYX)")
    vx0: float = _checks.param(0.0, "m/s", "initial velocity x (world)")
    vy0: float = _checks.param(0.0, "m/s", "initial velocity y (world)")
    vz0: float = _checks.param(0.0, "m/s", "initial velocity z (world)")
    wx0: float = _checks.param(0.0, "rad/s", "initial angular velocity body x")
    wy0: float = _checks.param(0.0, "rad/s", "initial angular velocity body y")
    wz0: float = _checks.param(0.0, "rad/s", "initial angular velocity body z")

    def __post_init__(self):
        _checks.check_params(self)          # finite numbers


def equivalent_rigid(p: FlexibleParams = FlexibleParams()) -> RigidParams:
    """The rigid body the flexible model becomes when K -> inf (inconsistency a)."""
    L = p.l_h + p.l_a
    J = p.J_b + 2 * (p.J_a + p.m_a * L**2)
    return RigidParams(m=p.total_mass, J=J, L=L, g=p.g)


#: Table 6.1 as printed (rigid inertia of a uniform beam, Eq. 6.1)
THESIS_RIGID = RigidParams()
#: rigid set with the flexible model's mass distribution
EQUIVALENT_RIGID = equivalent_rigid()

RIGID_SETS = {"thesis": THESIS_RIGID, "equivalent": EQUIVALENT_RIGID}


@dataclass(frozen=True)
class ControllerGains:
    """PD gains of the planar geometric controller (3.5.1), see controller.py.

    Position loop: a_cmd = a_ref + kp e_p + kd e_v  (per unit mass)
    Attitude loop: alpha_cmd = kr e_phi + kw e_omega (per unit inertia)
    Defaults: position natural frequency 2 rad/s, attitude 12 rad/s, both
    critically damped (zeta = 1), a 6x bandwidth separation.
    """

    kp: float = _checks.param(4.0, "1/s2", "position proportional gain (per unit mass)", positive=True)
    kd: float = _checks.param(4.0, "1/s", "position derivative gain (per unit mass)", positive=True)
    kr: float = _checks.param(144.0, "1/s2", "attitude proportional gain (per unit inertia)", positive=True)
    kw: float = _checks.param(24.0, "1/s", "attitude derivative gain (per unit inertia)", positive=True)

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field


@dataclass(frozen=True)
class ControllerParams:
    """The controller's own rigid model (it knows nothing of the hinges)."""

    m: float = _checks.param(EQUIVALENT_RIGID.m, "kg", "mass of the controller's rigid model", positive=True)
    J: float = _checks.param(EQUIVALENT_RIGID.J, "kg.m2", "inertia of the controller's rigid model", positive=True)
    L: float = _checks.param(EQUIVALENT_RIGID.L, "m", "centre-to-motor distance of the rigid model", positive=True)
    c_f: float = _checks.param(C_F, "N.s2/rad2", "lift coefficient (Eq. 3.26)", positive=True)
    g: float = _checks.param(G, "m/s2", "gravitational acceleration", positive=True)
    u_min: float = _checks.param(0.0, "rad2/s2", "lowest rotor command")
    u_max: float = _checks.param(1.0e5, "rad2/s2", "highest rotor command")
    gains: ControllerGains = field(default_factory=ControllerGains)

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field
        if not self.u_max > self.u_min:
            raise FlexError(f"u_max = {self.u_max} must exceed u_min = {self.u_min}")
        g = self.gains
        # the constants of one controller evaluation, read once per step as a tuple
        # (flexfmu.flight.controller: no attribute chains per step); not a field
        object.__setattr__(self, "_allocation", (self.m, self.g, g.kp, g.kd, g.kr, g.kw, self.J, self.L))
        object.__setattr__(self, "_limits", (self.c_f, self.u_min, self.u_max))
