"""A training run as a library: create a run folder, train (or resume) it, load it, score it.

:mod:`baselines.rl.train` is the ``dp-gym train`` application over these functions; :mod:`baselines.rl.seeds`
and :mod:`baselines.rl.sweep` call :func:`train` for each seed or trial.
"""

from __future__ import annotations

import json
import shlex
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import dp_gym  # noqa: F401
from baselines.rl.algos import algo_kwargs
from baselines.rl.curves import plot_learning_curve
from baselines.rl.envs import (
    env_config,
    episode_steps,
    eval_anchors,
    eval_seeds,
    make_train_env,
)
from baselines.rl.policy import spec_from_hyperparams
from baselines.rl.recipe import (
    ALGOS,
    ConfigError,
    check_algo,
    load_hyperparams,
    recipe_file,
)
from dp_gym.benchmark.report import build_report
from dp_gym.benchmark.suite import run_suite
from dp_gym.records import jsonable, package_versions

DEFAULT_ENV = "dp_gym/SupplyStationKeeping-v0"
RESUME_SEED_STRIDE = 7919  # a resumed session continues with fresh episode seeds: seed + 7919 * session index


def load_run(run_dir: str | Path) -> dict[str, Any]:
    """The ``config.json`` of a run folder to resume, with named errors for a missing folder, a missing or torn
    config, and a folder without ``model.zip``."""
    run = Path(run_dir)
    if not run.is_dir():
        raise ConfigError(f"--resume {run}: no such run folder")
    p = run / "config.json"
    if not p.exists():
        raise ConfigError(f"--resume {run}: no config.json (not a dp-gym train run folder)")
    try:
        cfg = json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"--resume {run}: config.json is not valid JSON ({exc}); the run cannot be resumed") from None
    missing = [k for k in ("algo", "env_id", "hyperparams", "seed") if not isinstance(cfg, dict) or k not in cfg]
    if missing:
        raise ConfigError(f"--resume {run}: config.json lacks {missing}; the run cannot be resumed")
    if not (run / "model.zip").exists():
        raise ConfigError(f"--resume {run}: no model.zip to continue from (the first checkpoint was never "
                          f"written); start a new run instead")
    return cfg


def _new_run(algo: str, env_id: str, config: str | Path | None, overrides: Mapping[str, Any] | None,
             run_dir: str | Path | None, seed: int, tensorboard: bool) -> tuple[Path, dict[str, Any]]:
    from dp_gym.sb3 import check_env_id  # optional: the rl extra (stable_baselines3)

    try:
        check_env_id(env_id, "env_id")  # before the run folder
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from None
    hp = load_hyperparams(algo, env_id, config, overrides)
    if run_dir is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        run_dir = Path("runs/rl") / f"{algo}_{hp['observation']}_{env_id.split('/')[-1]}_{stamp}"
    run = Path(run_dir)
    if (run / "model.zip").exists():
        raise ConfigError(f"--run-dir {run} already holds a trained model; continue it with --resume {run} or "
                          f"choose another folder")
    run.mkdir(parents=True, exist_ok=True)
    cfg = {
        "algo": algo,
        "env_id": env_id,
        "seed": int(seed),
        "config_file": str(recipe_file(algo, config)),
        "hyperparams": jsonable(hp),
        "observation": spec_from_hyperparams(hp).to_dict(),  # observer_timing absent in older runs: "predictor_v0"
        "env_config": env_config(env_id, hp["env_kwargs"]).to_dict(),
        "eval_seeds": eval_seeds(hp),
        "eval_episode_steps": episode_steps(env_id, hp),
        "tensorboard": bool(tensorboard),
    }
    (run / "config.json").write_text(json.dumps(cfg, indent=2))
    (run / "versions.json").write_text(json.dumps(package_versions(), indent=2))
    if int(hp["eval_freq"]) > 0 and hp.get("eval_anchors", True):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                (run / "eval_anchors.json").write_text(json.dumps(eval_anchors(env_id, hp), indent=2))
        except Exception as exc:  # the anchors are a plot aid only
            print(f"dp-gym train: could not evaluate the anchors: {exc}", file=sys.stderr)
    return run, cfg


