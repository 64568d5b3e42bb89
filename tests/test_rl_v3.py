"""RL v3 (issue 27): the benchmark_v2 reward is the benchmark's cost, in-training evaluation on the v2 score, the
goal check on a v2 summary, the throughput script. Tiny budgets only."""

from __future__ import annotations

import itertools
import json
import math
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.rl.reward import BenchmarkReward, BenchmarkRewardVecEnv, RunningCost, hold_cost_bound, wrap_reward
from dp_gym.benchmark import metrics as M
from dp_gym.benchmark.episodes import run_batch
from dp_gym.benchmark.policies import build_policy
from dp_gym.benchmark.scenarios import V2_SUITE, Scenario
from dp_gym.benchmark.stats import CostWeightsV2, cost_terms
from dp_gym.sb3 import DPSB3VecEnv

ENV_ID = "dp_gym/SupplyStationKeeping-v0"  # the SB3 adapter builds -v0 ids (see the report: -v1/-v2 need a fix)


def _scenario(actuation: str = "generalized", duration: float = 40.0) -> Scenario:
    return Scenario(name=f"rl_reward_{actuation}", env_id=ENV_ID, duration=duration, suite=V2_SUITE,
                    description="RL reward test",
                    env_kwargs={"reference": "path", "actuation": actuation, "thrust_time_constant": 1.0},
                    reset_options={"setpoints": [(0.0, 0.0, 0.0, 0.0), (15.0, 3.0, -2.0, 0.1)]},
                    metric_kwargs={"startup": 10.0})


class _Chatter:
    """The reference with a +-5 % every-step chatter on top (exercises the rate and reversal terms)."""

    def __init__(self, ref) -> None:
        self.ref, self.k = ref, 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        a, state = self.ref.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
        self.k += 1
        return np.clip(a + 0.05 * (-1.0) ** self.k, -1, 1), state


def _rollout(scn: Scenario, seeds: list[int], policy: str, **reward_kwargs):
    """Run the scenario's episodes through the reward wrapper; returns (sum of rewards, infos' benchmark_cost)."""
    mk = scn.resolved_metric_kwargs()
    base = DPSB3VecEnv(len(seeds), env_id=scn.env_id, config=scn.env_kwargs, max_episode_steps=scn.n_steps,
                       with_info=False)
    spec = {"startup": mk["startup"], "watch_radius": mk["watch_radius"], "heading_alarm": mk["heading_alarm"],
            **reward_kwargs}
    env = BenchmarkRewardVecEnv(base, spec)
    proto = scn.make_env()
    pol, _ = build_policy("reference", proto, scn)
    proto.close()
    if policy == "chatter":
        pol = _Chatter(pol)
    env.set_options(scn.reset_options)
    env.seed(seeds[0])
    obs = env.reset()
    state, start, total, cost = None, np.ones(len(seeds), bool), np.zeros(len(seeds)), None
    for _ in range(scn.n_steps):
        a, state = pol.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(len(seeds), bool)
        obs, r, dones, infos = env.step(a)
        total += r
    assert dones.all()  # the time limit ends every episode at the scenario's length
    cost = np.array([i["benchmark_cost"] for i in infos])
    env.close()
    return total, cost


@pytest.mark.parametrize("actuation", ["generalized", "allocated"])
def test_reward_sums_to_minus_the_benchmark_cost(actuation: str, monkeypatch) -> None:
    """On recorded episodes, the running cost at the last step equals the benchmark's J (its own runner, same
    seeds and policy) and the rewards sum to -scale J: one implementation of the v2 cost."""
    scn = _scenario(actuation)
    seeds = [3, 4]
    for policy in ("reference", "chatter"):
        if policy == "chatter":
            from dp_gym.benchmark import episodes

            def chatter(ps, env, s, real=episodes.build_policy):
                return _Chatter(real("reference", env, s)[0]), {}

            monkeypatch.setattr(episodes, "build_policy", chatter)
        rows = run_batch(scn, "reference", seeds, isolate=False)
        assert [r["status"] for r in rows] == ["ok", "ok"]
        J = np.array([r["cost"] for r in rows])
        total, cost = _rollout(scn, seeds, policy, scale=100.0)
        np.testing.assert_allclose(cost, J, rtol=1e-9)
        np.testing.assert_allclose(-total / 100.0, J, rtol=2e-5)  # float32 rewards
        if policy == "chatter":
            assert all(r["reversals_per_min"] > 10 for r in rows)  # the wear terms are exercised


