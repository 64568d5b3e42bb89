"""``dp-gym train``: train an SB3 / sb3-contrib agent on a dp_gym env (PPO, SAC, TD3, RecurrentPPO).

The application over a small library: recipes (:mod:`baselines.rl.recipe`), envs (:mod:`baselines.rl.envs`),
the training callback (:mod:`baselines.rl.callbacks`), learning curves (:mod:`baselines.rl.curves`), several
seeds locally or on Ray (:mod:`baselines.rl.seeds`) and Ray Tune sweeps (:mod:`baselines.rl.sweep`).

Run folder (``--run-dir``, default ``runs/rl/<algo>_<observation>_<env>_<timestamp>``): ``model.zip``,
``vecnormalize.pkl``, ``best_model.zip`` (best evaluation), ``config.json`` (resolved), ``command.txt``,
``versions.json``, ``evaluations.csv`` (timesteps, mean/std eval return, wall time), ``train_episodes.csv``,
``learning_curve.png``, optional ``tb/`` (tensorboard). ``model.zip`` and ``vecnormalize.pkl`` are
checkpointed every ``checkpoint_freq`` steps; ``--resume DIR`` continues from them up to ``n_timesteps``.
With ``--seeds S1 S2 ...`` the run folder is a parent holding ``seed_<S>/`` run folders and the summary.

Evaluation during training: deterministic, ``n_eval_episodes`` episodes in parallel on seeds
``EVAL_SEED_BASE + i`` (disjoint from the training seed stream and from the benchmark's evaluation seeds), run
through the same inference path as :class:`baselines.rl.policy.SB3Policy`.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.rl.envs import (
    EVAL_SEED_BASE,
    evaluate,
)
from baselines.rl.recipe import (
    ALGO_NAMES,
    ALGOS,
    ConfigError,
    check_algo,
    load_hyperparams,
    parse_value,
)
from baselines.rl.run import DEFAULT_ENV, bench_run, load_run, train
from baselines.rl.seeds import train_seeds
from dp_gym.benchmark.scenarios import SCENARIOS
from dp_gym.raycluster import check_address


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="dp-gym train", description="Train an SB3 / sb3-contrib agent on a dp_gym env.")
    p.add_argument("--algo", choices=(*ALGO_NAMES, "ppo_lstm"), help="algorithm")
    p.add_argument("--env", help=f"env id (default: {DEFAULT_ENV})")
    p.add_argument("--config", help="recipe: a YAML path or a shipped recipe's name (default: the algorithm's)")
    p.add_argument("--observation", choices=("raw_stack", "raw_recurrent", "observer"), help="observation variant")
    p.add_argument("-n", "--n-timesteps", type=float, help="training budget [env steps], > 0")
    p.add_argument("--params", "--hyperparams", nargs="+", default=[], metavar="KEY=VALUE",
                   help="config overrides (YAML values), e.g. learning_rate=1e-4 n_envs=8 env_kwargs.position_scale=2")
    p.add_argument("--seed", type=int, help="seed of a single run (default 0)")
    p.add_argument("--seeds", type=int, nargs="+", metavar="S", help="train one run per seed into RUN_DIR/seed_<S>")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="with --seeds: run the seeds one after another here (local) or as Ray tasks (ray)")
    p.add_argument("--address", help="Ray cluster address (ray backend; default: start a local Ray)")
    p.add_argument("--num-cpus", type=int, help="CPUs of the local Ray started without --address")
    p.add_argument("--run-dir", help="run folder (default runs/rl/<algo>_<obs>_<env>_<time>)")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR up to its n_timesteps (or -n)")
    p.add_argument("--tensorboard", action="store_true", help="log to RUN/tb")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--device", default="cpu")
    p.add_argument("--torch-threads", type=int, default=1, metavar="N",
                   help="torch intra-op threads of a single run (default 1: two runs side by side on two cores)")
    p.add_argument("-v", "--verbose", type=int, default=0)
    p.add_argument("--bench", nargs="*", metavar="SCENARIO",
                   help="after training, score the run on these scenarios (default calm_station_keeping) "
                        "against the reference and zero policies")
    p.add_argument("--bench-seeds", type=int, default=10)
    return p


def parse_overrides(items: Sequence[str], n_timesteps: float | None = None,
                    observation: str | None = None) -> dict[str, Any]:
    """``--params KEY=VALUE ...`` (+ ``-n``, ``--observation``) as a dict of overrides, checked by name."""
    overrides: dict[str, Any] = {}
    for kv in items:
        k, eq, v = kv.partition("=")
        if not eq or not k:
            raise ConfigError(f"--params expects KEY=VALUE, got {kv!r}")
        try:
            overrides[k] = parse_value(v)
        except ConfigError as exc:
            raise ConfigError(f"--params {k}: {exc}") from None
    if observation:
        overrides["observation"] = observation
    if n_timesteps is not None:
        if not np.isfinite(n_timesteps) or n_timesteps <= 0 or n_timesteps != int(n_timesteps):
            raise ConfigError(f"-n/--n-timesteps must be a positive integer number of env steps, got {n_timesteps:g}")
        overrides["n_timesteps"] = int(n_timesteps)
    return overrides


def _check_resume(args: argparse.Namespace, overrides: Mapping[str, Any]) -> None:
    """``--resume DIR``: the run's own config; nothing given that conflicts with it."""
    cfg = load_run(args.resume)
    conflicts = [f"--params {k}" for k in overrides if k not in ("n_timesteps",)]
    for flag, given, stored in (("--algo", args.algo and check_algo(args.algo), cfg["algo"]),
                                ("--env", args.env, cfg["env_id"]), ("--seed", args.seed, cfg["seed"])):
        if given is not None and given != stored:
            conflicts.append(f"{flag} {given} (the run has {stored})")
    for flag, given in (("--config", args.config), ("--seeds", args.seeds), ("--tensorboard", args.tensorboard),
                        ("--run-dir", (args.run_dir and Path(args.run_dir) != Path(args.resume)) or None)):
        if given:
            conflicts.append(flag)
    if conflicts:
        raise ConfigError(f"--resume {args.resume} continues the run with its own config; conflicting: "
                          f"{', '.join(conflicts)}")


