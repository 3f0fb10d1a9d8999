"""Rotors FMU: thrust f = c_f |w| w of thesis Eq. 3.26 (flexfmu.rotors)."""
from flexfmu.fmi import FlexSlave
from flexfmu.rotors import C_F, thrust_quadratic


class Rotors(FlexSlave):
    description = "Two rotors with the quadratic thrust of thesis Eq. 3.26, f = c_f |w| w"
    feedthrough = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port("c_f", "parameter", "N.s2/rad2", "lift coefficient", C_F)
        hover_u = 0.46 * 9.81 / 2 / C_F
        self.port("u1", "input", "rad2/s2", "rotor 1 (left) command |w1| w1", hover_u)
        self.port("u2", "input", "rad2/s2", "rotor 2 (right) command |w2| w2", hover_u)
        self.port("height", "input", "m", "height above ground (unused by this model)", 1.0)
        self.port("f1", "output", "N", "thrust of rotor 1 (left)")
        self.port("f2", "output", "N", "thrust of rotor 2 (right)")

    def initialise(self):
        self.compute()

    def compute(self):
        self.f1 = float(thrust_quadratic(self.u1, self.c_f))
        self.f2 = float(thrust_quadratic(self.u2, self.c_f))
        self.check_outputs(self.time)

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        self.compute()
        self._dirty = False
        return True
