"""Trajectory FMU: the rest-to-rest reference of thesis Eq. 3.46 (flexfmu.flight.trajectory)."""
from flexfmu.fmu.base import FlexSlave
from flexfmu.flight.trajectory import Trajectory as Model


class Trajectory(FlexSlave):
    description = "9th-order rest-to-rest reference trajectory in the xz plane (thesis Eq. 3.46)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = Model()
        self.port("x_start", "parameter", "m", "start position x", d.x_start)
        self.port("z_start", "parameter", "m", "start position z", d.z_start)
        self.port("x_end", "parameter", "m", "end position x", d.x_end)
        self.port("z_end", "parameter", "m", "end position z", d.z_end)
        self.port("t_start", "parameter", "s", "time the move starts", d.t_start)
        self.port("duration", "parameter", "s", "duration T of the move", d.duration)
        for n, u, desc in (("x_ref", "m", "reference position x"),
                           ("z_ref", "m", "reference position z"),
                           ("vx_ref", "m/s", "reference velocity x"),
                           ("vz_ref", "m/s", "reference velocity z"),
                           ("ax_ref", "m/s2", "reference acceleration x"),
                           ("az_ref", "m/s2", "reference acceleration z")):
            self.port(n, "output", u, desc)
        self.model = None

    def initialise(self):
        self.model = Model(self.x_start, self.z_start, self.x_end, self.z_end,
                           self.t_start, self.duration)
        self._update(self.time)

    def _update(self, t):
        (self.x_ref, self.z_ref, self.vx_ref, self.vz_ref,
         self.ax_ref, self.az_ref) = (float(v) for v in self.model.evaluate(t))

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        self._update(self.time)
        return True
