"""Which training episodes a hand-designed controller loses (RL v3, issue 27): the recipe's randomised training env
driven by the residual pipeline's base (``extended`` or ``reference``, a zero network), every finished episode's
drawn configuration beside whether the reward charged a loss of position, and the loss rate per drawn feature.

    PYTHONPATH=$PWD python scripts/rl_train_losses.py --recipe ppo_v3_residual_extended_sde --n-envs 256 --steps 6000

A diagnostic of the training distribution, not a test: a loss the base cannot avoid is charged to the learner too.
"""

from __future__ import annotations

import argparse
import itertools
import math
from typing import Any

import numpy as np

from baselines.rl.clone import teacher_pipeline
from baselines.rl.envs import find_layer, make_train_env
from baselines.rl.policy import PipelineVecEnv, command
from baselines.rl.randomization import RandomizedVecEnv
from baselines.rl.recipe import load_hyperparams


def _features(draw: Any) -> dict[str, Any]:
    c, o = draw.config, draw.options
    sp = o.get("setpoints") or []
    jump = max((math.hypot(r[1], r[2]) for r in sp), default=0.0)
    return {"current": float(c.current_speed) > 0, "wind": float(c.wind_speed) > 0, "waves": float(c.wave_height) > 0,
            "outage": "outage" in o, "outage_s": (o["outage"][1] - o["outage"][0]) if "outage" in o else 0.0,
            "allocated": str(c.actuation) == "allocated", "failure": bool(c.failed_thrusters),
            "moves": len(sp) > 1, "big_move": jump > 25.0, "current_speed": float(c.current_speed),
            "wind_speed": float(c.wind_speed), "wave_height": float(c.wave_height),
            "lag": float(c.thrust_time_constant)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--recipe", default="ppo_v3_residual_extended_sde")
    p.add_argument("--env", default="dp_gym/SupplyStationKeeping-v2")
    p.add_argument("--n-envs", type=int, default=256)
    p.add_argument("--steps", type=int, default=6000, help="steps per env (default 6000: two 3000-step episodes)")
    p.add_argument("--seed", type=int, default=123)
    p.add_argument("--base", choices=("extended", "reference"), default="extended")
    args = p.parse_args(argv)
    hp = load_hyperparams("ppo", args.env, args.recipe, {"n_envs": args.n_envs, "eval_freq": 0})
    venv = make_train_env(args.env, hp, args.seed)
    pv = find_layer(venv, PipelineVecEnv)
    teacher = teacher_pipeline(venv, hp, args.base)
    native = find_layer(venv, RandomizedVecEnv).adapter.venv
    venv.reset()
    n = venv.num_envs
    zero = np.zeros((n, 3), np.float32)
    dones = np.ones(n, bool)
    state = None
    charged = np.zeros(n, bool)
    episodes: list[dict[str, Any]] = []
    for _ in range(args.steps):
        _, state = teacher.observe(pv.raw_obs, state, dones)
        a = command(teacher, state, zero)
        state = teacher.act(state, pv.raw_obs, zero)
        draws = native.row_draws
        _, _, dones, _ = venv.step(a)
        r = venv.get_original_reward() if hasattr(venv, "get_original_reward") else None
        charged |= np.asarray(r) < -40.0 * float((hp.get("reward_kwargs") or {}).get("scale", 100.0)) / 100.0
        for i in np.flatnonzero(dones):
            episodes.append({**_features(draws[i]), "lost": bool(charged[i])})
            charged[i] = False
    venv.close()
    lost = np.array([e["lost"] for e in episodes])
    print(f"{len(episodes)} finished episodes, {lost.sum()} lost ({lost.mean():.1%}), base {args.base}, "
          f"recipe {args.recipe}")
    print("| drawn feature | episodes with it | lost with it | episodes without | lost without |")
    print("|---|---|---|---|---|")
    for k in ("current", "wind", "waves", "outage", "allocated", "failure", "moves", "big_move"):
        has = np.array([e[k] for e in episodes])
        print(f"| {k} | {has.sum()} | {lost[has].mean() if has.any() else float('nan'):.1%} | {(~has).sum()} | "
              f"{lost[~has].mean() if (~has).any() else float('nan'):.1%} |")
    for k, edges in (("outage_s", (0, 1, 30, 45, 61)), ("current_speed", (0, 0.01, 0.3, 0.5, 0.71)),
                     ("wind_speed", (0, 0.01, 10, 15, 20.1)), ("wave_height", (0, 0.01, 3, 4.5, 6.1))):
        v = np.array([e[k] for e in episodes])
        cells = []
        for lo, hi in itertools.pairwise(edges):
            m = (v >= lo) & (v < hi)
            cells.append(f"[{lo:g}, {hi:g}): {lost[m].mean() if m.any() else float('nan'):.0%} of {m.sum()}")
        print(f"{k}: " + "; ".join(cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
