"""The flight replay of the diagnosis: recorded commands -> rotors -> rigid body -> IMU and arm
voltages, restarted from the recorded state at the start of every window (multiple shooting).

An open-loop replay of an unstable craft drifts, so the record is cut into windows of
``window`` seconds; each starts from the recorded pose and a velocity estimated from it
(:func:`window_starts`), and all windows are integrated at once (numpy arrays over the
windows, RK4 with the thrusts held over each sample interval, as the co-simulation master
holds them). Every equation is the project's own:

* rotors: :func:`flexfmu.flight.rotor_effects.simulate` (Eq. 3.26 with lag, thrust
  factors, Cheeseman-Bennett ground effect), run over the whole record (the rotor speeds
  depend on the commands only);
* body: :func:`flexfmu.flight.rigid.rates` (Eq. 3.36, with optional linear drag and a
  centre-of-mass offset), the rigid body equivalent to the flexible preset
  (:func:`flexfmu.flight.params.equivalent_rigid`): chapter 6 shows the two fly the same
  to 1e-4 %;
* IMU: :func:`flexfmu.sensing.imu.specific_force`;
* arm voltages: :func:`flexfmu.flight.rigid.arm_moments` (the moment each hinge carries,
  quasi-static), :func:`flexfmu.sensing.beam.moment_to_strain`, Eq. 5.1 and the exact bridge
  (:func:`flexfmu.sensing.bridge.bridge_output`) at the record's excitation and gain.

With the flexible preset, the arm voltages also carry the hinge dynamics: the quasi-static
moments pass through the free craft's two hinge modes
(:func:`flexfmu.flight.flexible.hinge_response`, from the sympy-derived mass matrix of
Eq. 3.45; 36 Hz symmetric, 90 Hz antisymmetric at the measured K), run over the whole record
(the hinges are stable, they need no restarts); the IMU on the body centre also reads the
body's reaction to the hinge motion. That is where the hinge stiffness K shows:
the gauges read the moment K beta + c beta', whose quasi-static value l_a f - m_a l_a a does
not depend on K, so a stiffness error shows only in the moments' dynamics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.signal import savgol_coeffs

from flexfmu.flight.flexible import hinge_response
from flexfmu.flight.params import FlexibleParams, RigidParams, equivalent_rigid
from flexfmu.flight.rigid import arm_moments, rates
from flexfmu.flight.rotor_effects import RotorEffectsParams
from flexfmu.flight.rotor_effects import simulate as rotor_thrusts
from flexfmu.flight.rotors import C_F
from flexfmu.sensing import beam
from flexfmu.sensing.bridge import ReadoutParams, bridge_output
from flexfmu.sensing.gauge import gauge_resistance_change
from flexfmu.sensing.imu import specific_force

MOTION = ("x", "z", "phi")


@dataclass(frozen=True)
class FlightModelParams:
    """What the flight replay needs; the defaults are the project's baseline."""

    body: RigidParams = equivalent_rigid()   # mass [kg], inertia [kg m2], arm L [m], g [m/s2]
    c_f: float = C_F           # lift coefficient [N s2/rad2] (Eq. 3.26)
    k1: float = 1.0            # thrust factor of rotor 1 [-]
    k2: float = 1.0            # thrust factor of rotor 2 [-]
    tau_m: float = 0.0         # motor time constant [s]
    R: float = 0.0             # rotor radius of the ground effect [m] (0: none)
    drag: float = 0.0          # linear drag on the body velocity [N s/m]
    cog: float = 0.0           # centre of mass along body x, toward rotor 2 [m]
    sensor_gain: float = 1.0   # factor on both arm voltages [-]
    m_a: float = FlexibleParams.m_a      # motor + arm mass beyond the hinge [kg]
    J_a: float = FlexibleParams.J_a      # its inertia [kg m2]
    l_a: float = FlexibleParams.l_a      # hinge to motor [m]
    excitation: float = 5.0    # bridge excitation [V]
    gain: float = 1.0          # amplifier gain [-]
    r_x: float = 0.0           # IMU position on the body [m]
    r_z: float = 0.0
    flex: FlexibleParams | None = None   # the hinges (K [N m/rad], c [N m s/rad]); None: quasi-static

    def with_(self, **kw) -> "FlightModelParams":
        if "mass" in kw:
            kw["body"] = replace(self.body, m=kw.pop("mass"))
            if self.flex is not None:
                kw["flex"] = replace(self.flex, m_b=kw["body"].m - 2 * self.flex.m_a)
        if "K" in kw:
            kw["flex"] = replace(kw.get("flex", self.flex), K=kw.pop("K"))
        return replace(self, **kw)


