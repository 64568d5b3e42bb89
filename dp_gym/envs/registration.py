"""Registered environment ids. ``import dp_gym`` registers them (Gymnasium 1.x has no plugins)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym

ENTRY_POINT = "dp_gym.envs.dp_env:DPEnv"
VECTOR_ENTRY_POINT = "dp_gym.envs.vector:DPVectorEnv"

# id -> (max_episode_steps, kwargs). Each id documents its scenario; kwargs are DPEnvConfig fields.
ENV_SPECS: dict[str, tuple[int, dict[str, Any]]] = {
    # Supply vessel station keeping: random set-points in a 10 m x 10 m box with +-30 deg headings,
    # a new set-point every 100 s; 300 s episodes (3000 steps of 0.1 s).
    "dp_gym/SupplyStationKeeping-v0": (3000, {"vessel": "supply", "reference": "setpoint"}),
    # Supply vessel low-speed tracking (the paper's case): smooth surge and yaw trajectories
    # x_r = a_x (1 - cos w t), psi_r = a_psi (1 - cos w t), sway zero; a ~ 20 m / 20 deg, T ~ 300 s.
    "dp_gym/SupplyTracking-v0": (
        3000,
        {"vessel": "supply", "reference": "trajectory", "trajectory_amplitude": (20.0, 0.0, math.radians(20.0))},
    ),
    # Thruster-assisted mooring of the tanker (K != 0, course-unstable): set-points in a 20 m box
    # around the mooring equilibrium with +-10 deg headings, a change every 150 s; 450 s episodes.
    "dp_gym/TankerMooring-v0": (
        4500,
        {
            "vessel": "tanker",
            "reference": "setpoint",
            "setpoint_range": 10.0,
            "setpoint_heading_range": math.radians(10.0),
            "setpoint_interval": 150.0,
            "watch_radius": 40.0,
            "init_position_range": 2.0,
        },
    ),
}


def register_envs() -> None:
    """Register every id in :data:`ENV_SPECS` (idempotent)."""
    for env_id, (steps, kwargs) in ENV_SPECS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=ENTRY_POINT,
            vector_entry_point=VECTOR_ENTRY_POINT,
            max_episode_steps=steps,
            kwargs=dict(kwargs),
        )


__all__ = ["ENV_SPECS", "register_envs"]
