"""Residual policies (baselines/rl/residual.py) and the equal-wall-clock budget (``max_wall_time``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

import dp_gym  # noqa: F401
from baselines.extended import TAU_PREV as EXT_TAU_PREV
from baselines.extended import ExtendedReferencePolicy
from baselines.reference import ReferencePolicy
from baselines.reference_loop import TAU_PREV
from baselines.rl.policy import ObsSpec, PipelineVecEnv, SB3Policy, command, make_pipeline
from baselines.rl.randomization import CONTEXT, Randomization, RandomizedVecEnv
from baselines.rl.recipe import ConfigError, load_hyperparams
from baselines.rl.residual import TRAJECTORY_COLUMN, ResidualPipeline
from baselines.rl.run import train
from dp_gym.envs.config import DPEnvConfig
from dp_gym.envs.vector import DPVectorEnv

ROOT = Path(__file__).resolve().parents[1]
SK, TRACK = "dp_gym/SupplyStationKeeping-v0", "dp_gym/SupplyTracking-v0"
SPEC = ObsSpec("observer_integral", "reference", residual="reference", residual_scale=0.3)


def _config(env_id: str) -> DPEnvConfig:
    import gymnasium as gym

    return DPEnvConfig.from_dict(gym.spec(env_id).kwargs)


def _assert_zero_residual_is_the_base(spec: ObsSpec, cfg: DPEnvConfig, base_from_env: Any, tau_prev: Any,
                                      seeds: list[int], steps: int) -> None:
    """The pipeline of ``spec`` with a network that outputs zero and its base policy (``base_from_env(env)``) in
    closed loop on twin envs: the same actions and the same thrust memory (state columns ``tau_prev``) at every
    step, bit for bit, and the same final observation."""
    n = len(seeds)
    pipe = make_pipeline(spec, cfg.vessel, cfg.dt, cfg)
    assert isinstance(pipe, ResidualPipeline)
    env_a, env_b = DPVectorEnv(n, config=cfg, with_info=False), DPVectorEnv(n, config=cfg, with_info=False)
    base = base_from_env(env_b)
    obs_a, _ = env_a.reset(seed=seeds)
    obs_b, _ = env_b.reset(seed=seeds)
    st, bst, start = None, None, np.ones(n, bool)
    zero = np.zeros((n, 3), np.float32)
    for k in range(steps):
        feats, st = pipe.observe(obs_a, st, start)
        assert feats.shape == (n, pipe.feature_dim) and feats.dtype == np.float32
        applied = command(pipe, st, zero)
        st = pipe.act(st, obs_a, zero)
        a_base, bst = base.predict(obs_b, bst, start)
        np.testing.assert_array_equal(applied, a_base, err_msg=f"step {k}")
        np.testing.assert_array_equal(st[:, pipe.B][:, tau_prev], bst[:, tau_prev])
        start = np.zeros(n, bool)
        obs_a = env_a.step(applied)[0]
        obs_b = env_b.step(a_base)[0]
    np.testing.assert_array_equal(obs_a, obs_b)


@pytest.mark.parametrize("env_id", [SK, TRACK])
def test_zero_residual_is_the_reference_policy_exactly(env_id):
    """A network that outputs zero leaves the reference policy: same actions, bit for bit, over a closed loop with
    set-point changes (station keeping) and on the trajectory (tracking)."""
    cfg = _config(env_id)
    _assert_zero_residual_is_the_base(
        SPEC, cfg, lambda env: ReferencePolicy(cfg.vessel, cfg.vessel.tau_max, cfg.dt,
                                               reference_mode=str(cfg.reference)), TAU_PREV, [5, 6, 7], 400)


@pytest.mark.parametrize("env_id", [SK, "dp_gym/SupplyRoughSea-v0"])
def test_zero_residual_over_extended_is_the_extended_policy_exactly(env_id: str) -> None:
    """``residual: extended`` with a network that outputs zero is the extended policy, bit for bit, in closed loop
    (its wave filter from the env config, as ExtendedReferencePolicy.from_env sets it)."""
    import gymnasium as gym

    cfg = DPEnvConfig.from_dict({**gym.spec(env_id).kwargs, "reference": "setpoint"})
    spec = ObsSpec("extended", "reference", residual="extended", residual_scale=0.3)
    _assert_zero_residual_is_the_base(spec, cfg, ExtendedReferencePolicy.from_env, EXT_TAU_PREV, [5, 6], 300)


def test_command_is_bounded_and_the_observer_sees_the_applied_thrust():
    cfg = _config(SK)
    pipe = make_pipeline(SPEC, cfg.vessel, cfg.dt, cfg)
    env = DPVectorEnv(4, config=cfg, with_info=False)
    obs, _ = env.reset(seed=[1, 2, 3, 4])
    _, st = pipe.observe(obs, None)
    a_base = st[:, pipe.A].copy()
    net = np.array([[5.0, -5.0, 0.5], [-1.0, 1.0, 0.0], [0.2, 0.3, -0.4], [1.0, 1.0, 1.0]], np.float32)
    applied = command(pipe, st, net)
    expect = np.clip(a_base + 0.3 * np.clip(net, -1, 1), -1, 1)
    np.testing.assert_allclose(applied, expect, rtol=0, atol=1e-7)
    assert np.all(np.abs(applied - a_base) <= 0.3 + 1e-6) and np.all(np.abs(applied) <= 1.0)
    st2 = pipe.act(st, obs, net)
    np.testing.assert_allclose(st2[:, pipe.B][:, TAU_PREV], applied.astype(np.float64) * cfg.vessel.tau_max)
    # the inner (paper-observer) pipeline recorded the same applied thrust for its own observer
    inner = pipe.inner.inner
    S = inner.observer.state_size
    np.testing.assert_allclose(st2[:, S : S + 3], applied.astype(np.float64) * cfg.vessel.tau_max)


def test_training_context_selects_the_trajectory_base():
    """In a randomised training VecEnv the ``trajectory`` context column picks the base's reference mode, as the
    benchmark's reference policy is built from the env config."""
    assert TRAJECTORY_COLUMN == 14 + CONTEXT.index("trajectory")
    base = _config(SK)
    venv = RandomizedVecEnv(6, base, Randomization(reference=(("tracking", 1.0),)), 40)
    venv.seed(3)
    raw = venv.reset()
    assert np.all(raw[:, TRAJECTORY_COLUMN] == 1.0)
    pipe = make_pipeline(SPEC, base.vessel, base.dt, base)
    np.testing.assert_array_equal(pipe._trajectory_rows(raw), True)
    np.testing.assert_array_equal(pipe._trajectory_rows(raw[:, :14]), False)  # no context: the env config's
    _, st = pipe.observe(raw, None)
    a_traj, _ = pipe.bases["trajectory"].predict(raw[:, :14], None, np.ones(6, bool))
    np.testing.assert_array_equal(st[:, pipe.A], a_traj)