def baseline_params(record) -> FlightModelParams:
    """The baseline of a record: its airframe preset with the rig's overrides."""
    ap = dict(record.airframe_params)
    if record.airframe == "rigid" and {"m", "J", "L"} & set(ap):
        base = equivalent_rigid()
        body = RigidParams(m=ap.get("m", base.m), J=ap.get("J", base.J), L=ap.get("L", base.L),
                           g=ap.get("g", base.g))
        fp = FlexibleParams()
    else:
        fp = FlexibleParams(**{k: v for k, v in ap.items() if k in FlexibleParams.__dataclass_fields__})
        body = equivalent_rigid(fp)
    return FlightModelParams(body=body, m_a=fp.m_a, J_a=fp.J_a, l_a=fp.l_a,
                             excitation=record.excitation, gain=record.gain,
                             r_x=record.imu_position[0], r_z=record.imu_position[1],
                             flex=fp if record.airframe == "flexible" else None)


def sg_derivative(y, dt: float, half: int = 25, order: int = 3):
    """Savitzky-Golay first derivative (window 2 half + 1 samples, cubic) and the filter's
    noise gain ||c|| / dt (white noise of rms s on y gives s ||c|| / dt on the derivative)."""
    n = 2 * half + 1
    c = savgol_coeffs(n, order, deriv=1, delta=dt, use="dot")
    yp = np.pad(y, half, mode="reflect", reflect_type="odd")
    d = np.convolve(yp, c[::-1], mode="valid")
    return d, float(np.sqrt(np.sum(c * c)))


@dataclass
class Windows:
    starts: np.ndarray      # sample index of each window start
    length: int             # samples per window (the last may be cut at the record's end)
    x0: np.ndarray          # (n_windows, 6) start states x, z, phi, vx, vz, omega
    how: str                # how the start states were estimated


def window_starts(t, outputs: dict, window: float) -> Windows:
    """Window start states from the record: pose as recorded, velocities by a Savitzky-Golay
    derivative of x and z, the body rate from the gyro where recorded (else from phi)."""
    dt = float(np.median(np.diff(t)))
    n = max(int(round(window / dt)), 2)
    starts = np.arange(0, len(t), n)             # the last window may be short
    vel = {}
    for k in MOTION:
        vel[k], _ = sg_derivative(outputs[k], dt)
    om = outputs["gyro"] if "gyro" in outputs else vel["phi"]
    x0 = np.column_stack([outputs["x"][starts], outputs["z"][starts], outputs["phi"][starts],
                          vel["x"][starts], vel["z"][starts], om[starts]])
    how = ("pose as recorded; vx, vz from a Savitzky-Golay derivative (51 samples, cubic) of x, z; "
           + ("omega from the gyro" if "gyro" in outputs else "omega from the derivative of phi"))
    return Windows(starts=starts, length=n, x0=x0, how=how)


def thrusts(record, p: FlightModelParams, z=None):
    """Rotor thrusts (f1, f2) [N] on the record's grid for the record's commands: element i is
    the thrust the airframe holds over the step [t_i, t_i+1]. Without lag that is the
    thrust of the command of t_i; with lag it is the speed at the step's end, reached with
    that command (the master steps the rotors before the airframe, as in the co-simulation
    that made the record and in the FMU replay): the library's lagged thrust of t_i+1."""
    if record.input_kind == "u":
        u1, u2 = record.inputs["u1"], record.inputs["u2"]
    else:                               # thrust commands: the command the nominal rotor needs
        u1, u2 = record.inputs["f1_cmd"] / C_F, record.inputs["f2_cmd"] / C_F
    if z is None:
        z = record.outputs.get("z", np.full(record.t.shape, 10.0))
    rp = RotorEffectsParams(c_f=p.c_f, tau_m=p.tau_m, R=p.R, k1=p.k1, k2=p.k2)
    f1, f2 = rotor_thrusts(record.t, u1, u2, z, rp)
    if p.tau_m > 0:
        f1, f2 = np.append(f1[1:], f1[-1:]), np.append(f2[1:], f2[-1:])
    return f1, f2


