"""Domain randomisation for training: the recipes' ``randomization:`` block is the env's randomisation spec.

A recipe (``configs/rl/*.yml``) may carry a ``randomization:`` block: it is a
:mod:`dp_gym.envs.randomization` spec (:func:`parse_randomization` checks it key by key; unknown keys and bad
ranges are refused by name; the keys and what a draw covers are documented there). Training runs on
:class:`RandomizedVecEnv`: the native SB3 adapter :class:`dp_gym.sb3.DPSB3VecEnv` with that spec (every row
draws its own configuration at its own reset inside the compiled vector env; nothing is rebuilt per episode),
plus :data:`CONTEXT_DIM` observation columns of per-episode constants the operator knows and a model-based
observer is designed with (the wave peak frequency ``w0 = 2 pi / T_p`` [rad/s], 0 without waves: the extended
baseline reads it from the env config too; whether the reference is a trajectory, which the residual's base
controller needs as the benchmark's reference policy reads it from the env config: :data:`CONTEXT`). Feature
pipelines (:mod:`baselines.rl.features`) read them from the observation when present, else from the env config.

The vessel is **not** randomised: one policy per vessel (the env id's); see :mod:`dp_gym.envs.randomization`.

Seeds: :meth:`RandomizedVecEnv.seed` seeds row ``i`` with ``seed + i`` (SB3's convention); every draw of a row
comes from its generator; the per-episode env seed lies in ``[0, TRAIN_SEED_LIMIT)``, below the in-training
evaluation seeds (900 000 +) and the benchmark's evaluation seeds (1 000 000 +).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

import dp_gym  # noqa: F401  (registers the ids gym.spec reads)
from baselines.rl.reward import wrap_reward
from dp_gym.envs.config import DPEnvConfig
from dp_gym.envs.observation import VERSIONS, Field, ObsVersion, split
from dp_gym.envs.randomization import (
    EPISODE_SEED_LIMIT,
    REFERENCE_KINDS,
    Randomization,
    RandomizationError,
    parse_randomization,
)
from dp_gym.policy import fix_mask

TRAIN_SEED_LIMIT = EPISODE_SEED_LIMIT
"""Per-episode env seeds are drawn from ``[0, TRAIN_SEED_LIMIT)`` (disjoint from every evaluation seed)."""
CONTEXT_FIELDS: tuple[Field, ...] = (
    Field("w0", 1, (10.0,), "rad/s", "wave peak frequency 2 pi / T_p of the episode (0: no waves)", decode="scalar"),
    Field("trajectory", 1, (1.0,), "-", "1 when the episode's reference is followed as a trajectory (the env's "
          "trajectory, or its rate-limited path: reference='path'), else 0", decode="flag"),
)


def observation_layout(version: str = "v0") -> ObsVersion:
    """The layout :class:`RandomizedVecEnv` returns on an env of observation ``version``: the env's observation
    extended by the context columns (:data:`CONTEXT_FIELDS`; to a consumer of ``version`` they are extra columns)."""
    return VERSIONS[version].extend(f"{version}+rl_context", CONTEXT_FIELDS)


OBSERVATION: ObsVersion = observation_layout("v0")
"""The layout of a ``-v0`` / ``-v1`` id's randomised env (the ``-v2`` ids: :func:`observation_layout` ``("v1")``)."""
CONTEXT = tuple(f.name for f in CONTEXT_FIELDS)
"""Names of the context columns, in order: ``w0`` (wave peak frequency [rad/s], 0: none), ``trajectory`` (1.0
when the episode's reference is followed as a trajectory: the env's trajectory or its path, else 0.0)."""
CONTEXT_DIM = OBSERVATION.dim - VERSIONS["v0"].dim
BASE_DIM = VERSIONS["v0"].dim
CONTEXT_WIDTHS: frozenset[int] = frozenset(v.dim + CONTEXT_DIM for v in VERSIONS.values())
"""Observation widths that carry the context columns (last :data:`CONTEXT_DIM` columns); no version's own width."""
assert not CONTEXT_WIDTHS & {v.dim for v in VERSIONS.values()}, "a context width equals an observation version's"


def context(obs: np.ndarray, name: str) -> np.ndarray | None:
    """The context column ``name`` of observations ``obs`` (N, D) of a randomised training env, None when ``obs``
    has no context columns (an evaluation env: its width is an observation version's)."""
    if obs.shape[1] not in CONTEXT_WIDTHS:
        return None
    return obs[:, obs.shape[1] - CONTEXT_DIM + CONTEXT.index(name)]


def observation_version_of(obs: np.ndarray) -> str:
    """The observation version of ``obs`` (N, D): an evaluation env's (its width is a version's) or a randomised
    training env's (a version's width plus the context columns). Refuses any other width by name."""
    width = obs.shape[1] - (CONTEXT_DIM if obs.shape[1] in CONTEXT_WIDTHS else 0)
    for name, v in VERSIONS.items():
        if v.dim == width:
            return name
    raise ValueError(f"observation of width {obs.shape[1]} is no observation version's "
                     f"({ {k: v.dim for k, v in VERSIONS.items()} }) nor one with the {CONTEXT_DIM} context columns")


def fix_valid(obs: np.ndarray) -> np.ndarray:
    """(N,) bool: rows of ``obs`` (an evaluation or a training layout) with a valid DGPS fix; all True for a
    ``-v0`` observation, which has no flag (:func:`dp_gym.policy.fix_mask`)."""
    version = observation_version_of(obs)
    return fix_mask(split(obs[:, : VERSIONS[version].dim], version=version))


