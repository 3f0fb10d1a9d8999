"""FMU base classes of the flight blocks: the Rotors and Airframe port contracts
(``../shared/spec/interfaces.md``), shared by their variants."""
from __future__ import annotations

from flexfmu.flight.params import hover_thrust
from flexfmu.fmu.base import FlexSlave


class RotorsSlave(FlexSlave):
    """Ports shared by the Rotors variants (interface contract): ``u1``, ``u2`` [rad2/s2],
    ``height`` [m] in, ``f1``, ``f2`` [N] out. Subclasses declare their parameters, call
    :meth:`rotor_ports` and implement ``thrust(u)`` (one rotor, a library call)."""

    feedthrough = True

    def rotor_ports(self, hover_u: float, model: str = ""):
        self.port("u1", "input", "rad2/s2", "rotor 1 (left) command |w1| w1", hover_u)
        self.port("u2", "input", "rad2/s2", "rotor 2 (right) command |w2| w2", hover_u)
        self.port("height", "input", "m", "height above ground (unused by this model)", 1.0)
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
        self.port("f1", "input", "N", "thrust of rotor 1 (left)", hover_thrust())
        self.port("f2", "input", "N", "thrust of rotor 2 (right)", hover_thrust())
        for n, u, d in _AIRFRAME_OUT:
            self.port(n, "output", u, d)
        self.model = None

    def make_model(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def initialise(self):
        self.model = self.make_model()
        self._publish()

    def _publish(self):
        for k, v in self.model.outputs(self.f1, self.f2).items():
            setattr(self, k, v)

    def do_step(self, current_time, step_size):
        t = current_time
        self.guarded(self.model.step, self.f1, self.f2, step_size, t, what="airframe step", t=t)
        self.time = current_time + step_size
        self._publish()
        self.check_outputs(self.time)
        return True