def train(
    algo: str,
    env_id: str = DEFAULT_ENV,
    config: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    run_dir: str | Path | None = None,
    seed: int = 0,
    tensorboard: bool = False,
    progress_bar: bool = True,
    resume: str | Path | None = None,
    verbose: int = 0,
    device: str = "cpu",
    command: str | None = None,
    on_eval: Callable[[int, float], None] | None = None,
    torch_threads: int = 1,
) -> Path:
    """Train and return the run folder (see module doc). ``resume`` continues a run folder to its budget
    (``overrides`` may then only raise ``n_timesteps``); ``on_eval(timesteps, mean_return)`` after each evaluation.
    A new run whose recipe names a ``bc_teacher`` starts from a behaviour-cloned network
    (:func:`baselines.rl.clone.clone_start`, ``clone.json``); ``torch_threads``: torch's intra-op threads (1: two
    runs side by side on two cores; 2: one run alone)."""
    import torch

    from baselines.rl.callbacks import RunCallback, save_model  # optional: the rl extra (stable_baselines3)
    from baselines.rl.clone import clone_start, freeze_normalization  # optional: the rl extra (stable_baselines3)

    if isinstance(torch_threads, bool) or not isinstance(torch_threads, int) or torch_threads < 1:
        raise ConfigError(f"torch_threads must be a positive integer, got {torch_threads!r}")
    torch.set_num_threads(torch_threads)
    t0 = time.time()
    if resume is not None:
        cfg = load_run(resume)
        run = Path(resume)
        extra = sorted(set(overrides or {}) - {"n_timesteps"})
        if extra:
            raise ConfigError(f"--resume {run}: the run's config is fixed; cannot override {extra} (only -n)")
        algo, env_id, hp, seed = check_algo(cfg["algo"]), cfg["env_id"], cfg["hyperparams"], int(cfg["seed"])
        if overrides and "n_timesteps" in overrides:
            hp["n_timesteps"] = int(overrides["n_timesteps"])
        tb = bool(cfg.get("tensorboard", False))
    else:
        algo = check_algo(algo)
        run, cfg = _new_run(algo, env_id, config, overrides, run_dir, seed, tensorboard)
        hp, tb = cfg["hyperparams"], tensorboard
    with (run / "command.txt").open("a") as f:
        f.write((command or shlex.join(["dp-gym", "train", *sys.argv[1:]])) + "\n")

    cls = ALGOS[algo]()
    resuming = resume is not None
    timing_path = run / "timing.json"
    n_prev = len(json.loads(timing_path.read_text())["sessions"]) if timing_path.exists() else 0
    env = make_train_env(env_id, hp, seed + RESUME_SEED_STRIDE * n_prev if resuming else seed,
                         run / "vecnormalize.pkl" if resuming else None)
    tb_log = str(run / "tb") if tb else None
    if resuming:
        model = cls.load(str(run / "model.zip"), env=env, device=device, tensorboard_log=tb_log)
    else:

        model = cls(hp["policy"], env, seed=seed, verbose=verbose, tensorboard_log=tb_log, device=device,
                    **algo_kwargs(algo, hp))
        if hp.get("bc_teacher", "none") != "none":  # runs from before the key have none
            clone_start(model, env, hp, run, progress=progress_bar)
    freeze_normalization(env, hp)  # bc_freeze_normalize: the clone's statistics through RL, also on resume
    remaining = int(hp["n_timesteps"]) - int(model.num_timesteps)
    cb = RunCallback(run, env_id, hp, algo, t0, on_eval)
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=cb, progress_bar=progress_bar,
                    reset_num_timesteps=not resuming, tb_log_name="run")
    save_model(model, run)
    if remaining > 0 and int(hp["eval_freq"]) > 0 and cb.last_eval_t != int(model.num_timesteps):
        cb.init_callback(model)
        cb.run_eval()
    info = {"num_timesteps": int(model.num_timesteps), "wall_time_s": round(time.time() - t0, 1),
            "stopped_by": "max_wall_time" if cb.wall_stop else "n_timesteps"}
    prev = json.loads(timing_path.read_text()) if timing_path.exists() else {"sessions": []}
    prev["sessions"].append(info)
    prev["total_wall_time_s"] = round(sum(s["wall_time_s"] for s in prev["sessions"]), 1)
    timing_path.write_text(json.dumps(prev, indent=2))
    plot_learning_curve(run)
    env.close()
    return run


def bench_run(run_dir: str | Path, scenarios: Sequence[str] = ("calm_station_keeping",), n_seeds: int = 10,
              extra_policies: Sequence[str] = (), workers: int = 1, progress: bool = False) -> str:
    """Score a run with the benchmark runner (``sb3:RUN``) next to the reference and zero-thrust anchors;
    writes the tables to ``RUN/bench/`` and returns the markdown."""

    run_dir = Path(run_dir)
    pols = ["reference", "zero", *extra_policies, f"{run_dir.name}=sb3:{run_dir}"]
    rows = run_suite(list(scenarios), pols, run_dir / "bench", n_seeds=n_seeds, workers=workers, progress=progress)
    md, _ = build_report(rows, run_dir / "bench")
    return md


# --- CLI ----------------------------------------------------------------------------------------


__all__ = ["DEFAULT_ENV", "RESUME_SEED_STRIDE", "bench_run", "load_run", "train"]
