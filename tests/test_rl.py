"""RL recipes: tiny-budget train -> save -> load -> benchmark round trips, determinism, config refusal (seconds)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")
pytest.importorskip("yaml")

import gymnasium as gym

import dp_gym  # noqa: F401
from baselines.rl.policy import ObsSpec, PipelineVecEnv, SB3Policy, command, make_pipeline
from baselines.rl.train import ConfigError, evaluate, load_hyperparams, main, train
from dp_gym.benchmark.episodes import run_batch
from dp_gym.benchmark.scenarios import SUPPLY_SK, Scenario, register_scenario
from dp_gym.envs.config import DPEnvConfig

ENV_ID = "dp_gym/SupplyStationKeeping-v0"
TINY = {"n_envs": 2, "eval_freq": 256, "n_eval_episodes": 2, "eval_max_episode_steps": 40, "checkpoint_freq": 256,
        "max_episode_steps": 100}
ON_POLICY = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}
OFF_POLICY = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000, "gradient_steps": 1}

CASES = {
    "ppo-observer": ("ppo", None, {**ON_POLICY, "observation": "observer"}),
    "ppo-raw_stack": ("ppo", "ppo_stack.yml", {**ON_POLICY, "n_stack": 3, "stack_stride": 2}),
    "ppo-observer-rawfeatures-stack": ("ppo", None, {**ON_POLICY, "features": "raw", "n_stack": 2}),
    "ppo-observer-estimate_only-penalty": ("ppo", None, {**ON_POLICY, "features": "reference",
                                                         "action_rate_penalty": 0.1}),
    "recurrentppo-raw_recurrent": ("recurrentppo", None, {**ON_POLICY, "batch_size": 128}),
    "sac-observer": ("sac", None, OFF_POLICY),
    "td3-observer": ("td3", None, OFF_POLICY),
    "sac-raw_stack": ("sac", None, {**OFF_POLICY, "observation": "raw_stack", "n_stack": 2}),
}

SHORT = register_scenario(
    Scenario(name="rl_test_short", env_id=SUPPLY_SK, duration=3.0, description="3 s test scenario",
             reset_options={"setpoint": (0.0, 0.0, 0.0)}),
    overwrite=True,
)


def _config(name: str | None) -> Path | None:
    return None if name is None else Path(__file__).resolve().parents[1] / "configs" / "rl" / name


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    out = {}
    root = tmp_path_factory.mktemp("rl")
    for case, (algo, cfg, params) in CASES.items():
        out[case] = train(algo, ENV_ID, _config(cfg), {**TINY, **params, "n_timesteps": 256}, root / case,
                          seed=0, progress_bar=False)
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_round_trip(runs, case):
    run = runs[case]
    for name in ("model.zip", "vecnormalize.pkl", "config.json", "command.txt", "versions.json", "learning_curve.png",
                 "evaluations.csv", "best_model.zip"):
        assert (run / name).exists(), name
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["algo"] == CASES[case][0]
    pol = SB3Policy.from_path(run)
    obs = np.stack([np.asarray(SHORT.make_env().reset(seed=s)[0]) for s in (1, 2, 3)])
    a, st = pol.predict(obs)
    assert a.shape == (3, 3) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
    assert st.shape == (3, pol.state_size)
    a2, _ = pol.predict(obs, st, np.zeros(3, bool))
    assert a2.shape == (3, 3)
    rows = run_batch(SHORT, f"learned=sb3:{run}", [1_000_000, 1_000_001])
    assert [r["status"] for r in rows] == ["ok", "ok"], rows[0].get("error")
    assert all(np.isfinite(r["cost"]) for r in rows)
    best = run_batch(SHORT, f"learned=sb3:{run}@best", [1_000_000])
    assert best[0]["status"] == "ok"


def test_batched_equals_single_and_episode_start(runs):
    pol = SB3Policy.from_path(runs["recurrentppo-raw_recurrent"])
    env = SHORT.make_vec_env(3)
    obs, _ = env.reset(seed=[10, 11, 12])
    st, start = None, np.ones(3, bool)
    singles = [None, None, None]
    for _ in range(5):
        a, st = pol.predict(obs, st, start)
        for i in range(3):
            ai, singles[i] = pol.predict(obs[i : i + 1], singles[i], start[i : i + 1])
            np.testing.assert_allclose(ai[0], a[i], atol=1e-5)
        start = np.zeros(3, bool)
        obs, *_ = env.step(a)
    # episode_start resets the carried state: same as starting fresh
    a_fresh, st_fresh = pol.predict(obs, None)
    a_reset, st_reset = pol.predict(obs, st, np.ones(3, bool))
    np.testing.assert_allclose(a_fresh, a_reset, atol=1e-6)
    np.testing.assert_allclose(st_fresh, st_reset, atol=1e-6)


def _streams(case: str):
    """A training VecEnv (PipelineVecEnv over a raw VecEnv), an identical raw VecEnv and a second pipeline."""
    from baselines.rl.randomization import Randomization, RandomizedVecEnv
    from dp_gym.sb3 import DPSB3VecEnv

    if case == "observer_stack":
        spec = ObsSpec("observer", n_stack=2, stack_stride=2)
        raw = [DPSB3VecEnv(2, env_id=ENV_ID, max_episode_steps=30) for _ in range(2)]
    else:
        spec = (ObsSpec("extended_integral", "reference") if case == "extended_integral"
                else ObsSpec("extended", "reference", residual="reference"))
        raw = [RandomizedVecEnv(2, DPEnvConfig.from_dict(gym.spec(ENV_ID).kwargs), Randomization(p_waves=1.0), 25)
               for _ in range(2)]
    cfg = raw[0].config if hasattr(raw[0], "config") else None
    pipes = [make_pipeline(spec, raw[0].vessel, raw[0].dt, cfg) for _ in range(2)]
    return PipelineVecEnv(raw[0], pipes[0]), raw[1], pipes[1]


@pytest.mark.parametrize("case", ["observer_stack", "extended_integral", "residual"])
def test_training_pipeline_matches_inference(case):
    """Training (PipelineVecEnv) and inference (the pipeline on the same raw stream, the env stepped with the
    pipeline's applied command) agree, terminal observations included."""
    venv, raw_env, pipe = _streams(case)
    venv.seed(3)
    raw_env.seed(3)
    feats, raw = venv.reset(), raw_env.reset()
    f2, st = pipe.observe(raw, None)
    np.testing.assert_allclose(feats, f2)
    rng = np.random.default_rng(0)
    for _ in range(35):
        a = rng.uniform(-1, 1, (2, 3)).astype(np.float32)
        feats, _, _, infos = venv.step(a)
        applied = command(pipe, st, a)
        st = pipe.act(st, raw, a)
        raw, _, done2, infos2 = raw_env.step(applied)
        if done2.any():
            i = int(np.flatnonzero(done2)[0])
            ft, _ = pipe.observe(infos2[i]["terminal_observation"][None], st[i : i + 1])
            np.testing.assert_allclose(infos[i]["terminal_observation"], ft[0], rtol=1e-6, atol=1e-6)
        f2, st = pipe.observe(raw, st, done2)
        np.testing.assert_allclose(feats, f2, rtol=1e-6, atol=1e-6)


def test_evaluation_deterministic(runs):
    run = runs["ppo-observer"]
    pol = SB3Policy.from_path(run)
    hp = json.loads((run / "config.json").read_text())["hyperparams"]
    r1 = evaluate(pol, ENV_ID, hp, [5, 6], n_steps=30)
    r2 = evaluate(SB3Policy.from_path(run), ENV_ID, hp, [5, 6], n_steps=30)
    np.testing.assert_array_equal(r1, r2)
    r3 = evaluate(pol, ENV_ID, hp, [7, 8], n_steps=30)
    assert not np.array_equal(r1, r3)
    a = run_batch(SHORT, f"x=sb3:{run}", [1_000_003])[0]
    b = run_batch(SHORT, f"x=sb3:{run}", [1_000_003])[0]
    assert a["cost"] == b["cost"]


def test_resume(tmp_path):
    run = train("ppo", ENV_ID, None, {**TINY, **ON_POLICY, "n_timesteps": 128, "eval_freq": 0}, tmp_path / "r",
                progress_bar=False)
    run = train("", resume=run, overrides={"n_timesteps": 256}, progress_bar=False)
    from stable_baselines3 import PPO

    assert PPO.load(run / "model.zip").num_timesteps == 256
    timing = json.loads((run / "timing.json").read_text())
    assert len(timing["sessions"]) == 2


def test_unknown_key_refused():
    with pytest.raises(ConfigError, match=r"unknown config key\(s\) \['lerning_rate'\]"):
        load_hyperparams("ppo", ENV_ID, overrides={"lerning_rate": 1e-3})
    with pytest.raises(ConfigError, match="unknown algorithm 'a2c'"):
        load_hyperparams("a2c", ENV_ID)
    with pytest.raises(ConfigError, match="observation must be one of"):
        load_hyperparams("ppo", ENV_ID, overrides={"observation": "oracle"})
    with pytest.raises(ConfigError, match="raw_recurrent"):
        load_hyperparams("ppo", ENV_ID, overrides={"observation": "raw_recurrent"})
    with pytest.raises(ConfigError, match="env_kwargs"):
        load_hyperparams("ppo", ENV_ID, overrides={"env_kwargs": {"no_such_field": 1}})


def test_unknown_key_in_file_refused(tmp_path, capsys):
    bad = tmp_path / "bad.yml"
    bad.write_text("default:\n  n_envs: 2\n  n_stepz: 64\n")
    with pytest.raises(ConfigError, match="n_stepz"):
        load_hyperparams("ppo", ENV_ID, bad)
    assert main(["--algo", "ppo", "--config", str(bad), "--run-dir", str(tmp_path / "x")]) == 2
    assert "unknown config key(s) ['n_stepz']" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--algo", "dqn"])
    assert "invalid choice: 'dqn'" in capsys.readouterr().err


def test_yaml_scientific_notation(tmp_path):
    """PyYAML (YAML 1.1, as rl_zoo3 reads it) takes 2.0e6 for a string: refused in files, by key; numbers with a
    signed exponent are numbers; command-line values are read as numbers either way."""
    cfg = tmp_path / "sci.yml"
    cfg.write_text("default:\n  n_timesteps: 2.0e6\n")
    with pytest.raises(ConfigError, match=r"n_timesteps = '2.0e6' is a string to YAML 1.1"):
        load_hyperparams("ppo", ENV_ID, cfg)
    cfg.write_text("default:\n  env_kwargs: {setpoint_interval: 1.0e6}\n")
    with pytest.raises(ConfigError, match=r"env_kwargs: setpoint_interval = '1.0e6'"):
        load_hyperparams("ppo", ENV_ID, cfg)
    cfg.write_text("default:\n  n_timesteps: 2.0e+6\n  learning_rate: 1.0e-4\n"
                   "  env_kwargs: {setpoint_interval: 1.0e+6}\n")
    hp = load_hyperparams("ppo", ENV_ID, cfg)
    assert hp["n_timesteps"] == 2_000_000 and hp["learning_rate"] == 1e-4
    assert hp["env_kwargs"]["setpoint_interval"] == 1e6
    from baselines.rl.train import parse_overrides

    assert parse_overrides(["learning_rate=1e-4", "n_timesteps=2.0e6"]) == {"learning_rate": 1e-4, "n_timesteps": 2e6}