def test_log_form_sums_to_the_log_of_the_benchmark_cost() -> None:
    """``log``: the rewards of an episode sum to ``-scale log2(1 + J / J0)`` with ``J`` the benchmark runner's own
    cost of the same episode (so, as ``J0 -> 0``, to the episode's v2 score up to a policy-independent constant),
    also with a loss of position (``J`` then the running cost plus the charge); the info's cost is unchanged."""
    scn = _scenario()
    seeds = [3, 4]
    rows = run_batch(scn, "reference", seeds, isolate=False)
    J = np.array([r["cost"] for r in rows])
    for j0 in (0.5, 0.05):
        total, cost = _rollout(scn, seeds, "reference", form="log", log_offset=j0, scale=100.0)
        np.testing.assert_allclose(cost, J, rtol=1e-9)
        np.testing.assert_allclose(total, -100.0 * np.log2(1.0 + J / j0), rtol=2e-5)
    total, cost = _rollout(scn, seeds, "reference", form="log", watch_radius=0.05, lop_cost=7.0)
    assert np.all(cost > 7.0)
    np.testing.assert_allclose(total, -100.0 * np.log2(1.0 + cost / 0.5), rtol=2e-5)
    # scores: two episodes of the same seed, one at half the cost of the other, differ by 100 points, as the score
    rc = RunningCost(BenchmarkReward(form="log", log_offset=1e-9, startup=0.0), 2, 0.1, 100, np.ones(3))
    rc.reset_rows(np.ones(2, bool), np.array([1.0, 0.5]), np.zeros(2))
    out = sum(rc.step(np.array([1.0, 0.5]), np.zeros(2), np.zeros((2, 3))) for _ in range(100))
    assert out[0] - out[1] == pytest.approx(1.0, rel=1e-6)
    with pytest.raises(ValueError, match="log_offset"):
        BenchmarkReward(form="log", log_offset=0.0)


def test_squared_form_and_lop_penalty() -> None:
    """``squared`` sums to the squared-RMS proxy; a loss of position costs ``lop_cost`` once."""
    scn = _scenario()
    seeds = [3]
    rows = run_batch(scn, "reference", seeds, isolate=False)
    t = cost_terms(rows[0], CostWeightsV2())
    j_sq = t["position"] ** 2 + t["heading"] ** 2 + t["fuel"] + t["rate"] + t["reversals"]
    _, cost = _rollout(scn, seeds, "reference", form="squared")
    np.testing.assert_allclose(cost, [j_sq], rtol=1e-9)
    # a watch circle the set-point move crosses: a loss of position, charged once ("once": lop_cost alone; "floor":
    # at least lop_cost + the hold bound, whatever the running cost)
    _, cost_lop = _rollout(scn, seeds, "reference", watch_radius=0.05, lop_cost=7.0, lop_charge="once")
    np.testing.assert_allclose(cost_lop, [rows[0]["cost"] + 7.0], rtol=1e-9)
    spec = BenchmarkReward(watch_radius=0.05, lop_cost=7.0)
    _, cost_floor = _rollout(scn, seeds, "reference", watch_radius=0.05, lop_cost=7.0)
    assert cost_floor[0] >= 7.0 + hold_cost_bound(spec, scn.make_env().unwrapped.dt)


def test_running_cost_pure_and_checked() -> None:
    """The pure per-row state: nothing charged before the start-up; errors named."""
    spec = BenchmarkReward(startup=1.0)
    rc = RunningCost(spec, 2, 0.1, 30, np.ones(3))
    rc.reset_rows(np.ones(2, bool), np.ones(2), np.zeros(2))
    incs = [rc.step(np.ones(2), np.zeros(2), np.full((2, 3), 0.5)) for _ in range(30)]
    assert np.all(np.array(incs[:10]) == 0.0) and np.all(np.array(incs[11:]) > 0.0)
    # 1 m error all along the scored phase: position term 1; fuel 0.5^1.5 w_fuel; no rate after the first interval
    np.testing.assert_allclose(rc.J, 1.0 + 3.0 * 0.5**1.5, rtol=1e-12)
    with pytest.raises(ValueError, match="form"):
        BenchmarkReward(form="rms")
    with pytest.raises(ValueError, match="unknown key"):
        BenchmarkReward.from_dict({"scaling": 2})
    with pytest.raises(ValueError, match="weights: unknown"):
        BenchmarkReward.from_dict({"weights": {"w_fuell": 2}})
    with pytest.raises(ValueError, match="scored phase"):
        RunningCost(spec, 1, 0.1, 10, np.ones(3))
    with pytest.raises(ValueError, match="reward must be one of"):
        wrap_reward(None, "cost")
    with pytest.raises(TypeError, match="DPSB3VecEnv"):
        BenchmarkRewardVecEnv(object())


