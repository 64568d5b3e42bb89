"""What a trained model's exploration noise costs in the benchmark's own terms (RL v3, issue 27): the v2 cost
terms of the same episodes with the deterministic action (what the benchmark judges) and with the action sampled
as in training (what the reward charged), through the benchmark's runner.

    PYTHONPATH=$PWD python scripts/rl_noise_cost.py RUN [RUN ...] --scenarios calm_station_keeping current --seeds 3

Prints one Markdown row per (run, scenario, mode): the mean over seeds of J and its terms, and the failures.
A diagnostic, not a test.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from baselines.rl.policy import SB3Policy
from dp_gym.benchmark.episodes import run_batch
from dp_gym.benchmark.policies import PolicySpec, register_policy_loader
from dp_gym.benchmark.scenarios import V2_SUITE, get_scenario

TERMS = ("cost", "cost_position", "cost_heading", "cost_fuel", "cost_rate", "cost_reversals")


class _Sampled:
    """A policy whose every ``predict`` samples its action (``deterministic=False``), as during training."""

    def __init__(self, inner: SB3Policy) -> None:
        self.inner = inner

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        return self.inner.predict(obs, state=state, episode_start=episode_start, deterministic=False)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def _sampled_loader(path: str, env: Any, **kwargs: Any) -> _Sampled:
    return _Sampled(SB3Policy.from_env(env, path=path, **kwargs))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, help="dp-gym train run folders")
    p.add_argument("--scenarios", nargs="+", default=["calm_station_keeping"], help="dp-bench-v2 scenarios")
    p.add_argument("--seeds", type=int, default=3, help="evaluation seeds per scenario (default 3)")
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error("--seeds must be >= 1")
    for r in args.runs:
        if not (r / "model.zip").exists():
            p.error(f"{r}: no model.zip (not a dp-gym train run folder)")
    register_policy_loader("sampled", _sampled_loader, overwrite=True)
    seeds = list(range(1_000_000, 1_000_000 + args.seeds))
    print("| run | scenario | action | " + " | ".join(TERMS) + " | failed |")
    print("|" + "---|" * (len(TERMS) + 4))
    for run in args.runs:
        for name in args.scenarios:
            scn = get_scenario(name, V2_SUITE)
            for mode, spec in (("deterministic", f"sb3:{run}"), ("sampled", f"sampled:{run}")):
                rows = run_batch(scn, PolicySpec(label=mode, spec=spec), seeds, isolate=False)
                ok = [r for r in rows if r["status"] == "ok"]
                cells = [f"{np.mean([r[t] for r in ok]):.3g}" if ok else "-" for t in TERMS]
                print(f"| {run.name} | {name} | {mode} | " + " | ".join(cells) +
                      f" | {len(rows) - len(ok)}/{len(rows)} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
