"""The RL v3 goal check (issue 27) of a ``dp-gym bench --groups ...`` run of the v2 suite, from its ``summary.json``
and ``config.json`` (the group members); the criteria are in :mod:`baselines.rl.goal`.

    PYTHONPATH=$PWD python scripts/rl_goal_check.py runs/rl_v3/bench --pure ppo_pure

Exit status 0 whether or not the goal is reached (the verdict is the output); 2 on a malformed run folder.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from baselines.rl.goal import goal_check, verdict_markdown


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="a dp-gym bench run folder (v2 suite, with --groups)")
    p.add_argument("--pure", nargs="*", default=None, metavar="GROUP",
                   help="the pure (no residual) learned groups (default: the groups with 'pure' in their name)")
    p.add_argument("--reference", default="reference", help="label of the reference policy (default reference)")
    p.add_argument("--extended", default="extended", help="label of the extended controller (default extended)")
    p.add_argument("--min-seeds", type=int, default=5,
                   help="members a group needs to compete for criteria 1 and 2 (the goal's 5 seeds pooled; default 5)")
    args = p.parse_args(argv)
    try:
        summary = json.loads((args.run / "summary.json").read_text())
        cfg = json.loads((args.run / "config.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        p.error(f"{args.run}: cannot read summary.json / config.json: {exc}")
    groups = cfg.get("groups") or {}
    names = sorted({g["group"] for g in summary.get("groups") or []})
    pure = args.pure if args.pure is not None else [g for g in names if "pure" in g]
    try:
        crit = goal_check(summary, groups, pure, args.reference, args.extended, args.min_seeds)
    except ValueError as exc:
        p.error(str(exc))
    suite = summary.get("suite") or {}
    name = suite.get("name", "?") if isinstance(suite, dict) else suite
    if name not in ("dp-bench-v2", "?"):
        p.error(f"{args.run}: suite {name!r}; the RL v3 goal is defined on dp-bench-v2")
    print(f"RL v3 goal check of {args.run} (suite {name}):")
    print(verdict_markdown(crit))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
