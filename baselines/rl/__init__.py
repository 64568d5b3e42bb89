"""Learned (SB3 / sb3-contrib) policies: training (:mod:`baselines.rl.train`, ``dp-gym train``) and loading
(:class:`baselines.rl.policy.SB3Policy`; the benchmark runner resolves ``"sb3:RUN_DIR"`` via :func:`load_policy`).

Requires the ``rl`` extra (stable-baselines3, sb3-contrib, torch, pyyaml); imported lazily.
"""

from __future__ import annotations

from typing import Any


def load_policy(path: str, env: Any, **kwargs: Any) -> Any:
    """Loader for the benchmark runner's ``"sb3:PATH"`` specs (see :func:`baselines.rl.policy.load_policy`)."""
    from baselines.rl.policy import load_policy as _load

    return _load(path, env, **kwargs)


def __getattr__(name: str) -> Any:
    if name in ("SB3Policy", "ObsPipeline", "ObsSpec", "PipelineVecEnv"):
        from baselines.rl import policy

        return getattr(policy, name)
    raise AttributeError(name)


__all__ = ["load_policy"]
