"""The training callback of ``dp-gym train``: episode log, periodic deterministic evaluation (best model),
checkpoints of model + normalisation, and an optional hook per evaluation (Ray Tune reports through it).

With ``eval_scenarios`` in the recipe, each evaluation also scores the current policy with the benchmark's own
runner and v2 score (:func:`baselines.rl.envs.score_v2`, in-process) on those scenarios x
``eval_scenario_seeds`` seeds, paired with the reference's costs on the same seeds (computed once per run,
``eval_v2_reference.json``): ``evaluations.csv`` gains ``v2_score, v2_failure_rate, v2_lop_rate`` and
``evaluations_v2.csv`` holds the per-scenario scores; the best model is then the one with the highest v2 score."""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from baselines.rl.envs import eval_seeds, evaluate, find_vecnormalize, reference_rows, score_v2, v2_eval_seeds
from baselines.rl.policy import SB3Policy, spec_from_hyperparams

EVAL_HEADER = "timesteps,mean_return,std_return,wall_time\n"
EVAL_HEADER_V2 = "timesteps,mean_return,std_return,wall_time,v2_score,v2_failure_rate,v2_lop_rate\n"
EVAL_V2_HEADER = "timesteps,scenario,score,failure_rate\n"
EPISODE_HEADER = "timesteps,return,length,wall_time\n"


def save_model(model: Any, run_dir: Path) -> None:
    """``model.zip`` and ``vecnormalize.pkl``, each replaced atomically."""
    tmp = run_dir / "model.tmp.zip"
    model.save(str(tmp))
    os.replace(tmp, run_dir / "model.zip")
    vn = find_vecnormalize(model.get_env())
    if vn is not None:
        vn.save(str(run_dir / "vecnormalize.tmp.pkl"))
        os.replace(run_dir / "vecnormalize.tmp.pkl", run_dir / "vecnormalize.pkl")


