"""Environments for training and in-training evaluation, built from a resolved recipe (:mod:`baselines.rl.recipe`).

:func:`make_train_env` is the one place a training env is assembled from the recipe dict; evaluation
(:func:`evaluate`) runs deterministic episodes on seeds disjoint from training and from the benchmark.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

EVAL_SEED_BASE = 900_000


def eval_seeds(hp: Mapping[str, Any]) -> list[int]:
    """The in-training evaluation seeds: ``EVAL_SEED_BASE + i`` for ``i < n_eval_episodes``."""
    return [EVAL_SEED_BASE + i for i in range(int(hp["n_eval_episodes"]))]


def env_config(env_id: str, env_kwargs: Mapping[str, Any] | None) -> Any:
    """The :class:`~dp_gym.envs.config.DPEnvConfig` of ``env_id`` with the recipe's ``env_kwargs`` applied."""
    import gymnasium as gym

    import dp_gym  # noqa: F401  (registers the ids)
    from dp_gym.envs.config import DPEnvConfig

    return DPEnvConfig.from_dict({**gym.spec(env_id).kwargs, **dict(env_kwargs or {})})


def episode_steps(env_id: str, hp: Mapping[str, Any]) -> int:
    """Length of an in-training evaluation episode [steps]."""
    import gymnasium as gym

    import dp_gym  # noqa: F401

    return int(hp.get("eval_max_episode_steps") or hp["max_episode_steps"] or gym.spec(env_id).max_episode_steps)


def make_train_env(env_id: str, hp: Mapping[str, Any], seed: int, norm_path: Path | None = None) -> Any:
    """``VecNormalize(PipelineVecEnv(VecMonitor(DPSB3VecEnv)))`` from the recipe ``hp``, seeded with ``seed``
    (sub-env i: seed + i); ``norm_path`` restores saved normalisation statistics (resume)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from baselines.rl.policy import PipelineVecEnv, make_pipeline, spec_from_hyperparams
    from baselines.rl.randomization import make_randomized_env
    from dp_gym.sb3 import DPSB3VecEnv

    base = make_randomized_env(env_id, hp) or DPSB3VecEnv(  # the recipe's randomization block, if any
        hp["n_envs"], env_id=env_id, config=dict(hp["env_kwargs"] or {}), max_episode_steps=hp["max_episode_steps"],
        with_info=False)
    spec = spec_from_hyperparams(hp)
    pipeline = make_pipeline(spec, base.vessel, base.dt, base.config)
    venv = PipelineVecEnv(VecMonitor(base), pipeline, hp["action_rate_penalty"])
    venv.seed(seed)
    if norm_path is not None and norm_path.exists():
        venv = VecNormalize.load(str(norm_path), venv)
        venv.training = True
    elif hp["normalize"]:
        nkw = dict(hp["normalize"]) if isinstance(hp["normalize"], dict) else {}
        nkw.setdefault("gamma", float(hp.get("gamma", 0.99)))
        venv = VecNormalize(venv, **nkw)
    return venv


def find_vecnormalize(venv: Any) -> Any:
    """The ``VecNormalize`` layer of a wrapped vec env, or None."""
    from stable_baselines3.common.vec_env import VecNormalize

    v = venv
    while v is not None:
        if isinstance(v, VecNormalize):
            return v
        v = getattr(v, "venv", None)
    return None


def evaluate(predictor: Any, env_id: str, hp: Mapping[str, Any], seeds: Sequence[int],
             n_steps: int | None = None) -> np.ndarray:
    """Undiscounted return of one deterministic episode per seed (all in one batch; ends at termination or
    ``n_steps``). ``predictor`` has SB3's ``predict(obs, state, episode_start, deterministic)`` on raw obs."""
    from dp_gym.envs.vector import DPVectorEnv

    cfg = env_config(env_id, hp["env_kwargs"])
    limit = n_steps or episode_steps(env_id, hp)
    env = DPVectorEnv(len(seeds), config=cfg, with_info=False)
    obs, _ = env.reset(seed=[int(s) for s in seeds])
    ret = np.zeros(len(seeds))
    alive = np.ones(len(seeds), bool)
    state, start = None, np.ones(len(seeds), bool)
    for _ in range(int(limit)):
        a, state = predictor.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(len(seeds), bool)
        obs, r, term, _, _ = env.step(np.where(alive[:, None], a, 0.0).astype(np.float32))
        ret += np.where(alive, r, 0.0)
        alive &= ~term
        if not alive.any():
            break
    env.close()
    return ret


def eval_anchors(env_id: str, hp: Mapping[str, Any]) -> dict[str, float]:
    """Mean in-training evaluation return of the reference and zero-thrust controllers (for the curve)."""
    from baselines.reference import ReferencePolicy
    from baselines.zero import ZeroThrustPolicy
    from dp_gym.envs.vector import DPVectorEnv

    seeds = eval_seeds(hp)
    ref = ReferencePolicy.from_env(DPVectorEnv(1, config=env_config(env_id, hp["env_kwargs"])))
    return {"reference": float(evaluate(ref, env_id, hp, seeds).mean()),
            "zero": float(evaluate(ZeroThrustPolicy(), env_id, hp, seeds).mean())}


__all__ = ["EVAL_SEED_BASE", "env_config", "episode_steps", "eval_anchors", "eval_seeds", "evaluate",
           "find_vecnormalize", "make_train_env"]
