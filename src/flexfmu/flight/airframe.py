"""What every airframe model shares: its outputs and a fixed-step stepper.

An airframe integrates its own state over a communication step with the
rotor thrusts held constant (zero-order hold), with RK4 substeps
(:mod:`flexfmu.flight.integrate`). :class:`RigidAirframe` and
:class:`FlexibleAirframe` differ only in ``derivatives`` and ``outputs``.
"""
from __future__ import annotations

import math

from flexfmu.errors import SimulationError
from flexfmu.flight.integrate import rk4

#: airframe outputs of the port contract, in this order; ``ax``, ``az``, ``omega_dot`` are the
#: body centre's acceleration and angular acceleration from the equations of motion at the
#: current state and thrusts (at a step end: the thrusts held over that step), for an Imu
OUTPUTS = ("x", "z", "phi", "vx", "vz", "omega", "beta1", "beta2",
           "beta1_dot", "beta2_dot", "moment1", "moment2", "ax", "az", "omega_dot")


class Airframe:
    """Base class: ``state`` is a list, ``derivatives(state, f1, f2)`` its rate."""

    state: list
    substeps: int = 1
    #: external disturbance (fx, fz, m) [N, N, N m]: a force in world axes on the body centre
    #: and a pitching moment on the body (a gust); held over a step like the thrusts
    ext: tuple = (0.0, 0.0, 0.0)

    def ext_or_none(self):
        """``ext``, or None when it is zero (the undisturbed equations, to the last bit)."""
        return None if not any(self.ext) else self.ext

    def derivatives(self, y, f1, f2):  # pragma: no cover - abstract
        raise NotImplementedError

    def outputs(self, f1: float = 0.0, f2: float = 0.0) -> dict:  # pragma: no cover
        raise NotImplementedError

    def restart(self, x, z, phi, vx, vz, omega) -> None:
        """Put the body at a given pose and velocity (multiple shooting); hinge states, if
        any, are kept."""
        self.state[:3] = [x, z, phi]
        n = len(self.state) // 2
        self.state[n:n + 3] = [vx, vz, omega]

    def step(self, f1: float, f2: float, h: float, t: float = float("nan")) -> None:
        """Advance the state by h [s] with constant thrusts f1, f2 [N]."""
        if not (math.isfinite(f1) and math.isfinite(f2)):
            raise SimulationError(f"non-finite thrust input f1={f1}, f2={f2} at t={t:g} s")
        y = rk4(lambda s: self.derivatives(s, f1, f2), self.state, h, self.substeps)
        if not all(math.isfinite(v) for v in y):
            raise SimulationError(
                f"airframe state diverged (non-finite) during the step from t={t:g} s "
                f"with {self.substeps} substeps")
        self.state = y

    def simulate(self, t, f1, f2):
        """Run on a time grid with piecewise-constant thrust arrays; returns
        a dict of output arrays (length len(t)), sampled at the grid points."""
        import numpy as np

        t = np.asarray(t, dtype=float)
        rec = {k: np.empty(len(t)) for k in OUTPUTS}
        for i in range(len(t)):
            out = self.outputs(f1[i], f2[i])
            for k in OUTPUTS:
                rec[k][i] = out[k]
            if i + 1 < len(t):
                self.step(float(f1[i]), float(f2[i]), t[i + 1] - t[i], t[i])
        return rec
