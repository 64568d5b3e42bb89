"""The behaviour-cloned start of pure PPO (RL v3, issue 27; baselines/rl/clone.py): keys refused by name, the
discounted return in closed form, demonstrations that are the teacher's own actions, and a fit that imitates."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.rl.clone import check_clone, collect, discounted_returns, fit
from baselines.rl.recipe import ConfigError, load_hyperparams

ENV_ID = "dp_gym/SupplyStationKeeping-v2"
TINY = {"n_envs": 4, "n_steps": 32, "batch_size": 64, "n_epochs": 1, "n_timesteps": 128, "eval_freq": 0,
        "checkpoint_freq": 0, "max_episode_steps": 120, "eval_scenarios": [], "bc_steps": 60, "bc_epochs": 2,
        "reward_kwargs": {"startup": 2.0, "lop_cost": 50.0, "lop_charge": "floor"}}


def test_clone_keys_refused_by_name() -> None:
    for over, match in (({"bc_teacher": "pid"}, "bc_teacher must be one of"),
                        ({"bc_steps": 0}, "bc_steps must be a positive integer"),
                        ({"bc_epochs": 1.5}, "bc_epochs must be a positive integer"),
                        ({"bc_learning_rate": 0.0}, "bc_learning_rate must be a number > 0"),
                        ({"bc_teacher": "extended", "residual": "reference"}, "needs residual: none"),
                        ({"bc_dagger_iters": -1}, "bc_dagger_iters must be an integer >= 0"),
                        ({"bc_dagger_iters": 2.5}, "bc_dagger_iters must be an integer >= 0"),
                        ({"bc_batch_size": -5}, "bc_batch_size must be an integer >= 0"),
                        ({"bc_dagger_steps": 0}, "bc_dagger_steps must be a positive integer"),
                        ({"bc_dagger_epochs": True}, "bc_dagger_epochs must be a positive integer"),
                        ({"bc_lr_schedule": "linear"}, "bc_lr_schedule must be one of"),
                        ({"bc_teacher": "none", "bc_dagger_iters": 1}, "needs a bc_teacher"),
                        ({"bc_teacher": "extended", "bc_freeze_normalize": 1}, "bc_freeze_normalize must be true or"),
                        ({"bc_teacher": "none", "bc_freeze_normalize": True}, "bc_freeze_normalize true needs a")):
        with pytest.raises(ConfigError, match=match):
            load_hyperparams("ppo", ENV_ID, "ppo_v3_pure", over)
    hp = load_hyperparams("ppo", ENV_ID, "ppo_v3_pure_bc")
    assert hp["bc_teacher"] == "extended" and hp["residual"] == "none" and hp["n_timesteps"] == 20_000_000
    check_clone({"bc_teacher": "none", "bc_steps": 1, "bc_epochs": 1, "bc_learning_rate": 1e-3})
    hp = load_hyperparams("ppo", ENV_ID, "ppo_v3_pure_dagger")
    assert hp["bc_dagger_iters"] == 4 and hp["bc_batch_size"] == 512 and hp["n_timesteps"] == 20_000_000
    assert hp["bc_lr_schedule"] == "cosine"


def test_discounted_returns_closed_form() -> None:
    """A constant reward r over a segment of length L (done at its end): G_k = r (1 - g^(L-k)) / (1 - g)."""
    g, L, r = 0.9, 7, -2.0
    rew = np.full((2 * L, 1), r)
    done = np.zeros((2 * L, 1), bool)
    done[L - 1] = True  # the first episode ends at step L-1; the second is cut off by the segment's end
    ret = discounted_returns(rew, done, g)[:, 0]
    k = np.arange(L)
    np.testing.assert_allclose(ret[:L], r * (1 - g ** (L - k)) / (1 - g))
    np.testing.assert_allclose(ret[L:], r * (1 - g ** (L - k)) / (1 - g))  # cut off: the same closed form


def _train_env(overrides=None):
    from baselines.rl.envs import make_train_env

    hp = load_hyperparams("ppo", ENV_ID, "ppo_v3_pure_bc", {**TINY, **(overrides or {})})
    return hp, make_train_env(ENV_ID, hp, seed=3)


def _teacher_beside(hp):
    """A one-off native 4-row env with the training env's configuration and seeds, and the ``extended`` policy
    built from it (the benchmark's teacher run beside the learner)."""
    from baselines.extended import ExtendedReferencePolicy
    from baselines.rl.envs import env_config
    from dp_gym.envs.vector import DPVectorEnv

    env = DPVectorEnv(4, config=env_config(ENV_ID, hp["env_kwargs"]), with_info=False)
    obs, _ = env.reset(seed=[3, 4, 5, 6])
    with warnings.catch_warnings():  # the paper's design report (its Q1 condition fails; printed by the benchmark)
        warnings.simplefilter("ignore")
        pol = ExtendedReferencePolicy.from_env(env)
    return env, obs, pol


def test_demonstrations_are_the_teachers_actions() -> None:
    """The recorded action of every step is what the benchmark's ``extended`` policy does on a one-off native
    vector env with the same configuration and seeds, and the demonstration holds station (no episode ends)."""
    hp, venv = _train_env({"randomization": None, "max_episode_steps": 400})
    data = collect(venv, hp, 60)
    venv.close()
    assert data["features"].shape[:2] == (60, 4) and data["actions"].shape == (60, 4, 3)
    assert not data["dones"].any() and np.isfinite(data["rewards"]).all() and (data["rewards"] <= 0).all()
    env, obs, pol = _teacher_beside(hp)
    state, start = None, np.ones(4, bool)
    for k in range(60):
        a, state = pol.predict(obs, state=state, episode_start=start, deterministic=True)
        start[:] = False
        np.testing.assert_allclose(data["actions"][k], a, atol=1e-6, err_msg=f"step {k}")
        obs, *_ = env.step(a)


def test_fit_imitates_the_teacher() -> None:
    """Fitting a fresh PPO network to a teacher's actions cuts the actor's error several-fold, and the critic's."""
    from stable_baselines3 import PPO

    from baselines.rl.algos import algo_kwargs

    hp, venv = _train_env()
    model = PPO("MlpPolicy", venv, seed=0, **algo_kwargs("ppo", hp))
    data = collect(venv, hp, 80)
    obs = data["features"].reshape(-1, data["features"].shape[-1])
    obs = (obs - obs.mean(0)) / (obs.std(0) + 1e-6)
    ret = discounted_returns(data["rewards"], data["dones"], 0.9).reshape(-1)
    log = fit(model, obs, data["actions"].reshape(-1, 3), ret, np.ones(ret.shape, bool), epochs=60, batch_size=64,
              learning_rate=3e-3)
    assert log[-1]["actor_mse"] < 0.2 * log[0]["actor_mse"]
    assert log[-1]["critic_mse"] < log[0]["critic_mse"]
    # the cosine schedule: the same start, a different path (the step shrinks), and it imitates as well
    fresh = PPO("MlpPolicy", venv, seed=0, **algo_kwargs("ppo", hp))
    cos = fit(fresh, obs, data["actions"].reshape(-1, 3), ret, np.ones(ret.shape, bool), epochs=60, batch_size=64,
              learning_rate=3e-3, schedule="cosine")
    assert cos[0] == log[0] and cos[-1] != log[-1]
    assert cos[-1]["actor_mse"] < 0.2 * cos[0]["actor_mse"]
    with pytest.raises(ValueError, match="bc_lr_schedule must be one of"):
        fit(fresh, obs, data["actions"].reshape(-1, 3), ret, np.ones(ret.shape, bool), epochs=1, batch_size=64,
            learning_rate=3e-3, schedule="linear")
    venv.close()


def test_cloned_run_writes_its_record(tmp_path) -> None:
    """``dp-gym train`` on the cloned recipe: clone.json states the demonstration's env steps and losses; a resumed
    run does not clone again."""
    from baselines.rl.train import train

    run = train("ppo", ENV_ID, "ppo_v3_pure_bc", TINY, tmp_path / "r", seed=0, progress_bar=False)
    info = json.loads((run / "clone.json").read_text())
    assert info["teacher"] == "extended" and info["env_steps"] == 4 * 60 and len(info["epochs"]) == 2
    before = (run / "clone.json").stat().st_mtime_ns
    train("ppo", ENV_ID, resume=run, overrides={"n_timesteps": 256}, progress_bar=False)
    assert (run / "clone.json").stat().st_mtime_ns == before


class _FixedLearner:
    """A stand-in learner whose deterministic action is a fixed function of the step count (not the teacher's)."""

    def __init__(self) -> None:
        self.k = 0

    def predict(self, obs, deterministic=True):
        self.k += 1
        a = np.zeros((obs.shape[0], 3), np.float32)
        a[:, 0] = 0.3 * np.sin(0.1 * self.k)
        a[:, 2] = -0.2
        return a, None


def test_dagger_labels_are_the_teachers_actions_on_the_learners_states() -> None:
    """DAgger's collection: the env is driven by the learner (its action applied), and each step is labelled with
    what the benchmark's ``extended`` policy would do there, its observer fed the force actually applied: checked
    against the policy run beside a one-off native env driven by the same actions."""
    from baselines.extended import TAU_PREV

    hp, venv = _train_env({"randomization": None, "max_episode_steps": 400})
    data = collect(venv, hp, 50, learner=_FixedLearner())
    venv.close()
    ref = _FixedLearner()
    env, obs, pol = _teacher_beside(hp)
    state, start = None, np.ones(4, bool)
    for k in range(50):
        a_teacher, state = pol.predict(obs, state=state, episode_start=start, deterministic=True)
        start[:] = False
        a = ref.predict(obs)[0]
        np.testing.assert_allclose(data["actions"][k], a_teacher, atol=1e-6, err_msg=f"label, step {k}")
        np.testing.assert_array_equal(data["applied"][k], a, err_msg=f"applied, step {k}")
        state[:, TAU_PREV] = a * pol.tau_max  # the teacher's observer is fed what was applied
        obs, *_ = env.step(a)
    assert np.abs(data["applied"] - data["actions"]).max() > 0.05  # the learner is not the teacher


def test_dagger_run_records_its_iterations_and_scores_the_clone(tmp_path) -> None:
    """A DAgger run writes one record per iteration (learner-driven env steps, the refit's losses) and evaluates
    the cloned network at step 0, before RL."""
    import csv

    from baselines.rl.train import train

    over = {**TINY, "bc_dagger_iters": 2, "bc_dagger_steps": 30, "bc_dagger_epochs": 1, "bc_batch_size": 32,
            "eval_freq": 128, "n_eval_episodes": 1, "eval_max_episode_steps": 20, "eval_anchors": False}
    run = train("ppo", ENV_ID, "ppo_v3_pure_dagger", over, tmp_path / "r", seed=0, progress_bar=False)
    info = json.loads((run / "clone.json").read_text())
    assert info["lr_schedule"] == "cosine" and info["batch_size"] == 32 and info["dagger_env_steps"] == 2 * 30 * 4
    assert [d["iteration"] for d in info["dagger"]] == [1, 2]
    assert all(d["env_steps"] == 120 and len(d["epochs"]) == 1 and d["action_rms_vs_teacher"] >= 0
               for d in info["dagger"])
    steps = [int(float(r["timesteps"])) for r in csv.DictReader((run / "evaluations.csv").open())]
    assert steps[0] == 0 and steps[-1] == 128


def test_frozen_normalisation_keeps_the_clones_statistics(tmp_path) -> None:
    """bc_freeze_normalize: the statistics after RL (and after a resume) are those of the demonstrations the clone
    was fitted on (n_envs x (bc_steps + 1) observations: the reset and every step); without it PPO's steps move
    them."""
    import pickle

    from baselines.rl.train import train

    def stats(run):
        with (run / "vecnormalize.pkl").open("rb") as f:
            vn = pickle.load(f)
        return vn.obs_rms, vn.ret_rms

    frozen = train("ppo", ENV_ID, "ppo_v3_pure_bc", {**TINY, "bc_freeze_normalize": True}, tmp_path / "f", seed=0,
                   progress_bar=False)
    moving = train("ppo", ENV_ID, "ppo_v3_pure_bc", TINY, tmp_path / "m", seed=0, progress_bar=False)
    (fo, fr), (mo, mr) = stats(frozen), stats(moving)
    n_demo = TINY["n_envs"] * (TINY["bc_steps"] + 1)
    assert fo.count == pytest.approx(n_demo, abs=1e-3) and fr.count == pytest.approx(n_demo - TINY["n_envs"], abs=1)
    assert mo.count >= n_demo + TINY["n_timesteps"] and mr.count > fr.count  # PPO's rollout moved them
    train("ppo", ENV_ID, None, {"n_timesteps": 2 * TINY["n_timesteps"]}, resume=frozen, progress_bar=False)
    fo2, _ = stats(frozen)
    assert fo2.count == fo.count and np.array_equal(fo2.mean, fo.mean) and np.array_equal(fo2.var, fo.var)
