"""Nonlinear PID dynamic-positioning controller, as conventional DP toolboxes build it.

The design follows the structure of Fossen's Marine Systems Simulator ``DPpid`` / *Handbook of Marine
Craft Hydrodynamics and Motion Control* (2011, ch. 12-13), made to work from the benchmark's noisy
measurements (DGPS x, y with ~1 m noise; gyro heading as cos/sin):

1. **Reference model** (:class:`ReferenceModel`). A saturated third-order critically damped filter
   (triple pole at ``-omega_r``) with velocity and acceleration limits. It runs in *error
   coordinates*: ``eta_d = r + eps`` where ``r`` is the reference in the observation and ``eps`` is
   driven to zero. A jump of ``r`` (set-point change) is absorbed into ``eps`` so ``eta_d`` stays
   smooth (C2); for a smooth reference that the ship is already on (tracking task) ``eps`` stays at
   zero and ``eta_d = r`` with the reference's exact derivatives as feedforward (no filter lag).
   At the start of an episode ``eta_d`` is the measured pose at rest (the ship is taken smoothly
   to the set-point, as a DP operator would activate the system). Defaults: ``omega_r = 0.15
   rad/s`` (a 5 m step settles to 1.5 % in ~55 s, inside the benchmark's 100-150 s set-point
   intervals) and velocity/acceleration limits from :func:`default_reference_limits`, which keep
   the reference's damping and inertia forces, coupling included, to 50 % of ``tau_max`` each;
   the feedback and the disturbances get the rest. Because of the model feedforward the reference
   may be faster than the feedback loop.
2. **Measurement filter.** A model-free kinematic (alpha-beta) filter per DOF in the earth frame
   gives filtered ``eta_hat`` and ``eta_hat_dot``; its discrete poles are those of
   ``s^2 + 2 zeta_f omega_f s + omega_f^2`` (``omega_f = 4 omega_n = 0.24 rad/s``, ``zeta_f = 1``).
   It is a passive low-pass / filtered derivative that knows nothing about the ship (that is the
   Kalman filter's job in :mod:`baselines.kf_lqr`), except that its prediction is driven by the
   desired acceleration ``eta_d_ddot``: a plain alpha-beta filter lags an accelerating ship by
   ``2 zeta_f / omega_f * a`` in velocity, which through ``Kd / Kp`` made the supply vessel lead the
   tracking reference by ~1 m. The measured heading arrives as cos/sin and is unwrapped against the
   estimate, so ``psi_hat`` is continuous.
3. **Nonlinear PID law** in the body frame (errors rotated with ``J(psi_hat)^T``, heading error
   wrapped to (-pi, pi])::

       e      = eta_hat - eta_d                 (earth frame, e_psi wrapped)
       e_b    = J^T(psi_hat) e,   nu_tilde = J^T(psi_hat) (eta_hat_dot - eta_d_dot)
       tau    = tau_ff - Kp e_b - Kd nu_tilde - Ki J^T(psi_hat) z,   z_dot = e  (earth-frame integral)
       tau_ff = M nu_d_dot + D nu_d + K eta_d   (model feedforward of the reference, optional)

   The integral is kept in the earth frame so that an earth-fixed force (current, mean wind) needs a
   constant ``z`` whatever the heading.
4. **Gains by pole placement** on the vessel's M and D: with ``K = 0`` the linearised closed loop
   ``M s^3 + (D + Kd) s^2 + Kp s + Ki = 0`` is made equal to
   ``M (s + omega_i)(s^2 + 2 zeta omega_n s + omega_n^2)``::

       Kd = (2 zeta omega_n + omega_i) M - D,   Kp = (omega_n^2 + 2 zeta omega_n omega_i) M,
       Ki = omega_n^2 omega_i M,                omega_i = integral_ratio * omega_n

   This holds at every heading (in body-frame error coordinates the linearisation does not depend
   on psi when K = 0). ``Kd`` cancels the damping, so the course-unstable tanker (A2 has a positive
   eigenvalue) is stabilised like the supply vessel. The mooring stiffness ``K`` is *not*
   subtracted from ``Kp`` (``K eta`` acts on the earth-frame position while the PID acts on the
   body-frame error, so the cancellation would only be exact at psi = 0); it adds stiffness and
   shifts the tanker's poles slightly (checked stable in the tests).

   **Bandwidth:** ``omega_n = 0.06 rad/s`` (period ~105 s), ``zeta = 0.9``, ``omega_i = 0.1 omega_n``.
   This is inside the usual DP range 0.05-0.1 rad/s: well below the 0.1 s sample rate and the
   filter bandwidth (``omega_f = 4 omega_n = 0.24 rad/s``), slow enough that 1 m DGPS noise gives
   thrust noise of a few percent of ``tau_max``, and fast enough to hold the ship within ~1 m of the
   set-point against the process noise.
5. **Anti-windup** (``anti_windup="conditional"``, default): the integrator is held while any DOF
   of the command is saturated, and the integral force is clamped to ``integral_limit * tau_max``
   per DOF. ``"back_calculation"`` (``z_dot = e + J Ki^-1 (tau - sat(tau)) / T_t``,
   ``T_t = 1 / omega_n``) is available, but with 1 m DGPS noise the saturation excess is mostly
   P/D-term noise and transient, which it dumps into ``z``: on the tanker that left a 1-2 m offset
   decaying with ``1 / omega_i`` (~170 s) after each large set-point change.

Actions are ``clip(tau / tau_max, -1, 1)`` (float32). The internal state per env is stored in the
``state`` array of the SB3 ``predict`` protocol (layout in :attr:`PIDPolicy.state_layout`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from scipy.linalg import expm

from dp_gym.vessel import Vessel

OBS_DIM = 14
ACT_DIM = 3
_S = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # S in dJ^T/dpsi = -S J^T


# --- shared helpers (also used by baselines.kf_lqr) ----------------------------------------


def wrap_to_pi(a: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi) [rad] (vectorised)."""
    return np.mod(np.asarray(a) + np.pi, 2.0 * np.pi) - np.pi


