"""Inner thrust loop on the observed thrust (issue 12.5): the controller of 3.5.1 allocates
thrusts with its rigid model, and this loop makes the delivered thrust track them.

For each rotor, with the allocated thrust ``f_a`` (:func:`flexfmu.flight.controller.allocate`)
and the observed one ``f_hat`` (:mod:`flexfmu.sensing.thrust_observer`, from the arm
gauges and the IMU), the commanded thrust is a PI correction of the allocation:

    e      = f_a - f_hat
    f_cmd  = f_a + k_p e + I,        I' = k_i e   (clamped to |I| <= i_max)
    u      = f_cmd / c_f                          (Eq. 3.26 with the controller's c_f)

The integral removes a constant thrust error (a worn propeller, the ground effect's slowly
varying gain, a wrong c_f); the proportional part widens the bandwidth of a lagging motor
(first-order lag tau: closed-loop pole (1 + k_p)/tau). The controller still knows only the
rigid model and c_f: nothing here knows the rotors' true law. ``k_p = k_i = 0`` is the
controller of :mod:`flexfmu.flight.controller` exactly.
"""
from __future__ import annotations

from dataclasses import dataclass

from flexfmu import _checks
from flexfmu.flight.controller import allocate
from flexfmu.flight.params import ControllerParams


@dataclass(frozen=True)
class ThrustFeedbackGains:
    """Gains of the inner thrust loop (defaults: tuned on T3, ``orchestration/thrust_feedback.py``)."""

    k_p: float = _checks.param(2.0, "1", "proportional gain of the thrust loop", nonneg=True)
    k_i: float = _checks.param(20.0, "1/s", "integral gain of the thrust loop", nonneg=True)
    i_max: float = _checks.param(1.0, "N", "integrator clamp (anti-windup)", nonneg=True)

    def __post_init__(self):
        _checks.check_params(self)          # the range on each field


class ThrustFeedback:
    """The PI loop of both rotors; ``command`` is algebraic, ``step`` integrates over a step."""

    def __init__(self, gains: ThrustFeedbackGains = ThrustFeedbackGains()):
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        self.integral = [0.0, 0.0]

    def corrected(self, f_alloc, f_hat):
        g = self.gains
        return tuple(fa + g.k_p * (fa - fh) + i for fa, fh, i in zip(f_alloc, f_hat, self.integral))

    def step(self, f_alloc, f_hat, h: float) -> None:
        g = self.gains
        self.integral = [min(max(i + g.k_i * (fa - fh) * h, -g.i_max), g.i_max)
                         for fa, fh, i in zip(f_alloc, f_hat, self.integral)]


def control_with_feedback(ref, state, f_hat, loop: ThrustFeedback, p: ControllerParams = ControllerParams()):
    """The controller of 3.5.1 with the inner thrust loop: returns (u1, u2, f1_cmd, f2_cmd,
    f1_alloc, f2_alloc); ``f_cmd = c_f u`` after clipping, ``f_alloc`` the rigid allocation."""
    f_alloc = allocate(ref, state, p)
    f_cmd = loop.corrected(f_alloc, f_hat)
    u1 = min(max(f_cmd[0] / p.c_f, p.u_min), p.u_max)
    u2 = min(max(f_cmd[1] / p.c_f, p.u_min), p.u_max)
    return u1, u2, u1 * p.c_f, u2 * p.c_f, f_alloc[0], f_alloc[1]