def initial_hinge_angles(record, p: FlightModelParams, x0) -> tuple[float, float]:
    """The hinge angles [rad] at the record's first sample as the replay starts them: at rest
    under the first quasi-static load (K beta = M_qs), for the start state ``x0`` (6,)."""
    f1, f2 = thrusts(record, p)
    _, _, phi, vx, vz, om = x0
    a = rates(phi, vx, vz, om, f1[0], f2[0], p.body, p.drag, p.cog)
    m1, m2 = arm_moments(phi, *a, f1[0], f2[0], p.body.L, p.body.g, p.m_a, p.J_a, p.l_a)
    return float(m1) / p.flex.K, float(m2) / p.flex.K


def _arm_voltage(moment, p: FlightModelParams, design):
    strain = beam.moment_to_strain(moment, design)
    top, bottom = gauge_resistance_change(strain, design.GF)
    return p.sensor_gain * bridge_output(top, bottom, ReadoutParams(excitation=p.excitation, gain=p.gain))


def rotor_key(p: FlightModelParams) -> tuple:
    """The parameters the rotor thrusts depend on (with the record's commands): equal keys, equal
    :func:`thrusts`."""
    return (p.c_f, p.tau_m, p.R, p.k1, p.k2)


def replay(record, p: FlightModelParams, win: Windows, names, x0=None, f=None) -> dict:
    """Every output in ``names`` on the record's grid, window by window (module docstring);
    ``x0`` (windows, 6) replaces the windows' start states; ``f`` = (f1, f2) are
    :func:`thrusts` of ``record`` and ``p`` when the caller already has them (None: computed)."""
    t = record.t
    f1, f2 = thrusts(record, p) if f is None else f
    n, L = len(t), win.length
    idx = win.starts[:, None] + np.arange(L)[None, :]           # (windows, samples)
    valid = idx < n
    idx = np.minimum(idx, n - 1)
    F1, F2 = f1[idx], f2[idx]
    dts = np.diff(t)
    H = np.append(dts, dts[-1])[idx]
    S = np.empty((L,) + win.x0.shape)
    s = (win.x0 if x0 is None else x0).T.copy()                   # (6, windows)
    b = p.body

    kk = np.empty((4, 6, s.shape[1]))       # the RK4 stages, rows (x, z, phi, vx, vz, omega)

    def der(y, a1, a2, out):
        out[:3] = y[3:]
        out[3], out[4], out[5] = rates(y[2], y[3], y[4], y[5], a1, a2, b, p.drag, p.cog)
        return out

    for k in range(L):
        S[k] = s.T
        if k + 1 < L:
            a1, a2, h = F1[:, k], F2[:, k], H[:, k]
            k1 = der(s, a1, a2, kk[0])
            k2 = der(s + 0.5 * h * k1, a1, a2, kk[1])
            k3 = der(s + 0.5 * h * k2, a1, a2, kk[2])
            k4 = der(s + h * k3, a1, a2, kk[3])
            s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    S = np.transpose(S, (1, 0, 2))                                 # (windows, samples, 6)
    out = {}
    x, z, phi, vx, vz, om = (S[..., i] for i in range(6))
    # what an airframe outputs at a sample is evaluated with the thrusts held over the step that
    # ended there (the co-simulation's and the FMU replay's convention): the previous sample's
    P1, P2 = np.append(f1[:1], f1[:-1])[idx], np.append(f2[:1], f2[:-1])[idx]
    ax, az, al = rates(phi, vx, vz, om, P1, P2, b, p.drag, p.cog)
    full = {"x": x, "z": z, "phi": phi, "gyro": om}
    hinge = None
    if p.flex is not None and set(names) & {"v1", "v2", "acc_x", "acc_z", "gyro"}:
        # the hinge modes over the whole record, each step's load held over it
        a0 = rates(phi, vx, vz, om, F1, F2, b, p.drag, p.cog)
        m1, m2 = arm_moments(phi, *a0, F1, F2, b.L, b.g, p.m_a, p.J_a, p.l_a)
        q1, q2 = np.empty(n), np.empty(n)
        q1[idx[valid]], q2[idx[valid]] = m1[valid], m2[valid]
        hinge = {k: v[idx] for k, v in hinge_response(q1, q2, float(np.median(dts)), p.flex).items()}
        full["gyro"] = om + hinge["domega"]
    if {"acc_x", "acc_z"} & set(names):
        full["acc_x"], full["acc_z"] = specific_force(phi, om, ax, az, al, p.r_x, p.r_z, b.g)
        if hinge is not None:
            full["acc_x"] = full["acc_x"] + hinge["dax"]
            full["acc_z"] = full["acc_z"] + hinge["daz"]
    if {"v1", "v2"} & set(names):
        if hinge is None:
            m1, m2 = arm_moments(phi, ax, az, al, P1, P2, b.L, b.g, p.m_a, p.J_a, p.l_a)
        else:
            m1, m2 = hinge["moment1"], hinge["moment2"]
        design = beam.design("design2")
        full["v1"], full["v2"] = _arm_voltage(m1, p, design), _arm_voltage(m2, p, design)
    for k in names:
        y = np.empty(n)
        y[idx[valid]] = full[k][valid]
        out[k] = y
    return out


