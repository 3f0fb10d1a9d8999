"""Full-pose rest-to-rest references in 3D, built on thesis Eq. 3.46.

Position: p_ref = p_start + (p_end - p_start) s(tau) with the 9th-order shape s of
Eq. 3.46 (:func:`flexfmu.flight.trajectory.shape`), tau = (t - t_start) / T.

Attitude: from R_s to R_e about the fixed axis k (unit, start body axes) of the rotation
R_s^T R_e = Rot(k, theta): R_ref = R_s Rot(k, theta s(tau)). Its body angular velocity is
k theta s'(tau) / T and its body angular acceleration k theta s''(tau) / T^2 (k is fixed in
the body, so no transport term). Start and end are given as ZYX Euler angles (roll, pitch,
yaw) for readability; everything inside is a quaternion. Both move on the same clock and
start and end at rest (s', s'', s''', s'''' = 0 at both ends).

Scenarios (:data:`SCENARIOS`), from a hover at (0, 0, 1) m:

* ``hover_tilted``: the craft rolls to a fixed 10 deg over 2 s and holds it in place
  (thesis 7.3.3: the thrust vector at a fixed radial angle); only a craft with lateral
  force can hold position there;
* ``translation``: 1 m along x and 1 m along y in 5 s at a constant level attitude;
* ``manoeuvre``: to (1, 1, 2) m while turning to roll 5 deg, pitch -5 deg, yaw 45 deg in 5 s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexfmu import _checks
from flexfmu.flight import multirotor as mr
from flexfmu.flight.trajectory import shape

#: the reference's outputs, in the order of :meth:`PoseTrajectory.evaluate`
OUTPUTS = ("x_ref", "y_ref", "z_ref", "vx_ref", "vy_ref", "vz_ref", "ax_ref", "ay_ref", "az_ref",
           "qw_ref", "qx_ref", "qy_ref", "qz_ref", "wx_ref", "wy_ref", "wz_ref",
           "wx_dot_ref", "wy_dot_ref", "wz_dot_ref")


@dataclass(frozen=True)
class PoseTrajectory:
    """A rest-to-rest pose move (module docstring); lengths in m, angles in rad, times in s."""

    x_start: float = _checks.param(0.0, "m", "start position x")
    y_start: float = _checks.param(0.0, "m", "start position y")
    z_start: float = _checks.param(1.0, "m", "start position z")
    x_end: float = _checks.param(0.0, "m", "end position x")
    y_end: float = _checks.param(0.0, "m", "end position y")
    z_end: float = _checks.param(1.0, "m", "end position z")
    roll_start: float = _checks.param(0.0, "rad", "start roll (ZYX)")
    pitch_start: float = _checks.param(0.0, "rad", "start pitch (ZYX)")
    yaw_start: float = _checks.param(0.0, "rad", "start yaw (ZYX)")
    roll_end: float = _checks.param(0.0, "rad", "end roll (ZYX)")
    pitch_end: float = _checks.param(0.0, "rad", "end pitch (ZYX)")
    yaw_end: float = _checks.param(0.0, "rad", "end yaw (ZYX)")
    t_start: float = _checks.param(1.0, "s", "time the move starts")
    duration: float = _checks.param(5.0, "s", "duration T of the move", positive=True)

    def __post_init__(self):
        _checks.check_params(self)
        q_s = mr.euler_to_quat(self.roll_start, self.pitch_start, self.yaw_start)
        q_e = mr.euler_to_quat(self.roll_end, self.pitch_end, self.yaw_end)
        Rs, Re = mr.quat_to_rot(q_s), mr.quat_to_rot(q_e)
        dq = mr.rot_to_quat(Rs.T @ Re)                       # qw >= 0: the short way
        sin_half = float(np.linalg.norm(dq[1:]))
        theta = 2.0 * math.atan2(sin_half, dq[0])
        k = dq[1:] / sin_half if sin_half > 1e-15 else np.array([1.0, 0.0, 0.0])
        object.__setattr__(self, "_q_start", q_s)
        object.__setattr__(self, "_axis", k)
        object.__setattr__(self, "_theta", theta)
        # the reference is constant outside the move: evaluated once
        object.__setattr__(self, "_rest", (self._evaluate(self.t_start),
                                           self._evaluate(self.t_start + self.duration)))

    @property
    def q_start(self) -> np.ndarray:
        return self._q_start

    @property
    def q_end(self) -> np.ndarray:
        return self.quaternion(1.0)

    def quaternion(self, s: float) -> np.ndarray:
        """q_start (x) (cos(theta s / 2), k sin(theta s / 2))."""
        h = 0.5 * self._theta * s
        b = np.concatenate([[math.cos(h)], math.sin(h) * self._axis])
        a = self._q_start
        return np.array([
            a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])

    def evaluate(self, t: float) -> tuple:
        """The 19 reference values of :data:`OUTPUTS` at time t (floats)."""
        tau = (float(t) - self.t_start) / self.duration
        if tau <= 0.0:
            return self._rest[0]
        if tau >= 1.0:
            return self._rest[1]
        return self._evaluate(t)

    def _evaluate(self, t: float) -> tuple:
        T = self.duration
        tau = (float(t) - self.t_start) / T
        s, ds, dds = (float(v) for v in shape(tau))
        if not 0.0 < tau < 1.0:
            ds = dds = 0.0
        d = (self.x_end - self.x_start, self.y_end - self.y_start, self.z_end - self.z_start)
        p0 = (self.x_start, self.y_start, self.z_start)
        pos = tuple(a + b * s for a, b in zip(p0, d))
        vel = tuple(b * ds / T for b in d)
        acc = tuple(b * dds / T**2 for b in d)
        q = tuple(float(v) for v in self.quaternion(s))
        w = tuple(float(v) for v in self._axis * self._theta * ds / T)
        wd = tuple(float(v) for v in self._axis * self._theta * dds / T**2)
        return pos + vel + acc + q + w + wd

    def as_ref(self, t: float) -> tuple:
        """The reference at t grouped as the controller takes it: (p, v, a, q, w, w')."""
        v = self.evaluate(t)
        return v[0:3], v[3:6], v[6:9], v[9:13], v[13:16], v[16:19]


#: the three full-pose scenarios (module docstring), as PoseTrajectory keyword arguments
SCENARIOS = {
    "hover_tilted": dict(roll_end=math.radians(10.0), t_start=1.0, duration=2.0),
    "translation": dict(x_end=1.0, y_end=1.0, t_start=1.0, duration=5.0),
    "manoeuvre": dict(x_end=1.0, y_end=1.0, z_end=2.0, roll_end=math.radians(5.0),
                      pitch_end=math.radians(-5.0), yaw_end=math.radians(45.0),
                      t_start=1.0, duration=5.0),
}
