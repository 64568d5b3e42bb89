"""Scores, summary tables (Markdown, CSV, JSON) and plots of a benchmark run.

Scores follow :mod:`dp_gym.benchmark.stats`: per scenario the anchors are the IQMs of the episode cost ``J`` of
the zero-thrust policy and of the reference controller over the scenario's seeds, and every episode gets
``score = 100 (J_zero - J) / (J_zero - J_reference)``. A (scenario, policy) cell reports the IQM of its
per-seed scores with a 95 % bootstrap interval over seeds; the "all scenarios" line pools every scenario's
per-seed scores with a bootstrap stratified by scenario. Failed episodes (``status != "ok"``) and NaN values are
counted (``failed`` column) and excluded from every average.

matplotlib is imported only by :func:`plot_run` (``pip install dp-gym[plot]``).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dp_gym.benchmark.runner import POLICY_ALIASES, REFERENCE_ALIAS, ZERO_ALIAS, iter_trajectories, resolve_spec
from dp_gym.benchmark.stats import iqm, normalized_score, stratified_bootstrap_ci

SUMMARY_METRICS: tuple[str, ...] = (
    "cost",
    "pos_rms",
    "pos_max",
    "heading_rms",
    "heading_max",
    "settling_time",
    "watch_fraction",
    "drift_off",
    "thrust_mean",
    "thrust_variation_rate",
    "est_position_rms",
)
"""Metrics whose per-seed IQM enters the summary."""


def _finite_or_inf(v: Any) -> float:
    if v is None:
        return float("nan")
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def find_anchor_labels(rows: Sequence[Mapping[str, Any]]) -> tuple[str | None, str | None]:
    """Labels of the zero-thrust and reference policies among the rows (by resolved spec)."""
    zero_t, ref_t = POLICY_ALIASES[ZERO_ALIAS], POLICY_ALIASES[REFERENCE_ALIAS]
    zero = ref = None
    for r in rows:
        target = resolve_spec(r.get("policy_spec", r["policy"]))
        if zero is None and target == zero_t:
            zero = r["policy"]
        if ref is None and target == ref_t:
            ref = r["policy"]
    return zero, ref


def _ok(r: Mapping[str, Any]) -> bool:
    return r.get("status") == "ok"


def add_scores(
    rows: Sequence[Mapping[str, Any]], zero_label: str | None = None, reference_label: str | None = None
) -> tuple[list[dict[str, Any]], dict[str, dict[str, float]]]:
    """Copies of ``rows`` with a ``score`` column, and the anchors ``{scenario: {"j_zero", "j_reference"}}``.

    Anchors default to :func:`find_anchor_labels` (computed over their successful episodes). A failed episode
    (status != ok: NaN action, divergence, NaN metric, an exception) scores ``-inf``, the worst possible, so
    that it counts in the IQM and its confidence interval instead of being dropped (no survivorship bias).
    Scores are NaN for scenarios whose anchors are missing or degenerate (``J_zero <= J_reference``).
    """
    if zero_label is None or reference_label is None:
        z, r = find_anchor_labels(rows)
        zero_label = zero_label or z
        reference_label = reference_label or r
    by_scn: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        by_scn.setdefault(r["scenario"], []).append(r)
    anchors: dict[str, dict[str, float]] = {}
    for scn, rs in by_scn.items():
        jz = iqm([_finite_or_inf(r["cost"]) for r in rs if r["policy"] == zero_label and _ok(r)])
        jr = iqm([_finite_or_inf(r["cost"]) for r in rs if r["policy"] == reference_label and _ok(r)])
        anchors[scn] = {"j_zero": jz, "j_reference": jr}
    out = []
    for r in rows:
        a = anchors[r["scenario"]]
        j = _finite_or_inf(r.get("cost")) if _ok(r) else float("inf")
        out.append({**r, "score": float(normalized_score(j, a["j_zero"], a["j_reference"]))})
    return out, anchors


def summarize_rows(
    rows: Sequence[Mapping[str, Any]], n_boot: int = 2000, seed: int = 0
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Per-(scenario, policy) summary and per-policy overall summary of scored rows.

    Cell: ``n``, ``failed`` (status != ok), ``score`` (IQM over all episodes, failed ones at ``-inf``),
    ``score_lo``/``score_hi`` (95 % bootstrap over seeds), and the IQM of every metric in
    :data:`SUMMARY_METRICS` over the successful episodes (NaN values excluded; ``<metric>_nan`` counts them
    when any). Overall: the IQM of all per-seed scores of a policy with a bootstrap stratified by scenario.
    """
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    cells = []
    for scn in scenarios:
        for pol in policies:
            rs = [r for r in rows if r["scenario"] == scn and r["policy"] == pol]
            if not rs:
                continue
            ok = [r for r in rs if _ok(r)]
            scores = [_finite_or_inf(r.get("score")) for r in rs]
            est, lo, hi = stratified_bootstrap_ci([scores], n_boot=n_boot, seed=seed)
            cell: dict[str, Any] = {
                "scenario": scn, "policy": pol, "n": len(rs), "failed": len(rs) - len(ok),
                "score": est, "score_lo": lo, "score_hi": hi,
            }
            for m in SUMMARY_METRICS:
                vals = [_finite_or_inf(r.get(m)) for r in ok if m in r]
                if not vals:
                    continue
                cell[m] = iqm(vals)
                n_nan = int(np.isnan(vals).sum())
                if n_nan:
                    cell[f"{m}_nan"] = n_nan
            errors = sorted({r.get("error", "").splitlines()[0] for r in rs if not _ok(r) and r.get("error")})
            if errors:
                cell["errors"] = errors[:3]
            cells.append(cell)
    overall = []
    for pol in policies:
        mine = [r for r in rows if r["policy"] == pol]
        strata = {scn: [_finite_or_inf(r.get("score")) for r in mine if r["scenario"] == scn] for scn in scenarios}
        est, lo, hi = stratified_bootstrap_ci(strata, n_boot=n_boot, seed=seed)
        n = sum(1 for r in rows if r["policy"] == pol)
        failed = sum(1 for r in rows if r["policy"] == pol and not _ok(r))
        overall.append({"policy": pol, "n": n, "failed": failed, "score": est, "score_lo": lo, "score_hi": hi})
    return cells, overall


