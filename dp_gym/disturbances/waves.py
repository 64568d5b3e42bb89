"""Wave-frequency motion, added to the *measured* position and heading (not to the true state).

Per DOF the shaping filter ``h(s) = K_w s / (s^2 + 2 lambda w_0 s + w_0^2)`` driven by unit white noise,
``w_0 = 2 pi / T_p``, ``lambda = wave_damping`` (0.1), with ``K_w`` chosen so that the stationary std is
``sigma = 0.12 H_s`` [m] in x, y and ``0.15 deg H_s / m`` in heading (a stated response model for a DP
vessel in head/bow seas; ``H_s`` significant wave height [m], ``T_p`` peak period [s]). The spectrum of
the filter output peaks at ``w_0``. Discretised exactly over ``dt`` (matrix exponential, Van Loan's
covariance), so its statistics do not depend on ``dt``. Config fields: ``wave_height`` (0: no waves),
``wave_period``, ``wave_damping``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy.linalg import expm, solve_discrete_lyapunov

from dp_gym.disturbances.process import Process
from dp_gym.layout import Layout

WAVE_POSITION_STD_PER_HS = 0.12  # [m per m of Hs]
WAVE_HEADING_STD_PER_HS = math.radians(0.15)  # [rad per m of Hs]

PARAMS = Layout("disturbances.waves.params", (
    ("wave_on", 1),  # 1.0 when wave_height > 0 (the gate: the kernel skips the filters otherwise)
    ("wave_phi", 4),  # 2x2 transition matrix (row-major) of the unit-gain filter
    ("wave_l", 3),  # lower Cholesky factor of the discrete noise covariance (l11, l21, l22)
    ("wave_gain", 3),  # K_w per DOF
    ("wave_p", 3),  # lower Cholesky factor of the stationary state covariance (the initial draw)
))
STATE = Layout("disturbances.waves.state", (("wave", 6),))  # filter states (x1, x2) for x, y, psi
_PHI, _L, _GAIN, _P = (PARAMS.off(f) for f in ("wave_phi", "wave_l", "wave_gain", "wave_p"))


def wave_filter_discrete(w0: float, lam: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of x1' = x2, x2' = -w0^2 x1 - 2 lam w0 x2 + w (unit white noise).

    Returns the 2x2 transition matrix and the lower Cholesky factor of the discrete noise covariance
    (Van Loan's method). The output ``K_w x2`` has stationary variance ``K_w^2 / (4 lam w0)``.
    """
    A = np.array([[0.0, 1.0], [-(w0**2), -2.0 * lam * w0]])
    Bq = np.array([[0.0, 0.0], [0.0, 1.0]])
    M = np.zeros((4, 4))
    M[:2, :2] = -A
    M[:2, 2:] = Bq
    M[2:, 2:] = A.T
    E = expm(M * dt)
    Phi = E[2:, 2:].T
    Qd = Phi @ E[:2, 2:]
    Qd = 0.5 * (Qd + Qd.T)
    L = np.linalg.cholesky(Qd + 1e-300 * np.eye(2))
    return Phi, L


def pack(cfg) -> dict:
    if not cfg.wave_height > 0:
        return {}
    w0 = 2.0 * math.pi / cfg.wave_period
    Phi, L = wave_filter_discrete(w0, cfg.wave_damping, cfg.dt)
    sig = np.array([WAVE_POSITION_STD_PER_HS, WAVE_POSITION_STD_PER_HS, WAVE_HEADING_STD_PER_HS]) * cfg.wave_height
    P = solve_discrete_lyapunov(Phi, L @ L.T)
    F = np.linalg.cholesky(0.5 * (P + P.T))
    return {"wave_on": 1.0, "wave_phi": Phi.ravel(), "wave_l": (L[0, 0], L[1, 0], L[1, 1]),
            "wave_gain": sig * math.sqrt(4.0 * cfg.wave_damping * w0), "wave_p": (F[0, 0], F[1, 0], F[1, 1])}


def active(cfg) -> bool:
    return bool(cfg.wave_height > 0)


def initial(K: np.ndarray, z: np.ndarray) -> np.ndarray:
    if K[PARAMS.off("wave_on")] == 0.0:
        return np.zeros(STATE.dim)
    F = np.array([[K[_P], 0.0], [K[_P + 1], K[_P + 2]]])
    return (F @ z[:6].reshape(3, 2).T).T.ravel()


def initial_output(K: np.ndarray, x: np.ndarray) -> np.ndarray:
    return K[_GAIN : _GAIN + 3] * x[1:6:2]


@numba.njit(cache=True, inline="always")
def step(A, o, st, j, K, n, c, s, u, v):
    """Advance the three filters of env ``j``; return the wave-frequency offsets [m, m, rad]."""
    p00 = K[_PHI]
    p01 = K[_PHI + 1]
    p10 = K[_PHI + 2]
    p11 = K[_PHI + 3]
    l11 = K[_L]
    l21 = K[_L + 1]
    l22 = K[_L + 2]
    w = o + j
    x1, x2 = A[w], A[w + st]
    A[w] = p00 * x1 + p01 * x2 + l11 * n[0]
    A[w + st] = p10 * x1 + p11 * x2 + l21 * n[0] + l22 * n[1]
    x1, x2 = A[w + 2 * st], A[w + 3 * st]
    A[w + 2 * st] = p00 * x1 + p01 * x2 + l11 * n[2]
    A[w + 3 * st] = p10 * x1 + p11 * x2 + l21 * n[2] + l22 * n[3]
    x1, x2 = A[w + 4 * st], A[w + 5 * st]
    A[w + 4 * st] = p00 * x1 + p01 * x2 + l11 * n[4]
    A[w + 5 * st] = p10 * x1 + p11 * x2 + l21 * n[4] + l22 * n[5]
    return K[_GAIN] * A[w + st], K[_GAIN + 1] * A[w + 3 * st], K[_GAIN + 2] * A[w + 5 * st]


PROCESS = Process(name="waves", params=PARAMS, state=STATE, draws=6, init_draws=6, output="measurement", step=step,
                  pack=pack, active=active, initial=initial, initial_output=initial_output, gate="wave_on")