def test_fuel_and_wear_is_the_sum_of_step_terms() -> None:
    """fuel_and_wear equals its closed form (the formulas in its docstring) on random commands."""
    rng = np.random.default_rng(1)
    T = rng.normal(size=(300, 4)) * rng.choice([0.001, 0.05, 1.0], size=(300, 4))
    t = np.cumsum(rng.uniform(0.05, 0.2, 300))
    tmax = np.array([1.0, 2.0, 0.5, 1.5])
    got = M.fuel_and_wear(t, T, tmax)
    dur = t[-1] - t[0]
    fuel = np.sum(np.diff(t) * np.sum(np.abs(T[1:]) ** 1.5, axis=1)) / np.sum(tmax**1.5) / dur
    rate = np.sum(np.abs(np.diff(T, axis=0)) / tmax) / (4 * dur)
    rev = 0
    for i in range(4):  # crossings of the deadband, counted the slow way
        u = T[:, i] / tmax[i]
        s = [1 if x > M.REVERSAL_DEADBAND else -1 for x in u if abs(x) > M.REVERSAL_DEADBAND]
        rev += sum(a != b for a, b in itertools.pairwise(s))
    assert math.isclose(got["fuel"], fuel, rel_tol=1e-12)
    assert math.isclose(got["thrust_rate"], rate, rel_tol=1e-12)
    assert math.isclose(got["reversals_per_min"], rev / 4 / (dur / 60), rel_tol=1e-12)
    assert json.dumps(got)  # plain floats


# --- in-training evaluation on the v2 score -----------------------------------------------------------------
V2_SHORT = "rl_v3_test_short"


@pytest.fixture(scope="module")
def v2_run(tmp_path_factory):
    """A tiny PPO run with the benchmark_v2 reward and the v2 in-training evaluation on a short v2 scenario."""
    from baselines.rl.train import train
    from dp_gym.benchmark.scenarios import register_scenario

    register_scenario(Scenario(name=V2_SHORT, env_id=ENV_ID, duration=8.0, suite=V2_SUITE,
                               description="8 s v2 test scenario (scored after 3 s)",
                               reset_options={"setpoint": (0.0, 0.0, 0.0)}, metric_kwargs={"startup": 3.0}),
                      overwrite=True)
    hp = {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1, "eval_freq": 128, "n_eval_episodes": 2,
          "eval_max_episode_steps": 40, "checkpoint_freq": 256, "max_episode_steps": 100, "eval_anchors": False,
          "reward": "benchmark_v2", "reward_kwargs": {"startup": 2.0}, "eval_scenarios": [V2_SHORT],
          "eval_scenario_seeds": 2, "n_timesteps": 256}
    return train("ppo", ENV_ID, None, hp, tmp_path_factory.mktemp("v2") / "run", seed=0, progress_bar=False)