# --- formatting ---------------------------------------------------------------------------------


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    v = float(v)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v != 0 and (abs(v) >= 1e4 or abs(v) < 1e-3):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"


def _fmt1(v: Any) -> str:
    v = float(v)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v + 0.0:.1f}".replace("-0.0", "0.0")


def _fmt_score(c: Mapping[str, Any]) -> str:
    s = f"{_fmt1(c['score'])} [{_fmt1(c['score_lo'])}, {_fmt1(c['score_hi'])}]"
    if c.get("failed"):
        s += f" ({c['failed']}/{c['n']} failed)"
    return s


def markdown_tables(
    cells: Sequence[Mapping[str, Any]], overall: Sequence[Mapping[str, Any]], anchors: Mapping[str, Mapping[str, float]]
) -> str:
    """Markdown: the score table (scenarios x policies, IQM [95 % CI]) and a metric table per scenario."""
    scenarios = list(dict.fromkeys(c["scenario"] for c in cells))
    policies = list(dict.fromkeys(c["policy"] for c in cells))
    by = {(c["scenario"], c["policy"]): c for c in cells}
    lines = [
        "## Normalised score (zero thrust = 0, reference = 100; IQM over seeds [95 % bootstrap CI])",
        "",
        "| scenario | " + " | ".join(policies) + " |",
        "|---|" + "---|" * len(policies),
    ]
    for scn in scenarios:
        lines.append(f"| {scn} | " + " | ".join(_fmt_score(by[(scn, p)]) if (scn, p) in by else "-" for p in policies)
                     + " |")
    ov = {o["policy"]: o for o in overall}
    lines.append("| **all scenarios** | " + " | ".join(_fmt_score(ov[p]) if p in ov else "-" for p in policies)
                 + " |")
    degenerate = [s for s, a in anchors.items() if not (a["j_zero"] > a["j_reference"])]
    if degenerate:
        lines += ["", f"Score undefined (reference not better than zero thrust, or an anchor missing) in: "
                      f"{', '.join(sorted(degenerate))}."]
    cols = [
        ("score", "score", 1.0), ("cost", "J", 1.0), ("pos_rms", "pos RMS [m]", 1.0), ("pos_max", "pos max [m]", 1.0),
        ("heading_rms", "hdg RMS [deg]", 180 / math.pi), ("heading_max", "hdg max [deg]", 180 / math.pi),
        ("settling_time", "settle [s]", 1.0), ("watch_fraction", "in watch circle [%]", 100.0),
        ("drift_off", "drift-off [m]", 1.0), ("thrust_mean", "thrust use [-]", 1.0),
        ("thrust_variation_rate", "thrust var [1/s]", 1.0), ("est_position_rms", "est. pos RMS [m]", 1.0),
    ]
    lines += ["", "## Metrics (IQM over successful episodes)", ""]
    for scn in scenarios:
        a = anchors.get(scn, {})
        lines += [f"### {scn}  (J_zero = {_fmt(a.get('j_zero'))}, J_reference = {_fmt(a.get('j_reference'))})", ""]
        lines.append("| policy | " + " | ".join(h for _, h, _ in cols) + " | failed |")
        lines.append("|---|" + "---|" * (len(cols) + 1))
        for p in policies:
            c = by.get((scn, p))
            if c is None:
                continue
            vals = [(_fmt1(c[k]) if k == "score" else _fmt(c[k] * f)) if k in c else "-" for k, _, f in cols]
            lines.append(f"| {p} | " + " | ".join(vals) + f" | {c['failed']}/{c['n']} |")
        lines.append("")
    return "\n".join(lines)


