"""In-flight thrust observer: each rotor's thrust from the two arm bridge voltages and the IMU.

What is measured (thesis chapter 6, 7.3.2)
------------------------------------------
The gauges read the moment its hinge carries, ``M_i = K beta_i + c beta_i'`` (the
spring and damper of Eq. 3.44), through the bench sensitivity ``S`` [V per N at the
lever ``lever``]: ``M_i = v_i lever / S``. The hinge balance of arm i (motor mass
``m_a`` at ``l_a`` beyond the hinge, inertia ``J_a`` about the motor, i.e.
``I_h = J_a + m_a l_a^2`` about the hinge; s_1 = -1 for the left arm, s_2 = +1),
written in body axes where gravity and the body's acceleration appear together as
the specific force that the accelerometer reads:

    l_a f_i = M_i + I_h (beta_i'' + s_i omega') + m_a l_a (cos beta_i a_z,i - s_i sin beta_i a_x,i)

with ``(a_x,i, a_z,i) = (acc_x - s_i omega^2 l_h, acc_z + s_i omega' l_h)`` the specific
force at hinge i (IMU at the body centre). In hover ``a_z = g`` and the sensor reads
``f - m_a g`` (:func:`flexfmu.analysis.flight_metrics.implied_thrust`, the static calibration);
in a manoeuvre the motor mass's inertial load changes with the body's acceleration and
rotation, which is why the static calibration under-reads a collective change (43 %
reaches the hinges) and almost all of a differential one (4 %): the observer adds
those terms back from the IMU. Eqs. 6.2-6.6 (the thesis' empirical map) fit the same
thing from a flight with known thrust, which a bench does not give.

Estimator
---------
The hinge balance needs ``beta''`` and ``omega'``, derivatives of noisy signals. They
come from a Kalman filter on the flexible model itself (Eqs. 3.37-3.45, the generated
equations of :mod:`flexfmu.flight._flexible_eom`) with the unknown thrusts and their
rates as states: the *augmented Kalman filter* for input estimation of Lourens et al.
(2012), "An augmented Kalman filter for force identification in structural dynamics",
Mech. Syst. Signal Process. 27, 446-460. The state is

    s = (beta1, beta2, beta1', beta2', omega, f1, f2, f1', f2', d_x, d_z, d_m)

and the measurements ``(M1, M2, gyro, acc_x, acc_z)``. ``d_x, d_z`` [N] (body axes, at the
body centre) and ``d_m`` [N m] are an unknown external load on the body (a gust, a push, drag),
applied where the airframe applies ``fx_ext, fz_ext, m_ext`` (the generalised force
``(d_x, d_z, d_m, 0, 0)`` of :func:`flexfmu.flight.flexible.accelerations`): *disturbance
states*, random walks of intensity ``q_d_force`` [N2/s] and ``q_d_moment`` [N2 m2/s], which say
only how fast an external load may change (chosen from physics, not fitted: a gust load of
0.5 N rising in 0.1 s, 0.5^2 / 0.1 = 2.5 N2/s; that load at the hinge distance l_h, 0.077 N m,
0.06 N2 m2/s). Without them the filter must explain the IMU by f1, f2 alone and reads a push on
the body as thrust; with them the thrust is pinned by the hinge balance (the gauges and the motor
mass's load), which holds whatever pushes the body, and the IMU's unexplained part goes to the
load. The pair (Ad, C) stays observable (full-rank observability matrix and PBH test with the 12
states; tested). ``disturbance = False`` drops the three states (the 9-state filter of before). Uniform gravity drops out of
the relative motion (the craft's dynamics in body axes do not depend on phi, x, z),
so the model is the equations of motion at phi = 0 with the accelerometer reading
``(x'', z'' + g)``. It is linearised about the hover equilibrium of the bench
parameters (:func:`flexfmu.flight.flexible.hover_equilibrium`), where the deviations
in a manoeuvre (beta within a few mrad, omega below 1 rad/s) leave second-order
errors below 1e-4 N; discretised exactly (zero-order hold, Van Loan for the process
noise) for the step.

The thrust model is the manoeuvre's band, in two modes run as an *interacting multiple
model* filter (IMM; Blom and Bar-Shalom 1988, "The interacting multiple model algorithm
for systems with Markovian switching coefficients", IEEE TAC 33(8), 780-783):

* cruise: the thrust *rate* is a random walk of intensity ``q_fdot`` (an integrated
  random walk on the thrust, white noise ``q_f`` on top): a controller following a smooth
  trajectory changes its thrust rate slowly, and the filter's band shrinks to that;
* transient: the thrust itself is a random walk of intensity ``q_f_fast`` (and its
  rate of ``q_fdot_fast``): a wrong rotor, a take-off out of ground effect, a step.

The modes switch as a Markov chain with rates ``rate_to_fast`` and ``rate_to_cruise``
[1/s] (per step ``1 - exp(-rate h)``); each mode's filter propagates its own covariance
(starting from the steady-state Riccati covariance with the initial thrust and rate
unknown by ``sigma_f0``, ``sigma_fdot0``), and the output is the probability-weighted
mean. The IMU noise sets the floor: white noise of the gyro (differentiated: the
differential thrust) and of the accelerometer (the collective) through the filter's
band, which the cruise mode keeps narrow.

Motor-side mass from the weighed craft
--------------------------------------
The flight shows the body-side mass (``payload_hat``: the gauges carry (m_b + payload) a_z / 2
per arm, a sensitivity error 1 + e as (1 + e) times it) but neither the motor-side mass m_a nor
the sensitivity: with the bench numbers an m_a error dm_a is a thrust error dm_a a_z, a
sensitivity error one of e M / l_a. Given the craft's weighed total mass ``m_total`` (payload
on), the thrust uses ``m_a_hat = (m_total - m_b - payload_hat) / 2`` instead of ``m_a``: the
filter's thrust plus ``(m_a_hat - m_a)`` times the hinge balance's mass term
(:func:`motor_mass_load`, on the filter's state). That removes an m_a error and pins the sum of
the thrusts to m_total times the specific force, so a sensitivity error common to both gauges
leaves only e times the differential hinge moment (docs/thrust-observer.md, "What the flight
reveals, and what the weighed mass adds"). The filter itself does not change.

Parameters are what a bench gives: masses, inertias and lengths (weighed and
measured), K and c (static load and impulse, 5.2-5.3), the bridge sensitivity and
noise (a calibration and a quiet record, chapter 5), the IMU's datasheet noise and its
level-calibration offsets. Never the rotor model or a thrust: the ``q_*`` and rates only
say how fast a thrust and its rate may change.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from flexfmu import _checks, thesis
from flexfmu.errors import FlexError
from flexfmu.flight import _flexible_eom as eom
from flexfmu.flight.flexible import hover_equilibrium
from flexfmu.flight.params import C_THESIS, K_MEASURED, FlexibleParams, G
from flexfmu.sensing import beam
from flexfmu.sensing.bridge import ReadoutParams, bridge_output
from flexfmu.sensing.gauge import gauge_resistance_change
from flexfmu.sensing.imu import ICM42688P_ACC_DENSITY, ICM42688P_GYRO_DENSITY


def bench_sensitivity(design: str = "design2", excitation: float = 5.0, gain: float = 1.0) -> float:
    """Bridge slope at zero load [V per N at the lever] of the flight readout (exact bridge with
    the Table 4.5 base resistances), what a bench calibration with known weights gives."""
    d = beam.design(design)
    spn = beam.strain_per_newton(d)
    dF = 1e-3
    top, bottom = gauge_resistance_change(np.array([0.0, spn * dF]), d.GF)
    v = bridge_output(top, bottom, ReadoutParams(excitation=excitation, gain=gain))
    return float(v[1] - v[0]) / dF


_FP = FlexibleParams()
_SENS = bench_sensitivity()
_LEVER = beam.lever_arm(beam.design("design2"))


@dataclass(frozen=True)
class ThrustObserverParams:
    """Bench quantities of the craft, its arm sensors and its IMU, and the filter tuning."""

    m_b: float = _checks.param(_FP.m_b, "kg", "body mass (weighed)", positive=True)
    J_b: float = _checks.param(_FP.J_b, "kg.m2", "body inertia about its centre", positive=True)
    m_a: float = _checks.param(_FP.m_a, "kg", "arm and motor mass, lumped at the motor (weighed)", positive=True)
    J_a: float = _checks.param(_FP.J_a, "kg.m2", "arm inertia about the motor point", nonneg=True)
    l_h: float = _checks.param(_FP.l_h, "m", "body centre to hinge (measured)", positive=True)
    l_a: float = _checks.param(_FP.l_a, "m", "hinge to motor (measured)", positive=True)
    K: float = _checks.param(K_MEASURED, "N.m/rad", thesis.description("K_MEASURED"), positive=True)
    c: float = _checks.param(C_THESIS, "N.m.s/rad", "hinge damping (bench impulse, 5.3)", nonneg=True)
    g: float = _checks.param(G, "m/s2", "gravitational acceleration", positive=True)
    sensitivity: float = _checks.param(
        _SENS, "V/N", "bridge output per newton at the lever (bench calibration)", positive=True)
    lever: float = _checks.param(_LEVER, "m", "hinge to the calibration force (Eq. 3.19)", positive=True)
    # recorded voltage noise [V] rms per sample (quiet record, -104.8 dB)
    v_noise_rms: float = _checks.param(
        5.75e-6, "V", "recorded voltage noise rms per sample (bench quiet record)", nonneg=True)
    acc_noise_density: float = _checks.param(
        ICM42688P_ACC_DENSITY, "m/s2/Hz0.5", "accelerometer noise density (datasheet)", nonneg=True)
    gyro_noise_density: float = _checks.param(
        ICM42688P_GYRO_DENSITY, "rad/s/Hz0.5", "gyro noise density (datasheet)", nonneg=True)
    imu_rate: float = _checks.param(1000.0, "Hz", "IMU output data rate", positive=True)
    acc_bias_x: float = _checks.param(0.0, "m/s2", "accelerometer offset body x (level calibration)")
    acc_bias_z: float = _checks.param(0.0, "m/s2", "accelerometer offset body z (level calibration)")
    gyro_bias: float = _checks.param(0.0, "rad/s", "gyro offset (calibration at rest)")
    r_x: float = _checks.param(0.0, "m", "IMU position from the body centre, body x")
    r_z: float = _checks.param(0.0, "m", "IMU position from the body centre, body z")
    q_f: float = _checks.param(1e-6, "N2/s", "cruise mode: thrust white-noise intensity (tuning)", nonneg=True)
    q_fdot: float = _checks.param(1e-3, "N2/s3", "cruise mode: thrust-rate random-walk intensity (tuning)", nonneg=True)
    q_f_fast: float = _checks.param(0.01, "N2/s", "transient mode: thrust random-walk intensity (tuning)", nonneg=True)
    q_fdot_fast: float = _checks.param(
        0.1, "N2/s3", "transient mode: thrust-rate random-walk intensity (tuning)", nonneg=True)
    # cruise -> transient switching rate [1/s] (one per 10 s)
    rate_to_fast: float = _checks.param(0.1, "1/s", "IMM switching rate cruise -> transient", nonneg=True)
    # transient -> cruise switching rate [1/s] (lasts 0.1 s)
    rate_to_cruise: float = _checks.param(10.0, "1/s", "IMM switching rate transient -> cruise", nonneg=True)
    sigma_f0: float = _checks.param(0.5, "N", "initial thrust uncertainty (std)", nonneg=True)
    sigma_fdot0: float = _checks.param(1.0, "N/s", "initial thrust-rate uncertainty (std)", nonneg=True)
    q_model: float = _checks.param(1e-6, "rad2/s3", "model-error intensity on beta'' and omega' (tuning)", nonneg=True)
    # 0.5 N in 0.1 s, 0.5^2 / 0.1
    q_d_force: float = _checks.param(
        2.5, "N2/s", "external body force random-walk intensity, body x and z (tuning: how fast "
        "an external load may change)", nonneg=True)
    # that load at the hinge distance, 0.077 N m in 0.1 s
    q_d_moment: float = _checks.param(
        0.06, "N2.m2/s", "external body moment random-walk intensity (tuning: how fast an "
        "external load may change)", nonneg=True)
    disturbance: bool = _checks.param(
        True, "1", "estimate an unknown external body force and moment (d_x, d_z, d_m) "
        "alongside the thrusts; false: the filter without them")
    payload_tau: float = _checks.param(
        2.0, "s", "time constant of the in-flight payload estimate (a payload is a slow state: "
        "loaded on the ground, constant for seconds)", positive=True)
    # None (FMI 0): not given, the bench m_a is used as it is
    m_total: float | None = _checks.param(
        None, "kg", "weighed total mass of the craft as it flies, payload on (a scale); the motor-side "
        "mass m_a_hat = (m_total - m_b - payload_hat) / 2 then replaces m_a in the thrust; 0 = not given",
        none=0.0, positive=True)

    def __post_init__(self):
        v = self.disturbance
        if not isinstance(v, (bool, np.bool_)) and v not in (0, 1):
            raise FlexError(f"thrust observer: disturbance must be true or false, got {v!r}")
        _checks.check_params(self)          # the range on each field
        if self.m_total is not None and not v:
            raise FlexError("thrust observer: m_total needs the payload estimate, i.e. disturbance = true")

    def flexible(self) -> FlexibleParams:
        return FlexibleParams(m_b=self.m_b, J_b=self.J_b, m_a=self.m_a, J_a=self.J_a, l_h=self.l_h,
                              l_a=self.l_a, K=self.K, c=self.c, g=self.g)


#: names of the state and measurement vectors
STATE = ("beta1", "beta2", "beta1_dot", "beta2_dot", "omega", "f1", "f2", "f1_dot", "f2_dot", "d_x", "d_z", "d_m")
MEASUREMENTS = ("M1", "M2", "gyro", "acc_x", "acc_z")


def model(s, p: ThrustObserverParams):
    """(ds/dt, y): the flexible model in body axes at state ``s`` (module docstring); ``s`` may
    omit the thrust rates (7 entries: thrusts held) and the external load (9 entries: none).
    The external load (d_x, d_z, d_m) [N, N, N m] in body axes (entries 9-11) enters Eq. 3.45
    as the airframe's ``fx_ext, fz_ext, m_ext`` do (:func:`flexfmu.flight.flexible.accelerations`,
    the generalised force (d_x, d_z, d_m, 0, 0): at phi = 0 body and world axes agree); it is a
    random walk (held in ``ds``)."""
    b1, b2, bd1, bd2, om, f1, f2 = s[:7]
    pt = p.flexible().as_tuple()
    q, qd = (0.0, 0.0, 0.0, b1, b2), (0.0, 0.0, om, bd1, bd2)
    M = np.array(eom.mass_matrix(*q, *pt), dtype=float)
    h = np.array(eom.bias(*q, *qd, *pt), dtype=float)
    B = np.array(eom.thrust_map(*q, *pt), dtype=float)
    rhs = h + B @ np.array([f1, f2])
    if len(s) > 9:
        rhs[:3] += s[9:12]                                       # the external load, Q_ext
    a = np.linalg.solve(M, rhs)                                  # Eq. 3.45 at phi = 0
    ax, az, al = a[0], a[1] + p.g, a[2]
    acc_x = ax - al * p.r_z - om * om * p.r_x                   # flexfmu.sensing.imu.specific_force
    acc_z = az + al * p.r_x - om * om * p.r_z
    fdot = list(s[7:9]) if len(s) > 7 else [0.0, 0.0]                # the thrusts' rates
    ds = np.array([bd1, bd2, a[3], a[4], al, *fdot, 0.0, 0.0, 0.0, 0.0, 0.0][:len(s)])
    y = np.array([p.K * b1 + p.c * bd1, p.K * b2 + p.c * bd2, om, acc_x, acc_z])
    return ds, y


def motor_mass_load(beta, beta_ddot, omega, omega_dot, acc_x, acc_z, arm: int,
                    p: ThrustObserverParams = ThrustObserverParams()):
    """The hinge balance's thrust per kilogram of motor-side mass [N/kg], d f_i / d m_a (the m_a
    terms of arm i's equation in Eq. 3.45, module docstring; the balance is linear in m_a): ``l_a (beta'' + s omega') + cos beta a_z,i - s sin beta a_x,i``
    with the specific force ``(acc_x, acc_z)`` at the body centre; ``g cos beta`` in hover."""
    s = -1.0 if arm == 1 else 1.0
    axh = acc_x - s * omega ** 2 * p.l_h
    azh = acc_z + s * omega_dot * p.l_h
    return p.l_a * (beta_ddot + s * omega_dot) + np.cos(beta) * azh - s * np.sin(beta) * axh


def hinge_thrust(moment, beta, beta_ddot, omega, omega_dot, acc_x, acc_z, arm: int,
                 p: ThrustObserverParams = ThrustObserverParams()):
    """Thrust [N] of rotor ``arm`` from the hinge balance (module docstring), all inputs known:
    ``(M + J_a (beta'' + s omega')) / l_a + m_a`` :func:`motor_mass_load`."""
    s = -1.0 if arm == 1 else 1.0
    return ((moment + p.J_a * (beta_ddot + s * omega_dot)) / p.l_a
            + p.m_a * motor_mass_load(beta, beta_ddot, omega, omega_dot, acc_x, acc_z, arm, p))


class ThrustObserver:
    """The augmented Kalman filter with two thrust modes, cruise and transient, as an IMM
    (module docstring).

    ``step(v1, v2, acc_x, acc_z, gyro, h)`` takes the measurements at t, updates and
    predicts to t + h; returns (f1_hat, f2_hat, beta1_hat, beta2_hat) at t + h.
    ``mode_probability``: the transient mode's probability after the last update.
    ``payload_hat`` [kg]: the mass on the body beyond ``m_b`` that the flight shows (below)."""

    def __init__(self, p: ThrustObserverParams = ThrustObserverParams()):
        if p.m_total is not None and p.m_total <= p.m_b:
            raise FlexError(f"thrust observer: m_total = {p.m_total:g} kg is not above the body mass "
                            f"m_b = {p.m_b:g} kg (the weighed craft carries both arms)")
        self.p = p
        f_h, b_h = hover_equilibrium(p.flexible())
        self.s0 = np.array([b_h, b_h, 0.0, 0.0, 0.0, f_h, f_h, 0.0, 0.0] + [0.0] * (3 * bool(p.disturbance)))
        _, self.y0 = model(self.s0, p)
        self.A, self.C = self._jacobians()
        self._h = None
        self.reset()

    def _jacobians(self):
        n = len(self.s0)
        A, C = np.zeros((n, n)), np.zeros((5, n))
        scale = np.array([1e-5, 1e-5] + [1e-3] * (n - 2))
        for j in range(n):
            d = np.zeros(n)
            d[j] = scale[j]
            fp, yp = model(self.s0 + d, self.p)
            fm, ym = model(self.s0 - d, self.p)
            A[:, j] = (fp - fm) / (2 * scale[j])
            C[:, j] = (yp - ym) / (2 * scale[j])
        return A, C

    def reset(self) -> None:
        n = len(self.s0)
        self.xs = [np.zeros(n), np.zeros(n)]     # per mode: deviation from the hover point
        self.Ps = None                           # per mode: a priori covariance (set at the first step)
        self.mu = np.array([0.5, 0.5])           # mode probabilities (cruise, transient)
        self.x = np.zeros(n)                     # the combined deviation
        self._pay = np.zeros(2)                  # low-passed -d . a and a . a (the payload regression)

    @property
    def mode_probability(self) -> float:
        return float(self.mu[1])

    @property
    def payload_hat(self) -> float:
        """Payload [kg]: a point mass dm on the body centre that the filter's model (body mass
        ``m_b``) does not have. Newton on the body, (m_b + dm)(a + g) = F, against the model's
        m_b (a + g) = F + d, gives the external-load states d = -dm (a + g): minus the payload
        times the specific force at the body centre, which the accelerometer reads. A payload is a
        slow state, so dm is the regression of -d on the measured specific force (both body
        axes) through first-order low-passes of time constant ``payload_tau``:
        dm = <-(d_x a_x + d_z a_z)> / <a_x^2 + a_z^2>. It also holds a body-mass error (the same
        thing) and mirrors a sensitivity error (the gauges then read a body load that the IMU
        does not see); 0 without the external-load states."""
        return float(self._pay[0] / self._pay[1]) if self._pay[1] > 0 else 0.0

    def _discretise(self, h: float) -> None:
        p, n = self.p, len(self.s0)
        sig_m = p.v_noise_rms * p.lever / p.sensitivity
        k = math.sqrt(p.imu_rate / 2.0)
        R = np.diag([sig_m, sig_m, p.gyro_noise_density * k,
                     p.acc_noise_density * k, p.acc_noise_density * k]) ** 2
        self.R = R + np.eye(5) * 1e-16
        self.Ad, self.Qd, self.P_ss = [], [], []
        for q_f, q_fd in ((p.q_f, p.q_fdot), (p.q_f_fast, p.q_fdot_fast)):
            Qc = np.diag([0.0, 0.0, p.q_model, p.q_model, p.q_model, q_f, q_f, q_fd, q_fd]
                         + [p.q_d_force, p.q_d_force, p.q_d_moment][:n - 9])
            # Van Loan: exact ZOH transition and process-noise covariance
            V = np.zeros((2 * n, 2 * n))
            V[:n, :n], V[:n, n:], V[n:, n:] = -self.A, Qc, self.A.T
            E = expm(V * h)
            Ad = E[n:, n:].T
            Qd = Ad @ E[:n, n:]
            Qd = 0.5 * (Qd + Qd.T) + 1e-18 * np.eye(n)
            try:
                P = solve_discrete_are(Ad.T, self.C.T, Qd, self.R)     # steady a priori covariance
            except (ValueError, np.linalg.LinAlgError) as exc:
                raise FlexError(f"thrust observer: no steady-state Kalman gain ({exc})") from None
            self.Ad.append(Ad)
            self.Qd.append(Qd)
            self.P_ss.append(P)
        self._Ad, self._Qd = np.stack(self.Ad), np.stack(self.Qd)
        self._AdT = self._Ad.transpose(0, 2, 1)
        self._eye = np.eye(n)
        up, down = 1.0 - math.exp(-p.rate_to_fast * h), 1.0 - math.exp(-p.rate_to_cruise * h)
        self.Pi = np.array([[1.0 - up, up], [down, 1.0 - down]])      # Markov mode transitions
        self._h = h

    def measurements(self, v1, v2, acc_x, acc_z, gyro) -> np.ndarray:
        p = self.p
        k = p.lever / p.sensitivity
        return np.array([v1 * k, v2 * k, gyro - p.gyro_bias, acc_x - p.acc_bias_x,
                         acc_z - p.acc_bias_z])

    @property
    def m_a_hat(self) -> float:
        """Motor-side mass per arm [kg] the thrust uses: the bench ``m_a``, or with the weighed
        ``m_total`` what is left of it beside the body-side mass the flight shows,
        ``(m_total - m_b - payload_hat) / 2`` (a slow state, as ``payload_hat``)."""
        p = self.p
        return p.m_a if p.m_total is None else 0.5 * (p.m_total - p.m_b - self.payload_hat)

    def estimate(self):
        s = self.s0 + self.x
        f1, f2 = float(s[5]), float(s[6])
        if self.p.m_total is not None:                  # the motor-side mass from m_total
            p, dm = self.p, self.m_a_hat - self.p.m_a
            ds, y = self.A @ self.x, self.y0 + self.C @ self.x     # the filter's rates and IMU
            om, al = s[4], ds[4]
            ax = y[3] + al * p.r_z + om * om * p.r_x              # specific force at the body centre
            az = y[4] - al * p.r_x + om * om * p.r_z
            f1 += dm * float(motor_mass_load(s[0], ds[2], om, al, ax, az, 1, p))
            f2 += dm * float(motor_mass_load(s[1], ds[3], om, al, ax, az, 2, p))
        return f1, f2, float(s[0]), float(s[1])

    def step(self, v1, v2, acc_x, acc_z, gyro, h: float):
        if h <= 0:
            return self.estimate()
        if h != self._h:
            self._discretise(h)
        p, C, n = self.p, self.C, len(self.s0)
        if self.Ps is None:
            init = np.diag([0.0] * 5 + [p.sigma_f0 ** 2] * 2 + [p.sigma_fdot0 ** 2] * 2 + [0.0] * (n - 9))
            self.Ps = [P + init for P in self.P_ss]
        y = self.measurements(v1, v2, acc_x, acc_z, gyro) - self.y0
        c = self.Pi.T @ self.mu                                     # predicted mode probabilities
        W = self.Pi * self.mu[:, None] / c[None, :]                 # W[i, j] = P(mode i | mode j next)
        # both modes at once (axis 0: the mode j the filter is mixed for), each entry the same
        # arithmetic as one mode at a time
        X = np.stack(self.xs)                                       # X[i]: mode i's estimate
        x0 = W[0][:, None] * X[0] + W[1][:, None] * X[1]            # IMM mixing
        D = X[:, None, :] - x0[None, :, :]                          # D[i, j] = x_i - x0_j
        P0 = (W[0][:, None, None] * (self.Ps[0] + D[0][:, :, None] * D[0][:, None, :])
              + W[1][:, None, None] * (self.Ps[1] + D[1][:, :, None] * D[1][:, None, :]))
        CP = C @ P0
        S = CP @ C.T + self.R
        GT = np.linalg.solve(S, CP)                                 # Kalman gain, transposed
        G = GT.transpose(0, 2, 1)
        logdet = np.linalg.slogdet(S)[1]
        IG = self._eye - G @ C
        Pu = IG @ P0 @ IG.transpose(0, 2, 1) + G @ self.R @ GT      # Joseph form
        Pn = self._Ad @ Pu @ self._AdT + self._Qd                   # predict to t + h
        Ps = 0.5 * (Pn + Pn.transpose(0, 2, 1))
        xs, loglik = [], np.zeros(2)
        for j in range(2):                                          # the vectors mode by mode
            nu = y - C @ x0[j]
            loglik[j] = -0.5 * (nu @ np.linalg.solve(S[j], nu) + logdet[j])
            xs.append(self.Ad[j] @ (x0[j] + G[j] @ nu))
        mu = np.exp(loglik - loglik.max()) * c
        self.mu = mu / mu.sum()
        self.xs, self.Ps = xs, Ps
        self.x = self.mu[0] * xs[0] + self.mu[1] * xs[1]
        if n > 9:                                                   # the payload regression
            a = y[3:5] + self.y0[3:5]                               # measured specific force (x, z)
            w = 1.0 - math.exp(-h / p.payload_tau)
            self._pay += w * (np.array([-(self.x[9] * a[0] + self.x[10] * a[1]), a @ a]) - self._pay)
        return self.estimate()


def observe(v1, v2, acc_x, acc_z, gyro, h: float, p: ThrustObserverParams = ThrustObserverParams(),
            with_payload: bool = False):
    """The observer over a record on a uniform grid of step ``h`` [s]; the FMU's outputs at the
    same grid (row k: the estimate at t_k from the samples up to t_(k-1); row 0: hover):
    f1_hat, f2_hat, beta1_hat, beta2_hat and, ``with_payload``, payload_hat and m_a_hat."""
    obs = ThrustObserver(p)
    cols = [np.asarray(c, dtype=float) for c in (v1, v2, acc_x, acc_z, gyro)]
    n = len(cols[0])
    out = np.empty((n, 6))
    out[0] = (*obs.estimate(), 0.0, obs.m_a_hat)
    for k in range(n - 1):
        out[k + 1, :4] = obs.step(*(c[k] for c in cols), h)
        out[k + 1, 4] = obs.payload_hat
        out[k + 1, 5] = obs.m_a_hat
    return tuple(out[:, j] for j in range(6 if with_payload else 4))
