"""FMU classes of the flight blocks: the Rotors and Airframe port contracts
(``../shared/spec/interfaces.md``), shared by their variants, and the Trajectory,
Controller, Rotors and Airframe FMUs the wrappers in ``fmus/`` name. Parameter
ports come from the parameter dataclasses through :mod:`flexfmu.fmu.codec`."""
from __future__ import annotations

import math

import numpy as np

from flexfmu.flight.controller import control
from flexfmu.flight.flexible import FlexibleAirframe as FlexibleModel
from flexfmu.flight.params import (
    EQUIVALENT_RIGID,
    AirframeStart,
    ControllerGains,
    ControllerParams,
    FlexibleOptions,
    FlexibleParams,
    HingeStart,
    RigidParams,
    hover_thrust,
)
from flexfmu.flight.rigid import RigidAirframe as RigidModel
from flexfmu.flight.rigid import RigidExtras
from flexfmu.flight.rotor_effects import RotorEffects, RotorEffectsParams
from flexfmu.flight.rotors import C_F, thrust_quadratic
from flexfmu.flight.thrust_feedback import (
    ThrustFeedback,
    ThrustFeedbackGains,
    control_with_feedback,
)
from flexfmu.flight.trajectory import Trajectory as TrajectoryModel
from flexfmu.fmu import codec
from flexfmu.fmu.base import FlexSlave, port_accessors


