"""The issue-15 goal check of every group of a ``dp-gym bench --groups ...`` run, from its ``summary.json``.

    PYTHONPATH=$PWD python scripts/rl_goal_check.py runs/rl16/bench

Goal, on the paired score (reference = 100 on every seed; ``dp_gym.benchmark.stats``), each group's pooled IQM
over its training seeds and the evaluation seeds with the two-level 95 % interval:

* aggregate over the 14 scenarios >= 100 (at least the reference's);
* beats the reference under current and waves: ``current``, ``current_wind``, ``moderate_sea`` and
  ``rough_sea`` each with the interval's lower end above 100 (resolved, not just the estimate);
* at least 90 % of it on ``calm_station_keeping`` and ``box_test``: score >= 90 (a cost at most 2^0.1 = 1.07
  times the reference's; 90 on the score scale is stricter than 90 % of the reference's cost ratio, 84.8).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

DISTURBED = ("current", "current_wind", "moderate_sea", "rough_sea")
NOMINAL = ("calm_station_keeping", "box_test")


def _fig(c: dict) -> str:
    return f"{c['score']:.1f} [{c['score_lo']:.1f}, {c['score_hi']:.1f}]"


def check(cells: dict[str, dict]) -> list[tuple[str, bool, str]]:
    """``(criterion, met, figure)`` for one group's cells by scenario (``all`` the aggregate)."""
    out = []
    a = cells.get("all")
    if a is not None:
        out.append(("aggregate >= 100", a["score"] >= 100.0,
                    f"{_fig(a)} over {a.get('scenarios', '?')} scenarios"))
    for s in DISTURBED:
        c = cells.get(s)
        if c is not None:
            out.append((f"{s}: beats the reference (CI low > 100)", c["score_lo"] > 100.0,
                        _fig(c)))
    for s in NOMINAL:
        c = cells.get(s)
        if c is not None:
            out.append((f"{s}: >= 90", c["score"] >= 90.0, _fig(c)))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="a dp-gym bench run folder with --groups")
    args = p.parse_args(argv)
    summary = json.loads((args.run / "summary.json").read_text())
    groups: dict[str, dict[str, dict]] = {}
    for g in summary.get("groups") or []:
        groups.setdefault(g["group"], {})[g["scenario"]] = g
    if not groups:
        raise SystemExit(f"{args.run}: no groups in summary.json (run dp-gym bench with --groups)")
    for name, cells in groups.items():
        rows = check(cells)
        met = sum(ok for _, ok, _ in rows)
        print(f"- **{name}** (n={next(iter(cells.values()))['members']}): {met}/{len(rows)} met")
        for crit, ok, fig in rows:
            print(f"  - {'met' if ok else 'missed'}: {crit}: {fig}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