def test_v2_evaluation_in_benchmark_units(v2_run) -> None:
    """evaluations.csv carries the v2 score; the last one equals the benchmark's own score of the saved model
    (sb3:RUN through the runner, paired with the reference on the same seeds)."""
    import csv

    from baselines.rl.envs import v2_eval_seeds
    from dp_gym.benchmark.report import add_scores

    rows = list(csv.DictReader((v2_run / "evaluations.csv").open()))
    assert rows and set(rows[0]) >= {"v2_score", "v2_failure_rate", "v2_lop_rate"}
    assert int(rows[-1]["timesteps"]) == 256
    per = list(csv.DictReader((v2_run / "evaluations_v2.csv").open()))
    assert [r["scenario"] for r in per] == [V2_SHORT] * len(rows)
    seeds = v2_eval_seeds(2)
    learned = run_batch(V2_SHORT, f"sb3:{v2_run}", seeds, isolate=False)
    ref = run_batch(V2_SHORT, "reference", seeds, isolate=False)
    scored, _ = add_scores([{**r, "policy": "learned"} for r in learned] + ref, "reference")
    score = float(np.mean([r["score"] for r in scored if r["policy"] == "learned"]))  # the v2 suite's statistic
    assert math.isclose(float(rows[-1]["v2_score"]), score, rel_tol=1e-5, abs_tol=1e-3)
    fail = np.mean([r["status"] != "ok" for r in learned])
    assert math.isclose(float(rows[-1]["v2_failure_rate"]), fail)
    assert (v2_run / "v2_curve.png").exists() and (v2_run / "eval_v2_reference.json").exists()
    cfg = json.loads((v2_run / "config.json").read_text())["hyperparams"]
    assert cfg["reward"] == "benchmark_v2" and cfg["eval_scenarios"] == [V2_SHORT]


def test_v2_run_resumes_and_seed_curves(v2_run, tmp_path) -> None:
    """--resume continues the v2 columns; the seeds' summary has the v2 band."""
    import csv
    import shutil

    from baselines.rl.curves import seed_summary
    from baselines.rl.train import train

    run = tmp_path / "run"
    shutil.copytree(v2_run, run)
    train("", resume=run, overrides={"n_timesteps": 384}, progress_bar=False)
    rows = list(csv.DictReader((run / "evaluations.csv").open()))
    assert int(rows[-1]["timesteps"]) == 384 and all(r["v2_score"] for r in rows)
    summary = seed_summary(tmp_path / "seeds", {0: v2_run, 1: run})
    assert summary["v2"]["seeds"] == [0, 1] and (tmp_path / "seeds" / "v2_curves.png").exists()


def test_eval_scenarios_checked() -> None:
    from baselines.rl.recipe import ConfigError, load_hyperparams

    with pytest.raises(ConfigError, match="unknown dp-bench-v2 scenario"):
        load_hyperparams("ppo", ENV_ID, None, {"eval_scenarios": ["calm"]})
    with pytest.raises(ConfigError, match="reward must be one of"):
        load_hyperparams("ppo", ENV_ID, None, {"reward": "cost"})
    with pytest.raises(ConfigError, match="reward_kwargs are settings of reward: benchmark_v2"):
        load_hyperparams("ppo", ENV_ID, None, {"reward_kwargs": {"scale": 2.0}})
    with pytest.raises(ConfigError, match="lop_cost"):
        load_hyperparams("ppo", ENV_ID, None, {"reward": "benchmark_v2", "reward_kwargs": {"lop_cost": -1}})


# --- recipes ------------------------------------------------------------------------------------------------
V3_RECIPES = {"ppo_v3_pure": "ppo", "ppo_v3_residual_reference": "ppo", "ppo_v3_residual_extended": "ppo",
              "recurrentppo_v3_raw": "recurrentppo", "sac_v3_residual_extended": "sac", "ppo_v3_pure_bc": "ppo",
              "ppo_v3_residual_extended_sde": "ppo", "ppo_v3_residual_extended_log": "ppo", "ppo_v3_pure_dagger": "ppo",
              "ppo_v3_pure_dagger_ref": "ppo", "ppo_v3_pure_dagger_ref_frozen": "ppo"}


def test_v3_recipes_equal_step_budgets() -> None:
    """Every v3 recipe resolves on the -v2 id: the cost as reward, v2 in-training evaluation, step budgets (20 M for
    the PPO family, no wall-clock budget), many envs per learner, rollouts of 64-256 k steps."""
    from baselines.rl.recipe import load_hyperparams

    hps = {n: load_hyperparams(a, "dp_gym/SupplyStationKeeping-v2", n) for n, a in V3_RECIPES.items()}
    for name, hp in hps.items():
        assert hp["reward"] == "benchmark_v2" and hp["max_wall_time"] is None, name
        assert hp["eval_scenarios"] and hp["n_envs"] >= 32, name
        if V3_RECIPES[name] != "sac":
            assert hp["n_timesteps"] == 20_000_000 and hp["n_envs"] >= 256, name
            assert 64_000 <= hp["n_envs"] * hp["n_steps"] <= 256 * 1024, name
    assert {hps[n]["residual"] for n in hps} == {"none", "reference", "extended"}
    assert hps["recurrentppo_v3_raw"]["observation"] == "raw_recurrent"
    # the eighth session's recipe differs from ppo_v3_pure_dagger in the feature set alone (no raw fix)
    diff = {k for k in hps["ppo_v3_pure_dagger"] if hps["ppo_v3_pure_dagger"][k] != hps["ppo_v3_pure_dagger_ref"][k]}
    assert diff == {"features"} and hps["ppo_v3_pure_dagger_ref"]["features"] == "reference"
    diff = {k for k in hps["ppo_v3_pure_dagger_ref"]
            if hps["ppo_v3_pure_dagger_ref"][k] != hps["ppo_v3_pure_dagger_ref_frozen"][k]}
    assert diff == {"bc_freeze_normalize"} and hps["ppo_v3_pure_dagger_ref_frozen"]["bc_freeze_normalize"] is True


