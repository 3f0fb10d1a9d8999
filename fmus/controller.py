"""Controller FMU: planar geometric PD controller on the rigid model (flexfmu.flight.controller)."""
from flexfmu.fmu.base import FlexSlave
from flexfmu.flight.controller import control
from flexfmu.flight.params import ControllerGains, ControllerParams


class Controller(FlexSlave):
    description = ("Geometric controller of thesis 3.5.1 restricted to the xz plane: PD on position "
                   "and attitude with the rigid model only, allocation to u = |w| w")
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

    def initialise(self):
        self.params = ControllerParams(
            m=self.m, J=self.J, L=self.L, c_f=self.c_f, g=self.g, u_min=self.u_min,
            u_max=self.u_max, gains=ControllerGains(self.kp, self.kd, self.kr, self.kw))
        self.compute()

    def compute(self):
        ref = [getattr(self, n) for n in self._refs]
        st = [getattr(self, n) for n in self._states]
        self.u1, self.u2, self.f1_cmd, self.f2_cmd = control(ref, st, self.params)
        self.check_outputs(self.time)
