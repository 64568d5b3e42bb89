"""The compiled reference controller equals the numpy equations (issue: batched reference to 1e-10)."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import dp_gym  # noqa: F401
from baselines.reference import ReferencePolicy
from dp_gym.observer import observer_step_si

IDS = ["dp_gym/SupplyStationKeeping-v0", "dp_gym/SupplyTracking-v0", "dp_gym/TankerMooring-v0",
       "dp_gym/SupplyModerateSea-v0"]


def build(venv, backend):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ReferencePolicy.from_env(venv.unwrapped, backend=backend)


@pytest.mark.parametrize("env_id", IDS)
def test_numba_backend_equals_numpy_backend_along_a_closed_loop_run(env_id):
    n = 8
    venv = gym.make_vec(env_id, num_envs=n, max_episode_steps=300)
    obs, _ = venv.reset(seed=5)
    fast, ref = build(venv, "numba"), build(venv, "numpy")
    state, start = None, np.ones(n, dtype=bool)
    for _ in range(700):  # includes autoresets
        a_fast, s_fast = fast.predict(obs, state, start)
        a_ref, s_ref = ref.predict(obs, state, start)
        # per column: 1e-10 relative to the column's magnitude (forces are ~1e8 N m where the others are ~1)
        scale = 1.0 + np.abs(s_ref).max(axis=0)
        scale[9:12] = venv.unwrapped.vessel.tau_max  # state[:, 9:12] is the applied force [N, N, N m]
        assert np.all(np.abs(s_fast - s_ref) <= 1e-10 * scale)
        np.testing.assert_allclose(a_fast, a_ref, rtol=0, atol=1e-6)  # float32 actions: a few ulp at most
        state = s_ref
        obs, _, te, tr, _ = venv.step(a_ref)
        start = te | tr


def test_kernels_match_the_equations_on_random_inputs():
    rng = np.random.default_rng(0)
    for env_id in ("dp_gym/SupplyStationKeeping-v0", "dp_gym/TankerMooring-v0"):
        env = gym.make(env_id).unwrapped
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p = ReferencePolicy.from_env(env)
        n = 50
        x = np.column_stack([rng.normal(size=(n, 2)) * 5, rng.normal(size=n) * 2, rng.normal(size=(n, 2)) * 0.3,
                             rng.normal(size=n) * 0.01])
        y = x[:, :3] + rng.normal(size=(n, 3)) * [1, 1, 0.01]
        tau = rng.normal(size=(n, 3)) * env.vessel.tau_max
        np.testing.assert_allclose(p.compiled.observer_step(x, y, tau, 0.1),
                                   observer_step_si(x, y, tau, 0.1, p.vessel, p.obs_gains), rtol=1e-12, atol=1e-12)
        ed, edd, eddd = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 0.1, rng.normal(size=(n, 3)) * 0.01
        t_fast = p.compiled.tau(x, y, ed, edd, eddd)
        t_ref = p.controller.tau(x[:, :3], x[:, 3:], y, ed, edd, eddd)
        np.testing.assert_allclose(t_fast, t_ref, rtol=1e-10, atol=1e-10 * np.abs(t_ref).max())