@pytest.mark.parametrize("name", ["ppo_v3_residual_extended", "sac_v3_residual_extended"])
def test_v3_recipe_trains_tiny(name: str, tmp_path) -> None:
    """The recipe trains end to end with the benchmark_v2 reward (tiny budget; the randomised native env of
    issue 24 replaced by the plain adapter here)."""
    from baselines.rl.train import train

    tiny = {"n_envs": 2, "n_timesteps": 128, "eval_freq": 0, "checkpoint_freq": 0, "max_episode_steps": 60,
            "randomization": None, "eval_scenarios": [], "reward_kwargs": {"startup": 1.0},
            "env_kwargs": {"watch_radius": 80.0}}
    tiny.update({"n_steps": 64, "batch_size": 64, "n_epochs": 1} if name.startswith("ppo") else
                {"learning_starts": 32, "batch_size": 32, "buffer_size": 1000, "gradient_steps": 1})
    run = train(V3_RECIPES[name], ENV_ID, name, tiny, tmp_path / "r", seed=0, progress_bar=False)
    rows = (run / "train_episodes.csv").read_text().splitlines()[1:]
    assert rows and all(float(r.split(",")[1]) < 0 for r in rows)  # minus a cost: every return is negative


# --- goal check ---------------------------------------------------------------------------------------------
def _summary(pure=(120.0, 104.0, 130.0), best=(135.0, 120.0, 150.0), hard=140.0, ext=(126.0, 120.0, 132.0),
             ext_hard=130.0, lop=(0, 1, 1)) -> tuple[dict, dict]:
    """A synthetic v2 summary: reference, extended, two groups (pure / residual) of two seeds each; ``lop``: the
    loss-of-position events of (reference, each pure seed, each residual seed) out of 40 episodes."""
    from baselines.rl.goal import HARD_SCENARIOS

    def cell(s):
        return {"score": s[0], "score_lo": s[1], "score_hi": s[2]}

    groups = {"ppo_pure": ["pure_s0", "pure_s1"], "ppo_res_ext": ["res_s0", "res_s1"]}
    scen = [*HARD_SCENARIOS, "calm_station_keeping"]
    g = [{"group": "ppo_pure", "scenario": "all", "members": 2, **cell(pure)},
         {"group": "ppo_res_ext", "scenario": "all", "members": 2, **cell(best)}]
    g += [{"group": "ppo_res_ext", "scenario": s, "members": 2, **cell((hard, hard - 5, hard + 5))} for s in scen]
    g += [{"group": "ppo_pure", "scenario": s, "members": 2, **cell((90.0, 80.0, 100.0))} for s in scen]
    overall = [{"policy": "reference", "n": 40, "lop": lop[0], "score": 100.0, "score_lo": 100.0, "score_hi": 100.0},
               {"policy": "extended", "n": 40, "lop": 0, **cell(ext)}]
    overall += [{"policy": p, "n": 40, "lop": lop[1 if p.startswith("pure") else 2]} for m in groups.values()
                for p in m]
    cells = [{"policy": "extended", "scenario": s, **cell((ext_hard, ext_hard - 4, ext_hard + 4))} for s in scen]
    return {"schema": "dp-bench-summary/1", "suite": {"name": "dp-bench-v2"}, "groups": g, "overall": overall,
            "cells": cells}, groups


