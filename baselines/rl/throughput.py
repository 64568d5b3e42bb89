"""End-to-end training throughput of SB3 PPO on the native env (RL v3, issue 27): env-steps/s and where the time
goes, at several ``n_envs``, on the plain adapter and with the ``benchmark_v2`` reward.

:func:`measure` trains ``PPO("MlpPolicy", env)`` for ``rollouts`` rollouts of ``n_envs x n_steps`` env steps on
:class:`~dp_gym.sb3.DPSB3VecEnv` (``with_info=False``), optionally wrapped in
:class:`~baselines.rl.reward.BenchmarkRewardVecEnv`, and times with wall-clock timers around SB3's own calls:

* ``env``: ``VecEnv.step`` of the outermost env (the native kernel, the adapter, the reward wrapper);
* ``reward``: the reward wrapper's own share of ``env`` (its ``step_wait`` minus the adapter's);
* ``policy``: the policy's forward pass during collection (``ActorCriticPolicy.forward``);
* ``buffer``: ``RolloutBuffer.add`` and ``compute_returns_and_advantage``;
* ``train``: ``PPO.train`` (the gradient updates);
* ``other``: the rest of ``learn`` (tensor conversion, action clipping, callbacks, logging).

``steps_per_s`` is the env steps over the whole ``learn`` wall time (collection + updates), the figure the
issue's 30 k env-steps/s target is about; ``steps_per_cpu_s`` the same over this process's CPU time (one torch
thread), which on a loaded machine estimates what an otherwise idle core would do. The first rollout includes no
compilation (the env is stepped once before timing).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from baselines.rl.algos import ALGOS, algo_kwargs
from baselines.rl.envs import make_train_env
from baselines.rl.recipe import load_hyperparams
from baselines.rl.reward import wrap_reward

DEFAULT_ENV = "dp_gym/SupplyStationKeeping-v0"


class _Timer:
    def __init__(self) -> None:
        self.t: dict[str, float] = {}

    def wrap(self, key: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.t[key] = self.t.get(key, 0.0) + time.perf_counter() - t0

        return timed



def _timed_learn(model: Any, env: Any, timer: Any, n_envs: int, total: int) -> tuple[float, float, int]:
    """``(wall [s], CPU [s], env steps)`` of ``model.learn(total)`` after one warm-up step, with the policy's
    forward pass, the rollout buffer and the updates timed into ``timer``."""
    model.policy.forward = timer.wrap("policy", model.policy.forward)
    buf = model.rollout_buffer
    buf.add = timer.wrap("buffer", buf.add)
    buf.compute_returns_and_advantage = timer.wrap("buffer", buf.compute_returns_and_advantage)
    model.train = timer.wrap("train", model.train)
    env.reset()
    env.step(env.action_space.sample()[None].repeat(n_envs, 0))  # compile / warm up before timing
    timer.t.clear()
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=total, progress_bar=False)
    return time.perf_counter() - t0, time.process_time() - c0, int(model.num_timesteps)

def measure(n_envs: int, reward: str = "env", rollouts: int = 2, n_steps: int | None = None,
            env_id: str = DEFAULT_ENV, n_epochs: int = 5, batch_size: int | None = None, seed: int = 0,
            torch_threads: int = 1) -> dict[str, Any]:
    """One throughput measurement (module doc). ``n_steps`` defaults to ``max(32, min(256, 131072 // n_envs))``
    (rollouts of 4 k steps at 16 envs, 65-131 k at 256-1024), ``batch_size`` to ``min(8192, rollout)``."""
    import torch
    from stable_baselines3 import PPO

    from dp_gym.sb3 import DPSB3VecEnv  # optional: SB3

    if n_envs < 1 or rollouts < 1 or torch_threads < 1:
        raise ValueError(f"n_envs, rollouts and torch_threads must be >= 1, got {n_envs}, {rollouts}, {torch_threads}")
    torch.set_num_threads(torch_threads)
    n_steps = int(n_steps or max(32, min(256, 131072 // n_envs)))
    rollout = n_envs * n_steps
    batch_size = int(batch_size or min(8192, rollout))
    base = DPSB3VecEnv(n_envs, env_id=env_id, with_info=False)
    env = wrap_reward(base, reward, {"startup": 10.0} if reward == "benchmark_v2" else None)
    timer = _Timer()
    if env is not base:  # the reward wrapper's own share: its step_wait minus the adapter's
        base.step_wait = timer.wrap("adapter", base.step_wait)  # type: ignore[method-assign]
    env.step_wait = timer.wrap("env_wait", env.step_wait)  # type: ignore[method-assign]
    env.step_async = timer.wrap("env_async", env.step_async)  # type: ignore[method-assign]
    model = PPO("MlpPolicy", env, n_steps=n_steps, batch_size=batch_size, n_epochs=n_epochs, seed=seed, verbose=0,
                device="cpu")
    wall, cpu, steps = _timed_learn(model, env, timer, n_envs, rollouts * rollout)
    env.close()
    t = timer.t
    env_t = t.get("env_wait", 0.0) + t.get("env_async", 0.0)
    parts = {"env": env_t, "policy": t.get("policy", 0.0), "buffer": t.get("buffer", 0.0),
             "train": t.get("train", 0.0)}
    parts["other"] = max(0.0, wall - sum(parts.values()))
    out = {"n_envs": n_envs, "n_steps": n_steps, "rollouts": rollouts, "reward": reward, "env_id": env_id,
           "env_steps": steps, "wall_s": wall, "steps_per_s": steps / wall, "cpu_s": cpu,
           "steps_per_cpu_s": steps / max(cpu, 1e-12),
           "collect_steps_per_s": steps / max(wall - parts["train"], 1e-12),
           "seconds": parts, "share": {k: v / wall for k, v in parts.items()}}
    if "adapter" in t:
        out["seconds"]["reward"] = max(0.0, t.get("env_wait", 0.0) - t["adapter"])
    return out


_LAYERS = (("normalize", "VecNormalize"), ("pipeline", "PipelineVecEnv"), ("monitor", "VecMonitor"),
           ("context", "RandomizedVecEnv"), ("reward", "BenchmarkRewardVecEnv"), ("kernel", "DPSB3VecEnv"))
"""The layers of a recipe's training env, outermost first (:func:`baselines.rl.envs.make_train_env`) and the name
of each one's exclusive time: ``kernel`` the native env and its adapter, ``reward`` the benchmark_v2 wrapper,
``context`` the randomised env's context columns, ``monitor`` SB3's episode statistics, ``pipeline`` the feature
pipeline (observers, a residual's base controller), ``normalize`` VecNormalize."""


def _layers(env: Any) -> list[tuple[str, Any]]:
    out, v = [], env
    names = dict((cls, key) for key, cls in _LAYERS)
    while v is not None:
        key = names.get(type(v).__name__)
        if key is not None:
            out.append((key, v))
        v = getattr(v, "venv", None)
        if type(v).__name__ == "DPVectorEnv" or type(v).__name__ == "_InfoTap":
            break
    return out


def measure_recipe(recipe: str, n_envs: int = 256, rollouts: int = 2, n_steps: int = 128,
                   env_id: str = "dp_gym/SupplyStationKeeping-v2", algo: str = "ppo", seed: int = 0,
                   torch_threads: int = 1, batch_size: int | None = None) -> dict[str, Any]:
    """The training throughput of a recipe as ``dp-gym train`` builds it (its env: randomised native env, reward,
    feature pipeline, normalisation; its algorithm and network) at ``n_envs`` x ``n_steps`` per rollout, with the
    exclusive time of each env layer (:data:`_LAYERS`) beside the policy forward pass, buffer and updates.
    ``batch_size``: the minibatch (default ``min(8192, rollout)``); ``torch_threads``: torch's intra-op threads.
    A recipe's behaviour-cloned start is not run (it is timed in the run's ``clone.json``)."""
    import torch

    if torch_threads < 1:
        raise ValueError(f"torch_threads must be >= 1, got {torch_threads}")
    torch.set_num_threads(torch_threads)
    rollout = n_envs * n_steps
    hp = load_hyperparams(algo, env_id, recipe, {"n_envs": n_envs, "n_steps": n_steps, "eval_freq": 0,
                                                 "batch_size": int(batch_size or min(8192, rollout)),
                                                 "checkpoint_freq": 0})
    env = make_train_env(env_id, hp, seed)
    timer = _Timer()
    layers = _layers(env)
    for key, layer in layers:
        layer.step_wait = timer.wrap(key, layer.step_wait)  # type: ignore[method-assign]
        layer.step_async = timer.wrap(key, layer.step_async)  # type: ignore[method-assign]
    model = ALGOS[algo]()(hp["policy"], env, seed=seed, verbose=0, device="cpu", **algo_kwargs(algo, hp))
    wall, cpu, steps = _timed_learn(model, env, timer, n_envs, rollouts * rollout)
    env.close()
    t = timer.t
    parts = {}
    keys = [k for k, _ in layers]
    for i, k in enumerate(keys):  # exclusive: a layer's inclusive time minus its inner layer's
        parts[k] = t.get(k, 0.0) - (t.get(keys[i + 1], 0.0) if i + 1 < len(keys) else 0.0)
    for k in ("policy", "buffer", "train"):
        parts[k] = t.get(k, 0.0)
    parts["other"] = max(0.0, wall - t.get(keys[0], 0.0) - parts["policy"] - parts["buffer"] - parts["train"])
    return {"recipe": recipe, "reward": hp.get("reward", "env"), "n_envs": n_envs, "n_steps": n_steps,
            "torch_threads": torch_threads, "batch_size": hp["batch_size"],
            "rollouts": rollouts, "env_id": env_id, "env_steps": steps, "wall_s": wall, "steps_per_s": steps / wall,
            "cpu_s": cpu, "steps_per_cpu_s": steps / max(cpu, 1e-12),
            "collect_steps_per_s": steps / max(wall - parts["train"], 1e-12),
            "seconds": parts, "share": {k: v / wall for k, v in parts.items()}}


def markdown_recipes(results: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`measure_recipe` (and plain :func:`measure`) results: env-steps/s and the share of
    the wall time of each part."""
    cols = [k for k, _ in _LAYERS] + ["policy", "buffer", "train", "other"]
    lines = ["| run | n_envs | env steps | env-steps/s (end to end) | per CPU-second | collection only | "
             + " | ".join(cols) + " |", "|" + "---|" * (6 + len(cols))]
    for r in results:
        sh = r["share"]
        name = r.get("recipe") or f"plain SB3 PPO ({r['reward']} reward)"
        cells = [f"{sh[c]:.0%}" if c in sh else "-" for c in cols]
        if "recipe" not in r:  # plain measure(): env = kernel (+ reward wrapper)
            cells[cols.index("kernel")] = f"{sh['env']:.0%}"
        lines.append(f"| {name} | {r['n_envs']} | {r['env_steps']} | {r['steps_per_s']:,.0f} | "
                     f"{r['steps_per_cpu_s']:,.0f} | {r['collect_steps_per_s']:,.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def run(n_envs_list: Sequence[int] = (16, 256, 1024), rewards: Sequence[str] = ("env", "benchmark_v2"),
        rollouts: int = 2, env_id: str = DEFAULT_ENV, progress: Callable[[dict[str, Any]], None] | None = None
        ) -> list[dict[str, Any]]:
    """:func:`measure` for every (reward, n_envs); ``progress(result)`` after each."""
    out = []
    for reward in rewards:
        for n in n_envs_list:
            r = measure(int(n), reward, rollouts, env_id=env_id)
            out.append(r)
            if progress is not None:
                progress(r)
    return out


def markdown(results: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`measure` results."""
    lines = ["| reward | n_envs | rollout | env steps | env-steps/s (end to end) | per CPU-second | collection only | "
             "env | reward wrapper | policy fwd | buffer | updates | other |", "|" + "---|" * 13]
    for r in results:
        s, sh = r["seconds"], r["share"]
        rw = f"{s['reward'] / r['wall_s']:.0%}" if "reward" in s else "-"
        lines.append(f"| {r['reward']} | {r['n_envs']} | {r['n_envs'] * r['n_steps']} | {r['env_steps']} | "
                     f"{r['steps_per_s']:,.0f} | {r['steps_per_cpu_s']:,.0f} | {r['collect_steps_per_s']:,.0f} | "
                     f"{sh['env']:.0%} | {rw} | "
                     f"{sh['policy']:.0%} | {sh['buffer']:.0%} | {sh['train']:.0%} | {sh['other']:.0%} |")
    return "\n".join(lines)


__all__ = ["DEFAULT_ENV", "markdown", "markdown_recipes", "measure", "measure_recipe", "run"]
