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

3. **DAgger** (``bc_dagger_iters`` > 0; Ross, Gordon & Bagnell 2011, *A reduction of imitation learning and
   structured prediction to no-regret online learning*): behaviour cloning alone learns the teacher's actions on
   the teacher's states only, and a cloned policy's small errors carry it to states the teacher never visits
   (in waves, a loss of position: ``docs/rl.md``). Each iteration drives the training env for
   ``bc_dagger_steps`` steps per env with the *cloned network* (its deterministic action, the normalisation
   frozen at the statistics it was fitted with) while the teacher, fed the same measurements and the force
   actually applied, labels every step with its own action; the labelled steps join the data set and the
   network is fitted again (``bc_dagger_epochs`` epochs over the aggregate, continuing from its weights).

The fit's minibatch is ``bc_batch_size`` (0: the recipe's ``batch_size``; the first recipe's 16 384 gave 62
Adam steps per epoch over 1 M demonstrations and left the actor under-fitted, MSE 0.022 after 20 epochs), its
step schedule ``bc_lr_schedule`` (``constant``, or ``cosine`` decay to 0 over each fit).
The demonstration and labelling steps are env steps the learner did not learn from by RL; they are reported in
``clone.json`` (steps, wall time, losses per epoch and iteration) and stated beside the PPO budget on the RL page.
Resuming a run never re-clones.

``bc_freeze_normalize`` (default false): after the cloned start, VecNormalize's observation and return statistics
stay those the clone was fitted with, through RL and on resume (:func:`freeze_normalization`). Without it they
keep moving under PPO: in an eighth-session run the standard deviation of the heading-error feature grew 1.8x over
2 M PPO env steps, which scales the input the network's heading law was fitted on (``docs/rl.md``: frozen, a probe
kept the clone's score for 2 M steps, not beyond).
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
BC_LR_SCHEDULES = ("constant", "cosine")
"""Allowed ``bc_lr_schedule`` values: the fit's Adam step held, or decayed along a half cosine over each fit."""


def _int_at_least(hp: Mapping[str, Any], key: str, low: int, what: str) -> None:
    v = hp.get(key, DAGGER_DEFAULTS.get(key))
    if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v or v < low:
        raise ValueError(f"{key} must be {what}, got {v!r}")


#: the DAgger and minibatch keys' defaults (runs from before them have none: a plain cloned start)
DAGGER_DEFAULTS: dict[str, int] = {"bc_batch_size": 0, "bc_dagger_iters": 0, "bc_dagger_steps": 1000,
                                   "bc_dagger_epochs": 5}


def check_clone(hp: Mapping[str, Any]) -> None:
    """Refuse the cloning keys by name: ``bc_teacher`` in :data:`BC_TEACHERS`; ``bc_steps``, ``bc_epochs``,
    ``bc_dagger_steps``, ``bc_dagger_epochs`` positive integers; ``bc_batch_size`` (0: the recipe's batch size),
    ``bc_dagger_iters`` integers >= 0; ``bc_learning_rate`` > 0; ``bc_freeze_normalize`` a bool; a teacher needs
    a pure recipe (``residual: none``); DAgger iterations and a frozen normalisation need a teacher."""
    teacher = hp.get("bc_teacher", "none")
    if teacher not in BC_TEACHERS:
        raise ValueError(f"bc_teacher must be one of {list(BC_TEACHERS)}, got {teacher!r}")
    for k in ("bc_steps", "bc_epochs", "bc_dagger_steps", "bc_dagger_epochs"):
        _int_at_least(hp, k, 1, "a positive integer")
    for k in ("bc_batch_size", "bc_dagger_iters"):
        _int_at_least(hp, k, 0, "an integer >= 0")
    if hp.get("bc_lr_schedule", "constant") not in BC_LR_SCHEDULES:
        raise ValueError(f"bc_lr_schedule must be one of {list(BC_LR_SCHEDULES)}, got {hp.get('bc_lr_schedule')!r}")
    if teacher == "none" and int(hp.get("bc_dagger_iters", 0)) > 0:
        raise ValueError(f"bc_dagger_iters {hp.get('bc_dagger_iters')!r} needs a bc_teacher, got bc_teacher 'none'")
    lr = hp.get("bc_learning_rate")
    if isinstance(lr, bool) or not isinstance(lr, int | float) or not np.isfinite(lr) or lr <= 0:
        raise ValueError(f"bc_learning_rate must be a number > 0, got {lr!r}")
    freeze = hp.get("bc_freeze_normalize", False)
    if not isinstance(freeze, bool):
        raise ValueError(f"bc_freeze_normalize must be true or false, got {freeze!r}")
    if freeze and teacher == "none":
        raise ValueError("bc_freeze_normalize true needs a bc_teacher (it keeps the clone's statistics), "
                         "got bc_teacher 'none'")
    if teacher != "none" and hp.get("residual", "none") != "none":
        raise ValueError(f"bc_teacher {teacher!r} clones a pure policy: it needs residual: none, "
                         f"got residual {hp.get('residual')!r}")


