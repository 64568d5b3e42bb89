"""Compiled (numba) evaluation of the paper's observer step and backstepping law for N envs at once.

The same equations as :func:`dp_gym.observer.observer_step_si` ((10)-(11), one RK4 step of the
linear-with-y-held system in its nested Taylor form) and :meth:`baselines.backstepping.BacksteppingController.tau`
((28)-(50)), written per env with 3x3 loops instead of batched numpy matrix products. They agree with the
numpy implementation to rounding (tested to 1e-10 relative); :class:`baselines.reference.ReferencePolicy`
uses them by default (``backend="numba"``) and keeps the numpy path (``backend="numpy"``) as the
equation-by-equation reference.

Units: SI at the boundary, Bis inside (``eta_u, nu_u, tau_u`` are the SI values of one Bis unit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from dp_gym.observer import ObserverGains
from dp_gym.vessel import Vessel

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, inline="always")
def _wrap(a):
    """(-pi, pi], the same formula as :func:`dp_gym.observer.wrap`."""
    return math.pi - ((math.pi - a) % _TWO_PI)


@numba.njit(cache=True, inline="always")
def _gains(c, s, paper, K1b, K2b, P1, A1, sign, K1, K2):
    """K1(y), K2(y) at cos/sin of the measured heading into K1, K2 (3, 3).

    paper: K1 = P1^-1 Q1 (25), K2 = P2^-1 J^T P1 +- A1 (26); otherwise (Riccati variant)
    K1 = J K1b J^T, K2 = A1 + K2b J^T.
    """
    J = np.empty((3, 3))
    J[0, 0] = c
    J[0, 1] = -s
    J[0, 2] = 0.0
    J[1, 0] = s
    J[1, 1] = c
    J[1, 2] = 0.0
    J[2, 0] = 0.0
    J[2, 1] = 0.0
    J[2, 2] = 1.0
    if paper:
        for a in range(3):
            for b in range(3):
                K1[a, b] = K1b[a, b]
                acc = 0.0
                for m in range(3):
                    # (K2b J^T)[a, m] = sum_q K2b[a, q] J[m, q]
                    kj = K2b[a, 0] * J[m, 0] + K2b[a, 1] * J[m, 1] + K2b[a, 2] * J[m, 2]
                    acc += kj * P1[m, b]
                K2[a, b] = acc + sign * A1[a, b]
    else:
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for m in range(3):
                    acc += (J[a, 0] * K1b[0, m] + J[a, 1] * K1b[1, m] + J[a, 2] * K1b[2, m]) * J[b, m]
                K1[a, b] = acc
                K2[a, b] = A1[a, b] + K2b[a, 0] * J[b, 0] + K2b[a, 1] * J[b, 1] + K2b[a, 2] * J[b, 2]
    return J


@numba.njit(cache=True)
def observer_step_kernel(x_hat, y, tau, h, eta_u, nu_u, tau_u, paper, K1b, K2b, P1, A1, A2, B, sign, out):
    """(10)-(11) advanced by ``h`` (Bis time) for every row: x_hat (N, 6) SI, y (N, 3) SI, tau (N, 3) SI -> out."""
    n = x_hat.shape[0]
    K1 = np.empty((3, 3))
    K2 = np.empty((3, 3))
    F = np.empty((6, 6))
    x = np.empty(6)
    g = np.empty(6)
    w = np.empty(6)
    p = np.empty(6)
    q = np.empty(6)
    yb = np.empty(3)
    tb = np.empty(3)
    for i in range(n):
        for j in range(3):
            x[j] = x_hat[i, j] / eta_u[j]
            x[3 + j] = x_hat[i, 3 + j] / nu_u[j]
            yb[j] = y[i, j] / eta_u[j]
            tb[j] = tau[i, j] / tau_u[j]
        yb[2] = x[2] + _wrap(yb[2] - x[2])  # the branch of psi_y nearest psi_hat
        J = _gains(math.cos(yb[2]), math.sin(yb[2]), paper, K1b, K2b, P1, A1, sign, K1, K2)
        for a in range(3):
            for b in range(3):
                F[a, b] = -K1[a, b]
                F[a, 3 + b] = J[a, b]
                F[3 + a, b] = A1[a, b] - K2[a, b]
                F[3 + a, 3 + b] = A2[a, b]
        for a in range(3):
            g[a] = K1[a, 0] * yb[0] + K1[a, 1] * yb[1] + K1[a, 2] * yb[2]
            g[3 + a] = (K2[a, 0] * yb[0] + K2[a, 1] * yb[1] + K2[a, 2] * yb[2]
                        + B[a, 0] * tb[0] + B[a, 1] * tb[1] + B[a, 2] * tb[2])
        for a in range(6):
            acc = g[a]
            for b in range(6):
                acc += F[a, b] * x[b]
            w[a] = acc
        # nested 4th-order Taylor (= RK4 for this LTI step): p = w + h/2 F (w + h/3 F (w + h/4 F w))
        for a in range(6):
            acc = 0.0
            for b in range(6):
                acc += F[a, b] * w[b]
            p[a] = w[a] + 0.25 * h * acc
        for a in range(6):
            acc = 0.0
            for b in range(6):
                acc += F[a, b] * p[b]
            q[a] = w[a] + (h / 3.0) * acc
        for a in range(6):
            acc = 0.0
            for b in range(6):
                acc += F[a, b] * q[b]
            p[a] = w[a] + 0.5 * h * acc
        for j in range(3):
            out[i, j] = (x[j] + h * p[j]) * eta_u[j]
            out[i, 3 + j] = (x[3 + j] + h * p[3 + j]) * nu_u[j]


@numba.njit(cache=True)
def control_law_kernel(
    x_hat, y, eta_d, eta_d_dot, eta_d_ddot, t_u, eta_u, nu_u, tau_u, paper, K1b, K2b, P1, A1, A2, sign, CD1, CD1sq, C2,
    Binv, d, out,
):
    """tau (45) [N, N, N m] for every row from SI estimates x_hat (N, 6), measurement y (N, 3) and reference."""
    n = x_hat.shape[0]
    K1 = np.empty((3, 3))
    K2 = np.empty((3, 3))
    eh = np.empty(3)
    nh = np.empty(3)
    z1 = np.empty(3)
    z2 = np.empty(3)
    al = np.empty(3)
    ed = np.empty(3)
    edd = np.empty(3)
    v = np.empty(3)
    Om1 = np.empty((3, 3))
    for i in range(n):
        for j in range(3):
            eh[j] = x_hat[i, j] / eta_u[j]
            nh[j] = x_hat[i, 3 + j] / nu_u[j]
            z1[j] = eh[j] - eta_d[i, j] / eta_u[j]  # (28)
            ed[j] = eta_d_dot[i, j] / nu_u[j]
            edd[j] = eta_d_ddot[i, j] * t_u / nu_u[j]
        z1[2] = _wrap(z1[2])
        J = _gains(math.cos(y[i, 2]), math.sin(y[i, 2]), paper, K1b, K2b, P1, A1, sign, K1, K2)
        for a in range(3):
            al[a] = ed[a] - (CD1[a, 0] * z1[0] + CD1[a, 1] * z1[1] + CD1[a, 2] * z1[2])  # (32)
        for a in range(3):
            z2[a] = J[a, 0] * nh[0] + J[a, 1] * nh[1] + J[a, 2] * nh[2] - al[a]  # (30)
        # S(r_hat) nu_hat (38)
        sn0 = -nh[2] * nh[1]
        sn1 = nh[2] * nh[0]
        m0 = A1[0, 0] * eh[0] + A1[0, 1] * eh[1] + A1[0, 2] * eh[2] + A2[0, 0] * nh[0] + A2[0, 1] * nh[1] \
            + A2[0, 2] * nh[2] + sn0
        m1 = A1[1, 0] * eh[0] + A1[1, 1] * eh[1] + A1[1, 2] * eh[2] + A2[1, 0] * nh[0] + A2[1, 1] * nh[1] \
            + A2[1, 2] * nh[2] + sn1
        m2 = A1[2, 0] * eh[0] + A1[2, 1] * eh[1] + A1[2, 2] * eh[2] + A2[2, 0] * nh[0] + A2[2, 1] * nh[1] \
            + A2[2, 2] * nh[2]
        for a in range(3):
            phi = (CD1[a, 0] * z2[0] + CD1[a, 1] * z2[1] + CD1[a, 2] * z2[2]
                   - (CD1sq[a, 0] * z1[0] + CD1sq[a, 1] * z1[1] + CD1sq[a, 2] * z1[2])
                   - edd[a] + J[a, 0] * m0 + J[a, 1] * m1 + J[a, 2] * m2)  # (44)
            v[a] = phi + C2[a, 0] * z2[0] + C2[a, 1] * z2[1] + C2[a, 2] * z2[2] + z1[a]
        # Omega1 = (C1 + D1) K1 + J K2 (47); Omega2 = J T(nu_hat) (48): only its third column is nonzero
        for a in range(3):
            for b in range(3):
                Om1[a, b] = (CD1[a, 0] * K1[0, b] + CD1[a, 1] * K1[1, b] + CD1[a, 2] * K1[2, b]
                             + J[a, 0] * K2[0, b] + J[a, 1] * K2[1, b] + J[a, 2] * K2[2, b])
        o2_0 = J[0, 0] * (-nh[1]) + J[0, 1] * nh[0]
        o2_1 = J[1, 0] * (-nh[1]) + J[1, 1] * nh[0]
        w0 = Om1[0, 0] ** 2 + Om1[0, 1] ** 2 + Om1[0, 2] ** 2 + o2_0 * o2_0
        w1 = Om1[1, 0] ** 2 + Om1[1, 1] ** 2 + Om1[1, 2] ** 2 + o2_1 * o2_1
        w2 = Om1[2, 0] ** 2 + Om1[2, 1] ** 2 + Om1[2, 2] ** 2
        v[0] += d[3] * w0 * z2[0]  # D2 z2 (50)
        v[1] += d[4] * w1 * z2[1]
        v[2] += d[5] * w2 * z2[2]
        # tau = -B^-1 J^T v (45)
        jt0 = J[0, 0] * v[0] + J[1, 0] * v[1] + J[2, 0] * v[2]
        jt1 = J[0, 1] * v[0] + J[1, 1] * v[1] + J[2, 1] * v[2]
        jt2 = J[0, 2] * v[0] + J[1, 2] * v[1] + J[2, 2] * v[2]
        for a in range(3):
            out[i, a] = -(Binv[a, 0] * jt0 + Binv[a, 1] * jt1 + Binv[a, 2] * jt2) * tau_u[a]


@dataclass(frozen=True, eq=False)
class CompiledReference:
    """Constants of one (vessel, observer, controller) design for the compiled kernels."""

    vessel: Vessel
    gains: ObserverGains
    CD1: np.ndarray
    CD1sq: np.ndarray
    C2: np.ndarray
    Binv: np.ndarray
    d: np.ndarray

    @classmethod
    def build(cls, vessel: Vessel, gains: ObserverGains, C1: np.ndarray, C2: np.ndarray, d: np.ndarray,
              D1: np.ndarray) -> CompiledReference:
        CD1 = np.ascontiguousarray(C1 + D1)
        return cls(vessel, gains, CD1, CD1 @ CD1, np.ascontiguousarray(C2), np.linalg.inv(gains.B),
                   np.ascontiguousarray(d, dtype=np.float64))

    def _common(self) -> tuple:
        g = self.gains
        b = self.vessel.bis
        paper = g.design == "paper"
        sign = 1.0 if g.K2_form == "derived" else -1.0
        return (b.eta_unit, b.nu_unit, b.tau_unit, paper, np.ascontiguousarray(g.K1b), np.ascontiguousarray(g.K2b),
                np.ascontiguousarray(g.P1), np.ascontiguousarray(g.A1), np.ascontiguousarray(g.A2), sign)

    def observer_step(self, x_hat: np.ndarray, y: np.ndarray, tau: np.ndarray, dt: float) -> np.ndarray:
        """As :func:`dp_gym.observer.observer_step_si` (SI in and out, (N, 6))."""
        eu, nu_, tu, paper, K1b, K2b, P1, A1, A2, sign = self._common()
        out = np.empty((x_hat.shape[0], 6))
        observer_step_kernel(np.ascontiguousarray(x_hat, dtype=np.float64), np.ascontiguousarray(y, dtype=np.float64),
                             np.ascontiguousarray(tau, dtype=np.float64), float(self.vessel.bis.time_to_bis(dt)),
                             eu, nu_, tu, paper, K1b, K2b, P1, A1, A2, np.ascontiguousarray(self.gains.B), sign, out)
        return out

    def tau(self, x_hat: np.ndarray, y: np.ndarray, eta_d: np.ndarray, eta_d_dot: np.ndarray,
            eta_d_ddot: np.ndarray) -> np.ndarray:
        """As :meth:`baselines.backstepping.BacksteppingController.tau` (SI, (N, 3))."""
        eu, nu_, tu, paper, K1b, K2b, P1, A1, A2, sign = self._common()
        out = np.empty((x_hat.shape[0], 3))
        f = np.ascontiguousarray
        control_law_kernel(f(x_hat, dtype=np.float64), f(y, dtype=np.float64), f(eta_d, dtype=np.float64),
                           f(eta_d_dot, dtype=np.float64), f(eta_d_ddot, dtype=np.float64), self.vessel.bis.time,
                           eu, nu_, tu, paper, K1b, K2b, P1, A1, A2, sign, self.CD1, self.CD1sq, self.C2, self.Binv,
                           self.d, out)
        return out


__all__ = ["CompiledReference", "control_law_kernel", "observer_step_kernel"]
