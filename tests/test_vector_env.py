"""The native vector env equals Gymnasium's SyncVectorEnv of the single env, step by step."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import dp_gym  # noqa: F401
from dp_gym.envs import DPVectorEnv

IDS = [i for i in gym.registry if i.startswith("dp_gym/")]
INFO_KEYS = ("eta", "nu", "tau", "eta_d", "eta_d_dot", "position_error", "reward_thrust")


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_returns_native_env(env_id):
    venv = gym.make_vec(env_id, num_envs=4)
    assert isinstance(venv.unwrapped, DPVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP


@pytest.mark.parametrize("env_id", IDS)
def test_native_equals_sync_vector_env_with_autoreset(env_id):
    n, steps = 5, 400
    kw = {"max_episode_steps": 150, "watch_radius": 12.0}
    native = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kw)
    o1, _ = native.reset(seed=11)
    o2, _ = sync.reset(seed=11)
    np.testing.assert_allclose(o1, o2, rtol=0, atol=1e-10)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(steps):
        a = rng.uniform(-1.2, 1.2, size=(n, 3)).astype(np.float32)
        r1 = native.step(a)
        r2 = sync.step(a)
        np.testing.assert_allclose(r1[0], r2[0], rtol=0, atol=1e-10)
        np.testing.assert_allclose(r1[1], r2[1], rtol=0, atol=1e-10)
        np.testing.assert_array_equal(r1[2], r2[2])
        np.testing.assert_array_equal(r1[3], r2[3])
        for key in INFO_KEYS:
            np.testing.assert_allclose(r1[4][key], r2[4][key], rtol=0, atol=1e-10)
        ended += int(np.sum(r1[2] | r1[3]))
    assert ended > n  # autoreset exercised, both by drift-off and by the time limit


def test_same_step_autoreset_exposes_final_observation():
    venv = DPVectorEnv(num_envs=3, max_episode_steps=10, autoreset_mode=AutoresetMode.SAME_STEP)
    single = gym.make("dp_gym/SupplyStationKeeping-v0", max_episode_steps=10)
    venv.reset(seed=0)
    single.reset(seed=0)
    a = np.zeros((3, 3), dtype=np.float32)
    for _ in range(9):
        venv.step(a)
        single.step(a[0])
    obs, _, _, trunc, info = venv.step(a)
    s_obs, *_ = single.step(a[0])
    assert trunc.all() and info["_final_obs"].all()
    np.testing.assert_array_equal(info["final_obs"][0], s_obs)
    s_reset, _ = single.reset()
    np.testing.assert_array_equal(obs[0], s_reset)  # the sub-env continued from the same generator


def test_vector_env_rejects_bad_actions_without_changing_state():
    venv = DPVectorEnv(num_envs=2)
    venv.reset(seed=0)
    before = venv._kernel.b.S.copy()
    a = np.zeros((2, 3))
    a[1, 2] = np.nan
    with pytest.raises(ValueError, match="sub-env 1"):
        venv.step(a)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 3)))
    np.testing.assert_array_equal(venv._kernel.b.S, before)
