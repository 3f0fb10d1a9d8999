"""FMU base class of the flexible 3D airframe: the ports of the rigid 3D airframe
(:class:`flexfmu.fmu.multirotor_slaves.Airframe3DSlave`, so a system swaps rigid <-> flexible in one
line) plus the hinge parameters; the physics is :mod:`flexfmu.flight.flexible3d`."""
from __future__ import annotations

from flexfmu.flight import flexible3d as f3
from flexfmu.fmu import codec
from flexfmu.fmu.multirotor_slaves import Airframe3DSlave


class FlexibleMultirotorSlave(Airframe3DSlave):
    """The flexible N-arm airframe: the craft's geometry, mass and inertia as the rigid one's
    (its rigid limit), each arm with a flap and a lead-lag hinge l_a before its hub."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        codec.declare(self, f3.Hinges3D())
        self.airframe_ports()
        self.port("substeps", "local", "1", "integrator substeps per communication step (set at the first step)", 0)

    def make_model(self):
        hinges = codec.read(self, f3.Hinges3D)
        p = f3.from_multirotor(self.craft_params(), K_f=hinges.K_flap, K_l=hinges.K_lag, c_f=hinges.c_flap,
                               c_l=hinges.c_lag)
        pose = self.initial_pose()
        return f3.Flexible3DAirframe(p, pos=pose["position"], q=pose["q"], v_world=pose["velocity"],
                                     w_body=pose["omega"], start_at_hover=hinges.start_at_hover)

    def do_step(self, current_time, step_size):
        ok = super().do_step(current_time, step_size)
        self.substeps = float(self.model.substeps)
        return ok