def test_goal_check_verdicts() -> None:
    """Each criterion is met or missed exactly when it should be."""
    from baselines.rl.goal import goal_check

    def verdict(**kw):
        s, groups = _summary(**kw)
        return {c.name: c.met for c in goal_check(s, groups, ["ppo_pure"], min_seeds=2)}

    v = verdict(lop=(1, 1, 1))
    assert all(v.values()), v
    v = verdict(pure=(103.0, 99.0, 107.0), lop=(1, 1, 1))  # pure above 100 but the interval is not
    assert [k for k, x in v.items() if not x] == ["pure learned >= reference on the aggregate, interval above 100"]
    v = verdict(ext=(140.0, 130.0, 150.0), lop=(1, 1, 1))  # extended better on the aggregate
    assert not v["best learned >= extended on the aggregate"]
    v = verdict(ext_hard=141.0, lop=(1, 1, 1))  # extended better in every hard scenario
    assert [k for k, x in v.items() if not x] == [f"{s}: best learned > extended" for s in
                                                   ("current", "current_wind", "moderate_sea", "rough_sea")]
    v = verdict(lop=(0, 0, 1))  # the residual group loses position more often than the reference
    assert [k for k, x in v.items() if not x] == ["ppo_res_ext: loss-of-position rate <= reference's"]
    # the goal's "5 seeds pooled": a group of fewer seeds does not compete in criteria 1 and 2, whatever it scores
    s, groups = _summary(lop=(1, 1, 1))
    crit = goal_check(s, groups, ["ppo_pure"])  # min_seeds 5: both groups have 2 seeds
    assert [c.met for c in crit][:6] == [False] * 6 and "no group of 5 seeds" in crit[1].figure
    assert all(c.met for c in crit[6:])  # the loss-of-position criterion still holds every group
    s["groups"] += [{**g, "group": "ppo_big"} for g in s["groups"] if g["group"] == "ppo_res_ext"]
    for g in s["groups"]:
        if g["group"] == "ppo_big":
            g.update(score=g["score"] - 1.0)  # one point below the 2-seed group everywhere
    groups["ppo_big"] = [f"res_s{i}" for i in range(5)]
    s["overall"] += [{"policy": f"res_s{i}", "n": 40, "lop": 1} for i in range(2, 5)]
    crit = {c.name: c for c in goal_check(s, groups, ["ppo_pure"])}
    best = crit["best learned >= extended on the aggregate"]
    assert best.figure.startswith("ppo_big: 134.0") and "not competing: ppo_pure, ppo_res_ext" in best.figure
    with pytest.raises(ValueError, match="min_seeds"):
        goal_check(s, groups, ["ppo_pure"], min_seeds=0)


