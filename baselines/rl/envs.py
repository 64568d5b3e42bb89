"""Environments for training and in-training evaluation, built from a resolved recipe (:mod:`baselines.rl.recipe`).

:func:`make_train_env` is the one place a training env is assembled from the recipe dict; evaluation
(:func:`evaluate`) runs deterministic episodes on seeds disjoint from training and from the benchmark.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import dp_gym  # noqa: F401
from baselines.reference import ReferencePolicy
from baselines.zero import ZeroThrustPolicy
from dp_gym.benchmark.episodes import run_batch
from dp_gym.benchmark.policies import POLICY_LOADERS, PolicySpec, register_policy_loader
from dp_gym.benchmark.report import add_scores
from dp_gym.benchmark.scenarios import SUITES, V2_SUITE, get_scenario
from dp_gym.envs.config import DPEnvConfig
from dp_gym.envs.vector import DPVectorEnv

EVAL_SEED_BASE = 900_000


def eval_seeds(hp: Mapping[str, Any]) -> list[int]:
    """The in-training evaluation seeds: ``EVAL_SEED_BASE + i`` for ``i < n_eval_episodes``."""
    return [EVAL_SEED_BASE + i for i in range(int(hp["n_eval_episodes"]))]


def env_config(env_id: str, env_kwargs: Mapping[str, Any] | None) -> Any:
    """The :class:`~dp_gym.envs.config.DPEnvConfig` of ``env_id`` with the recipe's ``env_kwargs`` applied (the
    id's native-env arguments, such as the ``observation`` of the ``-v1`` / ``-v2`` ids, are not config fields)."""
    from dp_gym.sb3 import ENV_ARGS, _spec_kwargs  # optional: the rl extra (stable_baselines3)

    _, kwargs, _ = _spec_kwargs(env_id)
    return DPEnvConfig.from_dict({**kwargs, **{k: v for k, v in dict(env_kwargs or {}).items() if k not in ENV_ARGS}})


def episode_steps(env_id: str, hp: Mapping[str, Any]) -> int:
    """Length of an in-training evaluation episode [steps]."""
    import gymnasium as gym

    return int(hp.get("eval_max_episode_steps") or hp["max_episode_steps"] or gym.spec(env_id).max_episode_steps)


def make_train_env(env_id: str, hp: Mapping[str, Any], seed: int, norm_path: Path | None = None) -> Any:
    """``VecNormalize(PipelineVecEnv(VecMonitor(DPSB3VecEnv)))`` from the recipe ``hp``, seeded with ``seed``
    (sub-env i: seed + i); ``norm_path`` restores saved normalisation statistics (resume)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from baselines.rl.policy import (  # optional: the rl extra (stable_baselines3)
        PipelineVecEnv,
        make_pipeline,
        spec_from_hyperparams,
    )
    from baselines.rl.randomization import (  # optional: the rl extra (stable_baselines3)
        RandomizedVecEnv,
        make_randomized_env,
    )
    from baselines.rl.reward import wrap_reward  # optional: the rl extra (stable_baselines3)
    from dp_gym.sb3 import DPSB3VecEnv  # optional: the rl extra (stable_baselines3)

    base = make_randomized_env(env_id, hp) or DPSB3VecEnv(  # the recipe's randomization block, if any
        hp["n_envs"], env_id=env_id, config=dict(hp["env_kwargs"] or {}), max_episode_steps=hp["max_episode_steps"],
        with_info=False)
    spec = spec_from_hyperparams(hp)
    pipeline = make_pipeline(spec, base.vessel, base.dt, base.config)
    reward, reward_kwargs = hp.get("reward", "env"), hp.get("reward_kwargs")  # on the commanded thrust
    rewarded = (base.with_reward(reward, reward_kwargs) if isinstance(base, RandomizedVecEnv)
                else wrap_reward(base, reward, reward_kwargs))
    venv = PipelineVecEnv(VecMonitor(rewarded), pipeline, hp["action_rate_penalty"])
    venv.seed(seed)
    if norm_path is not None and norm_path.exists():
        venv = VecNormalize.load(str(norm_path), venv)
        venv.training = True
    elif hp["normalize"]:
        nkw = dict(hp["normalize"]) if isinstance(hp["normalize"], dict) else {}
        nkw.setdefault("gamma", float(hp.get("gamma", 0.99)))
        venv = VecNormalize(venv, **nkw)
    return venv


def find_layer(venv: Any, cls: type) -> Any:
    """The outermost layer of type ``cls`` of a wrapped vec env (walking ``.venv``), or None."""
    v = venv
    while v is not None:
        if isinstance(v, cls):
            return v
        v = getattr(v, "venv", None)
    return None


def find_vecnormalize(venv: Any) -> Any:
    """The ``VecNormalize`` layer of a wrapped vec env, or None."""
    from stable_baselines3.common.vec_env import VecNormalize

    return find_layer(venv, VecNormalize)


def evaluate(predictor: Any, env_id: str, hp: Mapping[str, Any], seeds: Sequence[int],
             n_steps: int | None = None) -> np.ndarray:
    """Undiscounted return of one deterministic episode per seed (all in one batch; ends at termination or
    ``n_steps``). ``predictor`` has SB3's ``predict(obs, state, episode_start, deterministic)`` on raw obs."""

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

    seeds = eval_seeds(hp)
    ref = ReferencePolicy.from_env(DPVectorEnv(1, config=env_config(env_id, hp["env_kwargs"])))
    return {"reference": float(evaluate(ref, env_id, hp, seeds).mean()),
            "zero": float(evaluate(ZeroThrustPolicy(), env_id, hp, seeds).mean())}


