"""Training recipes: the ``configs/rl/*.yml`` files, resolved and checked into one flat dict of hyperparameters.

A recipe file has two readers, rl_zoo3 and ``dp-gym train``, and is laid out so that both read it unchanged::

    default: &default              # rl_zoo3 reads the ENV_ID block, else `default` (it never merges blocks)
      n_timesteps: 1000000         # zoo keys: n_timesteps, n_envs, policy, normalize, policy_kwargs,
      n_envs: 16                   #   env_kwargs, noise_type, noise_std + the algorithm's constructor arguments
      policy: MlpPolicy
      learning_rate: lin_3.0e-4
    dp_gym/SupplyStationKeeping-v0:
      <<: *default                 # YAML merge key: the env block inherits `default`
      n_timesteps: 2000000
    dp_gym:                        # ignored by rl_zoo3: the project's run keys (:data:`PROJECT_KEYS`)
      default: {observation: observer, eval_freq: 100000}
      dp_gym/SupplyStationKeeping-v0: {max_episode_steps: 1500}
    search_space: {...}            # optional, read by ``dp-gym sweep`` only (:mod:`baselines.rl.sweep`)

Resolution for (algo, env id): :data:`RUN_KEYS` defaults < zoo block (env id's, else ``default``) <
``dp_gym.default`` < ``dp_gym.<env id>`` < overrides. Every key and value is checked here, with an error naming
the key and what is allowed (:class:`ConfigError`); nothing reaches SB3 unchecked.

The recipes ship inside the package (``baselines/configs/rl``) and are found with :mod:`importlib.resources`;
``--config`` takes a path or the name of a shipped recipe (``ppo_calm``).
"""

from __future__ import annotations

import inspect
import math
import re
from collections.abc import Mapping
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import numpy as np

from baselines.rl.algos import (
    ALGO_NAMES,
    ALGOS,
    SCHEDULE_KEYS,
    ZOO_ALGO_NAMES,
    ConfigError,
    algo_params,
    check_algo,
    policy_kwargs,
)
from baselines.rl.envs import check_eval_scenarios
from dp_gym.envs.config import DPEnvConfig

RECIPES: Traversable = resources.files("baselines") / "configs" / "rl"
PROJECT_BLOCK = "dp_gym"
SEARCH_SPACE_BLOCK = "search_space"

# keys rl_zoo3 understands besides the algorithm's constructor arguments (they live in the zoo block)
ZOO_KEYS: dict[str, Any] = {
    "n_timesteps": 1_000_000,  # environment steps (summed over sub-envs)
    "n_envs": 16,
    "policy": "MlpPolicy",
    "normalize": True,  # bool or dict of VecNormalize kwargs (norm_obs, norm_reward, clip_obs, gamma, ...)
    "env_kwargs": {},  # DPEnvConfig overrides for training and in-training evaluation
    "noise_type": None,  # TD3/SAC action noise: normal | ornstein-uhlenbeck
    "noise_std": 0.1,
}
# keys only dp-gym train knows (they live in the `dp_gym:` block, which rl_zoo3 does not read)
PROJECT_KEYS: dict[str, Any] = {
    "observation": "observer",  # raw_stack | raw_recurrent | observer
    "features": "relative",  # relative | raw | reference (observer only: no raw measurement features)
    "action_rate_penalty": 0.0,  # training-only reward shaping: - c * sum_i |a_i(k) - a_i(k-1)| per step
    "n_stack": 1,
    "stack_stride": 1,
    "max_episode_steps": None,  # None: the env id's time limit
    "eval_freq": 50_000,  # environment steps between evaluations (0: none)
    "n_eval_episodes": 8,
    "eval_max_episode_steps": None,  # None: max_episode_steps
    "checkpoint_freq": 100_000,  # environment steps between checkpoints of model + normalisation
    "eval_anchors": True,  # evaluate the reference / zero controllers once for the learning-curve plot
    "randomization": None,  # domain randomisation block (baselines.rl.randomization); None: the env id as is
    "residual": "none",  # none | reference: the applied action is the reference policy's + residual_scale * net
    "residual_scale": 0.3,  # (0, 2]: bound of the residual per normalised thrust axis (baselines.rl.residual)
    "max_wall_time": None,  # seconds of training after which learning stops and the run is finalised; None: off
    "reward": "env",  # env | benchmark_v2: minus the per-step terms of the v2 benchmark cost (baselines.rl.reward)
    "reward_kwargs": {},  # benchmark_v2 settings (baselines.rl.reward.BenchmarkReward: scale, form, lop_cost, ...)
    "eval_scenarios": [],  # v2-suite scenarios scored during training (baselines.rl.callbacks); []: none
    "eval_scenario_seeds": 2,  # seeds per scenario of that evaluation (disjoint from the benchmark's)
    "bc_teacher": "none",  # none | reference | extended: behaviour-cloned start of a pure policy (baselines.rl.clone)
    "bc_steps": 2000,  # demonstration steps per env of the cloned start
    "bc_epochs": 10,  # epochs of the cloned start's fit over the demonstrations
    "bc_learning_rate": 1.0e-3,  # Adam step of that fit
    "bc_batch_size": 0,  # minibatch of that fit (0: batch_size)
    "bc_lr_schedule": "constant",  # constant | cosine: that fit's Adam step held or decayed to 0 over each fit
    "bc_dagger_iters": 0,  # DAgger iterations after the cloned start (the clone drives, the teacher labels)
    "bc_dagger_steps": 1000,  # learner-driven steps per env of each DAgger iteration
    "bc_dagger_epochs": 5,  # epochs of each DAgger refit over the aggregate
    "bc_freeze_normalize": False,  # keep VecNormalize's statistics at the clone's through RL (and on resume)
}
RUN_KEYS: dict[str, Any] = {**ZOO_KEYS, **PROJECT_KEYS}
# rl_zoo3 keys that dp-gym train does not implement (refused by name rather than ignored)
ZOO_ONLY_KEYS = ("frame_stack", "env_wrapper", "vec_env_wrapper", "callback", "monitor_kwargs")
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")
# algorithm arguments with a range beyond their type
_POSITIVE_INT = ("n_steps", "batch_size", "n_epochs", "buffer_size", "n_envs", "n_timesteps", "n_eval_episodes",
                 "n_stack", "stack_stride")