class RunCallback(BaseCallback):
    """Training-episode log (``train_episodes.csv``), evaluation every ``eval_freq`` steps and, for a cloned start,
    at step 0 (``evaluations.csv``,
    ``best_model.zip``), checkpoints every ``checkpoint_freq`` steps, and a stop once ``max_wall_time`` seconds
    have passed since ``t0_wall`` (the run is then finalised like a finished one). ``on_eval(timesteps,
    mean_return)`` is called after each evaluation, once ``model.zip`` holds the evaluated model (so a run stopped
    there by a scheduler leaves a loadable folder)."""

    def __init__(self, run_dir: Path, env_id: str, hp: Mapping[str, Any], algo: str, t0_wall: float,
                 on_eval: Callable[[int, float], None] | None = None) -> None:
        super().__init__()
        self.run_dir, self.env_id, self.hp, self.algo, self.t0 = run_dir, env_id, hp, algo, t0_wall
        self.on_eval = on_eval
        self.next_eval: float = 0
        self.next_ckpt: float = 0
        self.best = -math.inf
        self.last_eval_t = -1
        self.max_wall_time = hp.get("max_wall_time")
        self.wall_stop = False  # learning was stopped by ``max_wall_time``
        self.ep_file = run_dir / "train_episodes.csv"
        self.eval_file = run_dir / "evaluations.csv"
        self.v2 = bool(hp.get("eval_scenarios"))
        self.v2_file = run_dir / "evaluations_v2.csv"
        self._ref_rows: dict[str, list[dict[str, Any]]] | None = None

    def _on_training_start(self) -> None:
        n = self.model.num_timesteps
        ef, cf = int(self.hp["eval_freq"]), int(self.hp["checkpoint_freq"])
        self.next_eval = (n // ef + 1) * ef if ef > 0 else math.inf
        self.next_ckpt = (n // cf + 1) * cf if cf > 0 else math.inf
        if self.eval_file.exists():
            rows = list(csv.DictReader(self.eval_file.open()))
            if rows:
                col = "v2_score" if self.v2 and "v2_score" in rows[0] else "mean_return"
                self.best = max(float(r[col]) for r in rows)
                self.last_eval_t = int(float(rows[-1]["timesteps"]))
            self.v2 = self.v2 and self.eval_file.open().readline() == EVAL_HEADER_V2  # an older run keeps its format
        if not self.ep_file.exists():
            self.ep_file.write_text(EPISODE_HEADER)
        if not self.eval_file.exists():
            self.eval_file.write_text(EVAL_HEADER_V2 if self.v2 else EVAL_HEADER)
        if self.v2 and not self.v2_file.exists():
            self.v2_file.write_text(EVAL_V2_HEADER)
        if n == 0 and ef > 0 and self.hp.get("bc_teacher", "none") != "none" and self.last_eval_t < 0:
            self.run_eval()  # a cloned start: its score before RL, on the curves and a candidate for the best model

    def _on_step(self) -> bool:
        lines = []
        for inf in self.locals.get("infos") or []:
            ep = inf.get("episode")
            if ep:
                lines.append(f"{self.num_timesteps},{ep['r']:.6g},{ep['l']},{time.time() - self.t0:.1f}\n")
        if lines:
            with self.ep_file.open("a") as f:
                f.writelines(lines)
        if self.num_timesteps >= self.next_eval:
            self.next_eval += int(self.hp["eval_freq"])
            self.run_eval()
        if self.num_timesteps >= self.next_ckpt:
            self.next_ckpt += int(self.hp["checkpoint_freq"])
            save_model(self.model, self.run_dir)
        if self.max_wall_time is not None and time.time() - self.t0 >= float(self.max_wall_time):
            self.wall_stop = True  # equal-wall-clock budgets: stop here; train() finalises the run
            return False
        return True

    def run_eval(self) -> float:
        """One deterministic evaluation on the evaluation seeds; saves the best model; returns the mean return."""
        hp = self.hp
        venv = self.model.get_env()
        spec = spec_from_hyperparams(hp)
        pol = SB3Policy.from_model(self.model, self.algo, spec, venv.get_attr("vessel")[0], venv.get_attr("dt")[0],
                                   find_vecnormalize(venv))
        ret = evaluate(pol, self.env_id, hp, eval_seeds(hp))
        m, s = float(ret.mean()), float(ret.std())
        t = int(self.model.num_timesteps)
        crit, extra = m, ""
        if self.v2:
            v2 = self.run_v2_eval()
            crit = v2["v2_score"]
            extra = f",{v2['v2_score']:.6g},{v2['v2_failure_rate']:.6g},{v2['v2_lop_rate']:.6g}"
            with self.v2_file.open("a") as f:
                f.writelines(f"{t},{name},{c['score']:.6g},{c['failure_rate']:.6g}\n"
                             for name, c in v2["scenarios"].items())
            self.logger.record("eval/v2_score", v2["v2_score"])
        with self.eval_file.open("a") as f:
            f.write(f"{t},{m:.6g},{s:.6g},{time.time() - self.t0:.1f}{extra}\n")
        self.last_eval_t = t
        self.logger.record("eval/mean_return", m)
        if crit > self.best:
            self.best = crit
            self.model.save(str(self.run_dir / "best_model.zip"))
            vn = find_vecnormalize(venv)
            if vn is not None:
                vn.save(str(self.run_dir / "best_vecnormalize.pkl"))
        if self.on_eval is not None:  # a scheduler may stop the run at this report: checkpoint first
            save_model(self.model, self.run_dir)
            self.on_eval(t, m)
        return m

    def run_v2_eval(self) -> dict[str, Any]:
        """The current policy's v2 score on the recipe's ``eval_scenarios`` (:func:`baselines.rl.envs.score_v2`)."""
        hp = self.hp
        seeds = v2_eval_seeds(hp["eval_scenario_seeds"])
        if self._ref_rows is None:
            path = self.run_dir / "eval_v2_reference.json"
            key = {"scenarios": list(hp["eval_scenarios"]), "seeds": seeds}
            cached = json.loads(path.read_text()) if path.exists() else None
            if cached is not None and cached.get("key") == key and "rows" in cached:  # an older cache held costs
                self._ref_rows = cached["rows"]
            else:
                self._ref_rows = reference_rows(hp["eval_scenarios"], seeds)
                path.write_text(json.dumps({"key": key, "rows": self._ref_rows}))
        venv = self.model.get_env()
        spec, norm, model, algo = spec_from_hyperparams(hp), find_vecnormalize(venv), self.model, self.algo

        def factory(env: Any, vessel: Any = None, **_: Any) -> SB3Policy:
            base = env.unwrapped
            return SB3Policy.from_model(model, algo, spec, vessel if vessel is not None else base.vessel, base.dt,
                                        norm, base.config)

        return score_v2(factory, hp["eval_scenarios"], seeds, self._ref_rows)


__all__ = ["EVAL_HEADER", "EVAL_HEADER_V2", "EVAL_V2_HEADER", "RunCallback", "save_model"]
