"""FMU base classes of the flight blocks: the Rotors and Airframe port contracts
(``../shared/spec/interfaces.md``), shared by their variants."""
from __future__ import annotations

import math

import numpy as np

from flexfmu.flight.controller import control
from flexfmu.flight.params import ControllerGains, ControllerParams, hover_thrust
from flexfmu.flight.rotor_effects import RotorEffects, RotorEffectsParams
from flexfmu.flight.rotors import C_F
from flexfmu.flight.thrust_feedback import (
    ThrustFeedback,
    ThrustFeedbackGains,
    control_with_feedback,
)
from flexfmu.fmu.base import FlexSlave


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


#: FMI parameter value meaning "no speed saturation" (an XML start value cannot be inf)
NO_SATURATION = 0.0

#: parameter ports of the rotor effects: name -> (unit, description, neutral value)
_EFFECT_PORTS = {
    "tau_m": ("s", "motor time constant on the rotor speed (first order, exact per step); 0: no lag",
              0.0),
    "R": ("m", "rotor radius for the Cheeseman-Bennett ground effect 1/(1-(R/4z)^2); 0: off", 0.0),
    "z_min_ratio": ("1", "ground effect evaluated at max(height, z_min_ratio R) (> 0.25)", 0.5),
    "k1": ("1", "thrust-coefficient factor of rotor 1 (left); a worn propeller: 0.85", 1.0),
    "k2": ("1", "thrust-coefficient factor of rotor 2 (right)", 1.0),
    "w_max": ("rad/s", "rotor speed saturation; 0: none", NO_SATURATION),
}


