"""Conventional DP design: gain-scheduled steady-state Kalman filter + LQR (what the paper replaces).

Fossen & Grøvlen (1998), Section I: "The kinematic equations of motion are typically linearized
about 36 different yaw angles (steps of 10 degrees to cover 360 degrees). For each of these
linearized models, optimal Kalman filter and feedback control gains are computed." This module is
that design, on the benchmark's SI model:

**Linear models.** For ``psi_k = k * 10 deg`` (k = 0..35) the kinematics (2) are frozen at
``J(psi_k)`` (the first-order term in ``psi - psi_k`` vanishes at ``nu = 0``)::

    eta_dot = J(psi_k) nu,   nu_dot = A1 eta + A2 nu + B (tau + w + J(psi_k)^T b),   b_dot = w_b

with the earth-fixed slowly varying force ``b`` [N, N, N m] (bias: current, mean wind, model error;
the standard DP-observer bias model). Inputs are normalised, ``u = tau / tau_max``, and the bias is
stored as ``b / tau_max`` for conditioning. Each model is discretised with zero-order hold at the
control step (``scipy.linalg.expm``).

**Kalman filters.** Steady-state discrete KF per heading from ``scipy.linalg.solve_discrete_are``,
measurement ``y = eta`` (DGPS x, y and gyro heading), ``R = diag(position_std^2, position_std^2,
heading_std^2)`` and process noise ``Q = Bd diag(process_noise^2) Bd^T`` (a body-frame force held
over a step with standard deviation ``process_noise * tau_max``: exactly how the env injects it;
the values are read from ``env.unwrapped.config``) plus ``bias_rate^2 dt`` on the bias states
(random walk, ``bias_rate`` in fractions of ``tau_max`` per sqrt(s)). Floors keep R and Q
positive when the config turns the noise off. The filter works on the continuous heading: the
measured cos/sin is turned into an angle with atan2 and unwrapped against the prior estimate. The
prediction uses the *applied* (saturated) thrust, so saturation cannot wind up the bias estimate.

**LQR.** Discrete LQR (``solve_discrete_are``) on the 6-state model ``[eta, nu]`` at each heading,
weights by Bryson's rule chosen so that each DOF, treated as a decoupled double integrator
``m_ii x_ddot = tau``, would get natural frequency ``omega_c`` and damping ``zeta``::

    R = I (u = tau / tau_max),  Q_eta,i = (m_ii omega_c^2 / tau_max,i)^2,
    Q_nu,i = (m_ii omega_c / tau_max,i)^2 (4 zeta^2 - 2)      (needs zeta > 1/sqrt 2)

i.e. the position error at which the proportional action alone would saturate the thrusters is the
Bryson "maximum" error. The LQR accounts for the real coupling, damping and mooring.

**Integral action** is the bias estimate (the conventional DP choice): ``tau`` contains
``-J(psi_k)^T b_hat``, which integrates the innovation and removes steady offsets from constant
disturbances and from the mooring/model errors. ``bias=False`` removes the bias states (no
integral action: constant disturbances then leave an offset).

**Set-point.** The set-point is filtered by the same saturated third-order reference model as
:class:`baselines.pid.PIDPolicy` (error coordinates, so a smooth tracking reference passes through
with its exact derivatives). The LQR acts on ``x_tilde = [eta_hat - eta_d, nu_hat - nu_d]``
(``nu_d = J^T(psi_d) eta_d_dot``, heading error wrapped), plus the model feedforward
``M nu_d_dot + D nu_d + K eta_d``::

    tau = tau_ff - tau_max * (K_lqr(psi_k) x_tilde) - J(psi_k)^T b_hat

**Gain scheduling** on the estimated heading: ``schedule="nearest"`` (default; the conventional
table look-up: the gain set of the nearest ``psi_k``, whose linearisation is up to 5 deg off) or
``"interpolate"`` (linear interpolation of all tables between the two neighbouring headings). The
filter update uses the prior heading estimate, the control law and the prediction the posterior.
All 36 gain sets are computed once in ``__init__``/``from_env``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from scipy.linalg import solve_discrete_are

from baselines.pid import (
    ReferenceModel,
    config_value,
    default_reference_limits,
    discretize_zoh,
    prepare_batch,
    reference_feedforward,
    rotation_matrix,
    split_observation,
    unwrap_near,
    wrap_to_pi,
)
from dp_gym.vessel import Vessel

N_HEADINGS = 36
HEADING_STEP = 2.0 * math.pi / N_HEADINGS  # 10 deg

# floors used when the env config switches a noise source off (keep R > 0 and Q > 0)
MIN_POSITION_STD = 0.05  # [m]
MIN_HEADING_STD = 1e-4  # [rad]
MIN_PROCESS_NOISE = 1e-3  # [fraction of tau_max]


class KalmanLQRPolicy:
    """Gain-scheduled (36 headings) steady-state Kalman filter + LQR DP controller.

    Args:
        vessel: design model (may differ from the simulated ship for model-mismatch studies).
        dt: control step [s].
        position_std: DGPS noise standard deviation used in R [m].
        heading_std: gyro noise standard deviation used in R [rad].
        process_noise: process-noise force standard deviation, fraction of ``tau_max``.
        bias: estimate an earth-fixed bias force and cancel it (integral action; default True).
        bias_rate: bias random-walk intensity, fraction of ``tau_max`` per sqrt(s) (default 0.01).
        omega_c: LQR design bandwidth [rad/s] (default 0.06).
        zeta: LQR design damping (default 0.9; must exceed 1/sqrt(2)).
        schedule: ``"nearest"`` or ``"interpolate"`` (see module docstring).
        reference_omega, v_max, accel_fraction, velocity_fraction: reference model (as in
            :class:`~baselines.pid.PIDPolicy`).
        feedforward: add the model feedforward of the reference (default True).
    """

    state_layout: ClassVar[dict[str, slice]] = {
        "reference": slice(0, 18),
        "eta_hat_prior": slice(18, 21),
        "nu_hat_prior": slice(21, 24),
        "bias_hat_prior": slice(24, 27),  # b / tau_max (earth frame)
    }
    state_dim: int = 27
    n_headings: int = N_HEADINGS

    def __init__(
        self,
        vessel: Vessel,
        dt: float,
        *,
        position_std: float = 1.0,
        heading_std: float = math.radians(0.05),
        process_noise: float = 0.01,
        bias: bool = True,
        bias_rate: float = 0.01,
        omega_c: float = 0.06,
        zeta: float = 0.9,
        schedule: str = "nearest",
        reference_omega: float = 0.15,
        v_max: np.ndarray | None = None,
        accel_fraction: float = 0.5,
        velocity_fraction: float = 0.5,
        feedforward: bool = True,
    ) -> None:
        if schedule not in ("nearest", "interpolate"):
            raise ValueError(f"schedule must be 'nearest' or 'interpolate', got {schedule!r}")
        if not (dt > 0.0 and omega_c > 0.0):
            raise ValueError("dt and omega_c must be > 0")
        if not zeta > 1.0 / math.sqrt(2.0):
            raise ValueError(f"zeta must exceed 1/sqrt(2) for the Bryson velocity weight, got {zeta}")
        if min(position_std, heading_std, process_noise, bias_rate) < 0.0:
            raise ValueError("noise levels must be >= 0")
        self.vessel = vessel
        self.dt = float(dt)
        self.schedule = schedule
        self.bias = bool(bias)
        self.feedforward = bool(feedforward)
        self.position_std = max(float(position_std), MIN_POSITION_STD)
        self.heading_std = max(float(heading_std), MIN_HEADING_STD)
        self.process_noise = max(float(process_noise), MIN_PROCESS_NOISE)
        self.bias_rate = float(bias_rate)
        self.omega_c, self.zeta = float(omega_c), float(zeta)
        v_lim, a_lim = default_reference_limits(vessel, accel_fraction, velocity_fraction)
        self.reference = ReferenceModel(
            float(reference_omega), v_lim if v_max is None else np.asarray(v_max, dtype=np.float64), a_lim, self.dt
        )
        self.headings = np.arange(N_HEADINGS) * HEADING_STEP
        self._build_tables()

    @classmethod
    def from_env(cls, env: Any, vessel: Vessel | None = None, **kwargs: Any) -> KalmanLQRPolicy:
        """Build from a (possibly wrapped) dp_gym env and pre-compute the 36 gain sets.

        Reads ``env.unwrapped.vessel``, ``.dt`` and the noise levels ``position_std``,
        ``heading_std``, ``process_noise`` of ``env.unwrapped.config``; ``vessel`` overrides the
        design model and ``kwargs`` override any ``__init__`` argument.
        """
        base = env.unwrapped
        cfg = getattr(base, "config", None)
        opts: dict[str, Any] = {
            "position_std": config_value(cfg, ("position_std",), 1.0),
            "heading_std": config_value(cfg, ("heading_std",), math.radians(0.05)),
            "process_noise": config_value(cfg, ("process_noise",), 0.01),
        }
        opts.update(kwargs)
        return cls(vessel if vessel is not None else base.vessel, float(base.dt), **opts)

    # --- design ----------------------------------------------------------------------------------
    def linear_model(self, psi_k: float) -> tuple[np.ndarray, np.ndarray]:
        """Continuous ``(A (9, 9), B (9, 3))`` linearised at heading ``psi_k`` (normalised input and bias)."""
        v = self.vessel
        tmax = np.diag(v.tau_max)
        J = rotation_matrix(psi_k)
        A = np.zeros((9, 9))
        A[0:3, 3:6] = J
        A[3:6, 0:3] = v.A1
        A[3:6, 3:6] = v.A2
        A[3:6, 6:9] = v.B @ J.T @ tmax
        B = np.zeros((9, 3))
        B[3:6] = v.B @ tmax
        return A, B

    def _build_tables(self) -> None:
        v, dt = self.vessel, self.dt
        n = N_HEADINGS
        self.Ad = np.zeros((n, 9, 9))
        self.Bd = np.zeros((n, 9, 3))
        self.L = np.zeros((n, 9, 3))  # Kalman gains (posterior update)
        self.K = np.zeros((n, 3, 6))  # LQR gains, u = -K x_tilde
        self.Kb = np.zeros((n, 3, 3))  # bias compensation u_b = -Kb b_hat_n
        self.P = np.zeros((n, 9, 9))  # prior error covariance
        C = np.zeros((3, 9))
        C[:, 0:3] = np.eye(3)
        R_kf = np.diag([self.position_std**2, self.position_std**2, self.heading_std**2])
        m = np.diag(v.M)
        tmax = v.tau_max
        q_eta = (m * self.omega_c**2 / tmax) ** 2
        q_nu = (m * self.omega_c / tmax) ** 2 * (4.0 * self.zeta**2 - 2.0)
        Q_lqr = np.diag(np.concatenate([q_eta, q_nu]))
        R_lqr = np.eye(3)
        nx = 9 if self.bias else 6
        for k, psi_k in enumerate(self.headings):
            A, B = self.linear_model(psi_k)
            Ad, Bd = discretize_zoh(A[:nx, :nx], B[:nx], dt)
            Qd = self.process_noise**2 * (Bd @ Bd.T)
            if self.bias:
                Qd[6:9, 6:9] += self.bias_rate**2 * dt * np.eye(3)
            Cn = C[:, :nx]
            P = solve_discrete_are(Ad.T, Cn.T, Qd, R_kf)
            L = P @ Cn.T @ np.linalg.inv(Cn @ P @ Cn.T + R_kf)
            self.Ad[k, :nx, :nx] = Ad
            self.Bd[k, :nx] = Bd
            self.L[k, :nx] = L
            self.P[k, :nx, :nx] = P
            Ad6, Bd6 = Ad[:6, :6], Bd[:6]
            S = solve_discrete_are(Ad6, Bd6, Q_lqr, R_lqr)
            self.K[k] = np.linalg.solve(R_lqr + Bd6.T @ S @ Bd6, Bd6.T @ S @ Ad6)
            if self.bias:
                self.Kb[k] = np.diag(1.0 / tmax) @ rotation_matrix(psi_k).T @ np.diag(tmax)

    @property
    def gain_tables(self) -> dict[str, np.ndarray]:
        """The 36 pre-computed gain sets: headings [rad], Kalman ``L``, LQR ``K``, bias ``Kb``, ``Ad``, ``Bd``."""
        return {"headings": self.headings, "L": self.L, "K": self.K, "Kb": self.Kb, "Ad": self.Ad, "Bd": self.Bd}

    def closed_loop_matrix(self, k: int) -> np.ndarray:
        """Discrete closed loop (15, 15) of design ``k`` with the plant linearised at ``psi_k``.

        States ``[x (6) plant, x_hat_prior (9)]``, noise-free, constant set-point at the origin, no
        saturation; the plant is ``self.vessel`` without bias. Stable iff all eigenvalues are
        inside the unit circle.
        """
        L, K, Kb, Ad, Bd = self.L[k], self.K[k], self.Kb[k], self.Ad[k], self.Bd[k]
        # the bias block is upper triangular in A, so the [eta, nu] block of the ZOH model is the
        # bias-free plant's own ZOH model
        Ad6, Bd6 = Ad[:6, :6], Bd[:6]
        n = 15
        X = np.zeros((6, n))
        X[:, :6] = np.eye(6)
        Xp = np.zeros((9, n))
        Xp[:, 6:] = np.eye(9)
        x_post = Xp + L @ (X[:3] - Xp[:3])
        u = -K @ x_post[:6] - Kb @ x_post[6:9]
        Phi = np.zeros((n, n))
        Phi[:6] = Ad6 @ X + Bd6 @ u
        Phi[6:] = Ad @ x_post + Bd @ u
        return Phi

    # --- run time --------------------------------------------------------------------------------
    def initial_state(self, n_envs: int) -> np.ndarray:
        """A zero state (N, 27); rows are initialised from the first observation of an episode."""
        return np.zeros((n_envs, self.state_dim))

    def _schedule(self, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Table indices ``i0, i1`` and weight ``w1`` (of ``i1``) for headings psi (N,) [rad]."""
        q = np.mod(psi, 2.0 * math.pi) / HEADING_STEP
        if self.schedule == "nearest":
            i0 = np.rint(q).astype(np.int64) % N_HEADINGS
            return i0, i0, np.zeros_like(q)
        f = np.floor(q)
        i0 = f.astype(np.int64) % N_HEADINGS
        return i0, (i0 + 1) % N_HEADINGS, q - f

    @staticmethod
    def _blend(table: np.ndarray, i0: np.ndarray, i1: np.ndarray, w1: np.ndarray) -> np.ndarray:
        w = w1[:, None, None]
        return (1.0 - w) * table[i0] + w * table[i1]

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """SB3-style ``predict``: actions (N, 3) float32 in [-1, 1] (or (3,)) and the new state (N, 27)."""
        obs, st, start, single = prepare_batch(observation, state, episode_start, self.state_dim)
        eta_m, r, r_dot, r_ddot = split_observation(obs)
        if np.any(start):
            st[start, 0:18] = self.reference.reset(eta_m[start], r[start], r_dot[start], r_ddot[start])
            st[start, 18:21] = eta_m[start]
            st[start, 21:27] = 0.0
        v = self.vessel
        tmax = v.tau_max
        x_prior = st[:, 18:27]
        # Kalman measurement update with the gains of the prior heading
        y = eta_m.copy()
        y[:, 2] = unwrap_near(y[:, 2], x_prior[:, 2])
        i0, i1, w1 = self._schedule(x_prior[:, 2])
        L = self._blend(self.L, i0, i1, w1)
        x_hat = x_prior + np.einsum("nij,nj->ni", L, y - x_prior[:, 0:3])
        # reference model and LQR with the gains of the posterior heading
        ref_state, eta_d, eta_d_dot, eta_d_ddot = self.reference.update(st[:, 0:18], r, r_dot, r_ddot)
        nu_d, _, tau_ff = reference_feedforward(v, eta_d, eta_d_dot, eta_d_ddot)
        x_tilde = np.empty((obs.shape[0], 6))
        x_tilde[:, 0:3] = x_hat[:, 0:3] - eta_d
        x_tilde[:, 2] = wrap_to_pi(x_tilde[:, 2])
        x_tilde[:, 3:6] = x_hat[:, 3:6] - nu_d
        i0, i1, w1 = self._schedule(x_hat[:, 2])
        u = -np.einsum("nij,nj->ni", self._blend(self.K, i0, i1, w1), x_tilde)
        if self.bias:
            u -= np.einsum("nij,nj->ni", self._blend(self.Kb, i0, i1, w1), x_hat[:, 6:9])
        tau = u * tmax
        if self.feedforward:
            tau += tau_ff
        tau_sat = np.clip(tau, -tmax, tmax)
        u_sat = tau_sat / tmax
        # Kalman prediction with the applied thrust
        Ad = self._blend(self.Ad, i0, i1, w1)
        Bd = self._blend(self.Bd, i0, i1, w1)
        new = np.empty_like(st)
        new[:, 0:18] = ref_state
        new[:, 18:27] = np.einsum("nij,nj->ni", Ad, x_hat) + np.einsum("nij,nj->ni", Bd, u_sat)
        actions = np.clip(u_sat, -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), new

    estimate_lead = 1
    """The state returned by ``predict(obs_k)`` holds the Kalman prior for t_{k+1} (benchmark protocol)."""

    def estimate(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Prior ``(eta_hat [m, m, rad], nu_hat [m/s, m/s, rad/s])``, each (N, 3), from a policy state."""
        st = np.atleast_2d(np.asarray(state, dtype=np.float64))
        return st[:, 18:21].copy(), st[:, 21:24].copy()

    def velocity_estimate(self, state: np.ndarray) -> np.ndarray:
        """Body-frame velocity estimate ``nu_hat`` (N, 3) [m/s, m/s, rad/s] (prior) from a state."""
        return np.asarray(state)[:, 21:24].copy()

    def bias_estimate(self, state: np.ndarray) -> np.ndarray:
        """Earth-fixed bias force estimate (N, 3) [N, N, N m] (prior) from a state."""
        return np.asarray(state)[:, 24:27] * self.vessel.tau_max


__all__ = ["HEADING_STEP", "N_HEADINGS", "KalmanLQRPolicy"]
