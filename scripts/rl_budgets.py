"""The budget table of trained runs: per recipe, its algorithm, observation, residual, seeds, env steps and wall
time per seed (from each run folder's ``config.json`` and ``timing.json``).

    PYTHONPATH=$PWD python scripts/rl_budgets.py ppo_dr_residual='baselines/rl/models/ppo_dr_residual_s*' ...

Each argument is ``NAME=GLOB`` (the run folders of one recipe, one per training seed).
"""

from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path


def row(name: str, runs: list[Path]) -> str:
    cfgs = [json.loads((r / "config.json").read_text()) for r in runs]
    timing = [json.loads((r / "timing.json").read_text()) for r in runs]
    c = cfgs[0]
    obs = c["observation"]
    hp = c["hyperparams"]
    steps = "/".join(f"{t['sessions'][-1]['num_timesteps'] / 1e6:.2f}M" for t in timing)
    wall = "/".join(f"{t['total_wall_time_s']:.0f}" for t in timing)
    cap = hp.get("max_wall_time")
    budget = f"{cap:.0f} s wall" if cap else f"{hp['n_timesteps'] / 1e6:.2f}M steps"
    residual = obs.get("residual", "none")
    if residual != "none":
        residual += f" (s = {obs.get('residual_scale')})"
    seeds = ",".join(str(x["seed"]) for x in cfgs)
    return (f"| {name} | {c['algo']} | {obs['variant']} | {residual} | {Path(c['config_file']).name} | {seeds} | "
            f"{budget} | {steps} | {wall} |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("recipes", nargs="+", metavar="NAME=GLOB")
    args = p.parse_args(argv)
    print("| recipe | algorithm | observation | residual | config | seeds | budget per seed | env steps | "
          "wall per seed [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for text in args.recipes:
        name, _, pattern = text.partition("=")
        runs = sorted(Path(x) for x in glob.glob(pattern) if (Path(x) / "timing.json").exists())
        if not runs:
            raise SystemExit(f"{text}: no finished run folder (with timing.json) matches")
        print(row(name, runs))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
