"""``dp-gym bench``: score policies on the benchmark suite and print the table.

With no arguments: every registered scenario x the classical policies (reference, zero, pid, kf_lqr) x the
first 10 evaluation seeds, 2 worker processes, results in ``runs/bench-<timestamp>/``. The zero-thrust and
reference policies are always run as well (they anchor the normalised score) unless ``--no-anchors``.

Run folder: ``config.json`` (resolved configuration: scenarios in full, policies, seeds, cost weights),
``command.txt``, ``versions.json``, ``episodes.jsonl`` (appended as episodes finish), ``episodes.csv``/``.json``
(tidy per-episode rows with scores), ``summary.md``/``.csv``/``.json``, ``trajectories/*.npz`` and PNG plots.
``--resume DIR`` finishes an interrupted run with the configuration stored in ``DIR``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import subprocess
import sys
import time
from dataclasses import asdict
from importlib import metadata
from pathlib import Path
from typing import Any

from dp_gym.benchmark.report import build_report, plot_run
from dp_gym.benchmark.runner import (
    POLICY_ALIASES,
    POLICY_LOADERS,
    REFERENCE_ALIAS,
    ZERO_ALIAS,
    PolicySpec,
    check_policy_spec,
    read_rows,
    run_suite,
)
from dp_gym.benchmark.scenarios import SCENARIOS, get_scenario, select_scenarios
from dp_gym.benchmark.stats import CostWeights

DEFAULT_POLICIES: tuple[str, ...] = ("reference", "zero", "pid", "kf_lqr", "extended")
DEFAULT_SEEDS = 10
CONFIG_FILE = "config.json"

VERSION_PACKAGES = (
    "dp-gym", "numpy", "scipy", "numba", "gymnasium", "stable-baselines3", "sb3-contrib", "torch", "matplotlib", "tqdm",
)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="dp-gym bench",
        description="Score policies on the DP benchmark scenarios (normalised: zero thrust = 0, reference = 100).",
    )
    p.add_argument("--scenarios", nargs="+", metavar="NAME",
                   help="scenario names, 'tag:TAG' or 'all' (default: all); see --list")
    p.add_argument("--policies", nargs="+", metavar="SPEC",
                   help="policy aliases, 'module:Class', 'sb3:PATH', optionally 'label=spec' "
                        f"(default: {' '.join(DEFAULT_POLICIES)})")
    p.add_argument("--seeds", type=int, default=None, metavar="N",
                   help=f"number of evaluation seeds per scenario (default {DEFAULT_SEEDS})")
    p.add_argument("--out", type=Path, default=None, metavar="DIR", help="run folder (default runs/bench-<timestamp>)")
    p.add_argument("--resume", type=Path, default=None, metavar="DIR",
                   help="finish the run in DIR with its stored configuration")
    p.add_argument("--workers", type=int, default=2, help="worker processes (1 = in-process; default 2)")
    p.add_argument("--batch-size", type=int, default=None, metavar="N",
                   help="seeds per vector env (default: all seeds of a scenario x policy pair)")
    p.add_argument("--no-anchors", action="store_true", help="do not add the zero and reference policies")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--n-boot", type=int, default=2000, help="bootstrap replicates for the intervals (default 2000)")
    p.add_argument("--list", action="store_true", help="list scenarios and policy names and exit")
    return p


def _list() -> str:
    lines = ["scenarios:"]
    for s in SCENARIOS.values():
        lines.append(f"  {s.name:<24} [{', '.join(s.tags)}] {s.duration:g} s - {s.description}")
    lines.append("policies (aliases):")
    lines += [f"  {k:<10} {v}" for k, v in POLICY_ALIASES.items()]
    lines.append("policy loaders: " + ", ".join(f"{k}:ARG ({v})" for k, v in POLICY_LOADERS.items()))
    return "\n".join(lines)


def package_versions() -> dict[str, Any]:
    """Versions of Python, the platform, the relevant packages and (if any) the git commit."""
    out: dict[str, Any] = {"python": sys.version, "platform": platform.platform(), "cpu_count": os.cpu_count()}
    pk: dict[str, str | None] = {}
    for name in VERSION_PACKAGES:
        try:
            pk[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pk[name] = None
    out["packages"] = pk
    try:
        import dp_gym

        out["dp_gym.__version__"] = getattr(dp_gym, "__version__", None)
    except ImportError:  # pragma: no cover
        pass
    try:
        root = Path(__file__).resolve().parents[2]
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        out["git_commit"] = commit.stdout.strip() if commit.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        out["git_commit"] = None
    return out


def _resolve_policies(args: argparse.Namespace) -> list[PolicySpec]:
    explicit = args.policies is not None
    specs = [PolicySpec.parse(s) for s in (args.policies or DEFAULT_POLICIES)]
    chosen: list[PolicySpec] = []
    for ps in specs:
        try:
            check_policy_spec(ps.spec)
        except ValueError as exc:
            if explicit:
                raise
            print(f"dp-gym bench: warning: skipping default policy {ps.label!r}: {exc}", file=sys.stderr)
            continue
        chosen.append(ps)
    if not args.no_anchors:
        targets = {ps.target for ps in chosen}
        labels = {ps.label for ps in chosen}
        for alias in (ZERO_ALIAS, REFERENCE_ALIAS):
            if POLICY_ALIASES[alias] not in targets and alias not in labels:
                chosen.append(PolicySpec.parse(alias))
    return chosen


def _write_json(path: Path, data: Any) -> None:
    path.write_text(json.dumps(data, indent=1, default=str) + "\n")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``dp-gym bench``; returns the exit code (2 for bad input)."""
    args = _parser().parse_args(argv)
    if args.list:
        print(_list())
        return 0
    try:
        if args.resume is not None:
            if args.scenarios or args.policies or args.seeds or args.out:
                raise ValueError("--resume uses the configuration stored in the run folder; drop "
                                 "--scenarios/--policies/--seeds/--out")
            run_dir = args.resume
            cfg = json.loads((run_dir / CONFIG_FILE).read_text())
            scenarios = [get_scenario(s["name"]) for s in cfg["scenarios"]]
            for s, stored in zip(scenarios, cfg["scenarios"], strict=True):
                if json.loads(json.dumps(s.to_dict(), default=str)) != stored:
                    print(f"dp-gym bench: warning: scenario {s.name!r} changed since the run started", file=sys.stderr)
            policies = [PolicySpec(p["label"], p["spec"], p.get("kwargs", {})) for p in cfg["policies"]]
            for ps in policies:
                check_policy_spec(ps.spec)
            n_seeds = int(cfg["seeds"])
            weights = CostWeights(**cfg.get("cost_weights", {}))
            done = len(read_rows(run_dir))
            print(f"dp-gym bench: resuming {run_dir} ({done} episodes already recorded)", file=sys.stderr)
        else:
            scenarios = select_scenarios(args.scenarios)
            policies = _resolve_policies(args)
            n_seeds = DEFAULT_SEEDS if args.seeds is None else args.seeds
            for s in scenarios:
                s.seeds(n_seeds)  # validates N
            weights = CostWeights()
            run_dir = args.out or Path("runs") / time.strftime("bench-%Y%m%d-%H%M%S")
            run_dir.mkdir(parents=True, exist_ok=True)
            _write_json(run_dir / CONFIG_FILE, {
                "scenarios": [s.to_dict() for s in scenarios],
                "policies": [p.to_dict() for p in policies],
                "seeds": n_seeds,
                "workers": args.workers,
                "batch_size": args.batch_size,
                "cost_weights": asdict(weights),
                "n_boot": args.n_boot,
            })
            _write_json(run_dir / "versions.json", package_versions())
        if not policies:
            raise ValueError("no policy to run")
        if args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
    except (KeyError, ValueError, FileNotFoundError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"dp-gym bench: error: {msg}", file=sys.stderr)
        return 2

    with (run_dir / "command.txt").open("a") as f:
        f.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} cwd={os.getcwd()}\n")
        f.write("dp-gym bench " + shlex.join(list(sys.argv[2:] if argv is None else argv)) + "\n")

    t0 = time.perf_counter()
    try:
        rows = run_suite(
            scenarios, policies, run_dir, n_seeds=n_seeds, workers=args.workers, batch_size=args.batch_size,
            progress=not args.no_progress, cost_weights=weights,
        )
    except KeyboardInterrupt:
        print(f"\ndp-gym bench: interrupted; finish with: dp-gym bench --resume {run_dir}", file=sys.stderr)
        return 130
    elapsed = time.perf_counter() - t0
    md, cells, _ = build_report(rows, run_dir, n_boot=args.n_boot)
    if not args.no_plots:
        try:
            plot_run(run_dir, cells, [p.label for p in policies])
        except ImportError as exc:
            print(f"dp-gym bench: plots skipped ({exc}); install dp-gym[plot]", file=sys.stderr)
    print(md)
    failed = [r for r in rows if r.get("status") != "ok"]
    if failed:
        kinds = dict.fromkeys(
            (r["policy"], r["status"], (r.get("error") or "").splitlines()[0][:160] if r.get("error") else "")
            for r in failed
        )
        print("\nfailed episodes (see episodes.csv):")
        for pol, status, err in list(kinds)[:10]:
            print(f"  {pol}: {status}: {err}")
    print(f"\n{len(rows)} episodes ({len(failed)} failed) in {elapsed:.1f} s; results in {run_dir}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
