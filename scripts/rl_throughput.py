"""SB3 PPO training throughput on the native env, end to end, and where the time goes (RL v3, issue 27); a thin
CLI over :func:`baselines.rl.throughput.run`.

    PYTHONPATH=$PWD nice -n 10 python scripts/rl_throughput.py --n-envs 16 256 1024 --rollouts 2 --out runs/rl_tp

    # RL v3 headline recipes as dp-gym train builds them, beside plain SB3 PPO on the plain env (same n_envs, n_steps):
    PYTHONPATH=$PWD nice -n 19 python scripts/rl_throughput.py --recipes ppo_v3_pure ppo_v3_residual_extended \
        --n-envs 256 --n-steps 128 --rollouts 2 --env dp_gym/SupplyStationKeeping-v2 --out runs/rl_v3/throughput

Writes ``throughput.json`` (every measurement), ``throughput.md`` (the table) and ``command.txt`` to ``--out``.
A benchmark command, not a test: the figures depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
from pathlib import Path

from baselines.rl.reward import REWARDS
from baselines.rl.throughput import DEFAULT_ENV, markdown, markdown_recipes, measure, measure_recipe, run


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-envs", type=int, nargs="+", default=[16, 256, 1024], metavar="N")
    p.add_argument("--rewards", nargs="+", default=["env", "benchmark_v2"], choices=list(REWARDS))
    p.add_argument("--rollouts", type=int, default=2, help="PPO rollouts per measurement (default 2)")
    p.add_argument("--env", default=DEFAULT_ENV, help=f"env id (default {DEFAULT_ENV})")
    p.add_argument("--out", type=Path, help="folder for throughput.json / .md (default: print only)")
    p.add_argument("--recipes", nargs="+", metavar="NAME",
                   help="measure these PPO recipes as dp-gym train builds them, and plain SB3 PPO on the plain env "
                        "with the same --n-envs / --n-steps (instead of the --rewards sweep)")
    p.add_argument("--n-steps", type=int, default=128, help="with --recipes: rollout steps per env (default 128)")
    p.add_argument("--batch-size", type=int, help="with --recipes: minibatch (default min(8192, rollout))")
    p.add_argument("--torch-threads", type=int, default=1, help="torch intra-op threads (default 1)")
    args = p.parse_args(argv)
    if any(n < 1 for n in args.n_envs) or args.rollouts < 1 or args.torch_threads < 1:
        p.error("--n-envs, --rollouts and --torch-threads must be >= 1")
    if args.batch_size is not None and args.batch_size < 1:
        p.error("--batch-size must be >= 1")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "command.txt").write_text(shlex.join([sys.executable, *sys.argv]) + "\n")

    def progress(r: dict) -> None:
        print(f"  {r['reward']:>12} n_envs={r['n_envs']:>5}: {r['steps_per_s']:,.0f} env-steps/s "
              f"({r['env_steps']} steps in {r['wall_s']:.1f} s)", flush=True)

    if args.recipes:
        results = []
        for n in args.n_envs:
            for rec in args.recipes:
                results.append(measure_recipe(rec, n, args.rollouts, args.n_steps, args.env,
                                              torch_threads=args.torch_threads, batch_size=args.batch_size))
                progress({**results[-1], "reward": rec})
            results.append(measure(n, "env", args.rollouts, args.n_steps, args.env, batch_size=args.batch_size,
                                   torch_threads=args.torch_threads))
            progress(results[-1])
        md = markdown_recipes(results)
    else:
        results = run(args.n_envs, args.rewards, args.rollouts, args.env, progress)
        md = markdown(results)
    print(md)
    if args.out is not None:
        meta = {"machine": platform.machine(), "cpus": os.cpu_count(), "load_avg": os.getloadavg(),
                "python": platform.python_version()}
        (args.out / "throughput.json").write_text(json.dumps({"meta": meta, "results": results}, indent=1))
        (args.out / "throughput.md").write_text(md + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
