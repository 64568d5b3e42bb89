"""Paired difference of a learned group's v2 score and one policy's (default: the extended controller), per
scenario and on the aggregate, from a ``dp-gym bench --groups`` run's ``episodes.csv`` and ``config.json``.

    PYTHONPATH=$PWD python scripts/rl_paired_diff.py runs/rl_v3_final6 ppo_res_ext_log_best [--against extended]

For each scenario and evaluation seed the group's members' mean score minus the other policy's score on the same
seed (the same draws and noise: the pairing the benchmark's score itself uses); the mean over seeds with a 95 %
bootstrap interval over seeds (2000 resamples, seed 0), and on the aggregate the mean over scenarios of those
(seeds resampled within each scenario). An interval that contains 0 means the difference is not resolved.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np


def paired_differences(run: Path, group: str, against: str = "extended", n_boot: int = 2000,
                       seed: int = 0) -> dict[str, tuple[float, float, float]]:
    """``{scenario: (mean, lo, hi)}`` and ``"all"``: the group's mean score minus ``against``'s, paired by seed."""
    cfg = json.loads((run / "config.json").read_text())
    members = (cfg.get("groups") or {}).get(group)
    if not members:
        raise SystemExit(f"{run}: no group {group!r} (groups: {sorted(cfg.get('groups') or {})})")
    score: dict[tuple[str, str, str], float] = {}
    for r in csv.DictReader((run / "episodes.csv").open()):
        score[(r["scenario"], r["policy"], r["seed"])] = float(r["score"])
    scenarios = sorted({k[0] for k in score})
    diffs: dict[str, np.ndarray] = {}
    for scn in scenarios:
        seeds = sorted({k[2] for k in score if k[0] == scn and k[1] == against})
        d = [np.mean([score[(scn, m, s)] for m in members]) - score[(scn, against, s)] for s in seeds]
        diffs[scn] = np.asarray(d)
    rng = np.random.default_rng(seed)
    out: dict[str, tuple[float, float, float]] = {}
    boots = []
    for scn, d in diffs.items():
        b = d[rng.integers(0, d.size, (n_boot, d.size))].mean(axis=1)
        boots.append(b)
        out[scn] = (float(d.mean()), float(np.quantile(b, 0.025)), float(np.quantile(b, 0.975)))
    allb = np.mean(boots, axis=0)
    out["all"] = (float(np.mean([d.mean() for d in diffs.values()])), float(np.quantile(allb, 0.025)),
                  float(np.quantile(allb, 0.975)))
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("group")
    p.add_argument("--against", default="extended")
    a = p.parse_args()
    res = paired_differences(a.run, a.group, a.against)
    print(f"| scenario | {a.group} - {a.against} [95 % CI] |\n|---|---|")
    for k, (m, lo, hi) in res.items():
        print(f"| {k} | {m:+.1f} [{lo:+.1f}, {hi:+.1f}] |")
