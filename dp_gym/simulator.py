"""Fixed-step integration of the dynamics in :mod:`dp_gym.dynamics`.

Control runs at a fixed step ``dt`` (0.1 s, the paper's sampling time) with zero-order hold on
``tau``; inside each step, ``substeps`` classical RK4 steps. With the paper's vessels the fastest
open-loop mode is 0.087 1/s (supply surge-sway, 11.5 s), so one RK4 step of 0.1 s already has a
local relative error of order (0.0087)^5/120 ~ 4e-13; the default is therefore ``substeps=1``.
"""

from __future__ import annotations

import numba
import numpy as np

from dp_gym.dynamics import derivative, pack_params
from dp_gym.vessel import Vessel


@numba.njit(cache=True)
def rk4_step(x, tau, current, params, dt, substeps, work):  # noqa: ANN001
    """Advance ``x`` (6,) in place by ``dt`` [s] with ``substeps`` classical RK4 steps.

    ``tau`` and ``current`` are held constant over ``dt`` (zero-order hold). ``work`` is a
    scratch array of shape (5, 6).
    """
    h = dt / substeps
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xt = work[4]
    for _ in range(substeps):
        derivative(x, tau, current, params, k1)
        for j in range(6):
            xt[j] = x[j] + 0.5 * h * k1[j]
        derivative(xt, tau, current, params, k2)
        for j in range(6):
            xt[j] = x[j] + 0.5 * h * k2[j]
        derivative(xt, tau, current, params, k3)
        for j in range(6):
            xt[j] = x[j] + h * k3[j]
        derivative(xt, tau, current, params, k4)
        for j in range(6):
            x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


def simulate(
    vessel: Vessel,
    x0: np.ndarray,
    tau: np.ndarray,
    dt: float,
    n_steps: int,
    substeps: int = 1,
    current: np.ndarray | None = None,
) -> np.ndarray:
    """Open-loop simulation with ``tau`` (3,) or (n_steps, 3) held per step; returns (n_steps+1, 6)."""
    tau = np.broadcast_to(np.asarray(tau, dtype=np.float64), (n_steps, 3))
    cur = np.zeros(2) if current is None else np.asarray(current, dtype=np.float64)
    params = pack_params(vessel)
    x = np.array(x0, dtype=np.float64)
    out = np.empty((n_steps + 1, 6))
    out[0] = x
    work = np.empty((5, 6))
    for k in range(n_steps):
        rk4_step(x, np.ascontiguousarray(tau[k]), cur, params, dt, substeps, work)
        out[k + 1] = x
    return out



__all__ = ["rk4_step", "simulate"]