def test_training_wrapper_sends_the_applied_action():
    base = _config(SK)
    pipe = make_pipeline(SPEC, base.vessel, base.dt, base)
    inner_env = RandomizedVecEnv(2, base, Randomization(), 30)
    venv = PipelineVecEnv(inner_env, pipe, action_rate_penalty=0.05)
    venv.seed(0)
    venv.reset()
    st = venv._state.copy()
    net = np.full((2, 3), 0.5, np.float32)
    venv.step(net)
    np.testing.assert_allclose(inner_env._actions, np.clip(st[:, pipe.A] + 0.15, -1, 1), atol=1e-7)


@pytest.mark.parametrize("override, match", [
    ({"residual": "pid"}, "residual must be one of"),
    ({"residual_scale": 0.0}, "residual_scale must be in"),
    ({"residual_scale": 3.0}, "residual_scale must be in"),
    ({"max_wall_time": -5}, "max_wall_time must be"),
    ({"max_wall_time": "soon"}, "max_wall_time must be"),
])
def test_residual_and_budget_keys_refused_by_name(override, match):
    with pytest.raises(ConfigError, match=match):
        load_hyperparams("ppo", SK, "ppo_dr_residual", override)


def test_max_wall_time_stops_and_finalises(tmp_path):
    """``max_wall_time`` ends learning early; the run is finalised (model, timing with the reason) and loads."""
    over = {"n_envs": 2, "n_timesteps": 10_000_000, "n_steps": 64, "batch_size": 64, "n_epochs": 1,
            "eval_freq": 0, "checkpoint_freq": 1_000_000, "max_episode_steps": 60, "max_wall_time": 0.01}
    run = train("ppo", SK, "ppo_dr_residual", over, tmp_path / "run", seed=0, progress_bar=False)
    timing = json.loads((run / "timing.json").read_text())["sessions"][0]
    assert timing["stopped_by"] == "max_wall_time" and 0 < timing["num_timesteps"] < 10_000
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["observation"]["residual"] == "reference" and cfg["observation"]["residual_scale"] == 0.3
    pol = SB3Policy.from_path(run)
    assert isinstance(pol.pipeline, ResidualPipeline)
    import torch

    assert torch.get_num_threads() == 1  # inference on a few rows: one thread per process (no oversubscription)
    env = DPVectorEnv(2, config=_config(SK), with_info=False)
    obs, _ = env.reset(seed=[0, 1])
    a, state = pol.predict(obs, None, np.ones(2, bool))
    assert a.shape == (2, 3) and state.shape == (2, pol.state_size)
    # resuming with nothing left to learn finalises the run again (it used to fail at the final evaluation)
    train("ppo", resume=run, overrides={"n_timesteps": timing["num_timesteps"]}, progress_bar=False)
    sessions = json.loads((run / "timing.json").read_text())["sessions"]
    assert len(sessions) == 2 and sessions[1]["num_timesteps"] == timing["num_timesteps"]


