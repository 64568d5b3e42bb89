"""The RL v3 goal check (issue 27) on the ``summary.json`` of a ``dp-gym bench --groups`` run of the v2 suite.

Each group pools the seeds of one learned recipe (``--groups ppo_pure=ppo_pure_s*``); its cells carry the
seed-pooled score with its 95 % interval (:func:`dp_gym.benchmark.report.summarize_groups`), the ``"all"`` cell
the aggregate. The single policies (reference, extended) are in ``overall`` (aggregate) and ``cells``. Criteria:

1. **pure**: some pure learned group (no residual) scores ``>= 100`` (the reference) on the aggregate, with the
   interval's lower end above 100 (resolved);
2. **best vs extended**: the best learned group (highest aggregate) scores ``>=`` the extended controller on the
   aggregate, and above it (point estimates; intervals printed) in each of :data:`HARD_SCENARIOS` (current,
   wind, waves);
3. **loss of position**: no learned group has a higher loss-of-position rate (LOP events per episode, pooled over
   its members) than the reference.

Group members come from the run's ``config.json`` (``groups``), the LOP counts of each member from ``overall``.
Criteria 1 and 2 are the goal's "5 seeds pooled": only groups of at least ``min_seeds`` members (5) compete in
them (a smaller group is named in the figure, not chosen); criterion 3 holds every learned group.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

HARD_SCENARIOS: tuple[str, ...] = ("current", "current_wind", "moderate_sea", "rough_sea")
"""The current (``current``), wind (``current_wind``) and wave (``moderate_sea``, ``rough_sea``) scenarios of the
v2 suite in which the best learned policy must beat the extended controller."""


@dataclass(frozen=True)
class Criterion:
    """One line of the verdict: ``name``, ``met``, and the figures behind it."""

    name: str
    met: bool
    figure: str


def _fig(c: Mapping[str, Any]) -> str:
    return f"{c['score']:.1f} [{c['score_lo']:.1f}, {c['score_hi']:.1f}]"


def _by_group(summary: Mapping[str, Any]) -> dict[str, dict[str, dict[str, Any]]]:
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for g in summary.get("groups") or []:
        out.setdefault(g["group"], {})[g["scenario"]] = g
    return out


def _policy(summary: Mapping[str, Any], label: str) -> dict[str, Any]:
    for o in summary.get("overall") or []:
        if o["policy"] == label:
            return o
    raise ValueError(f"policy {label!r} is not in the summary (policies: "
                     f"{[o['policy'] for o in summary.get('overall') or []]})")


def _cell(summary: Mapping[str, Any], label: str, scenario: str) -> dict[str, Any] | None:
    for c in summary.get("cells") or []:
        if c["policy"] == label and c["scenario"] == scenario:
            return c
    return None


def lop_rate(summary: Mapping[str, Any], labels: Sequence[str]) -> tuple[float, int, int]:
    """``(rate, events, episodes)`` of loss-of-position events over the policies ``labels`` (``overall``)."""
    k = n = 0
    for lab in labels:
        o = _policy(summary, lab)
        k += int(o.get("lop", 0))
        n += int(o["n"])
    return (k / n if n else float("nan")), k, n


def goal_check(summary: Mapping[str, Any], groups: Mapping[str, Sequence[str]], pure: Sequence[str],
               reference: str = "reference", extended: str = "extended", min_seeds: int = 5) -> list[Criterion]:
    """The three criteria of the module doc; ``groups`` maps each group to its member labels, ``pure`` names the
    pure (no residual) groups, ``min_seeds`` the members a group needs to compete in criteria 1 and 2. Refuses a
    summary without groups, a ``pure`` name that is not a group, or ``min_seeds < 1``."""
    if isinstance(min_seeds, bool) or not isinstance(min_seeds, int) or min_seeds < 1:
        raise ValueError(f"min_seeds must be an integer >= 1, got {min_seeds!r}")
    cells = _by_group(summary)
    if not cells:
        raise ValueError("no groups in summary.json (run dp-gym bench with --groups)")
    unknown = sorted(set(pure) - set(cells))
    if unknown:
        raise ValueError(f"--pure {unknown}: not a group of this run (groups: {sorted(cells)})")
    missing = sorted(set(cells) - set(groups))
    if missing:
        raise ValueError(f"groups {missing} have no member list (config.json 'groups')")
    out: list[Criterion] = []
    agg = {g: c["all"] for g, c in cells.items() if "all" in c}
    small = sorted(g for g in agg if len(groups[g]) < min_seeds)
    eligible = {g: a for g, a in agg.items() if g not in small}
    note = f" (fewer than {min_seeds} seeds, not competing: {', '.join(small)})" if small else ""
    # 1. a pure learned policy at least the reference's, resolved
    pure_ok = [g for g in pure if g in eligible]
    name1 = "pure learned >= reference on the aggregate, interval above 100"
    if pure_ok:
        best_pure = max(pure_ok, key=lambda g: eligible[g]["score_lo"])
        a = eligible[best_pure]
        ok = a["score"] >= 100.0 and a["score_lo"] > 100.0
        out.append(Criterion(name1, ok, f"{best_pure}: {_fig(a)}"))
    else:
        out.append(Criterion(name1, False, f"no pure group of {min_seeds} seeds (--pure {list(pure)}){note}"))
    # 2. the best learned policy against the extended controller
    ext = _policy(summary, extended)
    if not eligible:
        out.append(Criterion(f"best learned >= {extended} on the aggregate", False,
                             f"no group of {min_seeds} seeds{note}"))
        out.extend(Criterion(f"{scn}: best learned > {extended}", False, f"no group of {min_seeds} seeds")
                   for scn in HARD_SCENARIOS)
    else:
        best = max(eligible, key=lambda g: eligible[g]["score"])
        ok = eligible[best]["score"] >= ext["score"]
        out.append(Criterion(f"best learned >= {extended} on the aggregate", ok,
                             f"{best}: {_fig(eligible[best])} vs {extended}: {_fig(ext)}{note}"))
        for scn in HARD_SCENARIOS:
            g, e = cells[best].get(scn), _cell(summary, extended, scn)
            if g is None or e is None:
                out.append(Criterion(f"{scn}: best learned > {extended}", False, "scenario not in the run"))
                continue
            out.append(Criterion(f"{scn}: best learned > {extended}", g["score"] > e["score"],
                                 f"{best}: {_fig(g)} vs {extended}: {_fig(e)}"))
    # 3. loss of position: no learned group worse than the reference
    r_rate, r_k, r_n = lop_rate(summary, [reference])
    for g in sorted(cells):
        rate, k, n = lop_rate(summary, groups[g])
        out.append(Criterion(f"{g}: loss-of-position rate <= {reference}'s", rate <= r_rate,
                             f"{k}/{n} = {rate:.3f} vs {r_k}/{r_n} = {r_rate:.3f}"))
    return out


def verdict_markdown(criteria: Sequence[Criterion]) -> str:
    """The verdict as Markdown lines (``met`` / ``missed`` per criterion, then the overall verdict)."""
    lines = [f"- {'met' if c.met else 'missed'}: {c.name}: {c.figure}" for c in criteria]
    met = all(c.met for c in criteria)
    lines.append(f"\n**Goal {'reached' if met else 'not reached'}** ({sum(c.met for c in criteria)}/{len(criteria)}"
                 f" criteria met).")
    return "\n".join(lines)


__all__ = ["HARD_SCENARIOS", "Criterion", "goal_check", "lop_rate", "verdict_markdown"]