def choose_window(t, outputs: dict, noise: dict, lo: float = 0.1, hi: float = 2.0) -> tuple[float, str]:
    """Window length [s] from the data: the longest (within [lo, hi]) over which the errors of
    the start state alone keep the position within three noise levels: the velocity error
    sigma_v T (sigma_v: the Savitzky-Golay derivative of the position noise), and the attitude
    rate error acting through gravity, g sigma_omega T^2 / 2 (sigma_omega from the gyro noise,
    or the derivative of the phi noise)."""
    dt = float(np.median(np.diff(t)))
    _, cn = sg_derivative(np.zeros(64), dt)
    g = 9.81
    s_om = noise["gyro"] if "gyro" in noise else noise["phi"] * cn
    limits = {}
    for k in ("x", "z"):
        s = max(noise[k], 1e-12)
        lim_v = 3.0 / cn
        lim_w = math.sqrt(6.0 * s / (g * s_om)) if s_om > 0 else hi
        limits[k] = min(lim_v, lim_w)
    T_raw = min(limits.values())
    T = float(np.clip(T_raw, lo, hi))
    T = max(lo, math.floor(T / 0.05 + 1e-9) * 0.05)
    why = (f"{T:g} s: start-state errors alone (velocity from a 51-sample Savitzky-Golay derivative, "
           f"body rate {s_om:.3g} rad/s rms) keep x and z within 3 noise levels for {T_raw:.3g} s "
           f"(clamped to {lo:g}-{hi:g} s, rounded down to 50 ms)")
    return T, why


#: finite-difference steps of the start state (x, z, phi, vx, vz, omega) for its sensitivity
_X0_STEPS = np.array([1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3])


class StartStateFit:
    """Multiple shooting's nuisance: each window's start state, refined by linear least
    squares on that window's own samples (all outputs, in noise units). The sensitivity of
    the outputs to the start state is computed once, by finite differences of the baseline
    replay; over a short window it hardly depends on the model's parameters, so every
    candidate's prediction is corrected with the same matrices (one batched 6x6 solve per
    window)."""

    def __init__(self, record, p: FlightModelParams, win: Windows, names, noise: dict):
        self.win, self.names = win, list(names)
        n, L = len(record.t), win.length
        idx = win.starts[:, None] + np.arange(L)[None, :]
        self.valid = idx < n
        self.idx = np.minimum(idx, n - 1)
        self.scale = np.array([noise[k] for k in self.names])
        base = self._stack(replay(record, p, win, self.names))
        J = []
        for i, h in enumerate(_X0_STEPS):
            x0 = win.x0.copy()
            x0[:, i] += h
            J.append((self._stack(replay(record, p, win, self.names, x0)) - base) / h)
        self.J = np.stack(J, axis=-1)                                  # (W, L*O, 6)
        JtJ = np.einsum("wsi,wsj->wij", self.J, self.J)
        self.JtJ = JtJ + 1e-9 * np.trace(JtJ, axis1=1, axis2=2)[:, None, None] * np.eye(6)

    def _stack(self, pred: dict) -> np.ndarray:
        """(W, L*O) outputs in noise units, zero where a window runs past the record."""
        a = np.stack([pred[k][self.idx] / s for k, s in zip(self.names, self.scale)], axis=-1)
        a[~self.valid] = 0.0
        return a.reshape(a.shape[0], -1)

    def refine(self, y: dict, pred: dict) -> np.ndarray:
        """(windows, 6): the change of each window's start state that fits ``y`` best."""
        r = self._stack(y) - self._stack(pred)
        return np.linalg.solve(self.JtJ, np.einsum("wsi,ws->wi", self.J, r)[..., None])[..., 0]

    def correct(self, y: dict, pred: dict) -> dict:
        """``pred`` with each window's start state refined to the data ``y``."""
        delta = self.refine(y, pred)
        corr = np.einsum("wsi,wi->ws", self.J, delta).reshape(len(self.win.starts), -1, len(self.names))
        out = {k: v.copy() for k, v in pred.items()}
        for j, k in enumerate(self.names):
            out[k][self.idx[self.valid]] += (corr[..., j] * self.scale[j])[self.valid]
        return out
