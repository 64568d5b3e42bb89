"""A behaviour-cloned start for PPO: the network is fitted to a hand-designed controller before RL (RL v3, issue 27).

Pure PPO from a random network never holds station on the randomised training env (every training episode is a
loss of position within ~30 s, so it never sees the states it is judged on; ``docs/rl.md``). The classical remedy
is to start RL from a demonstration (behaviour cloning, then policy-gradient fine-tuning: Rajeswaran et al. 2018,
*Learning Complex Dexterous Manipulation with Deep RL and Demonstrations*; Nair et al. 2018). The policy stays
*pure*: the network's action is applied as is, no controller runs beside it at inference.

:func:`clone_start`, before ``learn`` of a new run whose recipe has ``bc_teacher`` set:

1. **Demonstrations**: the training env (the recipe's randomised vector env, reward and normalisation, exactly as
   PPO will see it) is driven for ``bc_steps`` steps per env by the teacher, the residual pipeline of the same
   features over ``bc_teacher`` (:class:`baselines.rl.residual.ResidualPipeline` with a zero network output:
   ``extended`` or ``reference``), on the raw observations of :class:`baselines.rl.policy.PipelineVecEnv`. Recorded
   per step: the features before normalisation, the teacher's applied action, the reward and the done flag.
2. **Fit**: the actor's mean to the teacher's action (MSE) and the critic to the discounted return of the
   demonstration under the training reward normalisation (MSE; the last ``tail`` steps of every env's segment,
   whose return is cut off, are left out of the critic's loss), with Adam over ``bc_epochs`` epochs of minibatches
   of the recipe's ``batch_size``; the features are normalised with the statistics the env holds after the
   demonstrations (which PPO then continues from).

The demonstration steps are env steps the learner did not act in; they are reported in ``clone.json`` (steps,
wall time, losses per epoch) and stated beside the PPO budget on the RL page. Resuming a run never re-clones.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from baselines.rl.envs import find_layer, find_vecnormalize
from baselines.rl.policy import PipelineVecEnv, command, make_pipeline, spec_from_hyperparams
from baselines.rl.residual import RESIDUAL_BASES

BC_TEACHERS = ("none", *(b for b in RESIDUAL_BASES if b != "none"))
"""Allowed ``bc_teacher`` values: ``none`` (no cloned start) or a residual base (``reference``, ``extended``)."""


def check_clone(hp: Mapping[str, Any]) -> None:
    """Refuse the cloning keys by name: ``bc_teacher`` in :data:`BC_TEACHERS`; ``bc_steps``, ``bc_epochs``
    positive integers; ``bc_learning_rate`` > 0; a teacher needs a pure recipe (``residual: none``)."""
    teacher = hp.get("bc_teacher", "none")
    if teacher not in BC_TEACHERS:
        raise ValueError(f"bc_teacher must be one of {list(BC_TEACHERS)}, got {teacher!r}")
    for k in ("bc_steps", "bc_epochs"):
        v = hp.get(k)
        if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v or v < 1:
            raise ValueError(f"{k} must be a positive integer, got {v!r}")
    lr = hp.get("bc_learning_rate")
    if isinstance(lr, bool) or not isinstance(lr, int | float) or not np.isfinite(lr) or lr <= 0:
        raise ValueError(f"bc_learning_rate must be a number > 0, got {lr!r}")
    if teacher != "none" and hp.get("residual", "none") != "none":
        raise ValueError(f"bc_teacher {teacher!r} clones a pure policy: it needs residual: none, "
                         f"got residual {hp.get('residual')!r}")


def _pipeline_layer(venv: Any) -> PipelineVecEnv:
    pv = find_layer(venv, PipelineVecEnv)
    if pv is None:
        raise TypeError("the training env has no PipelineVecEnv layer")
    return pv


def teacher_pipeline(venv: Any, hp: Mapping[str, Any], base: str) -> Any:
    """The residual pipeline of the recipe's features over ``base`` (``extended`` or ``reference``) for the training
    env ``venv``, built as :func:`baselines.rl.envs.make_train_env` builds the learner's; with a zero network
    output its applied action is the base controller's."""
    inner = _pipeline_layer(venv).venv
    spec = dataclasses.replace(spec_from_hyperparams(hp), residual=base)
    return make_pipeline(spec, inner.vessel, float(inner.dt), inner.config)


def collect(venv: Any, hp: Mapping[str, Any], n_steps: int) -> dict[str, np.ndarray]:
    """Drive the training env ``venv`` (``VecNormalize(PipelineVecEnv(...))`` of :func:`baselines.rl.envs.
    make_train_env`) for ``n_steps`` steps per env with the teacher ``hp['bc_teacher']``; returns arrays of shape
    (n_steps, n_envs, ...): ``features`` (unnormalised, float32), ``actions`` (the teacher's applied action, float32),
    ``rewards`` (the training reward before normalisation) and ``dones``."""
    pv = _pipeline_layer(venv)
    teacher = teacher_pipeline(venv, hp, str(hp["bc_teacher"]))
    vn = find_vecnormalize(venv)
    n = venv.num_envs
    obs = venv.reset()
    raw = pv.raw_obs
    zero = np.zeros((n, 3), dtype=np.float32)
    dones = np.ones(n, dtype=bool)
    t_state = None
    first = vn.get_original_obs() if vn is not None else obs
    out = {"features": np.empty((n_steps, *first.shape), np.float32), "actions": np.empty((n_steps, n, 3), np.float32),
           "rewards": np.empty((n_steps, n)), "dones": np.empty((n_steps, n), bool)}
    for k in range(n_steps):
        _, t_state = teacher.observe(raw, t_state, dones)
        a = command(teacher, t_state, zero)
        feats = vn.get_original_obs() if vn is not None else obs
        out["features"][k] = feats
        out["actions"][k] = a
        t_state = teacher.act(t_state, raw, zero)
        obs, rew, dones, _ = venv.step(a)
        out["rewards"][k] = vn.get_original_reward() if vn is not None else rew
        out["dones"][k] = dones
        raw = pv.raw_obs
    return out