def follows_trajectory(cfg: Any) -> bool:
    """Whether a base controller follows an env config's reference as a trajectory (``trajectory`` or ``path``;
    the benchmark's reference policy does the same, :meth:`baselines.reference.ReferencePolicy.from_env`)."""
    return str(getattr(cfg, "reference", "")) in ("trajectory", "path")


# --- the VecEnv -------------------------------------------------------------------------------------


def _vec_env_base() -> type:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    return VecEnv


def wave_frequency(cfg: Any) -> float:
    """The context value ``w0`` [rad/s] of an env config (0 without waves)."""
    return 2.0 * math.pi / float(cfg.wave_period) if float(cfg.wave_height) > 0 else 0.0


class RandomizedVecEnv(_vec_env_base()):  # type: ignore[misc]
    """SB3 ``VecEnv``: the native adapter with the randomisation spec, plus the context columns (module doc).

    Args:
        num_envs: number of rows.
        base: the base :class:`~dp_gym.envs.config.DPEnvConfig` (env id's kwargs + the recipe's ``env_kwargs``).
        randomization: the parsed block.
        max_episode_steps: episode length [steps] (every episode; also bounds the set-point schedules).

    Observations: (N, BASE_DIM + CONTEXT_DIM) float32 (the env's observation and the context columns). ``get_attr``
    gives the *base* config's ``vessel``, ``dt`` and ``config`` (the policy's nominal model) once per index;
    ``episode_configs`` each row's current episode configuration.
    """

    def __init__(self, num_envs: int, base: Any, randomization: Randomization, max_episode_steps: int,
                 observation: str = "v0") -> None:
        from dp_gym.sb3 import DPSB3VecEnv  # optional: dp_gym.sb3 imports stable_baselines3 (the rl extra)

        self.base = base
        self.randomization = randomization
        self.max_episode_steps = int(max_episode_steps)
        self.duration = self.max_episode_steps * float(base.dt)
        self.vessel, self.dt, self.config = base.vessel, float(base.dt), base
        self.render_mode = None
        self.venv = DPSB3VecEnv(int(num_envs), config=base, max_episode_steps=self.max_episode_steps,
                                with_info=False, randomization=randomization, observation=observation)
        self.adapter = self.venv  # the native adapter (self.venv may become a reward wrapper over it: with_reward)
        self.layout = observation_layout(observation)
        obs_space = spaces.Box(-np.inf, np.inf, shape=(self.layout.dim,), dtype=np.float32)
        super().__init__(int(num_envs), obs_space, self.venv.action_space)
        self._ctx = np.zeros((self.num_envs, CONTEXT_DIM), np.float32)
        self._actions: np.ndarray | None = None

    @property
    def episode_configs(self) -> list[Any]:
        """The current episode's config per row."""
        return self.adapter.venv.row_configs

    def _update_context(self, rows: Any) -> None:
        cfgs = self.adapter.venv.row_configs
        for i in rows:
            self._ctx[i, CONTEXT.index("w0")] = wave_frequency(cfgs[i])
            self._ctx[i, CONTEXT.index("trajectory")] = float(follows_trajectory(cfgs[i]))

    def with_reward(self, reward: str, reward_kwargs: Mapping[str, Any] | None = None) -> RandomizedVecEnv:
        """This env with the recipe's reward (:func:`baselines.rl.reward.wrap_reward`) applied to the native adapter
        inside it (the reward reads the adapter's actions and batched info; the context columns stay outside)."""
        self.venv = wrap_reward(self.adapter, reward, reward_kwargs)
        return self

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the rows' generators (row ``i``: ``seed + i``) for the next :meth:`reset`."""
        return self.venv.seed(seed)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._update_context(range(self.num_envs))
        return np.concatenate([obs, self._ctx], axis=1).astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, 3)  # the last ones sent
        self.venv.step_async(self._actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rew, dones, infos = self.venv.step_wait()
        ended = np.flatnonzero(dones)
        for i in ended:  # the ended episode's context, then the new one's
            infos[i]["terminal_observation"] = np.concatenate([infos[i]["terminal_observation"], self._ctx[i]])
        self._update_context(ended)
        return np.concatenate([obs, self._ctx], axis=1).astype(np.float32), rew, dones, infos

    def close(self) -> None:
        self.venv.close()

    # --- VecEnv attribute protocol ---------------------------------------------------------------
    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        return [getattr(self, method_name)(*args, **kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._indices(indices)]


def make_randomized_env(env_id: str, hp: Mapping[str, Any]) -> RandomizedVecEnv | None:
    """The training VecEnv for a resolved recipe with a ``randomization`` block (None without one): the id's
    kwargs (its observation version too) with the recipe's ``env_kwargs`` on top."""
    from dp_gym.sb3 import _spec_kwargs  # optional: SB3 (the adapter)

    rnd = parse_randomization(hp.get("randomization"))
    if rnd is None:
        return None
    limit, kwargs, env_kw = _spec_kwargs(env_id)
    over = dict(hp.get("env_kwargs") or {})
    observation = str(over.pop("observation", env_kw.get("observation", "v0")))
    base = DPEnvConfig.from_dict({**kwargs, **over})
    steps = hp.get("max_episode_steps") or limit
    return RandomizedVecEnv(int(hp["n_envs"]), base, rnd, int(steps), observation)


__all__ = ["BASE_DIM", "CONTEXT", "CONTEXT_DIM", "CONTEXT_FIELDS", "CONTEXT_WIDTHS", "context", "fix_valid",
           "follows_trajectory", "observation_version_of",
           "observation_layout", "OBSERVATION", "REFERENCE_KINDS", "TRAIN_SEED_LIMIT",
           "RandomizationError", "RandomizedVecEnv",
           "Randomization", "make_randomized_env", "parse_randomization", "wave_frequency"]