def freeze_normalization(venv: Any, hp: Mapping[str, Any]) -> bool:
    """With ``hp['bc_freeze_normalize']`` stop ``venv``'s VecNormalize from updating its statistics (observation and
    return; module doc); returns whether it was frozen."""
    vn = find_vecnormalize(venv)
    if not hp.get("bc_freeze_normalize", False) or vn is None:
        return False
    vn.training = False
    return True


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


def collect(venv: Any, hp: Mapping[str, Any], n_steps: int, learner: Any = None) -> dict[str, np.ndarray]:
    """Drive the training env ``venv`` (``VecNormalize(PipelineVecEnv(...))`` of :func:`baselines.rl.envs.
    make_train_env`) for ``n_steps`` steps per env with the teacher ``hp['bc_teacher']``, or with ``learner`` (an SB3
    model: its deterministic action on the env's normalised observation) while the teacher labels the steps (DAgger);
    returns arrays of shape (n_steps, n_envs, ...): ``features`` (unnormalised, float32), ``actions`` (the teacher's
    action, float32), ``applied`` (the action applied to the env), ``rewards`` (the training reward before
    normalisation) and ``dones``. The teacher's observer is fed the applied action, so its estimate is the one of
    the learner's features."""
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
           "applied": np.empty((n_steps, n, 3), np.float32), "rewards": np.empty((n_steps, n)),
           "dones": np.empty((n_steps, n), bool)}
    for k in range(n_steps):
        _, t_state = teacher.observe(raw, t_state, dones)
        a_teacher = command(teacher, t_state, zero)
        feats = vn.get_original_obs() if vn is not None else obs
        out["features"][k] = feats
        out["actions"][k] = a_teacher
        if learner is None:
            a = a_teacher
        else:
            a = np.clip(np.asarray(learner.predict(obs, deterministic=True)[0], np.float32), -1.0, 1.0)
        out["applied"][k] = a
        t_state = teacher.act_applied(t_state, raw, a)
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
        epochs: int, batch_size: int, learning_rate: float, seed: int = 0,
        schedule: str = "constant") -> list[dict[str, float]]:
    """Fit ``model.policy``'s action mean to ``actions`` and its value to ``returns`` (where ``value_mask``) by
    Adam on minibatches; ``schedule``: the step ``learning_rate`` throughout (``constant``) or decayed along a
    half cosine to 0 over the epochs (``cosine``); returns the mean losses per epoch."""
    import torch  # optional: the rl extra (torch)

    policy = model.policy
    dev = policy.device
    o = torch.as_tensor(obs, dtype=torch.float32, device=dev)
    a = torch.as_tensor(actions, dtype=torch.float32, device=dev)
    g = torch.as_tensor(returns, dtype=torch.float32, device=dev)
    m = torch.as_tensor(value_mask, dtype=torch.float32, device=dev)
    if schedule not in BC_LR_SCHEDULES:
        raise ValueError(f"bc_lr_schedule must be one of {list(BC_LR_SCHEDULES)}, got {schedule!r}")
    opt = torch.optim.Adam(policy.parameters(), lr=float(learning_rate))
    decay = (torch.optim.lr_scheduler.CosineAnnealingLR(opt, int(epochs)) if schedule == "cosine" else None)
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
        if decay is not None:
            decay.step()
    policy.set_training_mode(False)
    return log


def _value_tail(n_steps: int, gamma: float) -> int:
    """The last steps of a segment whose discounted return is cut off (the return's horizon, 3 time constants
    of ``gamma``), left out of the critic's fit."""
    return min(n_steps - 1, int(np.ceil(3.0 / max(1.0 - gamma, 1e-6))))


def _fit_data(chunks: list[dict[str, np.ndarray]], vn: Any, gamma: float) -> tuple[np.ndarray, ...]:
    """The aggregate of the collected ``chunks`` as fit arrays: features normalised with ``vn``'s current
    statistics, the teacher's actions, the discounted returns of each chunk's own rewards (normalised as PPO's)
    and the critic's mask (each chunk's last steps, whose return is cut off, left out)."""
    obs, act, ret, mask = [], [], [], []
    for data in chunks:
        feats, rew = data["features"], data["rewards"]
        n_steps = feats.shape[0]
        if vn is not None:
            feats = vn.normalize_obs(feats.reshape(-1, feats.shape[-1])).reshape(feats.shape)
            if vn.norm_reward:  # PPO's reward: r / sqrt(var(discounted return) + eps), clipped (VecNormalize)
                rew = np.clip(rew / np.sqrt(vn.ret_rms.var + vn.epsilon), -vn.clip_reward, vn.clip_reward)
        g = discounted_returns(rew, data["dones"], gamma)
        tail = _value_tail(n_steps, gamma)
        m = np.ones(g.shape, bool)
        m[n_steps - tail :] = False
        obs.append(feats.reshape(-1, feats.shape[-1]))
        act.append(data["actions"].reshape(-1, 3))
        ret.append(g.reshape(-1))
        mask.append(m.reshape(-1))
    return np.concatenate(obs), np.concatenate(act), np.concatenate(ret), np.concatenate(mask)


