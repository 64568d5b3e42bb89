"""Domain randomisation inside the native vector env (issue 24): the spec's named errors, a row equals a one-row env
built with the configuration it drew (bit for bit), determinism under a seed, redraw at every reset."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dp_gym  # noqa: F401
from dp_gym.envs import DPVectorEnv
from dp_gym.envs.randomization import (
    EPISODE_SEED_LIMIT,
    Randomization,
    RandomizationError,
    parse_randomization,
)

ENV_ID = "dp_gym/SupplyStationKeeping-v1"
#: every feature often: disturbances on in some rows and off in others, allocation and failures, outages,
#: model error, and a generic config field (the wave process's damping)
WIDE = {"p_current": 0.5, "p_wind": 0.5, "p_waves": 0.5, "p_model_error": 0.5, "p_allocated": 0.5,
        "p_thruster_failure": 1.0, "p_outage": 0.5, "outage_start": [1.0, 3.0], "outage_duration": [1.0, 2.0],
        "failure_time": [0.5, 2.0], "jump_interval": [1.0, 2.0], "thrust_time_constant": [0.0, 1.5],
        "config": {"wave_damping": [0.05, 0.2], "process_noise": {"loguniform": [0.005, 0.02], "p": 0.5}}}


def _actions(n: int, k: int) -> np.ndarray:
    i = np.arange(n)[:, None]
    return (0.6 * np.sin(0.3 * k + i + np.arange(3)[None, :])).astype(np.float32)


@pytest.mark.parametrize("block, match", [
    ({"p_currnt": 0.5}, r"unknown randomization key\(s\) \['p_currnt'\]"),
    ({"current_speed": [0.7, 0.1]}, "randomization.current_speed"),
    ({"p_waves": 1.5}, "randomization.p_waves must be a probability"),
    ({"reference": {"hold": 1.0, "spiral": 1.0}}, r"unknown kind\(s\) \['spiral'\]"),
    ({"config": {"wave_hieght": [1, 2]}}, "unknown config field 'wave_hieght'"),
    ({"config": {"dt": [0.1, 0.2]}}, r"randomization.config.dt is shared by every row"),
    ({"config": {"wave_height": {"normal": [1, 2]}}}, "must name one distribution"),
    ({"config": {"wave_height": {"loguniform": [0.0, 2]}}}, "0 < low <= high"),
    ({"config": {"wave_height": [3.0, 1.0]}}, "low <= high"),
    ({"config": {"wave_height": {"uniform": [1.0, 2.0], "p": 2}}}, "config.wave_height.p must be a probability"),
])
def test_bad_spec_refused_by_name(block, match):
    with pytest.raises(RandomizationError, match=match):
        parse_randomization(block)


def test_spec_values_refused_by_the_config_rules_at_construction():
    with pytest.raises(RandomizationError, match=r"randomization\.config\.wave_height"):
        DPVectorEnv(2, max_episode_steps=10, randomization={"config": {"wave_height": [-1.0, 1.0]}})
    with pytest.raises(RandomizationError, match="max_episode_steps"):
        DPVectorEnv(2, randomization=WIDE)


@pytest.mark.parametrize("env_id", [ENV_ID, "dp_gym/TankerMooring-v1"])
def test_row_equals_one_row_env_with_its_draw(env_id):
    n, steps = 12, 40
    env = gym.make_vec(env_id, num_envs=n, randomization=WIDE, max_episode_steps=1000, with_info=True)
    obs0, _ = env.reset(seed=11)
    draws = env.unwrapped.row_draws if hasattr(env, "unwrapped") else env.row_draws
    assert len({d.seed for d in draws}) == n and all(0 <= d.seed < EPISODE_SEED_LIMIT for d in draws)
    cfgs = [d.config for d in draws]
    assert all(c.vessel.name == env.unwrapped.config.vessel.name for c in cfgs)
    assert any(c.wave_height > 0 for c in cfgs) and any(c.wave_height == 0 for c in cfgs)
    assert any(c.actuation == "allocated" for c in cfgs) and any(c.actuation == "generalized" for c in cfgs)
    assert len({c.wave_damping for c in cfgs}) == n and all(0.05 <= c.wave_damping <= 0.2 for c in cfgs)
    obs, rew, info = [obs0], [], []
    for k in range(steps):
        o, r, te, tr, i = env.step(_actions(n, k))
        assert not (te.any() or tr.any())
        obs.append(o)
        rew.append(r)
        info.append(i["tau"])
    obs, rew, info = np.stack(obs), np.stack(rew), np.stack(info)
    for row, d in enumerate(draws):
        one = DPVectorEnv(1, config=d.config, max_episode_steps=1000, observation="v1")
        o1 = [one.reset(seed=d.seed, options=d.options)[0]]
        r1, t1 = [], []
        for k in range(steps):
            o, r, _, _, i = one.step(_actions(n, k)[row : row + 1])
            o1.append(o)
            r1.append(r)
            t1.append(i["tau"])
        np.testing.assert_array_equal(obs[:, row], np.stack(o1)[:, 0], err_msg=f"row {row}")
        np.testing.assert_array_equal(rew[:, row], np.stack(r1)[:, 0], err_msg=f"row {row}")
        np.testing.assert_array_equal(info[:, row], np.stack(t1)[:, 0], err_msg=f"row {row}")


def _rollout(seed: int, n: int = 5, steps: int = 50) -> tuple[np.ndarray, list]:
    env = DPVectorEnv(n, max_episode_steps=15, randomization=Randomization(), with_info=False)
    out = [env.reset(seed=seed)[0]]
    configs = [env.row_configs]
    for k in range(steps):
        out.append(env.step(_actions(n, k))[0])
        configs.append(env.row_configs)
    return np.stack(out), configs


def test_deterministic_under_a_seed_and_redrawn_per_episode():
    a, ca = _rollout(3)
    b, _ = _rollout(3)
    c, _ = _rollout(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # every row drew a new configuration at each of its (autoreset) episodes
    assert all(ca[0][i] is not ca[-1][i] for i in range(5))
    assert ca[1][0] is ca[2][0]


def test_sb3_adapter_takes_the_spec():
    pytest.importorskip("stable_baselines3")
    from dp_gym.sb3 import DPSB3VecEnv

    env = DPSB3VecEnv(4, env_id="dp_gym/SupplyStationKeeping-v0", randomization={"p_waves": 1.0},
                      max_episode_steps=5, with_info=False)
    env.seed(0)
    env.reset()
    cfgs = env.get_attr("row_configs")[0]
    assert all(c.wave_height > 0 for c in cfgs)
    for _ in range(6):
        env.step_async(np.zeros((4, 3), np.float32))
        env.step_wait()
    assert all(a is not b for a, b in zip(cfgs, env.get_attr("row_configs")[0], strict=True))


def _same_config(a, b) -> bool:
    import dataclasses

    return all((getattr(a, f.name) is getattr(b, f.name)) if f.name == "vessel" else
               (getattr(a, f.name) == getattr(b, f.name) and type(getattr(a, f.name)) is type(getattr(b, f.name)))
               for f in dataclasses.fields(a))


def test_replace_equals_building_the_config_anew():
    """``DPEnvConfig.replace`` runs only the overridden fields' rules (and the checks across fields): it gives the
    config that building it anew from all its fields gives (the oracle), for every id's config, for drawn rows and
    for overrides in a non-canonical form; a bad or unknown override is still refused by name."""
    from dp_gym.envs.config import DPEnvConfig
    from dp_gym.envs.validation import InvalidInputError, UnknownKeyError

    def anew(c, **over):
        return DPEnvConfig.from_dict(c.to_dict(keep_vessel=True), **over)

    ids = sorted(i for i in gym.registry if i.startswith("dp_gym/"))
    assert len(ids) >= 20
    for env_id in ids:
        cfg = gym.make(env_id).unwrapped.config
        assert _same_config(cfg.replace(), anew(cfg)), env_id
        over = {"wave_height": 2, "failure_time": np.float64(3.0), "position_std": np.float32(1.5),
                "bias_mean": [0.01, -0.02, 0.0]}
        assert _same_config(cfg.replace(**over), anew(cfg, **over)), env_id
        with pytest.raises(InvalidInputError, match="wave_height"):
            cfg.replace(wave_height=-1.0)
        with pytest.raises(UnknownKeyError, match="wave_hieght"):
            cfg.replace(wave_hieght=1.0)
    spec = parse_randomization(WIDE)
    base = gym.make(ENV_ID).unwrapped.config
    rng = np.random.default_rng(3)
    for _ in range(60):
        drawn, _ = spec.sample(rng, base, 300.0)
        assert _same_config(drawn, anew(drawn))
