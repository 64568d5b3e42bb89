"""Copy a trained run into ``baselines/rl/models/<name>/`` (what ``dp-gym bench --policies x=sb3:DIR`` loads).

    PYTHONPATH=$PWD python scripts/rl_ship_model.py runs/rl16/ppo_dr_residual/seed_0 ppo_dr_residual_s0

Kept: ``model.zip`` (final model), ``vecnormalize.pkl``, ``config.json`` (resolved recipe, seeds, env config),
``command.txt``, ``timing.json``, ``evaluations.csv``, ``evaluations_v2.csv`` and a cloned start's ``clone.json``
(when the run has them); nothing else (no checkpoints, no tensorboard). ``--best`` ships the run's best model
instead of its final one (``best_model.zip`` and ``best_vecnormalize.pkl``, saved at the in-training evaluation
with the highest score: the v2 score on the recipe's training-split seeds 900 000+, never the benchmark's), as
``model.zip`` and ``vecnormalize.pkl``, and records which evaluation it was in ``selection.json``. ``--slim``
saves the model without its optimiser moments (Adam state: half of an SAC / TD3 file; inference does not use
them and SB3 loads the file unchanged, with fresh optimiser state should training be resumed from it).
"""

from __future__ import annotations

import argparse
import shutil
from collections import defaultdict
from pathlib import Path

KEEP = ("model.zip", "vecnormalize.pkl", "config.json", "command.txt", "timing.json", "evaluations.csv",
        "evaluations_v2.csv", "clone.json")
BEST = {"model.zip": "best_model.zip", "vecnormalize.pkl": "best_vecnormalize.pkl"}  # shipped name -> run file
MODELS = Path(__file__).resolve().parents[1] / "baselines" / "rl" / "models"


def best_evaluation(run: Path) -> dict[str, float]:
    """The in-training evaluation whose model ``best_model.zip`` is: the first row of ``evaluations.csv`` with the
    highest criterion (``v2_score`` when the run evaluated on the v2 suite, else ``mean_return``), as the training
    callback keeps it (a later evaluation replaces it only when strictly better)."""
    import csv

    rows = list(csv.DictReader((run / "evaluations.csv").open()))
    if not rows:
        raise SystemExit(f"{run}: no in-training evaluation in evaluations.csv (no best model)")
    key = "v2_score" if rows[0].get("v2_score") not in (None, "") else "mean_return"
    best = rows[0]
    for r in rows[1:]:
        if float(r[key]) > float(best[key]):
            best = r
    return {"timesteps": int(best["timesteps"]), "criterion": key, "value": float(best[key])}


def ship(run: Path, name: str, slim: bool = False, best: bool = False) -> Path:
    missing = [f for f in KEEP[:3] if not (run / (BEST.get(f, f) if best else f)).exists()]
    if missing:
        raise SystemExit(f"{run}: missing {missing} (not a finished dp-gym train run)")
    out = MODELS / name
    out.mkdir(parents=True, exist_ok=True)
    for f in KEEP:
        src = run / (BEST.get(f, f) if best else f)
        if src.exists():
            shutil.copy2(src, out / f)
    if best:
        import json

        sel = {"model": "best", "source": "best_model.zip, best_vecnormalize.pkl",
               "selected_on": "the in-training evaluation (evaluations.csv; v2 runs: the v2 score on the recipe's "
                              "eval_scenarios x training-split seeds 900000+, never the benchmark's seeds)",
               **best_evaluation(run)}
        (out / "selection.json").write_text(json.dumps(sel, indent=2) + "\n")
    if slim:
        import json

        from baselines.rl.algos import ALGOS

        algo = json.loads((run / "config.json").read_text())["algo"]
        model = ALGOS[algo]().load(str(out / "model.zip"), device="cpu")
        names, _ = model._get_torch_save_params()  # "policy", "actor.optimizer", "critic.optimizer", ...
        for name in names:
            obj = model
            for part in name.split("."):
                obj = getattr(obj, part)
            if hasattr(obj, "param_groups"):  # an optimiser: drop its moments, keep its hyperparameters
                obj.state = defaultdict(dict)
        model.save(str(out / "model.zip"))
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("name")
    p.add_argument("--slim", action="store_true", help="drop the optimiser moments from the saved model")
    p.add_argument("--best", action="store_true",
                   help="ship the best in-training evaluation's model (best_model.zip) instead of the final one")
    a = p.parse_args()
    print(ship(a.run, a.name, a.slim, a.best))
