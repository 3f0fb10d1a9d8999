"""Full-pose geometric controller with a laterally bounded force (thesis 3.5.1, its reference 15:
Franchi, Carli, Bicego and Ryll 2018), knowing only the rigid model.

The structure of reference 15, as the thesis describes it: position and attitude are
tracked independently as long as the force the position loop wants has, in the body
frame, a lateral part inside a cylinder of feasible lateral forces (radius ``r_xy``,
computed at hover from the rotor limits); otherwise the attitude is moved from the
reference, by the smallest rotation, until it is. With ``r_xy = 0`` (an untilted
quadrotor, or the thesis' planar craft) the thrust axis follows the desired force: the
under-actuated geometric controller of the thesis' 2D model (:mod:`flexfmu.flight.controller`).

1. desired force (world)  F_d = m (a_r + kp (p_r - p) + kd (v_r - v) + g e_z)
2. desired attitude: R_d = R_r if the angle theta between R_r z_B and F_d has
   |F_d| sin(theta) <= r_xy; else R_d = Rot(k, theta - theta_max) R_r, k the unit vector of
   R_r z_B x F_d and sin(theta_max) = r_xy / |F_d| (the attitude closest to the reference
   whose cylinder holds F_d); theta_max <= 80 deg keeps the thrust upward
3. body force: F_B = R^T F_d with its lateral (x, y) part clipped to the cylinder (r_xy = 0:
   the collective thrust F_d . R z_B, as the planar step 3)
4. moment (Lee-type geometric attitude loop on SO(3), per unit inertia):
   e_R = vee(R_d^T R - R^T R_d) / 2, e_w = w - R^T R_d w_d,
   M = J (-kr e_R - kw e_w) + w x J w - J (hat(w) R^T R_d w_d - R^T R_d w_d')
   with w_d, w_d' the reference's body rates (transported to R_d)
5. allocation f = A^+ (F_B, M) with the allocation matrix of
   :func:`flexfmu.flight.multirotor.allocation_matrix` (the Moore-Penrose pseudo-inverse,
   the inverse for a full-rank hexarotor)
6. rotor commands u_i = f_i / c_f = |w_i| w_i (Eq. 3.26) clipped to the rotor limits
   [f_min, f_max] / c_f.

At zero error the commands are the hover thrusts of the reference attitude.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flexfmu import _checks
from flexfmu.flight import multirotor as mr

#: the largest tilt of the thrust from the desired force the cylinder may ask for
THETA_MAX = math.radians(80.0)


@dataclass(frozen=True)
class PoseGains:
    """Gains per unit mass (position) and per unit inertia (attitude); the planar defaults
    (:class:`flexfmu.flight.params.ControllerGains`: 2 rad/s and 12 rad/s, critically damped)."""

    kp: float = _checks.param(4.0, "1/s2", "position proportional gain (per unit mass)", positive=True)
    kd: float = _checks.param(4.0, "1/s", "position derivative gain (per unit mass)", positive=True)
    kr: float = _checks.param(144.0, "1/s2", "attitude proportional gain (per unit inertia)", positive=True)
    kw: float = _checks.param(24.0, "1/s", "attitude derivative gain (per unit inertia)", positive=True)

    def __post_init__(self):
        _checks.check_params(self)


def lateral_radius(p: mr.MultirotorParams, n_dirs: int = 360) -> float:
    """Radius [N] of the cylinder of feasible lateral body forces at hover: the largest r such
    that every lateral force of norm r, with the hover's vertical force m g and zero moment,
    is allocated (A^+) within [f_min, f_max]. 0 when the rotors cannot make a lateral force
    (an untilted craft)."""
    A = mr.allocation_matrix(p)
    P = np.linalg.pinv(A)
    lat = A @ P[:, :2]                     # what the allocation of a lateral unit force gives
    if not np.allclose(lat, np.eye(6)[:, :2], atol=1e-9):
        return 0.0
    f_h = P @ np.array([0.0, 0.0, p.m * p.g, 0.0, 0.0, 0.0])
    if np.any(f_h > p.f_max) or np.any(f_h < p.f_min):
        return 0.0
    ang = np.linspace(0.0, 2 * math.pi, n_dirs, endpoint=False)
    G = P[:, :2] @ np.vstack([np.cos(ang), np.sin(ang)])          # N x n_dirs
    with np.errstate(divide="ignore"):
        up = np.where(G > 1e-12, (p.f_max - f_h)[:, None] / G, np.inf)
        down = np.where(G < -1e-12, (p.f_min - f_h)[:, None] / G, np.inf)
    return float(min(up.min(), down.min()))


@dataclass(frozen=True)
class PoseControllerParams:
    """The controller's rigid model, gains and lateral cylinder radius."""

    craft: mr.MultirotorParams = mr.FIBERTHEX
    gains: PoseGains = field(default_factory=PoseGains)
    r_xy: float = _checks.param(-1.0, "N", "radius of the lateral force cylinder; < 0: from the rotor "
                                "limits at hover (0: under-actuated, thrust follows the force)")

    def __post_init__(self):
        _checks.check_params(self)