class RotorEffectsSlave(RotorsSlave):
    """Rotors (Eq. 3.26) with motor lag, ground effect, thrust factors and speed saturation
    (:mod:`flexfmu.flight.rotor_effects`). ``effects`` names the parameter ports a variant
    declares; ``defaults`` overrides their start values (the others stay neutral). At the
    neutral values the outputs equal Rotors' bit for bit. With ``tau_m > 0`` the thrust is
    that of the lagged speed (the state), stepped exactly over each communication step;
    it still follows ``height`` without delay."""

    effects: tuple = tuple(_EFFECT_PORTS)
    defaults: dict = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port("c_f", "parameter", "N.s2/rad2", "lift coefficient (Eq. 3.26)", C_F)
        for name, (unit, desc, neutral) in _EFFECT_PORTS.items():
            if name in self.effects:
                self.port(name, "parameter", unit, desc, self.defaults.get(name, neutral))
            else:
                setattr(self, name, neutral)
        self.rotor_ports(hover_thrust() / C_F, ", Eq. 3.26 with rotor effects",
                         height="height of the rotors above the ground (ground effect)")
        self.model = None

    def params(self) -> RotorEffectsParams:
        w_max = math.inf if self.w_max == NO_SATURATION else self.w_max
        return RotorEffectsParams(c_f=self.c_f, tau_m=self.tau_m, R=self.R,
                                  z_min_ratio=self.z_min_ratio, k1=self.k1, k2=self.k2, w_max=w_max)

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
        self.port("x0", "parameter", "m", "initial x", 1.0)
        self.port("z0", "parameter", "m", "initial z", 1.0)
        self.port("phi0", "parameter", "rad", "initial pitch angle", 0.0)
        self.port("vx0", "parameter", "m/s", "initial velocity x", 0.0)
        self.port("vz0", "parameter", "m/s", "initial velocity z", 0.0)
        self.port("omega0", "parameter", "rad/s", "initial angular velocity", 0.0)
        self.text("restarts_file", "multiple shooting: CSV with columns time, x, z, phi, vx, vz, omega; "
                  "at the end of a step reaching a listed time the body is put at that pose and "
                  "velocity (hinges kept). Empty (default): no restarts", "")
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

    def initialise(self):
        self.model = self.make_model()
        self._restarts = _read_restarts(self.restarts_file) if self.restarts_file else None
        self._publish()

    def _publish(self):
        self.model.ext = (self.fx_ext, self.fz_ext, self.m_ext)
        vars(self).update(self.model.outputs(self.f1, self.f2))   # the ports are plain attributes

    def do_step(self, current_time, step_size):
        t = current_time
        self.model.ext = (self.fx_ext, self.fz_ext, self.m_ext)
        self.guarded(self.model.step, self.f1, self.f2, step_size, t, what="airframe step", t=t)
        self.time = current_time + step_size
        if self._restarts is not None:
            times, states = self._restarts
            i = int(np.searchsorted(times, self.time - 1e-9 * step_size))
            if i < times.size and abs(times[i] - self.time) <= 1e-9 * max(step_size, 1.0):
                self.model.restart(*states[i])
        self._publish()
        self.check_outputs(self.time)
        return True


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
        d, g = ControllerParams(), ControllerGains()
        self.port("m", "parameter", "kg", "mass of the controller's rigid model", d.m)
        self.port("J", "parameter", "kg.m2", "inertia of the controller's rigid model", d.J)
        self.port("L", "parameter", "m", "centre-to-motor distance of the rigid model", d.L)
        self.port("c_f", "parameter", "N.s2/rad2", "lift coefficient (Eq. 3.26)", d.c_f)
        self.port("g", "parameter", "m/s2", "gravitational acceleration", d.g)
        self.port("u_min", "parameter", "rad2/s2", "lowest rotor command", d.u_min)
        self.port("u_max", "parameter", "rad2/s2", "highest rotor command", d.u_max)
        self.port("kp", "parameter", "1/s2", "position proportional gain (per unit mass)", g.kp)
        self.port("kd", "parameter", "1/s", "position derivative gain (per unit mass)", g.kd)
        self.port("kr", "parameter", "1/s2", "attitude proportional gain (per unit inertia)", g.kr)
        self.port("kw", "parameter", "1/s", "attitude derivative gain (per unit inertia)", g.kw)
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
        return ControllerParams(
            m=self.m, J=self.J, L=self.L, c_f=self.c_f, g=self.g, u_min=self.u_min,
            u_max=self.u_max, gains=ControllerGains(self.kp, self.kd, self.kr, self.kw))

    def initialise(self):
        self.params = self.controller_params()
        self.compute()

    def _ref_state(self):
        return [getattr(self, n) for n in self._refs], [getattr(self, n) for n in self._states]

    def compute(self):
        ref, st = self._ref_state()
        self.u1, self.u2, self.f1_cmd, self.f2_cmd = control(ref, st, self.params)
        self.check_outputs(self.time)


class ControllerThrustFeedbackSlave(ControllerSlave):
    """Controller with the inner thrust loop of flexfmu.flight.thrust_feedback: inputs
    ``f1_hat``, ``f2_hat`` (a ThrustObserver's), PI gains ``k_p``, ``k_i``, clamp ``i_max``;
    outputs also ``f1_alloc``, ``f2_alloc``. The integrator steps with the inputs held."""

    _STATE_KEYS = tuple(ControllerSlave._STATE_KEYS) + ("loop",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = ThrustFeedbackGains()
        self.port("k_p", "parameter", "1", "proportional gain of the thrust loop", d.k_p)
        self.port("k_i", "parameter", "1/s", "integral gain of the thrust loop", d.k_i)
        self.port("i_max", "parameter", "N", "integrator clamp (anti-windup)", d.i_max)
        self.port("f1_hat", "input", "N", "observed thrust of rotor 1 (ThrustObserver)", hover_thrust())
        self.port("f2_hat", "input", "N", "observed thrust of rotor 2 (ThrustObserver)", hover_thrust())
        self.port("f1_alloc", "output", "N", "thrust of rotor 1 the rigid model allocates")
        self.port("f2_alloc", "output", "N", "thrust of rotor 2 the rigid model allocates")
        self.loop = None

    def initialise(self):
        self.loop = ThrustFeedback(ThrustFeedbackGains(self.k_p, self.k_i, self.i_max))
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
