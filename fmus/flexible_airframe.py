"""FlexibleAirframe FMU: the 2D multirotor with elastic hinges (flexfmu.flight.flexible).

Equations from the Lagrangian of thesis Eq. 3.40 (derived with sympy, see
flexfmu/derive.py), hinge damping Eq. 3.44, integrated by ETDRK4 with the linear
hinge dynamics exact (parameter ``integrator``; "rk4": the reference RK4 with
substeps sized for the hinge mode at the K and c set), docs/flight-integrator.md.
"""
from flexfmu.fmu.flight import AirframeSlave
from flexfmu.flight.flexible import FlexibleAirframe as Model
from flexfmu.flight.params import FlexibleParams


class FlexibleAirframe(AirframeSlave):
    description = ("Planar multirotor with an elastic hinge in each arm (thesis 3.4.2, Table 6.1): "
                   "coordinates x, z, phi, beta1, beta2")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = FlexibleParams()
        self.port("m_b", "parameter", "kg", "body mass at the body centre", d.m_b)
        self.port("J_b", "parameter", "kg.m2", "body inertia about its centre", d.J_b)
        self.port("m_a", "parameter", "kg", "arm mass lumped at the motor", d.m_a)
        self.port("J_a", "parameter", "kg.m2", "arm inertia about the motor point", d.J_a)
        self.port("l_h", "parameter", "m", "body centre to hinge", d.l_h)
        self.port("l_a", "parameter", "m", "hinge to motor", d.l_a)
        self.port("K", "parameter", "N.m/rad", "hinge stiffness (measured 83.9)", d.K)
        self.port("c", "parameter", "N.m.s/rad",
                  "hinge damping (thesis 0.606; consistent with 21.3 Hz and decrement 0.1094: 0.0218)", d.c)
        self.port("g", "parameter", "m/s2", "gravitational acceleration", d.g)
        self.flag("start_at_hover", "start the hinges at the static hover deflection "
                  "(else at beta1_0, beta2_0)", True)
        self.port("beta1_0", "parameter", "rad", "initial hinge angle 1 if not start_at_hover", 0.0)
        self.port("beta2_0", "parameter", "rad", "initial hinge angle 2 if not start_at_hover", 0.0)
        self.text("integrator", "etdrk4 (default: exponential RK4, the linear hinge dynamics exact, "
                  "1 ms substeps) or rk4 (the reference: RK4, substeps sized for the fastest hinge mode)",
                  "etdrk4")
        self.airframe_ports()
        self.port("substeps", "local", "1", "integrator substeps per communication step (set at the first step)", 0)

    def make_model(self):
        p = FlexibleParams(self.m_b, self.J_b, self.m_a, self.J_a, self.l_h, self.l_a,
                           self.K, self.c, self.g)
        b1, b2 = (None, None) if self.start_at_hover else (self.beta1_0, self.beta2_0)
        return Model(p, x0=self.x0, z0=self.z0, phi0=self.phi0, beta1_0=b1, beta2_0=b2,
                     vx0=self.vx0, vz0=self.vz0, omega0=self.omega0, integrator=self.integrator)

    def do_step(self, current_time, step_size):
        ok = super().do_step(current_time, step_size)
        self.substeps = float(self.model.substeps)
        return ok
