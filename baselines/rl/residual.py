"""Residual policies: the paper's controller plus a learned, bounded correction.

Residual policy learning (Silver et al. 2018, *Residual Policy Learning*; Johannink et al. 2019, *Residual
Reinforcement Learning for Robot Control*): the applied action is the base controller's action plus a scaled
network output,

    a_k = clip(a_base,k + s * clip(a_net,k, -1, 1), -1, 1)      [-] (normalised thrust, tau = a * tau_max)

with ``a_base`` the reference policy (:class:`baselines.reference.ReferencePolicy`: the paper's observer (10)-(11)
and backstepping law (28)-(50), configs/reference_paper.toml) and ``s`` the ``residual_scale`` (0.3: the network
can move each thrust axis by at most 30 % of its limit). A network that outputs zero is the reference policy
exactly; learning has to earn every difference. The base's observer is fed the thrust actually applied (its
``TAU_PREV`` slot is overwritten with ``a_k tau_max``), so the certainty-equivalence model stays consistent.

Features: the inner pipeline's (any observation variant of :mod:`baselines.rl.policy`) followed by ``a_base``
(3): the network sees what the law is about to do. State per row: ``[inner state | base state (21) | a_base (3)]``
(float64).

The base runs with the set-point filter or on the observed trajectory as the env's reference (``config.reference``
"setpoint" / "trajectory", like the benchmark's reference policy); training episodes of a randomised VecEnv say
which in their context column ``trajectory`` (:data:`baselines.rl.randomization.CONTEXT`); without that column
the env config given at construction decides.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from baselines import extended
from baselines.design_check import DesignWarning
from baselines.reference import ReferencePolicy
from baselines.reference_loop import STATE_SIZE as BASE_STATE_SIZE
from baselines.reference_loop import TAU_PREV
from baselines.rl.features import restart_rows
from baselines.rl.randomization import CONTEXT, context, follows_trajectory, observation_version_of
from dp_gym.envs.observation import OBS_DIM, VERSIONS
from dp_gym.estimators.passive import PassiveObserverConfig, wave_frequency_from_env

RESIDUAL_BASES = ("none", "reference", "extended")
"""Allowed ``residual`` values: ``none`` (the network's action is applied), ``reference`` (this module) or
``extended`` (the same over :class:`baselines.extended.ExtendedReferencePolicy`; RL v3, issue 27)."""
TRAJECTORY_COLUMN = OBS_DIM + CONTEXT.index("trajectory")
"""The column of the ``trajectory`` context flag in the randomised training VecEnv of a ``-v0`` observation
(any version: :func:`baselines.rl.randomization.context`)."""


def check_residual(base: str, scale: float) -> None:
    """Refuse a residual spec by name (``residual`` in :data:`RESIDUAL_BASES`, ``residual_scale`` in (0, 2])."""
    if base not in RESIDUAL_BASES:
        raise ValueError(f"residual must be one of {list(RESIDUAL_BASES)}, got {base!r}")
    s = float(scale)
    if not np.isfinite(s) or not 0.0 < s <= 2.0:
        raise ValueError(f"residual_scale must be in (0, 2], got {scale!r}")


class ResidualPipeline:
    """``inner`` features + the reference policy's action; :meth:`command` composes the applied action."""

    def __init__(self, inner: Any, vessel: Any, dt: float, scale: float, env_config: Any = None,
                 base: str = "reference") -> None:
        self.inner = inner
        self.scale = float(scale)
        self.tau_max = np.asarray(vessel.tau_max, dtype=np.float64)
        with warnings.catch_warnings():  # the reference's design report: the benchmark's reference prints it
            warnings.simplefilter("ignore", DesignWarning)
            self.bases = {mode: ReferencePolicy(vessel, self.tau_max, dt, reference_mode=mode)
                          for mode in ("setpoint", "trajectory")}
        base_size, self.tau_prev = BASE_STATE_SIZE, TAU_PREV
        if base == "extended":  # RL v3 (issue 27): the extended policy as the base, as ExtendedReferencePolicy.from_env

            obs_cfg = PassiveObserverConfig(w0=wave_frequency_from_env(env_config)) if env_config is not None else None
            self.bases = {m: extended.ExtendedReferencePolicy(p, obs_cfg) for m, p in self.bases.items()}
            base_size, self.tau_prev = extended.STATE_SIZE, extended.TAU_PREV
        self.default_trajectory = env_config is not None and follows_trajectory(env_config)
        self.P = int(inner.state_size)
        self.B = slice(self.P, self.P + base_size)
        self.A = slice(self.B.stop, self.B.stop + 3)
        self.state_size = self.A.stop
        self.feature_dim = int(inner.feature_dim) + 3

    def _trajectory_rows(self, obs: np.ndarray) -> np.ndarray:
        col = context(obs, "trajectory")  # a randomised training VecEnv's context column
        if col is not None:
            return col > 0.5
        return np.full(obs.shape[0], self.default_trajectory)

    def _base(self, obs: np.ndarray, base_state: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The base policy's action and state on the observation's own version (a ``-v1`` / ``-v2`` observation
        carries the DGPS fix flag: the base dead-reckons in an outage as the benchmark's policy does)."""
        n = obs.shape[0]
        a = np.empty((n, 3))
        st = np.empty((n, self.B.stop - self.B.start))
        traj = self._trajectory_rows(obs)
        version = observation_version_of(obs)
        width = VERSIONS[version].dim
        for mode, rows in (("setpoint", ~traj), ("trajectory", traj)):
            if rows.all():  # one mode for every row (an evaluation env, or no tracking rows): no row gathering
                self.bases[mode].observation_version = version
                a, st = self.bases[mode].predict(obs[:, :width], base_state, start)
                return np.asarray(a, dtype=np.float64), st
            if rows.any():
                self.bases[mode].observation_version = version
                a[rows], st[rows] = self.bases[mode].predict(obs[rows, :width], base_state[rows], start[rows])
        return a, st

    def initial_state(self, obs: np.ndarray) -> np.ndarray:
        """Rows at rest for episodes starting at ``obs``: the inner pipeline's and the base policy's initial states
        (the base action slot is filled by :meth:`observe`)."""
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        base = self.bases["setpoint"].initial_state(obs[:, :OBS_DIM])  # the same for both reference modes
        return np.concatenate([self.inner.initial_state(obs), base, np.zeros((obs.shape[0], 3))], axis=1)

    def observe(self, obs: np.ndarray, state: np.ndarray | None,
                episode_start: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Features (N, feature_dim) float32 and the new state (the base policy has acted on ``obs``)."""
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        st_in, start = restart_rows(self, obs, state, episode_start)
        feats, inner_st = self.inner.observe(obs, st_in[:, : self.P], start)
        a_base, base_st = self._base(obs, st_in[:, self.B], start)
        st = np.concatenate([inner_st, base_st, a_base], axis=1)
        return np.concatenate([feats, a_base.astype(np.float32)], axis=1), st

    def command(self, state: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The applied action ``clip(a_base + s clip(a_net, -1, 1), -1, 1)`` (N, 3) float32."""
        a_net = np.clip(np.asarray(actions, dtype=np.float64).reshape(-1, 3), -1.0, 1.0)
        return np.clip(np.asarray(state)[:, self.A] + self.scale * a_net, -1.0, 1.0).astype(np.float32)

    def act(self, state: np.ndarray, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Record the applied action (:meth:`command` of the network's ``actions``) in the base observer's
        thrust slot and advance the inner pipeline with it."""
        return self.act_applied(state, obs, self.command(np.asarray(state), actions))

    def act_applied(self, state: np.ndarray, obs: np.ndarray, applied: np.ndarray) -> np.ndarray:
        """:meth:`act` for an ``applied`` action (N, 3) given directly (whoever chose it: a DAgger learner drives
        the env while this pipeline's base labels the steps, ``baselines.rl.clone``)."""
        st = np.array(state, dtype=np.float64)
        applied = np.clip(np.asarray(applied, dtype=np.float64).reshape(-1, 3), -1.0, 1.0)
        st[:, self.B.start + self.tau_prev.start : self.B.start + self.tau_prev.stop] = applied * self.tau_max
        st[:, : self.P] = self.inner.act(st[:, : self.P], obs, applied)
        return st


__all__ = ["RESIDUAL_BASES", "TRAJECTORY_COLUMN", "ResidualPipeline", "check_residual"]
