"""An independent flexible N-arm multirotor for the tests: Kane's method (Newton-Euler
projected on partial velocities), numpy only, no flexfmu physics imported.

Written from the physical description (docs/multirotor-3d.md), not from the Lagrangian of
flexfmu.flight.derive3d: world-axes velocity of the body centre, a rotation matrix (not a
quaternion) integrated as R' = R [w]x and re-orthonormalised, the motor accelerations and
the arm angular accelerations written out by hand, the rotor axis from the arm's own axes
(x_a = tip direction, y_a = Rz(gamma) e_y, z_a = x_a x y_a).

Model: body (m_b, diagonal J_b at the body centre); arm i at azimuth psi_i with its hinge
at l_h e_r,i; tip direction d = (cos g cos b, sin g cos b, sin b) in the arm's local frame
(e_r, e_t, z_B); motor mass m_a at l_a d beyond the hinge with isotropic inertia J_a; flap
spring/damper K_f, c_f on beta, lead-lag K_l, c_l on gamma; thrust f n at the motor,
n = cos(alpha_i) z_a - sin(alpha_i) y_a, drag torque -s_i kappa f n on the arm; gravity.
"""
from __future__ import annotations

import numpy as np


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class KaneHexarotor:
    def __init__(self, N, m_b, J_b, m_a, J_a, l_h, l_a, K_f, K_l, c_f, c_l, alpha, kappa, psi0, g,
                 spins=None):
        self.N, self.m_b, self.J_b = N, m_b, np.diag(J_b)
        self.m_a, self.J_a, self.l_h, self.l_a = m_a, J_a, l_h, l_a
        self.K_f, self.K_l, self.c_f, self.c_l = K_f, K_l, c_f, c_l
        self.kappa, self.g = kappa, g
        k = np.arange(N)
        self.psi = psi0 + 2 * np.pi * k / N
        self.alpha = alpha * np.where(k % 2 == 0, 1.0, -1.0)
        self.spin = np.where(k % 2 == 0, 1.0, -1.0) if spins is None else np.asarray(spins, float)
        self.P = [np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
                  for a in self.psi]

    # state: pos (3), R (9, row-major), beta (N), gamma (N), v_world (3), w_body (3), beta', gamma'
    def n_speeds(self):
        return 6 + 2 * self.N

    def split(self, y):
        N = self.N
        pos, R = y[:3], y[3:12].reshape(3, 3)
        b, g = y[12:12 + N], y[12 + N:12 + 2 * N]
        o = 12 + 2 * N
        v, w = y[o:o + 3], y[o + 3:o + 6]
        bd, gd = y[o + 6:o + 6 + N], y[o + 6 + N:]
        return pos, R, b, g, v, w, bd, gd

    def speed_derivatives(self, y, f, ext=np.zeros(6)):
        """u' = (v_world', w_body', beta'', gamma'') from Kane's equations M u' = rhs."""
        N = self.N
        pos, R, b, g, v, w, bd, gd = self.split(y)
        n = self.n_speeds()
        M = np.zeros((n, n))
        rhs = np.zeros(n)
        grav = np.array([0.0, 0.0, -self.g])
        # body: V = [I 0 0], Omega = [0 R 0]
        V = np.zeros((3, n))
        V[:, :3] = np.eye(3)
        Om = np.zeros((3, n))
        Om[:, 3:6] = R
        JW = R @ self.J_b @ R.T
        wW = R @ w
        M += self.m_b * V.T @ V + Om.T @ JW @ Om
        rhs += V.T @ (self.m_b * grav + ext[:3]) + Om.T @ (ext[3:] - np.cross(wW, JW @ wW))
        for i in range(N):
            P = self.P[i]
            cb, sb, cg, sg = np.cos(b[i]), np.sin(b[i]), np.cos(g[i]), np.sin(g[i])
            d = np.array([cg * cb, sg * cb, sb])
            d_b = np.array([-cg * sb, -sg * sb, cb])
            d_g = np.array([-sg * cb, cg * cb, 0.0])
            d_bb = np.array([-cg * cb, -sg * cb, -sb])
            d_bg = np.array([sg * sb, -cg * sb, 0.0])
            d_gg = np.array([-cg * cb, -sg * cb, 0.0])
            rho = P @ (np.array([self.l_h, 0, 0]) + self.l_a * d)        # body axes
            rho_dot = P @ (self.l_a * (d_b * bd[i] + d_g * gd[i]))
            # motor point: partial velocities (world)
            V = np.zeros((3, n))
            V[:, :3] = np.eye(3)
            V[:, 3:6] = -R @ _skew(rho)
            V[:, 6 + i] = R @ P @ (self.l_a * d_b)
            V[:, 6 + N + i] = R @ P @ (self.l_a * d_g)
            a0 = R @ (np.cross(w, np.cross(w, rho)) + 2 * np.cross(w, rho_dot)
                      + P @ (self.l_a * (d_bb * bd[i] ** 2 + 2 * d_bg * bd[i] * gd[i] + d_gg * gd[i] ** 2)))
            # arm rotation: w_arm = R (w + P w_rel), w_rel = gamma' z + beta' (sin g, -cos g, 0)
            e_b = np.array([sg, -cg, 0.0])
            w_rel = gd[i] * np.array([0, 0, 1.0]) + bd[i] * e_b
            Om = np.zeros((3, n))
            Om[:, 3:6] = R
            Om[:, 6 + i] = R @ P @ e_b
            Om[:, 6 + N + i] = R @ P @ np.array([0, 0, 1.0])
            al0 = R @ (P @ (bd[i] * gd[i] * np.array([cg, sg, 0.0])) + np.cross(w, P @ w_rel))
            # loads
            y_a = np.array([-sg, cg, 0.0])
            z_a = np.cross(d, y_a)
            nW = R @ P @ (np.cos(self.alpha[i]) * z_a - np.sin(self.alpha[i]) * y_a)
            F = f[i] * nW + self.m_a * grav
            T = -self.spin[i] * self.kappa * f[i] * nW
            M += self.m_a * V.T @ V + self.J_a * Om.T @ Om
            rhs += V.T @ (F - self.m_a * a0) + Om.T @ (T - self.J_a * al0)
            rhs[6 + i] += -self.K_f * b[i] - self.c_f * bd[i]
            rhs[6 + N + i] += -self.K_l * g[i] - self.c_l * gd[i]
        return np.linalg.solve(M, rhs)

    def rates(self, y, f):
        pos, R, b, g, v, w, bd, gd = self.split(y)
        ud = self.speed_derivatives(y, f)
        return np.concatenate([v, (R @ _skew(w)).ravel(), bd, gd, ud])

    def step(self, y, f, h, n=1):
        hs = h / n
        for _ in range(n):
            k1 = self.rates(y, f)
            k2 = self.rates(y + 0.5 * hs * k1, f)
            k3 = self.rates(y + 0.5 * hs * k2, f)
            k4 = self.rates(y + hs * k3, f)
            y = y + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        U, _, Vt = np.linalg.svd(y[3:12].reshape(3, 3))
        y[3:12] = (U @ Vt).ravel()
        return y

    def state(self, pos, R, beta, gamma, v=np.zeros(3), w=np.zeros(3), bd=None, gd=None):
        z = np.zeros(self.N)
        return np.concatenate([pos, np.asarray(R).ravel(), beta, gamma, v, w,
                               z if bd is None else bd, z if gd is None else gd]).astype(float)

    def hover(self, R=np.eye(3), iters=30):
        """(f, beta, gamma) at rest at attitude R: Newton on u' = 0 with a numerical Jacobian."""
        N = self.N
        m = self.m_b + N * self.m_a
        x = np.concatenate([np.full(N, m * self.g / N), np.full(N, 0.005), np.zeros(N)])

        def res(x):
            y = self.state(np.zeros(3), R, x[N:2 * N], x[2 * N:])
            return self.speed_derivatives(y, x[:N])

        for _ in range(iters):
            r = res(x)
            J = np.empty((len(r), len(x)))
            for k in range(len(x)):
                dx = np.zeros(len(x))
                dx[k] = 1e-7
                J[:, k] = (res(x + dx) - res(x - dx)) / 2e-7
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
            x = x + step
            if np.max(np.abs(step)) < 1e-14:
                break
        return x[:N], x[N:2 * N], x[2 * N:], np.max(np.abs(res(x)))

    def linearisation(self, R, beta, gamma, f, eps=1e-6):
        """Jacobian of (theta, rotation vector, u) -> (theta', rotation vector', u') at rest,
        by central differences (position drops out); returns the matrix."""
        N = self.N
        n = self.n_speeds()
        # minimal coordinates x = (phi (3, body rotation vector), beta, gamma, v, w, beta', gamma')
        dim = 3 + 2 * N + n

        def f_min(x):
            phi = x[:3]
            th = np.linalg.norm(phi)
            K = _skew(phi)
            Rp = np.eye(3) + (np.sin(th) / th if th > 0 else 1.0) * K + \
                ((1 - np.cos(th)) / th**2 if th > 0 else 0.5) * K @ K
            y = self.state(np.zeros(3), R @ Rp, beta + x[3:3 + N], gamma + x[3 + N:3 + 2 * N],
                           x[3 + 2 * N:6 + 2 * N], x[6 + 2 * N:9 + 2 * N],
                           x[9 + 2 * N:9 + 3 * N], x[9 + 3 * N:])
            ud = self.speed_derivatives(y, f)
            # phi' = w (to first order), theta' = theta_dot
            return np.concatenate([x[6 + 2 * N:9 + 2 * N], x[9 + 2 * N:], ud])

        J = np.empty((dim, dim))
        for k in range(dim):
            dx = np.zeros(dim)
            dx[k] = eps
            J[:, k] = (f_min(dx) - f_min(-dx)) / (2 * eps)
        return J