def write_rows(rows: Sequence[Mapping[str, Any]], run_dir: str | Path) -> None:
    """``episodes.csv`` and ``episodes.json`` (tidy: one row per episode; NaN/inf written as nan/inf and
    as the JSON tokens NaN/Infinity)."""
    run_dir = Path(run_dir)
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with (run_dir / "episodes.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (";".join(v) if isinstance(v, list) else v) for k, v in r.items()})
    (run_dir / "episodes.json").write_text(json.dumps(list(rows), indent=1))


def write_summary(
    cells: Sequence[Mapping[str, Any]], overall: Sequence[Mapping[str, Any]], anchors: Mapping[str, Any],
    markdown: str, run_dir: str | Path,
) -> None:
    """``summary.md``, ``summary.csv`` (one line per scenario x policy) and ``summary.json``."""
    run_dir = Path(run_dir)
    (run_dir / "summary.md").write_text(markdown + "\n")
    keys: list[str] = []
    for c in cells:
        for k in c:
            if k not in keys and k != "errors":
                keys.append(k)
    with (run_dir / "summary.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(cells)
    (run_dir / "summary.json").write_text(
        json.dumps({"cells": list(cells), "overall": list(overall), "anchors": dict(anchors)}, indent=1)
    )


def build_report(
    rows: Sequence[Mapping[str, Any]],
    run_dir: str | Path | None = None,
    n_boot: int = 2000,
    seed: int = 0,
    zero_label: str | None = None,
    reference_label: str | None = None,
) -> tuple[str, list[dict[str, Any]], list[dict[str, Any]]]:
    """Score, summarise and (with ``run_dir``) write every table. Returns ``(markdown, cells, overall)``.

    The anchor policies are found by :func:`find_anchor_labels` unless their labels are given."""
    scored, anchors = add_scores(rows, zero_label, reference_label)
    cells, overall = summarize_rows(scored, n_boot=n_boot, seed=seed)
    md = markdown_tables(cells, overall, anchors)
    if run_dir is not None:
        write_rows(scored, run_dir)
        write_summary(cells, overall, anchors, md, run_dir)
    return md, cells, overall


# --- plots --------------------------------------------------------------------------------------


def plot_run(
    run_dir: str | Path, cells: Sequence[Mapping[str, Any]] | None = None, policies: Sequence[str] | None = None
) -> list[Path]:
    """PNG figures in ``run_dir``: per scenario ``plot_<scenario>.png`` (horizontal-plane trajectories, position
    and heading errors and normalised thrust against time, one line per policy, from the saved trajectory of
    the first evaluation seed) and ``scores.png`` (IQM score with 95 % CI per scenario and policy)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dp_gym.benchmark.metrics import heading_error, position_error

    run_dir = Path(run_dir)
    trajs: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    for scn, label, _seed, arr in iter_trajectories(run_dir):
        label = str(arr["label"]) if "label" in arr else label
        trajs.setdefault(scn, {}).setdefault(label, arr)  # first seed per (scenario, policy)
    written = []
    for scn, by_pol in trajs.items():
        order = [p for p in (policies or by_pol) if p in by_pol]
        fig, ax = plt.subplots(2, 2, figsize=(12, 8.5))
        ref_drawn = False
        for p in order:
            a = by_pol[p]
            (line,) = ax[0, 0].plot(a["eta"][:, 1], a["eta"][:, 0], lw=1.2, label=p)
            if not ref_drawn:
                ax[0, 0].plot(a["eta_d"][:, 1], a["eta_d"][:, 0], "k--", lw=0.8, label="eta_d (desired)")
                ref_drawn = True
            t = a["t"]
            ax[0, 1].plot(t, position_error(a["eta"], a["eta_d"]), lw=1.0, color=line.get_color(), label=p)
            ax[1, 0].plot(t, np.rad2deg(heading_error(a["eta"], a["eta_d"])), lw=1.0, color=line.get_color(), label=p)
            thrust = np.sum(np.abs(a["tau"]) / a["tau_max"], axis=1) / 3.0
            ax[1, 1].plot(t, thrust, lw=0.8, color=line.get_color(), label=p)
        ax[0, 0].set(xlabel="y (east) [m]", ylabel="x (north) [m]", title="horizontal plane (true position)")
        ax[0, 0].set_aspect("equal", adjustable="datalim")
        ax[0, 1].set(xlabel="t [s]", ylabel="position error [m]", title="horizontal position error")
        ax[1, 0].set(xlabel="t [s]", ylabel="heading error [deg]", title="heading error")
        ax[1, 1].set(xlabel="t [s]", ylabel="mean |tau_i| / tau_max,i [-]", title="thrust use", ylim=(0, 1.02))
        for a_ in ax.flat:
            a_.grid(alpha=0.3)
        ax[0, 0].legend(fontsize=8)
        fig.suptitle(f"{scn} (first evaluation seed)")
        fig.tight_layout()
        path = run_dir / f"plot_{scn}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    if cells:
        scenarios = list(dict.fromkeys(c["scenario"] for c in cells))
        pols = list(policies or dict.fromkeys(c["policy"] for c in cells))
        by = {(c["scenario"], c["policy"]): c for c in cells}
        fig, ax = plt.subplots(figsize=(min(16.0, max(8.0, 0.45 * len(scenarios) * max(1, len(pols)))), 5.5))
        width = 0.8 / max(1, len(pols))
        x = np.arange(len(scenarios))
        for j, p in enumerate(pols):
            vals = np.array([by.get((s, p), {}).get("score", np.nan) for s in scenarios], dtype=float)
            lo = np.array([by.get((s, p), {}).get("score_lo", np.nan) for s in scenarios], dtype=float)
            hi = np.array([by.get((s, p), {}).get("score_hi", np.nan) for s in scenarios], dtype=float)
            shown = np.clip(np.nan_to_num(vals, nan=0.0), -100, 300)
            err = np.vstack([np.clip(vals - lo, 0, None), np.clip(hi - vals, 0, None)])
            ax.bar(x + (j - (len(pols) - 1) / 2) * width, shown, width, yerr=np.nan_to_num(err), capsize=2, label=p)
        ax.axhline(100.0, color="k", lw=0.8, ls="--")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xticks(x, scenarios, rotation=30, ha="right")
        ax.set(ylabel="normalised score (zero = 0, reference = 100)", title="IQM score per scenario [95 % CI]")
        ax.legend(fontsize=8)
        ax.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        path = run_dir / "scores.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


__all__ = [
    "SUMMARY_METRICS",
    "add_scores",
    "build_report",
    "find_anchor_labels",
    "markdown_tables",
    "plot_run",
    "summarize_rows",
    "write_rows",
    "write_summary",
]