def test_goal_check_script(tmp_path, capsys) -> None:
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("rl_goal_check", Path(__file__).parents[1] / "scripts" /
                                                  "rl_goal_check.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    s, groups = _summary(lop=(0, 0, 1))
    (tmp_path / "summary.json").write_text(json.dumps(s))
    (tmp_path / "config.json").write_text(json.dumps({"groups": groups}))
    assert mod.main([str(tmp_path), "--min-seeds", "2"]) == 0
    out = capsys.readouterr().out
    assert "missed: ppo_res_ext: loss-of-position rate" in out and "Goal not reached" in out
    with pytest.raises(SystemExit):
        mod.main([str(tmp_path), "--pure", "ppo_nope"])
    assert "not a group of this run" in capsys.readouterr().err


# --- throughput ---------------------------------------------------------------------------------------------
def test_throughput_measure_accounts_for_the_time() -> None:
    from baselines.rl.throughput import markdown, measure

    for reward in ("env", "benchmark_v2"):
        r = measure(4, reward, rollouts=1, n_steps=32, n_epochs=1)
        assert r["env_steps"] == 128 and r["steps_per_s"] > 0
        assert all(v >= 0 for v in r["seconds"].values())
        assert sum(r["share"].values()) == pytest.approx(1.0, abs=1e-9)
        assert ("reward" in r["seconds"]) == (reward == "benchmark_v2")
    assert "| benchmark_v2 | 4 |" in markdown([r])
    with pytest.raises(ValueError, match="n_envs"):
        measure(0)


def test_recipe_throughput_times_every_layer_of_the_training_env() -> None:
    """measure_recipe builds the recipe's training env as dp-gym train does (randomised -v2 env, reward, context,
    pipeline, normalisation) and times each layer exclusively: the parts add up to the wall time."""
    from baselines.rl.throughput import _LAYERS, markdown_recipes, measure_recipe

    r = measure_recipe("ppo_v3_residual_extended", n_envs=4, rollouts=1, n_steps=16)
    assert r["env_steps"] == 64 and r["reward"] == "benchmark_v2"
    assert {k for k, _ in _LAYERS} <= set(r["seconds"])  # every layer of the training env was found and timed
    assert all(v >= -1e-6 for v in r["seconds"].values())
    assert sum(r["share"].values()) == pytest.approx(1.0, abs=1e-6)
    assert "| ppo_v3_residual_extended | 4 | 64 |" in markdown_recipes([r])


def test_losing_position_never_pays() -> None:
    """The gaming policies of the reward. With ``lop_charge="once"`` (the first v3 runs) driving off before the
    start-up (nothing else is charged there; the env's wider termination radius then ends the episode) costs less
    than the worst episode that holds station, and losing position later costs more than losing it at once: pure
    PPO learned to drive off. With the default ``floor`` every episode that loses position costs more than the worst
    holding episode (at the watch radius and the heading alarm all along, full thrust reversed every step: the
    hold bound, 41 J at the v2 settings and dt = 0.1 s), of two losses the later costs less, and what follows a
    loss costs nothing."""
    spec = BenchmarkReward()
    assert hold_cost_bound(spec, 0.1) == pytest.approx(5.0 + 10.0 + 3.0 + 20.0 + 3.0)
    assert hold_cost_bound(BenchmarkReward(form="squared"), 0.1) == pytest.approx(25.0 + 100.0 + 3.0 + 20.0 + 3.0)
    dt, steps = 0.1, 2000

    def episodes(**kw: Any) -> np.ndarray:
        """Totals of 5 rows: driven off at once, lost at 150 s after holding at the edge (then driven to the env's
        termination radius), lost at 195 s, held at the edge with full thrust reversed every step (the worst
        holding episode), lost at 150 s like row 1 but then kept at 6 m to the end (not terminated)."""
        s = BenchmarkReward(**kw)
        rc = RunningCost(s, 5, dt, steps, np.array([1.0, 1.0, 1.0]))
        rc.reset_rows(np.ones(5, bool), np.zeros(5), np.zeros(5))
        total, alive = np.zeros(5), np.ones(5, bool)
        edge = s.watch_radius * 0.999
        for k in range(steps):
            t = (k + 1) * dt
            lost_late = edge if t < 150 else edge + 10 * (t - 150)
            e_p = np.array([0.5 * k, lost_late, edge if t < 195 else 80.0, edge, min(lost_late, 6.0)])
            e_psi = np.array([0.0, 0.0, 0.0, s.heading_alarm * 0.999, 0.0])
            sign = 1.0 if k % 2 else -1.0
            thrust = np.tile([sign, -sign, sign], (5, 1))
            inc = rc.step(e_p, e_psi, thrust)
            total += np.where(alive, inc, 0.0)
            alive &= e_p <= 80.0  # the env's termination radius ends an episode
        return total

    off, late, later, hold, kept = episodes(lop_charge="once", lop_cost=10.0)
    assert hold <= hold_cost_bound(spec, dt) + 1e-9
    assert off < hold  # the exploit seed 3 found: driving off at once is cheaper than holding badly
    off, late, later, hold, kept = episodes(lop_charge="once", lop_cost=50.0)
    assert off < late  # the one seed 5 found: of two losses, the earlier is cheaper
    assert late < kept  # and after a loss, driving on to the termination radius stops the charge (seed 7)
    off, late, later, hold, kept = episodes()
    assert min(off, late, later) > hold  # losing position never pays
    assert off > late > later  # and holding longer is never penalised
    assert min(off, late, later) >= spec.lop_cost + hold_cost_bound(spec, dt)
    assert kept == pytest.approx(late, rel=1e-12)  # nothing is charged after the loss
    # the log form is a monotone map of the same totals: the same verdicts
    off, late, later, hold, kept = episodes(form="log")
    assert min(off, late, later) > hold and off > late > later
    assert kept == pytest.approx(late, rel=1e-12)
    assert min(off, late, later) >= np.log2(1.0 + (spec.lop_cost + hold_cost_bound(spec, dt)) / spec.log_offset)


def test_cost_terms_table_means_the_held_episodes():
    """``scripts/rl_cost_terms.py``: the mean cost terms per (scenario, policy) over the held episodes only."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "rl_cost_terms.py"
    spec = importlib.util.spec_from_file_location("rl_cost_terms", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)

    def row(policy, pos, lop=0.0):
        return {"scenario": "calm", "policy": policy, "status": "ok", "lop": str(lop), "cost_position": str(pos),
                "cost_heading": "0.1", "cost_fuel": "0.0", "cost_rate": "0.05", "cost_reversals": "0.05",
                "cost": str(pos + 0.2)}

    rows = [row("a", 1.0), row("a", 2.0), row("a", 50.0, lop=1.0), row("b", 1.8)]
    lines = mod.table(rows, None, None).splitlines()
    assert lines[2].startswith("| calm | a | 2 | 1.5000 | 0.1000 |") and lines[2].endswith("| 1.7000 | 88 % |")
    assert lines[3].startswith("| calm | b | 1 | 1.8000 |")
    assert len(lines) == 4


def test_ship_best_takes_the_best_in_training_evaluation(tmp_path, monkeypatch):
    """``scripts/rl_ship_model.py --best``: ships ``best_model.zip`` / ``best_vecnormalize.pkl`` as the model and
    records the evaluation they are (the first with the highest v2 score, as the training callback keeps it)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "rl_ship_model.py"
    spec = importlib.util.spec_from_file_location("rl_ship_model", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    run = tmp_path / "run"
    run.mkdir()
    for f, text in (("model.zip", "final"), ("vecnormalize.pkl", "final-vn"), ("best_model.zip", "best"),
                    ("best_vecnormalize.pkl", "best-vn"), ("config.json", "{}")):
        (run / f).write_text(text)
    (run / "evaluations.csv").write_text(
        "timesteps,mean_return,std_return,wall_time,v2_score,v2_failure_rate,v2_lop_rate\n"
        "2000384,1.0,0.1,10.0,126.5,0,0\n4000256,0.5,0.1,20.0,126.8,0,0\n6000128,2.0,0.1,30.0,126.8,0,0\n"
        "8000000,3.0,0.1,40.0,122.7,0,0\n")
    monkeypatch.setattr(mod, "MODELS", tmp_path / "models")
    out = mod.ship(run, "x_best", best=True)
    assert (out / "model.zip").read_text() == "best" and (out / "vecnormalize.pkl").read_text() == "best-vn"
    sel = json.loads((out / "selection.json").read_text())
    assert sel["model"] == "best" and sel["timesteps"] == 4000256 and sel["value"] == 126.8
    assert sel["criterion"] == "v2_score"
    out = mod.ship(run, "x_final")
    assert (out / "model.zip").read_text() == "final" and not (out / "selection.json").exists()
    (run / "best_model.zip").unlink()
    with pytest.raises(SystemExit, match="missing"):
        mod.ship(run, "y", best=True)


def test_paired_diff_pairs_by_seed(tmp_path):
    """``scripts/rl_paired_diff.py``: the group's members' mean score minus the other policy's, paired by scenario
    and seed; the aggregate is the mean over scenarios; a constant difference has a zero-width interval."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "rl_paired_diff.py"
    spec = importlib.util.spec_from_file_location("rl_paired_diff", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rows = ["scenario,policy,seed,score"]
    for scn, shift in (("calm", 1.0), ("rough", 3.0)):
        for seed in range(4):
            base = 100.0 + 10.0 * seed  # the seeds differ by far more than the policies
            rows += [f"{scn},extended,{seed},{base}", f"{scn},a_s0,{seed},{base + shift - 1.0}",
                     f"{scn},a_s1,{seed},{base + shift + 1.0}"]
    (tmp_path / "episodes.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "config.json").write_text(json.dumps({"groups": {"a": ["a_s0", "a_s1"]}}))
    res = mod.paired_differences(tmp_path, "a")
    assert res["calm"] == pytest.approx((1.0, 1.0, 1.0)) and res["rough"] == pytest.approx((3.0, 3.0, 3.0))
    assert res["all"] == pytest.approx((2.0, 2.0, 2.0))
    with pytest.raises(SystemExit, match="no group"):
        mod.paired_differences(tmp_path, "b")
