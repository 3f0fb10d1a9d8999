"""FMU base class of the flexible 3D airframe: the ports of the rigid 3D airframe
(:class:`flexfmu.fmu.multirotor_slaves.Airframe3DSlave`, so a system swaps rigid <-> flexible in one
line) plus the hinge parameters; the physics is :mod:`flexfmu.flight.flexible3d`."""
from __future__ import annotations

from flexfmu.flight import flexible3d as f3
from flexfmu.flight.params import C_CONSISTENT, C_THESIS, K_MEASURED
from flexfmu.fmu.multirotor_slaves import Airframe3DSlave


class FlexibleMultirotorSlave(Airframe3DSlave):
    """The flexible N-arm airframe: the craft's geometry, mass and inertia as the rigid one's
    (its rigid limit), each arm with a flap and a lead-lag hinge l_a before its hub."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port("K_flap", "parameter", "N.m/rad", "flap hinge stiffness (thesis 5.2.2: 83.9 measured)",
                  K_MEASURED)
        self.port("K_lag", "parameter", "N.m/rad", "lead-lag hinge stiffness (design 2 is square: "
                  "= K_flap; a b x d section: K_flap (b/d)^2)", f3.lag_stiffness(K_MEASURED))
        self.port("c_flap", "parameter", "N.m.s/rad",
                  f"flap hinge damping (thesis {C_THESIS}; consistent with 21.3 Hz and decrement 0.1094: "
                  f"{C_CONSISTENT:.4f})", C_THESIS)
        self.port("c_lag", "parameter", "N.m.s/rad", "lead-lag hinge damping", C_THESIS)
        self.flag("start_at_hover", "start the hinges at the static deflection of the hover at the "
                  "initial attitude (else undeformed)", True)
        self.airframe_ports()
        self.port("substeps", "local", "1", "integrator substeps per communication step (set at the first step)", 0)

    def make_model(self):
        p = f3.from_multirotor(self.craft_params(), K_f=self.K_flap, K_l=self.K_lag, c_f=self.c_flap,
                               c_l=self.c_lag)
        pose = self.initial_pose()
        return f3.Flexible3DAirframe(p, pos=pose["position"], q=pose["q"], v_world=pose["velocity"],
                                     w_body=pose["omega"], start_at_hover=bool(self.start_at_hover))

    def do_step(self, current_time, step_size):
        ok = super().do_step(current_time, step_size)
        self.substeps = float(self.model.substeps)
        return ok