def discounted_returns(rewards: np.ndarray, dones: np.ndarray, gamma: float) -> np.ndarray:
    """``G_k = r_k + gamma G_{k+1} (1 - done_k)`` backwards over axis 0 (the segment's end cut off: ``G = r``)."""
    g = np.zeros_like(rewards[0], dtype=np.float64)
    out = np.empty(rewards.shape)
    for k in range(rewards.shape[0] - 1, -1, -1):
        g = rewards[k] + gamma * g * (~dones[k])
        out[k] = g
    return out


def fit(model: Any, obs: np.ndarray, actions: np.ndarray, returns: np.ndarray, value_mask: np.ndarray,
        epochs: int, batch_size: int, learning_rate: float, seed: int = 0) -> list[dict[str, float]]:
    """Fit ``model.policy``'s action mean to ``actions`` and its value to ``returns`` (where ``value_mask``) by
    Adam on minibatches; returns the mean losses per epoch."""
    import torch  # optional: the rl extra (torch)

    policy = model.policy
    dev = policy.device
    o = torch.as_tensor(obs, dtype=torch.float32, device=dev)
    a = torch.as_tensor(actions, dtype=torch.float32, device=dev)
    g = torch.as_tensor(returns, dtype=torch.float32, device=dev)
    m = torch.as_tensor(value_mask, dtype=torch.float32, device=dev)
    opt = torch.optim.Adam(policy.parameters(), lr=float(learning_rate))
    rng = np.random.default_rng(seed)
    log = []
    policy.set_training_mode(True)
    for _ in range(int(epochs)):
        perm = torch.as_tensor(rng.permutation(o.shape[0]), device=dev)
        tot = {"actor_mse": 0.0, "critic_mse": 0.0}
        nb = 0
        for s in range(0, o.shape[0], int(batch_size)):
            idx = perm[s : s + int(batch_size)]
            mean = policy.get_distribution(o[idx]).distribution.mean
            v = policy.predict_values(o[idx]).squeeze(-1)
            la = torch.mean((mean - a[idx]) ** 2)
            lv = torch.sum(m[idx] * (v - g[idx]) ** 2) / torch.clamp(torch.sum(m[idx]), min=1.0)
            opt.zero_grad()
            (la + 0.5 * lv).backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
            opt.step()
            tot["actor_mse"] += la.item()
            tot["critic_mse"] += lv.item()
            nb += 1
        log.append({k: v / max(nb, 1) for k, v in tot.items()})
    policy.set_training_mode(False)
    return log


def clone_start(model: Any, venv: Any, hp: Mapping[str, Any], run_dir: Path, progress: bool = False) -> dict[str, Any]:
    """Behaviour-cloned start of ``model`` on its training env ``venv`` (module doc); writes ``clone.json``."""
    t0 = time.time()
    n_steps = int(hp["bc_steps"])
    data = collect(venv, hp, n_steps)
    vn = find_vecnormalize(venv)
    t_collect = time.time() - t0
    feats, rew = data["features"], data["rewards"]
    gamma = float(hp.get("gamma", 0.99))
    if vn is not None:
        feats = vn.normalize_obs(feats.reshape(-1, feats.shape[-1])).reshape(feats.shape)
        if vn.norm_reward:  # PPO's reward: r / sqrt(var(discounted return) + eps), clipped (VecNormalize)
            rew = np.clip(rew / np.sqrt(vn.ret_rms.var + vn.epsilon), -vn.clip_reward, vn.clip_reward)
    ret = discounted_returns(rew, data["dones"], gamma)
    tail = min(n_steps - 1, int(np.ceil(3.0 / max(1.0 - gamma, 1e-6))))  # the return's horizon, 3 time constants
    mask = np.ones(ret.shape, bool)
    mask[n_steps - tail :] = False
    log = fit(model, feats.reshape(-1, feats.shape[-1]), data["actions"].reshape(-1, 3), ret.reshape(-1),
              mask.reshape(-1), int(hp["bc_epochs"]), int(hp.get("batch_size", 4096)), float(hp["bc_learning_rate"]),
              seed=int(model.seed or 0))
    info = {"teacher": hp["bc_teacher"], "env_steps": int(n_steps * venv.num_envs), "steps_per_env": n_steps,
            "episodes_done": int(data["dones"].sum()), "value_tail_steps": tail,
            "demonstration_return_per_step": float(data["rewards"].mean()),
            "collect_wall_s": round(t_collect, 1), "wall_s": round(time.time() - t0, 1), "epochs": log}
    (Path(run_dir) / "clone.json").write_text(json.dumps(info, indent=2))
    if progress:
        print(f"behaviour-cloned start from {hp['bc_teacher']}: {info['env_steps']} env steps, actor MSE "
              f"{log[0]['actor_mse']:.4g} -> {log[-1]['actor_mse']:.4g}, {info['wall_s']} s", flush=True)
    return info


__all__ = ["BC_TEACHERS", "check_clone", "clone_start", "collect", "discounted_returns", "fit", "teacher_pipeline"]
