"""Copy a trained run into ``baselines/rl/models/<name>/`` (what ``dp-gym bench --policies x=sb3:DIR`` loads).

    PYTHONPATH=$PWD python scripts/rl_ship_model.py runs/rl16/ppo_dr_residual/seed_0 ppo_dr_residual_s0

Kept: ``model.zip`` (final model), ``vecnormalize.pkl``, ``config.json`` (resolved recipe, seeds, env config),
``command.txt``, ``timing.json``, ``evaluations.csv``, ``evaluations_v2.csv`` and a cloned start's ``clone.json``
(when the run has them); nothing else (no checkpoints, no tensorboard). ``--slim``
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
MODELS = Path(__file__).resolve().parents[1] / "baselines" / "rl" / "models"


def ship(run: Path, name: str, slim: bool = False) -> Path:
    missing = [f for f in KEEP[:3] if not (run / f).exists()]
    if missing:
        raise SystemExit(f"{run}: missing {missing} (not a finished dp-gym train run)")
    out = MODELS / name
    out.mkdir(parents=True, exist_ok=True)
    for f in KEEP:
        if (run / f).exists():
            shutil.copy2(run / f, out / f)
    if slim:
        import json

        from baselines.rl.algos import ALGOS

        algo = json.loads((run / "config.json").read_text())["algo"]
        model = ALGOS[algo]().load(str(run / "model.zip"), device="cpu")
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
    a = p.parse_args()
    print(ship(a.run, a.name, a.slim))
