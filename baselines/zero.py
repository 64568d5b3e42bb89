"""Zero-thrust policy: the benchmark's 0 score.

The ship drifts freely under the environment's disturbances (and, for the moored tanker, is held
only by the mooring spring ``K eta``). Every score is normalised against this policy.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dp_gym.vessel import Vessel

OBS_DIM = 14
ACT_DIM = 3


class ZeroThrustPolicy:
    """Always commands ``tau = 0``; stateless.

    Implements SB3's ``predict`` protocol (see ``docs/design.md``). The returned state is an array of
    shape ``(N, 0)`` so that callers can treat every baseline the same way.
    """

    state_dim: int = 0

    def __init__(self, vessel: Vessel | None = None) -> None:
        self.vessel = vessel

    @classmethod
    def from_env(cls, env: Any, vessel: Vessel | None = None, **kwargs: Any) -> ZeroThrustPolicy:
        """Build from a (possibly wrapped) dp_gym env; ``vessel`` overrides ``env.unwrapped.vessel``."""
        if kwargs:
            raise TypeError(f"ZeroThrustPolicy takes no options, got {sorted(kwargs)}")
        return cls(vessel if vessel is not None else getattr(env.unwrapped, "vessel", None))

    def initial_state(self, n_envs: int) -> np.ndarray:
        """Empty state of shape (n_envs, 0)."""
        return np.zeros((n_envs, 0), dtype=np.float64)

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Zero actions: (3,) float32 for one observation (14,), (N, 3) for a batch (N, 14)."""
        obs = np.asarray(observation)
        if obs.ndim == 1 and obs.shape[0] == OBS_DIM:
            return np.zeros(ACT_DIM, dtype=np.float32), self.initial_state(1)
        if obs.ndim == 2 and obs.shape[1] == OBS_DIM:
            n = obs.shape[0]
            return np.zeros((n, ACT_DIM), dtype=np.float32), self.initial_state(n)
        raise ValueError(f"observation must have shape ({OBS_DIM},) or (N, {OBS_DIM}), got {obs.shape}")


__all__ = ["ZeroThrustPolicy"]