def unwrap_near(angle: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """The representative of ``angle`` (mod 2 pi) closest to ``ref`` [rad]."""
    return ref + wrap_to_pi(angle - ref)


def rotate(psi: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``J(psi) v`` for a batch: psi (N,), v (N, 3) -> (N, 3) (body -> earth)."""
    c, s = np.cos(psi), np.sin(psi)
    out = np.empty_like(v)
    out[:, 0] = c * v[:, 0] - s * v[:, 1]
    out[:, 1] = s * v[:, 0] + c * v[:, 1]
    out[:, 2] = v[:, 2]
    return out


def rotate_T(psi: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``J(psi)^T v`` for a batch: psi (N,), v (N, 3) -> (N, 3) (earth -> body)."""
    c, s = np.cos(psi), np.sin(psi)
    out = np.empty_like(v)
    out[:, 0] = c * v[:, 0] + s * v[:, 1]
    out[:, 1] = -s * v[:, 0] + c * v[:, 1]
    out[:, 2] = v[:, 2]
    return out


def rotation_matrix(psi: float) -> np.ndarray:
    """J(psi) (3, 3) of (3)."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def discretize_zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation ``(Ad, Bd)`` of ``x_dot = A x + B u`` over ``dt`` [s]."""
    n, m = B.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = A
    blk[:n, n:] = B
    E = expm(blk * dt)
    return E[:n, :n], E[:n, n:]


def prepare_batch(
    observation: np.ndarray, state: np.ndarray | None, episode_start: np.ndarray | None, state_dim: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Validate the SB3 ``predict`` arguments.

    Returns ``(obs (N, 14) float64, state (N, S) float64 copy, start (N,) bool, single)``, where
    ``single`` is True for a (14,) observation. ``state=None`` means every episode starts.
    """
    obs = np.asarray(observation, dtype=np.float64)
    single = obs.ndim == 1
    if single:
        obs = obs[None, :]
    if obs.ndim != 2 or obs.shape[1] != OBS_DIM:
        raise ValueError(f"observation must have shape ({OBS_DIM},) or (N, {OBS_DIM}), got {np.shape(observation)}")
    if not np.all(np.isfinite(obs)):
        raise ValueError("observation has non-finite entries")
    n = obs.shape[0]
    if state is None:
        st = np.zeros((n, state_dim))
        start = np.ones(n, dtype=bool)
    else:
        st = np.array(state, dtype=np.float64)
        if st.ndim == 1 and n == 1:
            st = st[None, :]
        if st.shape != (n, state_dim):
            raise ValueError(f"state must have shape ({n}, {state_dim}), got {np.shape(state)}")
        if episode_start is None:
            start = np.zeros(n, dtype=bool)
        else:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            if start.shape != (n,):
                raise ValueError(f"episode_start must have shape ({n},), got {np.shape(episode_start)}")
    return obs, st, start, single


def split_observation(obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Unpack a batch (N, 14) into measured eta (psi = atan2, in (-pi, pi]) and the reference.

    Returns ``eta_m, r, r_dot, r_ddot``, each (N, 3) [m, m, rad] / [m/s, rad/s] / [m/s^2, rad/s^2].
    """
    eta_m = np.column_stack([obs[:, 0], obs[:, 1], np.arctan2(obs[:, 3], obs[:, 2])])
    r = np.column_stack([obs[:, 4], obs[:, 5], np.arctan2(obs[:, 7], obs[:, 6])])
    return eta_m, r, obs[:, 8:11].copy(), obs[:, 11:14].copy()


def config_value(config: Any, names: tuple[str, ...], default: float) -> float:
    """First attribute of ``config`` among ``names`` (env configs evolve); ``default`` if none."""
    for name in names:
        if config is not None and hasattr(config, name):
            return float(getattr(config, name))
    return float(default)


def reference_feedforward(
    vessel: Vessel, eta_d: np.ndarray, eta_d_dot: np.ndarray, eta_d_ddot: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body-frame desired velocity/acceleration and model feedforward ``M nu_d_dot + D nu_d + K eta_d``.

    ``nu_d = J^T(psi_d) eta_d_dot``, ``nu_d_dot = J^T(psi_d) eta_d_ddot - r_d S J^T(psi_d) eta_d_dot``.
    Returns ``(nu_d, nu_d_dot, tau_ff)`` (N, 3).
    """
    psi_d = eta_d[:, 2]
    nu_d = rotate_T(psi_d, eta_d_dot)
    nu_d_dot = rotate_T(psi_d, eta_d_ddot) - eta_d_dot[:, 2:3] * (nu_d @ _S.T)
    tau_ff = nu_d_dot @ vessel.M.T + nu_d @ vessel.D.T + eta_d @ vessel.K.T
    return nu_d, nu_d_dot, tau_ff


# --- reference model -------------------------------------------------------------------------


class ReferenceModel:
    """Saturated third-order critically damped reference model in error coordinates.

    ``eta_d = r + eps`` with ``eps = [eps_eta, eps_v, eps_a]`` (each (N, 3)) obeying the cascade::

        v_c = sat_vmax(-omega/3 * eps_eta),  a_c = sat_amax(omega (v_c - eps_v)),
        eps_a_dot = 3 omega (a_c - eps_a),   eps_v_dot = eps_a,   eps_eta_dot = eps_v

    whose linear part is ``(s + omega)^3`` (critically damped, no overshoot), with
    ``|eta_d_dot - r_dot| <= v_max`` and ``|eta_d_ddot - r_ddot| <= a_max`` (up to the small
    overshoot of the inner loops). Integration: semi-implicit Euler at the control step ``dt``.

    Before each step the reference ``r`` and ``r_dot`` of the observation are compared with their
    Taylor prediction from the previous step; the difference (a set-point jump, or O(dt^2) for a
    smooth trajectory) is absorbed into ``eps`` so that ``eta_d`` and ``eta_d_dot`` are continuous.
    The reference acceleration passes through (``eta_d_ddot = r_ddot + eps_a``). The heading reference is unwrapped
    against the previous one, and ``eps_psi`` is wrapped, so heading changes take the short way.

    State per env (18): ``[eps_eta, eps_v, eps_a, r_prev, r_dot_prev, r_ddot_prev]``.
    """

    state_dim: int = 18

    def __init__(self, omega: float, v_max: np.ndarray, a_max: np.ndarray, dt: float) -> None:
        if not omega > 0.0 or not dt > 0.0:
            raise ValueError(f"omega and dt must be > 0, got {omega}, {dt}")
        self.omega = float(omega)
        self.v_max = np.broadcast_to(np.asarray(v_max, dtype=np.float64), (3,)).copy()
        self.a_max = np.broadcast_to(np.asarray(a_max, dtype=np.float64), (3,)).copy()
        if np.any(self.v_max <= 0.0) or np.any(self.a_max <= 0.0):
            raise ValueError("v_max and a_max must be > 0")
        self.dt = float(dt)

    def reset(self, eta0: np.ndarray, r: np.ndarray, r_dot: np.ndarray, r_ddot: np.ndarray) -> np.ndarray:
        """Initial state (N, 18) for the reference ``r`` (psi raw): ``eta_d = eta0`` with
        ``eta_d_dot = 0`` (the ship is taken to be at rest) and ``eta_d_ddot = r_ddot``."""
        r = r.copy()
        r[:, 2] = unwrap_near(r[:, 2], eta0[:, 2])
        eps = eta0 - r
        eps[:, 2] = wrap_to_pi(eps[:, 2])
        return np.hstack([eps, -r_dot, np.zeros_like(r_ddot), r, r_dot, r_ddot])

    def update(
        self, state: np.ndarray, r: np.ndarray, r_dot: np.ndarray, r_ddot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control step.

        Returns ``(new_state, eta_d, eta_d_dot, eta_d_ddot)``: the desired motion at the current
        time and the state propagated to the next step.
        """
        dt = self.dt
        eps, eps_v, eps_a = state[:, 0:3], state[:, 3:6], state[:, 6:9]
        rp, rdp, rddp = state[:, 9:12], state[:, 12:15], state[:, 15:18]
        r = r.copy()
        r[:, 2] = unwrap_near(r[:, 2], rp[:, 2])
        # absorb the unpredicted part of r and r_dot (set-point jumps) into eps so that eta_d and
        # eta_d_dot stay continuous; r_ddot is not absorbed (eta_d_ddot = r_ddot + eps_a), since its
        # step-to-step change dt * r''' is systematic for a smooth trajectory and absorbing it would
        # feed -r''' into the filter (a lag of |r'''| / omega^3)
        eps = eps - (r - (rp + dt * rdp + 0.5 * dt * dt * rddp))
        eps_v = eps_v - (r_dot - (rdp + dt * rddp))
        eps[:, 2] = wrap_to_pi(eps[:, 2])
        eta_d, eta_d_dot, eta_d_ddot = r + eps, r_dot + eps_v, r_ddot + eps_a
        # propagate the cascade to the next step
        w = self.omega
        v_c = np.clip(-w / 3.0 * eps, -self.v_max, self.v_max)
        a_c = np.clip(w * (v_c - eps_v), -self.a_max, self.a_max)
        eps_a = eps_a + dt * 3.0 * w * (a_c - eps_a)
        eps_v = eps_v + dt * eps_a
        eps = eps + dt * eps_v
        new_state = np.hstack([eps, eps_v, eps_a, r, r_dot, r_ddot])
        return new_state, eta_d, eta_d_dot, eta_d_ddot


def default_reference_limits(
    vessel: Vessel, accel_fraction: float, velocity_fraction: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Feasible reference-model limits ``(v_max, a_max)`` per DOF [m/s, m/s, rad/s] / [.../s].

    ``v_max_j = min(v_nom_j, velocity_fraction * min_i tau_max_i / |D_ij|)`` with the nominal
    ``v_nom = [0.5 m/s, 0.5 m/s, 1 deg/s]`` and ``a_max_j = accel_fraction * min_i tau_max_i / |M_ij|``:
    a reference moving at ``v_max`` (``a_max``) in DOF j needs at most that fraction of the thrust in
    every DOF, *including the coupling*. This matters for the tanker, whose sway-yaw damping
    ``d23 = 4.7e8 N s`` turns a 1 deg/s yaw rate into 8 MN of sway force (3.4 x its limit); its yaw
    reference rate is limited to ~0.07 deg/s.
    """
    tmax = vessel.tau_max[:, None]
    with np.errstate(divide="ignore"):
        v_cap = np.min(np.where(vessel.D != 0.0, tmax / np.abs(vessel.D), np.inf), axis=0)
        a_cap = np.min(np.where(vessel.M != 0.0, tmax / np.abs(vessel.M), np.inf), axis=0)
    v_max = np.minimum(np.array([0.5, 0.5, np.deg2rad(1.0)]), velocity_fraction * v_cap)
    a_max = accel_fraction * a_cap
    return v_max, a_max


def alpha_beta_gains(omega_f: float, zeta_f: float, dt: float) -> tuple[float, float]:
    """alpha-beta filter gains placing the discrete prediction-error poles at ``exp(s dt)``,
    ``s^2 + 2 zeta_f omega_f s + omega_f^2 = 0``.

    Prediction-error dynamics ``[[1 - alpha, dt], [-beta/dt, 1]]`` have the characteristic polynomial
    ``z^2 - (2 - alpha) z + (1 - alpha + beta)``.
    """
    s = np.roots([1.0, 2.0 * zeta_f * omega_f, omega_f**2])
    z = np.exp(s * dt)
    alpha = float(np.real(2.0 - z.sum()))
    beta = float(np.real(np.prod(z) - 1.0 + alpha))
    return alpha, beta


# --- the PID policy --------------------------------------------------------------------------


class PIDPolicy:
    """Nonlinear PID DP controller with reference model and kinematic measurement filter.

    Args:
        vessel: model used for the gains and the feedforward (may differ from the simulated ship).
        dt: control step [s].
        omega_n: closed-loop natural frequency [rad/s] (default 0.06).
        zeta: closed-loop relative damping (default 0.9).
        integral_ratio: ``omega_i / omega_n`` (default 0.1; 0 disables integral action).
        filter_ratio: ``omega_f / omega_n`` of the alpha-beta measurement filter (default 4).
        filter_zeta: damping of the filter poles (default 1: critically damped).
        reference_omega: reference-model bandwidth [rad/s] (default 0.15).
        v_max: reference-model velocity limits [m/s, m/s, rad/s] (default: :func:`default_reference_limits`).
        accel_fraction, velocity_fraction: reference limits (see :func:`default_reference_limits`).
        integral_limit: clamp of the integral force, fraction of ``tau_max`` (default 0.5).
        tracking_time: back-calculation time constant [s] (default ``1 / omega_n``).
        feedforward: add ``M nu_d_dot + D nu_d + K eta_d`` of the reference (default True).
        anti_windup: ``"conditional"`` (default) or ``"back_calculation"``.
    """

    state_layout: ClassVar[dict[str, slice]] = {
        "reference": slice(0, 18),
        "eta_hat_prior": slice(18, 21),
        "eta_hat_dot_prior": slice(21, 24),
        "z": slice(24, 27),
    }
    state_dim: int = 27

    def __init__(
        self,
        vessel: Vessel,
        dt: float,
        *,
        omega_n: float = 0.06,
        zeta: float = 0.9,
        integral_ratio: float = 0.1,
        filter_ratio: float = 4.0,
        filter_zeta: float = 1.0,
        reference_omega: float = 0.15,
        v_max: np.ndarray | None = None,
        accel_fraction: float = 0.5,
        velocity_fraction: float = 0.5,
        integral_limit: float = 0.5,
        tracking_time: float | None = None,
        feedforward: bool = True,
        anti_windup: str = "conditional",
    ) -> None:
        if anti_windup not in ("conditional", "back_calculation"):
            raise ValueError(f"anti_windup must be 'conditional' or 'back_calculation', got {anti_windup!r}")
        self.anti_windup = anti_windup
        if not (omega_n > 0.0 and zeta > 0.0 and dt > 0.0 and filter_ratio > 0.0):
            raise ValueError("omega_n, zeta, dt and filter_ratio must be > 0")
        if integral_ratio < 0.0 or integral_limit < 0.0:
            raise ValueError("integral_ratio and integral_limit must be >= 0")
        self.vessel = vessel
        self.dt = float(dt)
        self.omega_n, self.zeta = float(omega_n), float(zeta)
        self.omega_i = float(integral_ratio) * self.omega_n
        self.feedforward = bool(feedforward)
        M, D = vessel.M, vessel.D
        w, z, wi = self.omega_n, self.zeta, self.omega_i
        self.Kp = (w * w + 2.0 * z * w * wi) * M
        self.Kd = (2.0 * z * w + wi) * M - D
        self.Ki = (w * w * wi) * M
        self.Ki_inv = np.linalg.inv(self.Ki) if wi > 0.0 else np.zeros((3, 3))
        self.omega_f = float(filter_ratio) * self.omega_n
        self.alpha, self.beta = alpha_beta_gains(self.omega_f, float(filter_zeta), self.dt)
        v_lim, a_lim = default_reference_limits(vessel, accel_fraction, velocity_fraction)
        self.reference = ReferenceModel(
            float(reference_omega),
            v_lim if v_max is None else np.asarray(v_max, dtype=np.float64),
            a_lim,
            self.dt,
        )
        self.integral_max = float(integral_limit) * vessel.tau_max
        self.tracking_time = 1.0 / self.omega_n if tracking_time is None else float(tracking_time)
        if not self.tracking_time > 0.0:
            raise ValueError("tracking_time must be > 0")

    @classmethod
    def from_env(cls, env: Any, vessel: Vessel | None = None, **kwargs: Any) -> PIDPolicy:
        """Build from a (possibly wrapped) dp_gym env (reads ``env.unwrapped.vessel`` and ``.dt``).

        ``vessel`` overrides the design model (model-mismatch studies); ``kwargs`` go to ``__init__``.
        """
        base = env.unwrapped
        return cls(vessel if vessel is not None else base.vessel, float(base.dt), **kwargs)

    # ------------------------------------------------------------------------------------------
    def initial_state(self, n_envs: int) -> np.ndarray:
        """A zero state (N, 27); rows are initialised from the first observation of an episode."""
        return np.zeros((n_envs, self.state_dim))

    def _reset_rows(self, st: np.ndarray, rows: np.ndarray, eta_m: np.ndarray, ref: tuple) -> None:
        r, r_dot, r_ddot = (a[rows] for a in ref)
        st[rows, 0:18] = self.reference.reset(eta_m[rows], r, r_dot, r_ddot)
        st[rows, 18:21] = eta_m[rows]
        st[rows, 21:27] = 0.0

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
            self._reset_rows(st, start, eta_m, (r, r_dot, r_ddot))
        tau_sat, st = self._step(st, eta_m, r, r_dot, r_ddot)
        actions = np.clip(tau_sat / self.vessel.tau_max, -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), st

    def _step(
        self, st: np.ndarray, eta_m: np.ndarray, r: np.ndarray, r_dot: np.ndarray, r_ddot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        dt = self.dt
        vessel = self.vessel
        x_prior, v_prior, z = st[:, 18:21], st[:, 21:24], st[:, 24:27]
        # measurement update of the alpha-beta filter (heading unwrapped against the estimate)
        y = eta_m.copy()
        y[:, 2] = unwrap_near(y[:, 2], x_prior[:, 2])
        innov = y - x_prior
        eta_hat = x_prior + self.alpha * innov
        eta_hat_dot = v_prior + (self.beta / dt) * innov
        # reference model
        ref_state, eta_d, eta_d_dot, eta_d_ddot = self.reference.update(st[:, 0:18], r, r_dot, r_ddot)
        # PID in the body frame
        psi = eta_hat[:, 2]
        e = eta_hat - eta_d
        e[:, 2] = wrap_to_pi(e[:, 2])
        e_b = rotate_T(psi, e)
        nu_tilde = rotate_T(psi, eta_hat_dot - eta_d_dot)
        tau = -(e_b @ self.Kp.T) - nu_tilde @ self.Kd.T
        if self.feedforward:
            tau += reference_feedforward(vessel, eta_d, eta_d_dot, eta_d_ddot)[2]
        if self.omega_i > 0.0:
            tau_i = -(rotate_T(psi, z) @ self.Ki.T)
            tau_i_c = np.clip(tau_i, -self.integral_max, self.integral_max)
            clamped = np.any(tau_i_c != tau_i, axis=1)
            if np.any(clamped):  # keep z consistent with the clamped integral force
                z = z.copy()
                z[clamped] = rotate(psi[clamped], -(tau_i_c[clamped] @ self.Ki_inv.T))
            tau += tau_i_c
        tau_sat = np.clip(tau, -vessel.tau_max, vessel.tau_max)
        if self.omega_i > 0.0:
            if self.anti_windup == "back_calculation":
                excess = tau - tau_sat
                z = z + dt * (e + rotate(psi, excess @ self.Ki_inv.T) / self.tracking_time)
            else:  # conditional integration: hold z while any DOF is saturated
                free = np.all(tau == tau_sat, axis=1)
                z = z + dt * e * free[:, None]
        new = np.empty_like(st)
        new[:, 0:18] = ref_state
        # filter prediction, aided by the desired acceleration (removes the alpha-beta lag of
        # 2 zeta_f / omega_f * acceleration on accelerating references)
        new[:, 18:21] = eta_hat + dt * eta_hat_dot + (0.5 * dt * dt) * eta_d_ddot
        new[:, 21:24] = eta_hat_dot + dt * eta_d_ddot
        new[:, 24:27] = z
        return tau_sat, new

    # --- analysis --------------------------------------------------------------------------------
    def closed_loop_matrix(self, psi0: float) -> np.ndarray:
        """Discrete closed-loop matrix (15, 15) of the design linearised at heading ``psi0`` [rad].

        States ``[eta, nu, eta_hat_prior, eta_hat_dot_prior, z]``; ZOH plant
        ``eta_dot = J(psi0) nu, nu_dot = A1 eta + A2 nu + B tau``; no saturation, constant set-point
        at the origin (so the reference model and feedforward drop out). Stable iff every
        eigenvalue is inside the unit circle. Uses ``self.vessel`` as the plant.
        """
        v, dt = self.vessel, self.dt
        J0 = rotation_matrix(psi0)
        A = np.block([[np.zeros((3, 3)), J0], [v.A1, v.A2]])
        Bc = np.vstack([np.zeros((3, 3)), v.B])
        Ad, Bd = discretize_zoh(A, Bc, dt)
        I3, Z3 = np.eye(3), np.zeros((3, 3))
        C = np.hstack([I3, Z3])  # eta from the plant state
        # posterior estimates as linear maps of the 15-state [x(6), xp(3), vp(3), z(3)]
        n = 15
        X = np.zeros((6, n))
        X[:, :6] = np.eye(6)
        Xp = np.zeros((3, n))
        Xp[:, 6:9] = I3
        Vp = np.zeros((3, n))
        Vp[:, 9:12] = I3
        Zs = np.zeros((3, n))
        Zs[:, 12:15] = I3
        innov = C @ X - Xp
        eta_hat = Xp + self.alpha * innov
        eta_hat_dot = Vp + (self.beta / dt) * innov
        tau = -self.Kp @ J0.T @ eta_hat - self.Kd @ J0.T @ eta_hat_dot
        if self.omega_i > 0.0:
            tau = tau - self.Ki @ J0.T @ Zs
        Phi = np.zeros((n, n))
        Phi[:6] = Ad @ X + Bd @ tau
        Phi[6:9] = eta_hat + dt * eta_hat_dot
        Phi[9:12] = eta_hat_dot
        Phi[12:15] = Zs + dt * eta_hat if self.omega_i > 0.0 else np.zeros((3, n))
        return Phi


__all__ = [
    "PIDPolicy",
    "ReferenceModel",
    "alpha_beta_gains",
    "config_value",
    "default_reference_limits",
    "discretize_zoh",
    "prepare_batch",
    "reference_feedforward",
    "rotate",
    "rotate_T",
    "rotation_matrix",
    "split_observation",
    "unwrap_near",
    "wrap_to_pi",
]