# --- in-training evaluation on the v2 score ---------------------------------------------------------
LIVE_PREFIX = "rllive"
"""Policy-loader prefix of the in-memory policies scored during training (``rllive:<key>``)."""
_LIVE: dict[str, Any] = {}


def _live_loader(key: str, env: Any, **kwargs: Any) -> Any:
    """The benchmark loader of ``rllive:<key>``: the factory registered under ``key``, built for ``env``."""
    if key not in _LIVE:
        raise ValueError(f"no live policy {key!r} (registered: {sorted(_LIVE)})")
    return _LIVE[key](env, **kwargs)


def check_eval_scenarios(names: Any) -> list[str]:
    """The recipe's ``eval_scenarios``: a list of ``dp-bench-v2`` scenario names (``[]``: no v2 evaluation)."""

    if names is None:
        return []
    if not isinstance(names, list | tuple) or not all(isinstance(n, str) for n in names):
        raise TypeError(f"must be a list of {V2_SUITE} scenario names, got {names!r}")
    bad = [n for n in names if n not in SUITES[V2_SUITE]]
    if bad:
        raise ValueError(f"unknown {V2_SUITE} scenario(s) {bad}; valid: {sorted(SUITES[V2_SUITE])}")
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate scenario names in {list(names)}")
    return list(names)


def v2_eval_seeds(n: int) -> list[int]:
    """Seeds of the in-training v2 evaluation: ``EVAL_SEED_BASE + i`` (training seeds of the benchmark's
    split, disjoint from its evaluation seeds, so no model is selected on the seeds it is judged on)."""
    return [EVAL_SEED_BASE + i for i in range(int(n))]


REFERENCE_ROW_KEYS: tuple[str, ...] = ("scenario", "policy", "seed", "status", "cost", "cost_pre_failure", "suite")
"""The columns of a reference row that the paired score reads (:func:`dp_gym.benchmark.report.add_scores`)."""


def reference_rows(scenarios: Sequence[Any], seeds: Sequence[int]) -> dict[str, list[dict[str, Any]]]:
    """The reference policy's v2 episodes per scenario on ``seeds`` (the pairing of the score), each reduced to
    :data:`REFERENCE_ROW_KEYS` (JSON-serialisable, for the run's cache)."""

    out = {}
    for name in scenarios:
        scn = name if not isinstance(name, str) else get_scenario(name, V2_SUITE)
        rows = run_batch(scn, "reference", list(seeds), isolate=False)
        out[scn.name] = [{k: r.get(k) for k in REFERENCE_ROW_KEYS} for r in rows]
    return out


def score_v2(factory: Any, scenarios: Sequence[Any], seeds: Sequence[int],
             ref_rows: Mapping[str, Sequence[Mapping[str, Any]]]) -> dict[str, Any]:
    """The v2 score of a policy on ``scenarios`` x ``seeds`` with the benchmark's own runner and score
    (in-process; :func:`dp_gym.benchmark.report.add_scores`, so a seed the reference lost follows the v2 rule):
    ``factory(env, **kwargs) -> policy`` is built per scenario as the benchmark builds any loader's policy;
    ``ref_rows`` from :func:`reference_rows`. Returns ``v2_score`` (the suite's statistic, the mean, of the pooled
    per-seed paired scores), ``v2_failure_rate`` (share of failed episodes: loss of position, divergence,
    errors), ``v2_lop_rate`` and ``scenarios`` (name -> score, failure rate)."""
    import uuid

    if POLICY_LOADERS.get(LIVE_PREFIX) is not _live_loader:
        register_policy_loader(LIVE_PREFIX, _live_loader, overwrite=True)
    key = uuid.uuid4().hex[:12]
    _LIVE[key] = factory
    try:
        per, pooled, failed, lop = {}, [], 0, 0
        for name in scenarios:
            scn = name if not isinstance(name, str) else get_scenario(name, V2_SUITE)
            rows = run_batch(scn, PolicySpec(label="learned", spec=f"{LIVE_PREFIX}:{key}"), list(seeds), isolate=False)
            refs = [dict(r) for r in ref_rows[scn.name]]
            scored, _ = add_scores(refs + rows, "reference")
            s = [r["score"] for r in scored if r["policy"] == "learned"]
            f = [r["status"] != "ok" for r in rows]
            per[scn.name] = {"score": float(np.mean(s)), "failure_rate": float(np.mean(f))}  # the v2 statistic
            pooled += s
            failed += sum(f)
            lop += sum(r["status"] == "loss_of_position" for r in rows)
        n = max(len(pooled), 1)
        return {"v2_score": float(np.mean(pooled)), "v2_failure_rate": failed / n, "v2_lop_rate": lop / n,
                "scenarios": per}
    finally:
        _LIVE.pop(key, None)


__all__ = ["EVAL_SEED_BASE", "LIVE_PREFIX", "check_eval_scenarios", "env_config", "episode_steps", "eval_anchors",
           "eval_seeds", "evaluate", "find_layer", "find_vecnormalize", "make_train_env", "REFERENCE_ROW_KEYS",
           "reference_rows", "score_v2", "v2_eval_seeds"]
