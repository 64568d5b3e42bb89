"""Milliseconds of one randomised row's draw at its reset (configuration, parameter column, episode), best of 5
windows of 200 draws, for the spec's defaults on the default env and for the RL v3 recipes' spec on the -v2 id.

Usage: ``python scripts/speed_draw.py``; for an A/B, run it from two checkouts in the same minute
(``git worktree add /tmp/old COMMIT`` and ``PYTHONPATH=/tmp/old python scripts/speed_draw.py`` there).
"""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import yaml

import dp_gym  # noqa: F401  (registers the ids)
from dp_gym.envs.config import DPEnvConfig
from dp_gym.envs.randomization import Randomization, RowSampler, parse_randomization

RECIPE = Path(__file__).resolve().parents[1] / "configs" / "rl" / "ppo_v3_residual_extended_sde.yml"


def best_ms(sampler: RowSampler, windows: int = 5, draws: int = 200) -> float:
    """The fastest window's milliseconds per draw (after 30 warm-up draws)."""
    rng = np.random.default_rng(0)
    for _ in range(30):
        sampler.draw(rng, None)
    best = float("inf")
    for _ in range(windows):
        t0 = time.perf_counter()
        for _ in range(draws):
            sampler.draw(rng, None)
        best = min(best, (time.perf_counter() - t0) / draws * 1e3)
    return best


def main() -> None:
    recipe = yaml.safe_load(RECIPE.read_text())["dp_gym"]["default"]["randomization"]
    v2 = gym.make("dp_gym/SupplyStationKeeping-v2", reference="path", watch_radius=80.0).unwrapped.config
    for name, spec, cfg in (("spec defaults, default env", Randomization(), DPEnvConfig(watch_radius=80.0)),
                            ("RL v3 recipes' spec, -v2 id", parse_randomization(recipe), v2)):
        print(f"{name}: draw {best_ms(RowSampler(spec, cfg, 300.0)):.3f} ms", flush=True)


if __name__ == "__main__":
    main()
