"""The passive observer (FS-1)-(FS-5) of :mod:`dp_gym.estimators.passive`, one row at a time, compiled.

:func:`passive_step_row` is :meth:`dp_gym.estimators.passive.PassiveObserver.step` for one row (the midpoint
measurement held over the sample, the measured heading unwrapped against ``psi_hat + psi_w_hat``, ``substeps``
4th-order Taylor steps of the LTI system ``x_dot = F(y) x + g``, the next ``y_prev`` unwrapped against
``psi_hat``) without forming ``F``: the right-hand side is evaluated from the equations themselves
(:func:`rhs_row`), ``F v`` as the same right-hand side with the measurement and the force set to zero. The
numpy form (``observer_step`` with the 15 x 15 ``F_matrix``) is its test oracle (``tests/test_compiled_policies.py``,
1e-10).

Constants (:func:`passive_constants`): the gains' ``A_w (6, 6), K1 (6, 3), K2, K3, K4, T_inv, M_inv, D, K
(3, 3)`` as a tuple of C-contiguous arrays (SI). The state layout is the estimator's (``STATE`` below, the
15 entries of :mod:`dp_gym.estimators.passive` then the last measurement).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from dp_gym.estimators.passive import STATE_DIM, PassiveObserverGains
from dp_gym.layout import Layout
from dp_gym.policy import wrap_scalar

#: the passive observer's state as :class:`~dp_gym.estimators.passive.PassiveObserver` keeps it (SI)
STATE = Layout("passive_observer.state", (
    ("xi", 6),  # wave states [xi_1, xi_2] [m, m, rad]
    ("eta_hat", 3),  # [m, m, rad]
    ("b_hat", 3),  # earth-frame bias [N, N, N m]
    ("nu_hat", 3),  # [m/s, m/s, rad/s]
    ("y_prev", 3),  # the last measurement [m, m, rad] (heading continuous)
))
assert STATE.off("y_prev") == STATE_DIM
_ETA, _BIAS, _NU = STATE.off("eta_hat"), STATE.off("b_hat"), STATE.off("nu_hat")


def passive_constants(gains: PassiveObserverGains) -> tuple[np.ndarray, ...]:
    """The gains as the compiled step takes them: ``(A_w, K1, K2, K3, K4, T_inv, M_inv, D, K)``."""
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in (
        gains.A_w, gains.K1, gains.K2, gains.K3, gains.K4, gains.T_inv, gains.M_inv, gains.D, gains.K))


@numba.njit(cache=True, inline="always", error_model="numpy")
def rhs_row(v, c, s, y0, y1, y2, t0, t1, t2, G, out, fix=True):
    """``out = F(psi) v + g(y, tau)`` (15,) of (FS-1)-(FS-5) with ``c, s`` = cos, sin of the held measured heading;
    ``y = 0, tau = 0`` gives ``F v``. ``fix`` False (no valid DGPS fix): no position innovation (``y_tilde``'s x, y
    components are zero, in ``F`` and ``g``: dead reckoning in position, the gyro still corrects the heading)."""
    A_w, K1, K2, K3, K4, T_inv, M_inv, D, K = G
    yt0 = y0 - v[_ETA] - v[3]  # (FS-5) y_tilde = y - eta_hat - C_w xi
    yt1 = y1 - v[_ETA + 1] - v[4]
    yt2 = y2 - v[_ETA + 2] - v[5]
    if not fix:
        yt0 = 0.0
        yt1 = 0.0
    for r in range(6):  # (FS-1)
        acc = K1[r, 0] * yt0 + K1[r, 1] * yt1 + K1[r, 2] * yt2
        for q in range(6):
            acc += A_w[r, q] * v[q]
        out[r] = acc
    u, vv, rr = v[_NU], v[_NU + 1], v[_NU + 2]
    b0, b1, b2 = v[_BIAS], v[_BIAS + 1], v[_BIAS + 2]
    e0, e1, e2 = v[_ETA], v[_ETA + 1], v[_ETA + 2]
    jn = (c * u - s * vv, s * u + c * vv, rr)  # J(psi) nu
    for r in range(3):
        out[_ETA + r] = jn[r] + K2[r, 0] * yt0 + K2[r, 1] * yt1 + K2[r, 2] * yt2  # (FS-2)
        out[_BIAS + r] = (K3[r, 0] * yt0 + K3[r, 1] * yt1 + K3[r, 2] * yt2
                          - (T_inv[r, 0] * b0 + T_inv[r, 1] * b1 + T_inv[r, 2] * b2))  # (FS-3)
    k0 = K4[0, 0] * yt0 + K4[0, 1] * yt1 + K4[0, 2] * yt2
    k1 = K4[1, 0] * yt0 + K4[1, 1] * yt1 + K4[1, 2] * yt2
    k2 = K4[2, 0] * yt0 + K4[2, 1] * yt1 + K4[2, 2] * yt2
    # (FS-4): M nu_dot = -D nu - K eta + J^T b + J^T K4 y_tilde + tau
    f = (c * (b0 + k0) + s * (b1 + k1) + t0, -s * (b0 + k0) + c * (b1 + k1) + t1, b2 + k2 + t2)
    q0 = f[0] - (D[0, 0] * u + D[0, 1] * vv + D[0, 2] * rr) - (K[0, 0] * e0 + K[0, 1] * e1 + K[0, 2] * e2)
    q1 = f[1] - (D[1, 0] * u + D[1, 1] * vv + D[1, 2] * rr) - (K[1, 0] * e0 + K[1, 1] * e1 + K[1, 2] * e2)
    q2 = f[2] - (D[2, 0] * u + D[2, 1] * vv + D[2, 2] * rr) - (K[2, 0] * e0 + K[2, 1] * e1 + K[2, 2] * e2)
    for r in range(3):
        out[_NU + r] = M_inv[r, 0] * q0 + M_inv[r, 1] * q1 + M_inv[r, 2] * q2


@numba.njit(cache=True, error_model="numpy")
def passive_work():
    """Scratch of :func:`passive_step_row` (allocate once per batch): four (15,) rows."""
    return np.empty((4, STATE_DIM))


@numba.njit(cache=True, error_model="numpy")
def passive_step_row(x, y_prev, y, tau, G, h, substeps, W, out_x, out_y, fix=True):
    """One sample of the passive observer for one row: ``x`` (15,) and ``y_prev`` (3,) at ``t_{k-1}``, the new
    measurement ``y`` (3,) and the force ``tau`` (3,) applied over the sample -> ``out_x`` (15,) at ``t_k`` and
    ``out_y`` (3,) (``y`` with its heading unwrapped against ``psi_hat``). ``h = dt / substeps`` [s]; ``W``:
    :func:`passive_work`. ``fix`` False (a DGPS outage: the held fix is stale): no position innovation
    (:func:`rhs_row`) and the predicted position is stored as ``out_y``'s x, y, as
    :meth:`dp_gym.estimators.passive.PassiveObserver.step` does with ``fix_valid``."""
    ym0 = 0.5 * (y_prev[0] + y[0])  # the midpoint measurement (heading on the short arc)
    ym1 = 0.5 * (y_prev[1] + y[1])
    ym2 = y_prev[2] + 0.5 * wrap_scalar(y[2] - y_prev[2])
    ref = x[_ETA + 2] + x[5]  # unwrapped against psi_hat + psi_w_hat
    ym2 = ref + wrap_scalar(ym2 - ref)
    c = math.cos(ym2)
    s = math.sin(ym2)
    xx, w, p, t = W[0], W[1], W[2], W[3]
    for j in range(STATE_DIM):
        xx[j] = x[j]
    for _ in range(substeps):  # the 4th-order Taylor step of the LTI system
        rhs_row(xx, c, s, ym0, ym1, ym2, tau[0], tau[1], tau[2], G, w, fix)
        rhs_row(w, c, s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, G, t, fix)
        for j in range(STATE_DIM):
            p[j] = w[j] + (0.25 * h) * t[j]
        rhs_row(p, c, s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, G, t, fix)
        for j in range(STATE_DIM):
            p[j] = w[j] + (h / 3.0) * t[j]
        rhs_row(p, c, s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, G, t, fix)
        for j in range(STATE_DIM):
            p[j] = w[j] + (0.5 * h) * t[j]
        for j in range(STATE_DIM):
            xx[j] = xx[j] + h * p[j]
    for j in range(STATE_DIM):
        out_x[j] = xx[j]
    out_y[0] = y[0] if fix else xx[_ETA]
    out_y[1] = y[1] if fix else xx[_ETA + 1]
    out_y[2] = xx[_ETA + 2] + wrap_scalar(y[2] - xx[_ETA + 2])


@numba.njit(cache=True, error_model="numpy")
def passive_step_rows(state, y, tau, G, h, substeps, out, fix):
    """:func:`passive_step_row` for every row of ``state`` (N, 18) (the estimator's state) -> ``out`` (N, 18);
    ``fix`` (N,) bool: rows with a valid DGPS fix (:func:`dp_gym.policy.fix_mask`)."""
    W = passive_work()
    for i in range(state.shape[0]):
        passive_step_row(state[i, :STATE_DIM], state[i, STATE_DIM:], y[i], tau[i], G, h, substeps, W,
                         out[i, :STATE_DIM], out[i, STATE_DIM:], fix[i])


@numba.njit(cache=True, error_model="numpy")
def observer_step_rows(x, y, tau, G, h, substeps, out, fix):
    """:func:`dp_gym.estimators.passive.observer_step` compiled: ``x`` (N, 15) advanced over one sample with
    ``y`` and ``tau`` (N, 3) held -> ``out`` (N, 15) (the row step with ``y_prev = y``: the midpoint is ``y``);
    ``fix`` (N,) bool as its ``fix_valid``."""
    W = passive_work()
    y_out = np.empty(3)
    for i in range(x.shape[0]):
        passive_step_row(x[i], y[i], y[i], tau[i], G, h, substeps, W, out[i], y_out, fix[i])


__all__ = ["STATE", "observer_step_rows", "passive_constants", "passive_step_row", "passive_step_rows",
           "passive_work", "rhs_row"]