MAX_N_ENVS = 10**7  # DPVectorEnv's num_envs bound
_NONNEG_INT = ("learning_starts", "eval_freq", "checkpoint_freq", "policy_delay")
_UNIT_INTERVAL = ("gamma", "gae_lambda", "tau")


# --- files --------------------------------------------------------------------------------------


def packaged_recipes() -> list[str]:
    """Names of the recipes shipped in the package (``ppo``, ``ppo_calm``, ...)."""
    return sorted(p.name[:-4] for p in RECIPES.iterdir() if p.name.endswith(".yml"))


def recipe_file(algo: str, config: str | Path | None = None) -> Traversable | Path:
    """The recipe file: ``config`` as a path, else as a shipped recipe's name, else the algorithm's own."""
    if config is None:
        return RECIPES / f"{check_algo(algo)}.yml"
    p = Path(config)
    name = str(config).removesuffix(".yml")
    if p.is_file():
        return p
    if name in packaged_recipes():  # a shipped name, even where a folder of that name exists (e.g. its run folder)
        return RECIPES / f"{name}.yml"
    if p.exists():
        raise ConfigError(f"--config {config}: not a file")
    raise ConfigError(f"--config {config}: no such file, nor a shipped recipe "
                      f"(shipped: {', '.join(packaged_recipes())})")


def read_recipe(path: Traversable | Path) -> dict[str, Any]:
    """The parsed YAML mapping of a recipe file, with named errors for a missing, malformed or non-mapping file."""
    import yaml

    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"config file {path}: cannot be read ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {path}: malformed YAML: {exc}") from None
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path}: top level must be a mapping of env ids (and 'default', "
                          f"'{PROJECT_BLOCK}') to blocks, got {type(data).__name__}")
    return data


def _block(data: Mapping[str, Any], name: str, where: str) -> dict[str, Any]:
    b = data.get(name)
    if b is None:
        return {}
    if not isinstance(b, dict):
        raise ConfigError(f"{where}: block {name!r} must be a mapping, got {type(b).__name__}")
    return dict(b)