class RotorsSlave(FlexSlave):
    """Ports shared by the Rotors variants (interface contract): ``u1``, ``u2`` [rad2/s2],
    ``height`` [m] in, ``f1``, ``f2`` [N] out. Subclasses declare their parameters, call
    :meth:`rotor_ports` and implement ``thrust(u)`` (one rotor, a library call)."""

    feedthrough = True

    def rotor_ports(self, hover_u: float, model: str = "",
                    height: str = "height above ground (unused by this model)"):
        self.port("u1", "input", "rad2/s2", "rotor 1 (left) command |w1| w1", hover_u)
        self.port("u2", "input", "rad2/s2", "rotor 2 (right) command |w2| w2", hover_u)
        self.port("height", "input", "m", height, 1.0)
        self.port("f1", "output", "N", "thrust of rotor 1 (left)" + model)
        self.port("f2", "output", "N", "thrust of rotor 2 (right)" + model)

    def thrust(self, u: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def initialise(self):
        self.compute()

    def compute(self):
        self.f1 = self.thrust(self.u1)
        self.f2 = self.thrust(self.u2)
        self.check_outputs(self.time)


class QuadraticRotorsSlave(RotorsSlave):
    """Rotors FMU: the quadratic thrust of Eq. 3.26, ``f = c_f |w| w`` (flexfmu.flight.rotors)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, RotorEffectsParams(), ("c_f",))
        self.rotor_ports(hover_thrust() / C_F)

    def thrust(self, u):
        return float(thrust_quadratic(u, self.c_f))


#: FMI parameter value meaning "no speed saturation" (an XML start value cannot be inf)
NO_SATURATION = codec.info(RotorEffectsParams, "w_max")["start"]
#: the rotor-effect parameters (RotorEffectsParams fields after c_f), in port order
EFFECTS = tuple(codec.parameters(RotorEffectsParams))[1:]
#: effect parameters added since the first builds: declared after the rotor ports, so the value
#: references of the ports before them do not move (docs/adding-a-variant.md, a new rotor effect)
ADDED_EFFECTS = (
)


class RotorEffectsSlave(RotorsSlave):
    """Rotors (Eq. 3.26) with motor lag, ground effect, thrust factors and speed saturation
    (:mod:`flexfmu.flight.rotor_effects`). ``effects`` names the parameter ports a variant
    declares; ``defaults`` overrides their start values (the others stay neutral). At the
    neutral values the outputs equal Rotors' bit for bit. With ``tau_m > 0`` the thrust is
    that of the lagged speed (the state), stepped exactly over each communication step;
    it still follows ``height`` without delay."""

    effects: tuple = EFFECTS
    defaults: dict = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        params = RotorEffectsParams(**self.defaults)
        names = ("c_f",) + tuple(n for n in EFFECTS if n in self.effects)
        codec.declare(self, params, tuple(n for n in names if n not in ADDED_EFFECTS))
        for name, neutral in codec.encode(RotorEffectsParams(), EFFECTS).items():
            if name not in self.effects:
                setattr(self, name, neutral)
        self.rotor_ports(hover_thrust() / C_F, ", Eq. 3.26 with rotor effects",
                         height="height of the rotors above the ground (ground effect)")
        added = tuple(n for n in names if n in ADDED_EFFECTS)
        if added:
            codec.declare(self, params, added)
        self.model = None

    def params(self) -> RotorEffectsParams:
        return codec.read(self, RotorEffectsParams)

    def initialise(self):
        self.model = RotorEffects(self.params(), (self.u1, self.u2))
        self.compute()

    def compute(self):
        self.f1, self.f2 = self.model.thrust(self.u1, self.u2, self.height)
        self.check_outputs(self.time)

    def do_step(self, current_time, step_size):
        t = current_time
        self.guarded(self.model.step, self.u1, self.u2, step_size, what="rotor step", t=t)
        return super().do_step(current_time, step_size)


_AIRFRAME_OUT = (
    ("x", "m", "body centre x"), ("z", "m", "body centre z"),
    ("phi", "rad", "body pitch angle (Eq. 3.33, counter-clockwise with x right, z up)"),
    ("vx", "m/s", "body velocity x"), ("vz", "m/s", "body velocity z"),
    ("omega", "rad/s", "body angular velocity"),
    ("beta1", "rad", "hinge angle arm 1 (left), positive tip up"),
    ("beta2", "rad", "hinge angle arm 2 (right), positive tip up"),
    ("beta1_dot", "rad/s", "hinge rate arm 1"), ("beta2_dot", "rad/s", "hinge rate arm 2"),
    ("moment1", "N.m", "bending moment carried by hinge 1"),
    ("moment2", "N.m", "bending moment carried by hinge 2"),
    ("ax", "m/s2", "body centre acceleration x (equations of motion at the step end, thrusts held)"),
    ("az", "m/s2", "body centre acceleration z (equations of motion at the step end, thrusts held)"),
    ("omega_dot", "rad/s2", "body angular acceleration (equations of motion at the step end)"),
)


class AirframeSlave(FlexSlave):
    """Ports shared by RigidAirframe and FlexibleAirframe (interface contract).

    Subclasses declare their parameters, then call :meth:`airframe_ports`,
    and implement ``make_model()`` returning a :class:`flexfmu.flight.airframe.Airframe`.
    """

    def airframe_ports(self):
        codec.declare(self, AirframeStart())
        self.port("f1", "input", "N", "thrust of rotor 1 (left)", hover_thrust())
        self.port("f2", "input", "N", "thrust of rotor 2 (right)", hover_thrust())
        self.port("fx_ext", "input", "N", "external force on the body centre, world x (a gust; 0: none)", 0.0)
        self.port("fz_ext", "input", "N", "external force on the body centre, world z (a gust; 0: none)", 0.0)
        self.port("m_ext", "input", "N.m", "external pitching moment on the body (a gust; 0: none)", 0.0)
        for n, u, d in _AIRFRAME_OUT:
            self.port(n, "output", u, d)
        self.model = None

    def make_model(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def start(self) -> AirframeStart:
        """The initial state and restarts the ports hold (checked)."""
        return codec.read(self, AirframeStart)

    def initialise(self):
        self.model = self.make_model()
        restarts = self.start().restarts_file
        self._restarts = _read_restarts(restarts) if restarts else None
        self._publish()

    def _publish(self):
        self.model.ext = (self.fx_ext, self.fz_ext, self.m_ext)
        vars(self).update(self.model.outputs(self.f1, self.f2))   # the ports are plain attributes

    #: the FMU has the local ``substeps`` (the integrator's substeps, set after every step)
    _substeps_port = False
    #: whether the model's outputs() are all the output ports (then their sum is the check)
    _publishes_all = None

    def do_step(self, current_time, step_size):
        t = current_time
        model = self.model
        model.ext = (self.fx_ext, self.fz_ext, self.m_ext)
        try:                                # guarded(), inlined: this runs at every step
            model.step(self.f1, self.f2, step_size, t)
        except Exception as exc:  # noqa: BLE001 - every failure becomes an FMI error
            self.guarded(_reraise, exc, what="airframe step", t=t)
        self.time = current_time + step_size
        if self._restarts is not None:
            times, states = self._restarts
            i = int(np.searchsorted(times, self.time - 1e-9 * step_size))
            if i < times.size and abs(times[i] - self.time) <= 1e-9 * max(step_size, 1.0):
                model.restart(*states[i])
        # _publish() and check_outputs(), inlined: the outputs dict published in one update,
        # its values' sum the finiteness check where it holds every output port
        out = model.outputs(self.f1, self.f2)
        d = vars(self)
        d.update(out)
        every = self._publishes_all
        if every is None:
            every = self._publishes_all = set(out) == set(self._outputs)
        if not (every and math.isfinite(sum(out.values()))):
            self.check_outputs(self.time)
        if self._substeps_port:
            self.substeps = float(model.substeps)
        return True


class RigidAirframeSlave(AirframeSlave):
    """RigidAirframe FMU (thesis Eq. 3.36, flexfmu.flight.rigid): RigidParams (default the
    flexible model's equivalent, EQUIVALENT_RIGID) and the arm quantities of the hinge-moment
    output, the drag and the centre-of-mass offset."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, EQUIVALENT_RIGID)
        codec.declare(self, RigidExtras())
        self.airframe_ports()

    def make_model(self):
        e = codec.read(self, RigidExtras)
        return RigidModel(codec.read(self, RigidParams), **self.start().state, m_a=e.m_a, J_a=e.J_a,
                          l_a=e.l_a, drag=e.drag, cog=e.cog)


class FlexibleAirframeSlave(AirframeSlave):
    """FlexibleAirframe FMU (thesis 3.4.2, flexfmu.flight.flexible): FlexibleParams, the
    initial hinge angles, the integrator (ETDRK4 or the reference RK4) and the substeps it chose
    as a local variable."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, FlexibleParams())
        codec.declare(self, HingeStart())
        self.airframe_ports()
        self.port("substeps", "local", "1", "integrator substeps per communication step (set at the first step)", 0)
        # declared last, so the value references of the ports before it are those of earlier builds
        codec.declare(self, FlexibleOptions())

    def make_model(self):
        b1, b2 = codec.read(self, HingeStart).angles
        return FlexibleModel(codec.read(self, FlexibleParams), **self.start().state, beta1_0=b1, beta2_0=b2,
                             integrator=codec.read(self, FlexibleOptions).integrator)

    _substeps_port = True       # AirframeSlave.do_step sets it after every step


def _reraise(exc: Exception):
    """Raise ``exc`` again (inside :meth:`FlexSlave.guarded`, which turns it into an FMI error)."""
    raise exc


def _read_restarts(path: str):
    """(times, states) of an airframe's multiple-shooting restart file (the ``restarts_file`` parameter)."""
    from flexfmu.sensing.playback import read_column
    cols = [read_column(path, c) for c in ("x", "z", "phi", "vx", "vz", "omega")]
    return cols[0].time, np.column_stack([c.values for c in cols])


class ControllerSlave(FlexSlave):
    """The Controller port contract (interface): six references and the measured state in,
    ``u1``, ``u2``, ``f1_cmd``, ``f2_cmd`` out; the rigid model and the gains as parameters
    (flexfmu.flight.controller)."""

    feedthrough = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, ControllerParams())
        codec.declare(self, ControllerGains())
        self._refs = ("x_ref", "z_ref", "vx_ref", "vz_ref", "ax_ref", "az_ref")
        self._states = ("x", "z", "phi", "vx", "vz", "omega")
        starts = dict(x_ref=1.0, z_ref=1.0, x=1.0, z=1.0)
        for n, u in zip(self._refs, ("m", "m", "m/s", "m/s", "m/s2", "m/s2")):
            self.port(n, "input", u, f"reference {n[:-4]}", starts.get(n, 0.0))
        for n, u in zip(self._states, ("m", "m", "rad", "m/s", "m/s", "rad/s")):
            self.port(n, "input", u, f"measured {n}", starts.get(n, 0.0))
        self.port("u1", "output", "rad2/s2", "rotor 1 (left) command |w1| w1")
        self.port("u2", "output", "rad2/s2", "rotor 2 (right) command |w2| w2")
        self.port("f1_cmd", "output", "N", "thrust rotor 1 stands for, c_f u1")
        self.port("f2_cmd", "output", "N", "thrust rotor 2 stands for, c_f u2")

    def controller_params(self) -> ControllerParams:
        return codec.read(self, ControllerParams, gains=codec.read(self, ControllerGains))

    def initialise(self):
        self.params = self.controller_params()
        self.compute()

    _ref_state_getters = None

    def _ref_state(self):
        get = self._ref_state_getters
        if get is None:                     # once: the references' and states' attributes
            get = self._ref_state_getters = (port_accessors(self._refs)[2],
                                             port_accessors(self._states)[2])
        return get[0](self), get[1](self)

    def compute(self):
        ref, st = self._ref_state()
        out = self.u1, self.u2, self.f1_cmd, self.f2_cmd = control(ref, st, self.params)
        # check_outputs(), in its cheapest form where these four are all the outputs
        if not (len(self._outputs) == 4 and math.isfinite(sum(out))):
            self.check_outputs(self.time)


class ControllerThrustFeedbackSlave(ControllerSlave):
    """Controller with the inner thrust loop of flexfmu.flight.thrust_feedback: inputs
    ``f1_hat``, ``f2_hat`` (a ThrustObserver's), PI gains ``k_p``, ``k_i``, clamp ``i_max``;
    outputs also ``f1_alloc``, ``f2_alloc``. The integrator steps with the inputs held."""

    _STATE_KEYS = tuple(ControllerSlave._STATE_KEYS) + ("loop",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, ThrustFeedbackGains())
        self.port("f1_hat", "input", "N", "observed thrust of rotor 1 (ThrustObserver)", hover_thrust())
        self.port("f2_hat", "input", "N", "observed thrust of rotor 2 (ThrustObserver)", hover_thrust())
        self.port("f1_alloc", "output", "N", "thrust of rotor 1 the rigid model allocates")
        self.port("f2_alloc", "output", "N", "thrust of rotor 2 the rigid model allocates")
        self.loop = None

    def initialise(self):
        self.loop = ThrustFeedback(codec.read(self, ThrustFeedbackGains))
        super().initialise()

    def compute(self):
        ref, st = self._ref_state()
        (self.u1, self.u2, self.f1_cmd, self.f2_cmd, self.f1_alloc,
         self.f2_alloc) = control_with_feedback(ref, st, (self.f1_hat, self.f2_hat), self.loop, self.params)
        self.check_outputs(self.time)

    def do_step(self, current_time, step_size):
        self.compute()
        self.loop.step((self.f1_alloc, self.f2_alloc), (self.f1_hat, self.f2_hat), step_size)
        self.time = current_time + step_size
        self.compute()
        self._dirty = False
        return True


class TrajectorySlave(FlexSlave):
    """Trajectory FMU: the rest-to-rest reference of thesis Eq. 3.46 (flexfmu.flight.trajectory)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, TrajectoryModel())
        for n, u, desc in (("x_ref", "m", "reference position x"),
                           ("z_ref", "m", "reference position z"),
                           ("vx_ref", "m/s", "reference velocity x"),
                           ("vz_ref", "m/s", "reference velocity z"),
                           ("ax_ref", "m/s2", "reference acceleration x"),
                           ("az_ref", "m/s2", "reference acceleration z")):
            self.port(n, "output", u, desc)
        self.model = None

    def initialise(self):
        self.model = codec.read(self, TrajectoryModel)
        self._update(self.time)

    def _update(self, t):
        (self.x_ref, self.z_ref, self.vx_ref, self.vz_ref,
         self.ax_ref, self.az_ref) = map(float, self.model.evaluate(t))

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        self._update(self.time)
        return True
