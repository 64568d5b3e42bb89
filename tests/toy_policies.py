"""Small policies that the benchmark-runner tests load by import path (``test_benchmark_runner``,
``test_benchmark_hardening``)."""

from __future__ import annotations

from typing import Any

import numpy as np


class ToyBase:
    """Built by the runner through ``from_env(env, **kwargs)``; keeps the env, its thrust limits and a vessel."""

    def __init__(self, env: Any, vessel: Any = None) -> None:
        self.env = env
        self.tau_max = env.unwrapped.vessel.tau_max
        self.vessel = vessel

    @classmethod
    def from_env(cls, env: Any, **kwargs: Any) -> ToyBase:
        return cls(env, **kwargs)


class PPolicy(ToyBase):
    """Proportional feedback on the measured position error (uses the noisy observation)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.atleast_2d(obs)
        a = np.zeros((obs.shape[0], 3), np.float32)
        a[:, :2] = np.clip(-0.2 * (obs[:, 0:2] - obs[:, 4:6]), -1, 1)
        return a, state