# --- resolution ---------------------------------------------------------------------------------


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None,
                     overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Resolve and check the config for (algo, env id) (see module doc). ``overrides`` may set one key of a
    dict-valued key with a dotted name (``env_kwargs.position_scale``)."""
    algo = check_algo(algo)
    p = recipe_file(algo, path)
    data = read_recipe(p)
    if env_id not in data and "default" not in data:
        raise ConfigError(f"{p} has no block for {env_id!r} and no 'default' block; blocks: {sorted(data)}")
    zoo = _block(data, env_id if env_id in data else "default", str(p))
    project = _block(data, PROJECT_BLOCK, str(p))
    unknown_sub = sorted(k for k, v in project.items() if k != "default" and not (isinstance(v, dict) and "/" in k))
    if unknown_sub:
        raise ConfigError(f"{p}: block {PROJECT_BLOCK!r} holds 'default' and env-id blocks, got {unknown_sub}")
    proj = {**_block(project, "default", f"{p}: {PROJECT_BLOCK}"), **_block(project, env_id, f"{p}: {PROJECT_BLOCK}")}
    misplaced = sorted(set(zoo) & set(PROJECT_KEYS))
    if misplaced:
        raise ConfigError(f"{p}: key(s) {misplaced} belong in the '{PROJECT_BLOCK}:' block (rl_zoo3 passes every "
                          f"key of an env block to the algorithm)")
    misplaced = sorted(set(proj) - set(PROJECT_KEYS))
    if misplaced:
        raise ConfigError(f"{p}: key(s) {misplaced} in the '{PROJECT_BLOCK}:' block are not project keys "
                          f"(valid there: {sorted(PROJECT_KEYS)}); algorithm and zoo keys go in the env block")
    for where, b in (("env block", zoo), (PROJECT_BLOCK, proj)):
        _refuse_numeric_strings(b, f"{p}: {where}")
    merged: dict[str, Any] = {**RUN_KEYS, **zoo, **proj}
    for k, v in (overrides or {}).items():
        head, dot, sub = str(k).partition(".")
        if dot:
            if not isinstance(merged.get(head), dict):
                raise ConfigError(f"override {k!r}: {head!r} is not a mapping key (dotted keys set one entry of "
                                  f"env_kwargs, normalize or policy_kwargs given as a mapping)")
            merged[head] = {**merged[head], sub: v}
        else:
            merged[k] = v
    return check_hyperparams(algo, merged, str(p))


_FLOAT_RE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)$")


def _refuse_numeric_strings(x: Any, where: str) -> None:
    """YAML 1.1 (PyYAML, hence rl_zoo3) reads ``2.0e6`` as a string: refuse it in files, naming the key."""
    if isinstance(x, dict):
        for k, v in x.items():
            _refuse_numeric_strings(v, f"{where}: {k}")
    elif isinstance(x, list):
        for v in x:
            _refuse_numeric_strings(v, where)
    elif isinstance(x, str) and _FLOAT_RE.match(x.strip()):
        raise ConfigError(f"{where} = {x!r} is a string to YAML 1.1 (PyYAML, rl_zoo3); write the number with a "
                          f"dot and a signed exponent (2.0e+6) or in full (2000000)")


def parse_value(text: str) -> Any:
    """A command-line value (``--params KEY=VALUE``): YAML, with ``1e-4`` / ``2.0e6`` read as numbers."""
    import yaml

    try:
        v = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"value {text!r} is not valid YAML: {exc}") from None
    return _coerce_numbers(v)


def _coerce_numbers(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _coerce_numbers(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_coerce_numbers(v) for v in x]
    if isinstance(x, str) and _FLOAT_RE.match(x.strip()):
        return float(x)
    return x


# --- checks -------------------------------------------------------------------------------------


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool | np.bool_)


def _number(key: str, v: Any, where: str) -> float:
    if not _is_number(v) or not math.isfinite(float(v)):
        raise ConfigError(f"{where}: {key} must be a finite number, got {v!r}")
    return float(v)


def _integer(key: str, v: Any, where: str, low: int) -> int:
    if not _is_number(v) or not math.isfinite(float(v)) or float(v) != int(v):
        raise ConfigError(f"{where}: {key} must be an integer >= {low}, got {v!r}")
    if int(v) < low:
        raise ConfigError(f"{where}: {key} must be an integer >= {low}, got {v!r}")
    return int(v)


def _schedule_ok(key: str, v: Any, where: str) -> None:
    if isinstance(v, str):
        head, _, x = v.partition("_")
        try:
            ok = head == "lin" and float(x) > 0 and math.isfinite(float(x))
        except ValueError:
            ok = False
        if not ok:
            raise ConfigError(f"{where}: {key} must be a positive number or a schedule 'lin_<x>', got {v!r}")
    elif _number(key, v, where) <= 0 and key == "learning_rate":
        raise ConfigError(f"{where}: learning_rate must be > 0, got {v!r}")


def _check_keys(algo: str, hp: Mapping[str, Any], params: Mapping[str, Any], where: str) -> None:
    valid = set(RUN_KEYS) | set(params)
    zoo_only = sorted(set(hp) & set(ZOO_ONLY_KEYS))
    if zoo_only:
        raise ConfigError(f"{where}: rl_zoo3 key(s) {zoo_only} are not supported by dp-gym train")
    unknown = sorted(set(hp) - valid)
    if unknown:
        raise ConfigError(f"unknown config key(s) {unknown} for algorithm {algo!r} ({where}); valid keys: "
                          f"{sorted(valid)}")


def _check_numbers(hp: dict[str, Any], where: str) -> None:
    """The integer and numeric run keys (integers converted to ``int`` in place)."""
    for k in _POSITIVE_INT:
        if k in hp:
            hp[k] = _integer(k, hp[k], where, 1)
    if hp["n_envs"] > MAX_N_ENVS:
        raise ConfigError(f"{where}: n_envs must be an integer in [1, {MAX_N_ENVS}] (the native vector env's "
                          f"limit), got {hp['n_envs']!r}")
    for k in _NONNEG_INT:
        if k in hp:
            hp[k] = _integer(k, hp[k], where, 0)
    for k in ("max_episode_steps", "eval_max_episode_steps"):
        if hp[k] is not None:
            hp[k] = _integer(k, hp[k], where, 1)
    for k in _UNIT_INTERVAL:
        if k in hp and not 0.0 < _number(k, hp[k], where) <= 1.0:
            raise ConfigError(f"{where}: {k} must be in (0, 1], got {hp[k]!r}")
    if _number("action_rate_penalty", hp["action_rate_penalty"], where) < 0:
        raise ConfigError(f"{where}: action_rate_penalty must be >= 0, got {hp['action_rate_penalty']!r}")
    if hp["max_wall_time"] is not None and _number("max_wall_time", hp["max_wall_time"], where) <= 0:
        raise ConfigError(f"{where}: max_wall_time must be a number of seconds > 0 or null, "
                          f"got {hp['max_wall_time']!r}")
    hp["eval_scenario_seeds"] = _integer("eval_scenario_seeds", hp["eval_scenario_seeds"], where, 1)


def _check_kinds(algo: str, hp: Mapping[str, Any], where: str) -> None:
    """The flags, the policy name, ``normalize`` and the action noise."""
    if not isinstance(hp["eval_anchors"], bool):
        raise ConfigError(f"{where}: eval_anchors must be true or false, got {hp['eval_anchors']!r}")
    if not isinstance(hp["policy"], str):
        raise ConfigError(f"{where}: policy must be a policy name such as MlpPolicy, got {hp['policy']!r}")
    if algo == "recurrentppo" and "Lstm" not in hp["policy"]:
        raise ConfigError(f"recurrentppo needs an LSTM policy (e.g. MlpLstmPolicy), got {hp['policy']!r}")
    norm = hp["normalize"]
    if isinstance(norm, dict):
        bad = sorted(set(norm) - set(NORMALIZE_KEYS))
        if bad:
            raise ConfigError(f"{where}: normalize key(s) {bad} unknown; valid: {list(NORMALIZE_KEYS)}")
    elif not isinstance(norm, bool):
        raise ConfigError(f"{where}: normalize must be true, false or a mapping of {list(NORMALIZE_KEYS)}, "
                          f"got {norm!r}")
    if hp["noise_type"] is not None:
        if hp["noise_type"] not in NOISE_TYPES or algo not in ("sac", "td3"):
            raise ConfigError(f"{where}: noise_type must be one of {list(NOISE_TYPES)} (sac, td3 only) or null, "
                              f"got {hp['noise_type']!r} for {algo}")
        if _number("noise_std", hp["noise_std"], where) <= 0:
            raise ConfigError(f"{where}: noise_std must be > 0, got {hp['noise_std']!r}")
    if hp["observation"] == "raw_recurrent" and algo != "recurrentppo":
        raise ConfigError(f"observation 'raw_recurrent' needs algo recurrentppo, got {algo!r}")


def _named(where: str, fn: Any, *args: Any, prefix: str = "") -> Any:
    """``fn(*args)``, its ValueError / TypeError / KeyError a :class:`ConfigError` naming ``where``."""
    try:
        return fn(*args)
    except (ValueError, TypeError, KeyError) as exc:
        raise ConfigError(f"{where}: {prefix}{exc}") from None


def _check_dp_gym(hp: dict[str, Any], where: str) -> None:
    """The dp_gym keys: observation / residual spec, randomisation, reward, evaluation scenarios, env kwargs."""
    from baselines.rl.clone import check_clone  # optional: the rl extra (stable_baselines3)
    from baselines.rl.policy import spec_from_hyperparams  # optional: the rl extra (stable_baselines3)
    from baselines.rl.randomization import parse_randomization  # optional: the rl extra (stable_baselines3)
    from baselines.rl.reward import REWARDS, BenchmarkReward  # optional: the rl extra (stable_baselines3)

    _named(where, spec_from_hyperparams, hp)
    _named(where, parse_randomization, hp["randomization"])
    _named(where, check_clone, hp)
    if hp["reward"] not in REWARDS:
        raise ConfigError(f"{where}: reward must be one of {list(REWARDS)}, got {hp['reward']!r}")
    if not isinstance(hp["reward_kwargs"] or {}, dict):
        raise ConfigError(f"{where}: reward_kwargs must be a mapping, got {hp['reward_kwargs']!r}")
    if hp["reward_kwargs"] and hp["reward"] != "benchmark_v2":
        raise ConfigError(f"{where}: reward_kwargs are settings of reward: benchmark_v2, got reward {hp['reward']!r}")
    _named(where, BenchmarkReward.from_dict, hp["reward_kwargs"])
    hp["eval_scenarios"] = _named(where, check_eval_scenarios, hp["eval_scenarios"], prefix="eval_scenarios: ")
    if not isinstance(hp["env_kwargs"] or {}, dict):
        raise ConfigError(f"{where}: env_kwargs must be a mapping of DPEnvConfig fields, got {hp['env_kwargs']!r}")
    _named(where, DPEnvConfig.from_dict, hp["env_kwargs"] or {}, prefix="env_kwargs: ")


def check_hyperparams(algo: str, hp: Mapping[str, Any], where: str = "config") -> dict[str, Any]:
    """Check every key and value of a resolved config; returns it with integers as ``int``."""
    algo = check_algo(algo)
    params = algo_params(algo)
    hp = dict(hp)
    _check_keys(algo, hp, params, where)
    _check_numbers(hp, where)
    _check_kinds(algo, hp, where)
    for k in SCHEDULE_KEYS:
        if k in hp and not (k == "clip_range_vf" and hp[k] is None):
            _schedule_ok(k, hp[k], where)
    _check_algo_types(algo, hp, params, where)
    if "policy_kwargs" in hp:
        policy_kwargs(hp["policy_kwargs"])
    _check_dp_gym(hp, where)
    return hp


def _check_algo_types(algo: str, hp: Mapping[str, Any], params: Mapping[str, inspect.Parameter], where: str) -> None:
    """Algorithm arguments against the type of their default (bool / int / float), with the known exceptions."""
    for k, par in params.items():
        if k not in hp or k in SCHEDULE_KEYS or k == "policy_kwargs":
            continue
        v, d = hp[k], par.default
        if k == "train_freq":
            ok = (_is_number(v) and int(v) == v and v >= 1) or (
                isinstance(v, list | tuple) and len(v) == 2 and _is_number(v[0]) and v[1] in ("step", "episode"))
            if not ok:
                raise ConfigError(f"{where}: train_freq must be an integer >= 1 or [n, 'step' | 'episode'], got {v!r}")
        elif k in ("ent_coef", "target_entropy") and isinstance(v, str):
            if not re.fullmatch(r"auto(_\d+(\.\d*)?([eE][-+]?\d+)?)?", v) or algo != "sac":
                raise ConfigError(f"{where}: {k} must be a number or 'auto' / 'auto_<x>' (sac), got {v!r}")
        elif k == "gradient_steps":
            if not (_is_number(v) and int(v) == v and (v >= 1 or v == -1)):
                raise ConfigError(f"{where}: gradient_steps must be an integer >= 1 or -1, got {v!r}")
        elif isinstance(d, bool):
            if not isinstance(v, bool):
                raise ConfigError(f"{where}: {k} must be true or false, got {v!r}")
        elif isinstance(d, int | float) and d is not None:
            _number(k, v, where)
            if isinstance(d, int) and float(v) != int(v):
                raise ConfigError(f"{where}: {k} must be an integer, got {v!r}")


__all__ = [
    "ALGOS", "ALGO_NAMES", "ConfigError", "PROJECT_KEYS", "RECIPES", "RUN_KEYS", "ZOO_ALGO_NAMES", "ZOO_KEYS",
    "check_algo", "check_hyperparams", "load_hyperparams", "packaged_recipes", "parse_value", "read_recipe",
    "recipe_file",
]