def _cross(a, b):
    """a x b of two 3-vectors (numpy's cross costs ~60 us per call on 3-vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _hat(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _axis_angle(k, a):
    """Rotation matrix of angle a about the unit axis k (Rodrigues)."""
    K = _hat(k)
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * (K @ K)


def desired_attitude(F_d, R_r, r_xy: float):
    """Step 2: the attitude closest to R_r whose lateral cylinder (radius r_xy) holds F_d."""
    F = float(np.linalg.norm(F_d))
    if F < 1e-9:
        return R_r
    b3, Fh = R_r[:, 2], np.asarray(F_d) / F
    theta = math.acos(max(-1.0, min(1.0, float(b3 @ Fh))))
    theta_max = min(math.asin(min(1.0, max(0.0, r_xy) / F)), THETA_MAX)
    if theta <= theta_max:
        return R_r
    k = _cross(b3, Fh)
    nk = float(np.linalg.norm(k))
    k = R_r[:, 0] if nk < 1e-12 else k / nk
    return _axis_angle(k, theta - theta_max) @ R_r


class PoseController:
    """One controller with its allocation precomputed; :meth:`control` per evaluation."""

    def __init__(self, cp: PoseControllerParams = PoseControllerParams()):
        self.cp = cp
        p = cp.craft
        self.A = mr.allocation_matrix(p)
        self.A_pinv = np.linalg.pinv(self.A)
        self.r_xy = lateral_radius(p) if cp.r_xy < 0 else cp.r_xy
        self.J = p.J
        self.u_min, self.u_max = p.f_min / p.c_f, p.f_max / p.c_f

    def wrench(self, ref, state):
        """Steps 1-4: (F_B, M, R_d) for ``ref`` = (p_r, v_r, a_r, q_r, w_r, w_r') and
        ``state`` = (p, v, q, w) (sequences of 3, 3, 3, 4, 3, 3 and 3, 3, 4, 3 floats)."""
        p, k = self.cp.craft, self.cp.gains
        pr, vr, ar, qr, wr, wdr = (np.asarray(v, dtype=float) for v in ref)
        x, v, q, w = (np.asarray(s, dtype=float) for s in state)
        F_d = p.m * (ar + k.kp * (pr - x) + k.kd * (vr - v) + np.array([0.0, 0.0, p.g]))
        R = mr.quat_to_rot(q / np.linalg.norm(q))
        R_r = mr.quat_to_rot(qr / np.linalg.norm(qr))
        R_d = desired_attitude(F_d, R_r, self.r_xy)
        F_B = R.T @ F_d
        lat = math.hypot(F_B[0], F_B[1])
        if lat > self.r_xy:
            s = self.r_xy / lat if lat > 0 else 0.0
            F_B[0] *= s
            F_B[1] *= s
        # the reference's body rates, transported to the desired attitude's frame
        T = R_d.T @ R_r
        w_d, wd_d = T @ wr, T @ wdr
        E = R_d.T @ R
        e_R = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        Rt = R.T @ R_d
        w_dB = Rt @ w_d
        e_w = w - w_dB
        J = self.J
        M = J @ (-k.kr * e_R - k.kw * e_w) + _cross(w, J @ w) - J @ (_cross(w, w_dB) - Rt @ wd_d)
        return F_B, M, R_d

    def allocate(self, ref, state):
        """Steps 1-5: the thrusts [N] the rigid model allocates (before the rotor limits)."""
        F_B, M, _ = self.wrench(ref, state)
        return self.A_pinv @ np.concatenate([F_B, M])

    def control(self, ref, state):
        """Steps 1-6: (u, f_cmd): rotor commands [rad2/s2] and the thrusts [N] they stand for."""
        c_f = self.cp.craft.c_f
        u = np.clip(self.allocate(ref, state) / c_f, self.u_min, self.u_max)
        return u, u * c_f