def _check_seeds(args: argparse.Namespace) -> None:
    """``--seed`` / ``--seeds`` and what goes with several seeds."""
    if args.seed is not None and args.seeds:
        raise ConfigError("--seed and --seeds exclude each other")
    if args.seeds:
        if len(set(args.seeds)) != len(args.seeds) or min(args.seeds) < 0:
            raise ConfigError(f"--seeds must be distinct non-negative integers, got {args.seeds}")
        if args.bench is not None:
            raise ConfigError("--bench scores a single run; with --seeds, score the seed folders with "
                              "dp-gym bench --policies NAME=sb3:RUN_DIR/seed_<S> ...")
    elif args.seed is not None and args.seed < 0:
        raise ConfigError(f"--seed must be a non-negative integer, got {args.seed}")


def _check_backend(args: argparse.Namespace) -> None:
    """``--backend``, ``--address`` (probed) and ``--num-cpus``."""
    if args.backend != "ray" and (args.address or args.num_cpus is not None):
        raise ConfigError("--address and --num-cpus need --backend ray")
    if args.backend == "ray" and not args.seeds:
        raise ConfigError("--backend ray runs several seeds: give --seeds S1 S2 ...")
    if args.address is not None:
        try:
            args.address = check_address(args.address)  # format, then a short TCP probe: before any folder
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    if args.num_cpus is not None and args.num_cpus < 1:
        raise ConfigError(f"--num-cpus must be >= 1, got {args.num_cpus}")


def _check_bench_and_device(args: argparse.Namespace) -> None:
    if args.torch_threads < 1:
        raise ConfigError(f"--torch-threads must be >= 1, got {args.torch_threads}")
    if args.bench_seeds < 1:
        raise ConfigError(f"--bench-seeds must be >= 1, got {args.bench_seeds}")
    if args.bench:

        unknown = [s for s in args.bench if s not in SCENARIOS]
        if unknown:
            raise ConfigError(f"--bench: unknown scenario(s) {unknown}; valid: {', '.join(sorted(SCENARIOS))}")
    try:
        import torch

        torch.device(args.device)
    except RuntimeError as exc:
        raise ConfigError(f"--device {args.device!r}: {exc}") from None


def _check_args(args: argparse.Namespace, overrides: Mapping[str, Any]) -> None:
    """Every CLI argument checked before anything is trained or written."""
    if args.resume is not None:
        _check_resume(args, overrides)
    elif args.algo is None:
        raise ConfigError("--algo is required (or --resume DIR)")
    if args.env is not None:
        from dp_gym.sb3 import check_env_id  # optional: the rl extra (stable_baselines3)

        try:
            check_env_id(args.env, "--env")  # '' is refused, not read as the default
        except (TypeError, ValueError) as exc:
            raise ConfigError(str(exc)) from None
    _check_seeds(args)
    _check_backend(args)
    _check_bench_and_device(args)
    if args.resume is None:
        load_hyperparams(args.algo, DEFAULT_ENV if args.env is None else args.env, args.config, overrides)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    cmd = shlex.join(["dp-gym", "train", *argv])
    try:
        overrides = parse_overrides(args.params, args.n_timesteps, args.observation)
        _check_args(args, overrides)
        env_id = DEFAULT_ENV if args.env is None else args.env
        if args.seeds:

            summary = train_seeds(args.algo, args.seeds, env_id, args.config, overrides,
                                  args.run_dir, backend=args.backend, address=args.address, num_cpus=args.num_cpus,
                                  device=args.device, command=cmd, progress=not args.no_progress)
            print(f"run folder: {summary['parent']}")
            final = summary["final"]
            if final:
                print(f"final evaluation return over {final['n']} seeds: {final['mean']:.4g} ± {final['std']:.3g}")
            return 1 if summary["failed"] else 0
        run = train(args.algo or "", env_id, args.config, overrides, args.run_dir,
                    0 if args.seed is None else args.seed, args.tensorboard, not args.no_progress, args.resume,
                    args.verbose, args.device, command=cmd, torch_threads=args.torch_threads)
    except ConfigError as exc:
        print(f"dp-gym train: {exc}", file=sys.stderr)
        return 2
    print(f"run folder: {run}")
    if args.bench is not None:
        print(bench_run(run, args.bench or ["calm_station_keeping"], args.bench_seeds))
    return 0


__all__ = ["ALGOS", "ALGO_NAMES", "ConfigError", "EVAL_SEED_BASE", "bench_run", "evaluate", "load_hyperparams",
           "load_run", "main", "parse_overrides", "train"]


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