def test_zero_residual_over_extended_dead_reckons_in_an_outage_as_the_benchmark_policy() -> None:
    """On a -v2 id (the fix flag in the observation) through a DGPS outage: the residual's extended base, with a
    network that outputs zero, acts as the benchmark's ``extended`` policy bit for bit (both dead-reckon in
    position while the fix is held) and carries the same estimate."""
    from dp_gym.envs.observation import split
    from dp_gym.envs.registration import ENV_SPECS

    kwargs = dict(ENV_SPECS["dp_gym/SupplyStationKeeping-v2"][1])
    n, seeds, opts = 3, [5, 6, 7], {"outage": (3.0, 12.0)}
    env_a = DPVectorEnv(n, with_info=False, max_episode_steps=400, **kwargs)
    env_b = DPVectorEnv(n, with_info=False, max_episode_steps=400, **kwargs)
    cfg = env_a.config
    pipe = make_pipeline(ObsSpec("extended", "reference", residual="extended", residual_scale=0.3), cfg.vessel,
                         cfg.dt, cfg)
    base = ExtendedReferencePolicy.from_env(env_b)
    obs_a, _ = env_a.reset(seed=seeds, options=opts)
    obs_b, _ = env_b.reset(seed=seeds, options=opts)
    st, bst, start = None, None, np.ones(n, bool)
    zero = np.zeros((n, 3), np.float32)
    outage_steps = 0
    for k in range(200):
        _, st = pipe.observe(obs_a, st, start)
        applied = command(pipe, st, zero)
        st = pipe.act(st, obs_a, zero)
        a_base, bst = base.predict(obs_b, bst, start)
        np.testing.assert_array_equal(applied, a_base, err_msg=f"step {k}")
        eta_hat_feat = st[:, pipe.B][:, :15][:, 6:9]  # the base's passive-observer eta_hat
        np.testing.assert_array_equal(eta_hat_feat, ExtendedReferencePolicy.estimate(bst)[0])
        outage_steps += int((~split(obs_b, version="v1").fix_valid).all())
        start = np.zeros(n, bool)
        obs_a = env_a.step(applied)[0]
        obs_b = env_b.step(a_base)[0]
    assert outage_steps > 50  # the outage was in the episode (the fix flag column was False)
