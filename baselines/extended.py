"""Extended reference policy: passive observer (waves + bias) + the paper's backstepping law with bias feedforward.

Beyond Fossen & Grøvlen (1998), who note that "extensions to wave filtering and bias state estimation also must be
made": the observer is the passive nonlinear observer of Fossen & Strand (1999) (:mod:`dp_gym.estimators.passive`),
and the control law is the paper's vectorial observer backstepping (28)-(50) (:mod:`baselines.backstepping`, the
same design values as :class:`baselines.reference.ReferencePolicy`) with the estimated bias entering the model::

    nu_dot = A1 eta + A2 nu + B tau + B J^T(y) b                  (7) + the bias of (FS-4)
    phi_b  = phi (44) + J(y) B J^T(y) b_hat                        (44) with the bias term
    tau    = -B^-1 J^T(y) (phi_b + C2 z2 + D2 z2 + z1)             (45)
           = tau_paper - J^T(y) b_hat                              (feedforward cancellation of the bias)

fed with the wave-filtered estimates ``eta_hat``, ``nu_hat`` of (FS-2), (FS-4) (Bis inside the law, SI outside, as
in the reference policy). With ``b_hat -> b`` the closed loop is the paper's, so a constant current or wind force no
longer leaves a position offset (the paper's law does: with no integral action its steady state needs ``z1 != 0``).

Protocol: SB3's ``predict(obs, state=None, episode_start=None, deterministic=True)``, batched over N envs, the
observer and reference-model state carried in ``state`` (N, 30)::

    state[:, 0:15]   passive-observer state [xi_1, xi_2, eta_hat, b_hat, nu_hat] (see dp_gym.estimators.passive) SI
    state[:, 15:18]  the last call's measurement y = [x, y, psi]                 [m, m, rad] (psi continuous)
    state[:, 18:21]  the force applied after the last call                       [N, N, N m]
    state[:, 21:30]  reference-model state [eta_d, eta_d_dot, eta_d_ddot]        SI

Rows where ``episode_start`` is True (all rows when ``state`` is None) restart from the observation: ``eta_hat = y``,
``nu_hat = b_hat = xi = 0``, the reference model at rest at ``y``. One call follows the reference policy's timing:
the observer is propagated ``t_{k-1} -> t_k`` with ``tau_{k-1}`` and the midpoint measurement held, the reference is
the reference policy's (the limited 3rd-order model on set-points, the observed trajectory otherwise), and
``a = clip(tau / tau_max, -1, 1)`` (or ``"scale"``, from the reference config).

Observer tuning (:class:`dp_gym.estimators.passive.PassiveObserverConfig`): the wave peak frequency ``w0`` is
``2 pi / wave_period`` when the env has waves, otherwise the observer is a pure bias observer (no wave states).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from baselines.reference import ReferenceConfig, ReferencePolicy
from baselines.reference_models import STATE_DIM as REF_DIM
from baselines.reference_models import init_state
from dp_gym.envs.observation import split
from dp_gym.estimators.passive import (
    PassiveObserver,
    PassiveObserverConfig,
    PassiveObserverGains,
    wave_frequency_from_env,
)
from dp_gym.policy import BatchedPolicy, PredictArgs, env_attr, rotate_T
from dp_gym.vessel import Vessel

EST = slice(0, PassiveObserver.state_size)  # the passive observer's state [x_hat (15), y_prev (3)]
Y_PREV = slice(15, 18)
TAU_PREV = slice(18, 21)
REF = slice(21, 21 + REF_DIM)
STATE_SIZE = 21 + REF_DIM


class ExtendedReferencePolicy(BatchedPolicy):
    """Passive observer + backstepping with bias feedforward as an SB3-style policy (see module doc).

    Args:
        paper: the paper-literal :class:`baselines.reference.ReferencePolicy` that supplies the vessel model
            (certainty equivalence), thrust limits, control step, reference mode, the law (45), its design
            check and the reference model.
        observer: :class:`PassiveObserverConfig` (default: no wave filter; :meth:`from_env` sets ``w0``).
        bias_feedforward: subtract ``J^T b_hat`` from the paper's tau (default True; False gives the paper's law
            on the passive observer's estimates, for ablation).
    """

    state_size = STATE_SIZE
    accepts_extra = True

    def __init__(
        self, paper: ReferencePolicy, observer: PassiveObserverConfig | None = None, bias_feedforward: bool = True
    ) -> None:
        self.paper = paper
        self.config = paper.config
        self.vessel = paper.vessel
        self.tau_max = paper.tau_max
        self.dt = paper.dt
        self.reference_mode = paper.reference_mode
        self.controller = paper.controller
        self.reference = paper.reference
        self.observer_config = observer or PassiveObserverConfig()
        self.observer = PassiveObserver(self.vessel, self.observer_config, self.dt)
        self.obs_gains: PassiveObserverGains = self.observer.gains
        self.bias_feedforward = bool(bias_feedforward)
        self.last_tau_command: np.ndarray | None = None  # (N, 3) unsaturated tau of the last call [N, N, N m]

    @classmethod
    def from_env(
        cls,
        env: Any,
        vessel: Vessel | None = None,
        config: ReferenceConfig | None = None,
        observer: PassiveObserverConfig | None = None,
        bias_feedforward: bool = True,
    ) -> ExtendedReferencePolicy:
        """Build from a dp_gym env (or a VecEnv): :meth:`ReferencePolicy.from_env` (its vessel unless given, dt,
        thrust limits, reference type) and the wave peak frequency (``w0 = 2 pi / wave_period`` if
        ``wave_height > 0``; overrides ``observer.w0``)."""
        w0 = wave_frequency_from_env(env_attr(env, "config"))
        obs_cfg = dataclasses.replace(observer or PassiveObserverConfig(), w0=w0)
        return cls(ReferencePolicy.from_env(env, vessel, config), obs_cfg, bias_feedforward)

    def initial_state(self, obs: np.ndarray) -> np.ndarray:
        """State (N, 30) for episodes starting at observation ``obs`` (N, >=14)."""
        y = split(obs, extra=True).y
        st = np.zeros((y.shape[0], STATE_SIZE))
        st[:, EST] = self.observer.initial_state(y)
        st[:, REF] = init_state(y)
        return st

    @staticmethod
    def estimate(state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(eta_hat [m, m, rad], nu_hat [m/s, m/s, rad/s])``, each (N, 3), from a policy state (N, 30)."""
        return PassiveObserver.estimate(np.atleast_2d(state)[:, EST])

    @staticmethod
    def bias_estimate(state: np.ndarray) -> np.ndarray:
        """Earth-frame bias estimate ``b_hat`` [N, N, N m] (N, 3) from a policy state."""
        return PassiveObserver.bias_estimate(np.atleast_2d(state)[:, EST])

    @staticmethod
    def wave_estimate(state: np.ndarray) -> np.ndarray:
        """Estimated wave-frequency motion ``C_w xi_hat`` [m, m, rad] (N, 3) from a policy state."""
        return PassiveObserver.wave_estimate(np.atleast_2d(state)[:, EST])

    def act(self, args: PredictArgs) -> tuple[np.ndarray, np.ndarray]:
        obs, y = args.obs, args.fields.y
        if args.state is None:
            st = self.initial_state(obs)
        else:
            st = args.state
            # (FS-1)-(FS-5): t_{k-1} -> t_k with tau_{k-1} and the midpoint measurement held
            st[:, EST] = self.observer.step(st[:, EST], y, st[:, TAU_PREV])
            if args.start.any():
                st[args.start] = self.initial_state(obs[args.start])
        eta_hat, nu_hat = self.observer.estimate(st[:, EST])
        b_hat = self.observer.bias_estimate(st[:, EST])
        y = st[:, Y_PREV]  # y_k, its heading unwrapped against psi_hat

        eta_d, eta_d_dot, eta_d_ddot, ref_next = self.paper.reference_signals(obs, eta_hat[:, 2], st[:, REF])

        x_hat = np.concatenate([eta_hat, nu_hat], axis=1)
        tau_cmd = self.controller.tau(x_hat, y, eta_d, eta_d_dot, eta_d_ddot)  # (45)
        if self.bias_feedforward:
            tau_cmd = tau_cmd - rotate_T(y[:, 2], b_hat)  # tau_paper - J^T(y) b_hat
        self.last_tau_command = tau_cmd
        a, tau_applied = self.paper.saturate(tau_cmd)
        new_state = np.empty_like(st)
        new_state[:, EST] = st[:, EST]
        new_state[:, TAU_PREV] = tau_applied
        new_state[:, REF] = ref_next
        return a, new_state


__all__ = ["STATE_SIZE", "ExtendedReferencePolicy"]
