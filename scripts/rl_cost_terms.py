"""Where a policy's v2 cost goes: the mean per-episode cost terms of each policy in a ``dp-gym bench`` run (v2 suite),
over the held episodes of each scenario, as a markdown table (the terms of ``J``: position, heading, fuel, thrust
rate, reversals; ``J`` itself; the share of ``J`` that the position term is).

    PYTHONPATH=$PWD python scripts/rl_cost_terms.py runs/rl_v3_final [--policies reference extended res_sde_s12]
        [--scenarios calm_station_keeping current]

Reads ``episodes.csv``; episodes that lost position are left out (their cost is the floor, not these terms).
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

TERMS = ("cost_position", "cost_heading", "cost_fuel", "cost_rate", "cost_reversals", "cost")


def table(rows: list[dict[str, str]], policies: list[str] | None, scenarios: list[str] | None) -> str:
    """The markdown table of the mean cost terms per (scenario, policy) over the held episodes of ``rows``."""
    acc: dict[tuple[str, str], list[list[float]]] = defaultdict(list)
    for r in rows:
        if r.get("status", "ok") != "ok" or float(r.get("lop") or 0.0) > 0.0:
            continue
        if (policies and r["policy"] not in policies) or (scenarios and r["scenario"] not in scenarios):
            continue
        acc[(r["scenario"], r["policy"])].append([float(r[t]) for t in TERMS])
    order_s = scenarios or sorted({s for s, _ in acc})
    order_p = policies or sorted({p for _, p in acc})
    out = ["| scenario | policy | held episodes | position | heading | fuel | rate | reversals | J | position share |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for s in order_s:
        for p in order_p:
            v = acc.get((s, p))
            if not v:
                continue
            m = [sum(col) / len(v) for col in zip(*v, strict=True)]
            out.append(f"| {s} | {p} | {len(v)} | " + " | ".join(f"{x:.4f}" for x in m)
                       + f" | {100 * m[0] / m[-1]:.0f} % |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="a dp-gym bench run folder (episodes.csv)")
    p.add_argument("--policies", nargs="*", default=None, help="policy labels (default: all, sorted)")
    p.add_argument("--scenarios", nargs="*", default=None, help="scenario names (default: all, sorted)")
    args = p.parse_args(argv)
    path = args.run / "episodes.csv"
    try:
        rows = list(csv.DictReader(path.open()))
    except OSError as exc:
        p.error(f"{path}: {exc}")
    missing = [t for t in TERMS if rows and t not in rows[0]]
    if missing:
        p.error(f"{path}: no column(s) {missing}: not a v2-suite run")
    print(table(rows, args.policies, args.scenarios))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