def _collection_summary(data: dict[str, np.ndarray]) -> dict[str, float]:
    """A collection's summary: episodes ended, the mean reward per step, the RMS of applied - teacher action."""
    return {"episodes_done": int(data["dones"].sum()), "return_per_step": float(data["rewards"].mean()),
            "action_rms_vs_teacher": float(np.sqrt(np.mean((data["applied"] - data["actions"]) ** 2)))}


def clone_start(model: Any, venv: Any, hp: Mapping[str, Any], run_dir: Path, progress: bool = False) -> dict[str, Any]:
    """Behaviour-cloned start of ``model`` on its training env ``venv``, then ``bc_dagger_iters`` DAgger iterations
    (module doc); writes ``clone.json``."""
    t0 = time.time()
    n_steps = int(hp["bc_steps"])
    data = collect(venv, hp, n_steps)
    vn = find_vecnormalize(venv)
    t_collect = time.time() - t0
    gamma = float(hp.get("gamma", 0.99))
    batch = int(hp.get("bc_batch_size", 0)) or int(hp.get("batch_size", 4096))
    seed = int(model.seed or 0)
    chunks = [data]
    fit_args = _fit_data(chunks, vn, gamma)
    schedule = str(hp.get("bc_lr_schedule", "constant"))
    log = fit(model, *fit_args, int(hp["bc_epochs"]), batch, float(hp["bc_learning_rate"]), seed=seed,
              schedule=schedule)
    tail = _value_tail(n_steps, gamma)
    info: dict[str, Any] = {
        "teacher": hp["bc_teacher"], "env_steps": int(n_steps * venv.num_envs), "steps_per_env": n_steps,
        "episodes_done": int(data["dones"].sum()), "value_tail_steps": tail,
        "demonstration_return_per_step": float(data["rewards"].mean()), "batch_size": batch, "lr_schedule": schedule,
        "collect_wall_s": round(t_collect, 1), "epochs": log}
    iters = int(hp.get("bc_dagger_iters", 0))
    if iters:
        d_steps, d_epochs = int(hp.get("bc_dagger_steps", 1000)), int(hp.get("bc_dagger_epochs", 5))
        dagger = []
        for i in range(iters):
            ti = time.time()
            training = vn.training if vn is not None else False
            if vn is not None:  # the learner acts on the statistics it was fitted with
                vn.training = False
            d = collect(venv, hp, d_steps, learner=model)
            if vn is not None:
                vn.training = training
            chunks.append(d)
            t_c = time.time() - ti
            ilog = fit(model, *_fit_data(chunks, vn, gamma), d_epochs, batch, float(hp["bc_learning_rate"]),
                       seed=seed + 1 + i, schedule=schedule)
            dagger.append({"iteration": i + 1, "env_steps": int(d_steps * venv.num_envs), **_collection_summary(d),
                           "collect_wall_s": round(t_c, 1), "wall_s": round(time.time() - ti, 1), "epochs": ilog})
            if progress:
                print(f"DAgger {i + 1}/{iters}: learner-driven {dagger[-1]['env_steps']} env steps, "
                      f"{dagger[-1]['episodes_done']} episodes ended, applied - teacher RMS "
                      f"{dagger[-1]['action_rms_vs_teacher']:.4f}, actor MSE -> {ilog[-1]['actor_mse']:.4g}",
                      flush=True)
        info["dagger"] = dagger
        info["dagger_env_steps"] = int(iters * d_steps * venv.num_envs)
    info["wall_s"] = round(time.time() - t0, 1)
    (Path(run_dir) / "clone.json").write_text(json.dumps(info, indent=2))
    if progress:
        print(f"behaviour-cloned start from {hp['bc_teacher']}: {info['env_steps']} env steps "
              f"(+ {info.get('dagger_env_steps', 0)} DAgger), actor MSE {log[0]['actor_mse']:.4g} -> "
              f"{(info.get('dagger') or [{'epochs': log}])[-1]['epochs'][-1]['actor_mse']:.4g}, {info['wall_s']} s",
              flush=True)
    return info


__all__ = ["BC_LR_SCHEDULES", "BC_TEACHERS", "DAGGER_DEFAULTS", "check_clone", "clone_start", "collect",
           "discounted_returns", "fit", "freeze_normalization", "teacher_pipeline"]
