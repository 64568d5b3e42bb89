"""Learning curves with a seed band: one panel per quantity, one line per recipe (mean over seeds, band = min-max).

    PYTHONPATH=$PWD python scripts/rl_curves.py --out docs/figures/rl/curves_v2.png \
        ppo_dr_extended='runs/rl15/ppo_dr_extended_s*' ppo_dr_observer='runs/rl15/ppo_dr_observer_s*'

Left: in-training deterministic evaluation (``evaluations.csv``: mean return per step on the recipe's evaluation
seeds 900 000+, the id's own configuration; with ``--v2``, the in-training v2 score instead, in benchmark units:
the reference is 100); right: training episodes (``train_episodes.csv``: return per step,
binned over env steps; the randomised distribution for the DR recipes). x: environment steps.
"""

from __future__ import annotations

import argparse
import csv
import glob
import json
import shlex
import sys
from pathlib import Path

import numpy as np


def _read(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(path.open())) if path.exists() else []


def _eval_curve(run: Path, v2: bool = False) -> tuple[np.ndarray, np.ndarray]:
    rows = _read(run / "evaluations.csv")
    steps = json.loads((run / "config.json").read_text()).get("eval_episode_steps") or 1
    seen: dict[float, float] = {}
    for r in rows:  # the final evaluation repeats the last step count: keep the last
        if v2 and r.get("v2_score"):
            seen[float(r["timesteps"])] = float(r["v2_score"])
        elif not v2:
            seen[float(r["timesteps"])] = float(r["mean_return"]) / steps
    t = np.array(sorted(seen))
    return t, np.array([seen[x] for x in t])


def _train_curve(run: Path, bins: np.ndarray) -> np.ndarray:
    rows = _read(run / "train_episodes.csv")
    t = np.array([float(r["timesteps"]) for r in rows])
    r = np.array([float(r["return"]) / max(1.0, float(r["length"])) for r in rows])
    idx = np.digitize(t, bins) - 1
    return np.array([r[idx == i].mean() if np.any(idx == i) else np.nan for i in range(len(bins) - 1)])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("groups", nargs="+", metavar="LABEL=GLOB")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--bins", type=int, default=20)
    p.add_argument("--v2", action="store_true", help="left panel: the in-training v2 score (benchmark units)")
    args = p.parse_args()
    if args.bins < 1:
        p.error(f"--bins must be >= 1, got {args.bins}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_e, ax_t) = plt.subplots(1, 2, figsize=(12, 4.5))
    for k, g in enumerate(args.groups):
        label, _, pattern = g.partition("=")
        runs = [Path(r) for r in sorted(glob.glob(pattern)) if (Path(r) / "config.json").exists()]
        if not runs:
            print(f"{label}: no runs match {pattern}")
            continue
        c = f"C{k}"
        curves = [_eval_curve(r, args.v2) for r in runs]
        n = min(len(t) for t, _ in curves)
        if n:
            t = curves[0][0][:n]
            Y = np.stack([y[:n] for _, y in curves])
            ax_e.plot(t, Y.mean(0), "o-", color=c, label=f"{label} (n={len(runs)} seeds)")
            ax_e.fill_between(t, Y.min(0), Y.max(0), color=c, alpha=0.2)
        logged = [r for r in runs if _read(r / "train_episodes.csv")]  # a shipped (slim) copy has none
        if not logged:
            continue
        tmax = max(float(_read(r / "train_episodes.csv")[-1]["timesteps"]) for r in logged)
        bins = np.linspace(0, tmax, args.bins + 1)
        Y = np.stack([_train_curve(r, bins) for r in logged])
        mid = 0.5 * (bins[1:] + bins[:-1])
        ax_t.plot(mid, np.nanmean(Y, 0), color=c, label=f"{label} (n={len(logged)})")
        ax_t.fill_between(mid, np.nanmin(Y, 0), np.nanmax(Y, 0), color=c, alpha=0.2)
    anchors_drawn = False
    for g in args.groups:
        for r in sorted(glob.glob(g.partition("=")[2])):
            a = Path(r) / "eval_anchors.json"
            if a.exists() and not anchors_drawn and not args.v2:
                steps = json.loads((Path(r) / "config.json").read_text()).get("eval_episode_steps") or 1
                for (name, v), ls in zip(json.loads(a.read_text()).items(), ("--", ":"), strict=False):
                    ax_e.axhline(v / steps, color="k", ls=ls, lw=1, label=f"{name} controller, same evaluation")
                anchors_drawn = True
    if args.v2:
        ax_e.axhline(100.0, color="k", ls="--", lw=1, label="reference controller (100)")
        ax_e.set(xlabel="environment steps", ylabel="v2 score (mean over the eval scenarios x seeds)",
                 title="in-training v2 score (mean over training seeds, band min-max)")
    else:
        ax_e.set(xlabel="environment steps", ylabel="eval return per step (max 1)",
                 title="deterministic evaluation (mean over seeds, band min-max)")
    ax_t.set(xlabel="environment steps", ylabel="training return per step",
             title="training episodes (binned; mean over seeds, band min-max)")
    if not ax_t.lines:
        ax_t.text(0.5, 0.5, "no train_episodes.csv in these runs\n(shipped slim copies keep the evaluations only)",
                  ha="center", va="center", transform=ax_t.transAxes)
    for ax in (ax_e, ax_t):
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    (args.out.parent / f"{args.out.stem}.command.txt").write_text(
        "PYTHONPATH=$PWD python scripts/rl_curves.py " + " ".join(shlex.quote(a) for a in sys.argv[1:]) + "\n")
    print(args.out)


if __name__ == "__main__":
    main()
