"""Run policies on scenarios: one tidy row of metrics per (scenario, policy, seed) episode.

Policies are named by a *spec* string:

* an alias from :data:`POLICY_ALIASES` (``reference``, ``zero``, ``pid``, ``kf_lqr``);
* an import path ``"module:Class"`` (e.g. ``"baselines.reference:ReferencePolicy"``), built with
  ``Class.from_env(env, **kwargs)``;
* ``"PREFIX:ARG"`` for a registered loader (:func:`register_policy_loader`), e.g. ``"sb3:runs/ppo/model.zip"``,
  resolved as ``loader(ARG, env, **kwargs)`` — the hook for learned policies.

Each policy implements SB3's ``predict(obs, state, episode_start, deterministic) -> (actions, state)``
(``docs/design.md``). A policy may also expose ``estimate(state) -> (eta_hat (N, 3), nu_hat (N, 3))`` for the
state returned by ``predict(obs_k)``, and an integer attribute ``estimate_lead`` (default 0): the estimate is
compared with the true state at ``t_{k + estimate_lead}`` (0: a filtered estimate at the time of the observation,
as the paper's observer keeps; 1: a one-step prediction, as a Kalman filter's prior).

Execution: the seeds of one (scenario, policy) pair run as one batch in the scenario's vector env (one
``predict`` call per step for the whole batch); sub-env ``i`` is seeded with its own seed, so each episode is
a function of (scenario, policy, seed) alone and equals the episode run on its own. The TRUE state is
recorded from ``info`` (``eta, nu, tau, eta_d, t``) at every step, starting with the reset sample, and the
metrics of :mod:`dp_gym.benchmark.metrics` are computed from it.

Failures never stop a suite: a policy that cannot be built, raises in ``predict`` or returns a malformed
action fails the episode(s) (a raising batch is re-run seed by seed to isolate the culprit); a non-finite
action fails that episode at that step; a termination (the vessel beyond the 10 km divergence radius or a
non-finite state) fails it too. A failed row has ``status != "ok"``, an ``error`` text and NaN metrics.

:func:`run_suite` spreads batches over a ``ProcessPoolExecutor`` and appends every finished row to
``episodes.jsonl`` in the run folder as it arrives; rerunning on the same folder skips the rows already there.
"""

from __future__ import annotations

import importlib
import inspect
import json
import math
import os
import time
import traceback
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dp_gym.benchmark import metrics as M
from dp_gym.benchmark.scenarios import Scenario, get_scenario
from dp_gym.benchmark.stats import CostWeights, episode_cost

EPISODES_FILE = "episodes.jsonl"
TRAJECTORY_DIR = "trajectories"

# --- policy specs ------------------------------------------------------------------------------

POLICY_ALIASES: dict[str, str] = {
    "zero": "baselines.zero:ZeroThrustPolicy",
    "pid": "baselines.pid:PIDPolicy",
    "kf_lqr": "baselines.kf_lqr:KalmanLQRPolicy",
    "reference": "baselines.reference:ReferencePolicy",
    "extended": "baselines.extended:ExtendedReferencePolicy",
}
"""Short names of the classical policies (``alias -> "module:Class"``)."""

ZERO_ALIAS = "zero"
REFERENCE_ALIAS = "reference"

PolicyLoader = Callable[..., Any]
POLICY_LOADERS: dict[str, PolicyLoader | str] = {
    "sb3": "baselines.rl:load_policy",
}
"""``prefix -> loader(arg, env, **kwargs) -> policy`` (or the loader's ``"module:function"`` path, imported
on first use). ``"sb3:PATH"`` is expected to be provided by ``baselines.rl.load_policy``."""


def register_policy_alias(name: str, target: str, overwrite: bool = False) -> None:
    """Make ``name`` a short name for the spec ``target`` (``"module:Class"`` or ``"prefix:arg"``)."""
    if name in POLICY_ALIASES and not overwrite and POLICY_ALIASES[name] != target:
        raise ValueError(f"policy alias {name!r} already points to {POLICY_ALIASES[name]!r}")
    if ":" in name:
        raise ValueError(f"a policy alias may not contain ':', got {name!r}")
    POLICY_ALIASES[name] = target


def register_policy_loader(prefix: str, loader: PolicyLoader | str, overwrite: bool = False) -> None:
    """Register ``loader(arg, env, **kwargs) -> policy`` for specs ``"prefix:arg"`` (a callable or its
    ``"module:function"`` import path)."""
    if prefix in POLICY_LOADERS and not overwrite and POLICY_LOADERS[prefix] != loader:
        raise ValueError(f"policy loader {prefix!r} is already registered")
    POLICY_LOADERS[prefix] = loader


def _valid_policy_names() -> str:
    loaders = ", ".join(f"'{p}:ARG'" for p in sorted(POLICY_LOADERS))
    return f"aliases {', '.join(sorted(POLICY_ALIASES))}; an import path 'module:Class'; or a loader spec {loaders}"


def resolve_spec(spec: str) -> str:
    """The canonical target of a spec: the alias's target, else the spec itself."""
    return POLICY_ALIASES.get(spec, spec)


def _import_attr(path: str) -> Any:
    module, _, attr = path.partition(":")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def check_policy_spec(spec: str) -> str:
    """Validate a spec without building the policy; returns its canonical target.

    Raises ``ValueError`` naming the valid choices for an unknown alias, or a ``module:Class`` that cannot be
    imported.
    """
    target = resolve_spec(spec)
    if ":" not in target:
        raise ValueError(f"unknown policy {spec!r}; valid: {_valid_policy_names()}")
    prefix, _, arg = target.partition(":")
    if prefix in POLICY_LOADERS:
        if not arg:
            raise ValueError(f"policy spec {spec!r} needs an argument after '{prefix}:'")
        return target
    try:
        cls = _import_attr(target)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"cannot import policy {spec!r} ({target}): {exc}; valid: {_valid_policy_names()}") from None
    if not callable(getattr(cls, "from_env", None)):
        raise ValueError(f"policy {spec!r} ({target}) has no from_env(env, **kwargs) constructor")
    return target


@dataclass(frozen=True)
class PolicySpec:
    """A named policy: ``label`` (table column), ``spec`` (alias / import path / loader spec), ``kwargs`` for
    ``from_env`` (or the loader)."""

    label: str
    spec: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def parse(cls, text: str | PolicySpec) -> PolicySpec:
        """``"spec"`` or ``"label=spec"``; the label defaults to the spec."""
        if isinstance(text, PolicySpec):
            return text
        label, eq, spec = text.partition("=")
        if not eq:
            label, spec = text, text
        if not label or not spec:
            raise ValueError(f"bad policy spec {text!r}; use 'spec' or 'label=spec'")
        return cls(label=label, spec=spec)

    @property
    def target(self) -> str:
        return resolve_spec(self.spec)

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "spec": self.spec, "target": self.target, "kwargs": dict(self.kwargs)}


def _accepts(fn: Callable[..., Any], name: str) -> bool:
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    return name in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def build_policy(
    spec: str | PolicySpec, env: Any, scenario: Scenario | None = None
) -> tuple[Any, dict[str, Any]]:
    """Build a policy for ``env`` (a single env of the scenario). Returns ``(policy, notes)``.

    With a scenario whose ``policy_kwargs`` has ``model_error``, the policy gets
    ``vessel=env.unwrapped.vessel.with_model_error(**model_error)`` when its constructor takes ``vessel``;
    ``notes["model_error_applied"]`` says whether it did.
    """
    ps = PolicySpec.parse(spec)
    target = check_policy_spec(ps.spec)
    kwargs = dict(ps.kwargs)
    notes: dict[str, Any] = {}
    prefix, _, arg = target.partition(":")
    if prefix in POLICY_LOADERS:
        loader = POLICY_LOADERS[prefix]
        if isinstance(loader, str):
            try:
                loader = _import_attr(loader)
            except (ImportError, AttributeError) as exc:
                path = POLICY_LOADERS[prefix]
                raise ValueError(f"policy loader {prefix!r} ({path}) is not importable: {exc}") from exc
        ctor: Callable[..., Any] = lambda **kw: loader(arg, env, **kw)  # noqa: E731
        sig_fn: Callable[..., Any] = loader
    else:
        cls = _import_attr(target)
        ctor = lambda **kw: cls.from_env(env, **kw)  # noqa: E731
        sig_fn = cls.from_env
    model_error = (scenario.policy_kwargs.get("model_error") if scenario else None) or None
    if model_error is not None:
        applied = _accepts(sig_fn, "vessel")
        if applied:
            kwargs["vessel"] = env.unwrapped.vessel.with_model_error(**model_error)
        notes["model_error_applied"] = applied
    return ctor(**kwargs), notes


# --- one batch of episodes ---------------------------------------------------------------------


class PolicyError(RuntimeError):
    """The policy raised or returned a malformed action for the whole batch."""


def _row_base(scenario: Scenario, ps: PolicySpec, seed: int) -> dict[str, Any]:
    return {
        "scenario": scenario.name,
        "policy": ps.label,
        "policy_spec": ps.spec,
        "seed": int(seed),
    }


def _nan_metrics(has_est: bool, has_drift: bool = True) -> dict[str, float]:
    return {
        k: float("nan")
        for k in M.METRIC_NAMES
        if (has_est or not k.startswith("est_")) and (has_drift or k != "drift_off")
    }


def _save_trajectory(
    path: Path, rec: dict[str, np.ndarray], tau_max: np.ndarray, labels: Mapping[str, str], max_points: int = 1500
) -> None:
    n = rec["t"].size
    stride = max(1, math.ceil(n / max_points))
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    data = {k: np.asarray(v)[idx] for k, v in rec.items() if v is not None}
    data["tau_max"] = np.asarray(tau_max)
    data.update({k: np.asarray(v) for k, v in labels.items()})
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **data)
    os.replace(tmp, path)


def trajectory_path(run_dir: str | Path, scenario: str, label: str, seed: int) -> Path:
    """Where :func:`run_batch` stores the (down-sampled) trajectory of an episode."""
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in label)
    return Path(run_dir) / TRAJECTORY_DIR / f"{scenario}__{safe}__{seed}.npz"


def run_batch(
    scenario: Scenario | str,
    policy: PolicySpec | str,
    seeds: Sequence[int],
    save_trajectories: Iterable[int] = (),
    run_dir: str | Path | None = None,
    cost_weights: CostWeights | None = None,
) -> list[dict[str, Any]]:
    """Run ``policy`` on ``scenario`` for every seed in one vector env; one row per seed (order of ``seeds``).

    A batch in which the policy raises is re-run one seed at a time, so only the episodes that really raise
    fail. Warnings raised while building or running the policy are not printed: their first lines are stored in
    the rows (``warnings``). Trajectories of the seeds in ``save_trajectories`` are written to ``run_dir`` (see
    :func:`trajectory_path`).
    """
    scn = get_scenario(scenario)
    ps = PolicySpec.parse(policy)
    seeds = [int(s) for s in seeds]
    save = set(int(s) for s in save_trajectories)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            rows = _run_vectorized(scn, ps, seeds, save, run_dir, cost_weights)
        notes = list(dict.fromkeys(f"{w.category.__name__}: {str(w.message).splitlines()[0][:200]}" for w in caught))
        if notes:
            for r in rows:
                r["warnings"] = notes[:5]
        return rows
    except PolicyError as exc:
        if len(seeds) == 1:
            return [_failed_row(scn, ps, seeds[0], "policy_error", str(exc), cost_weights)]
        rows: list[dict[str, Any]] = []
        for s in seeds:
            rows += run_batch(scn, ps, [s], save, run_dir, cost_weights)
        return rows


def run_episode(
    scenario: Scenario | str, policy: PolicySpec | str, seed: int, cost_weights: CostWeights | None = None
) -> dict[str, Any]:
    """One episode's row (the same numbers as the seed gets inside any batch)."""
    return run_batch(scenario, policy, [seed], cost_weights=cost_weights)[0]


def _failed_row(
    scn: Scenario, ps: PolicySpec, seed: int, status: str, error: str, cost_weights: CostWeights | None,
    has_est: bool = False, extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    row = _row_base(scn, ps, seed)
    row.update({"status": status, "error": error, "steps": 0, "sim_time": 0.0})
    row.update(extra or {})
    row.update(_nan_metrics(has_est, scn.resolved_metric_kwargs().get("drift_window") is not None))
    row["cost"] = episode_cost(row, cost_weights)
    return row


def _run_vectorized(
    scn: Scenario,
    ps: PolicySpec,
    seeds: list[int],
    save: set[int],
    run_dir: str | Path | None,
    cost_weights: CostWeights | None,
) -> list[dict[str, Any]]:
    wall0 = time.perf_counter()
    n = len(seeds)
    proto = scn.make_env()
    try:
        try:
            policy, notes = build_policy(ps, proto, scn)
        except Exception as exc:  # a policy that cannot be built fails its episodes, not the suite
            msg = f"building the policy failed: {type(exc).__name__}: {exc}"
            return [_failed_row(scn, ps, s, "build_error", msg, cost_weights) for s in seeds]
        tau_max = np.asarray(proto.unwrapped.vessel.tau_max, dtype=np.float64)
    finally:
        proto.close()

    env = scn.make_vec_env(n)
    try:
        n_steps = scn.n_steps
        T = n_steps + 1
        t = np.full((T, n), np.nan)
        rec = {k: np.full((T, n, 3), np.nan) for k in ("eta", "nu", "tau", "eta_d")}
        estimate = getattr(policy, "estimate", None)
        has_est = callable(estimate)
        lead = int(getattr(policy, "estimate_lead", 0))
        if lead not in (0, 1):
            raise ValueError(f"estimate_lead must be 0 or 1, got {lead}")
        eta_hat = np.full((T, n, 3), np.nan) if has_est else None
        nu_hat = np.full((T, n, 3), np.nan) if has_est else None

        def record(k: int, info: Mapping[str, Any]) -> None:
            t[k] = np.asarray(info["t"], dtype=np.float64).reshape(n)
            for key, arr in rec.items():
                arr[k] = np.asarray(info[key], dtype=np.float64).reshape(n, 3)

        obs, info = env.reset(seed=seeds, options=scn.reset_options)
        record(0, info)
        alive = np.ones(n, dtype=bool)
        last = np.full(n, n_steps)  # index of each episode's last valid sample
        status = ["ok"] * n
        error = [""] * n
        state: Any = None
        episode_start = np.ones(n, dtype=bool)
        not_start = np.zeros(n, dtype=bool)
        for k in range(n_steps):
            try:
                actions, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=True)
                actions = np.asarray(actions, dtype=np.float64)
                if actions.shape != (n, 3):
                    if actions.size == 3 * n:
                        actions = actions.reshape(n, 3)
                    else:
                        raise ValueError(f"predict returned actions of shape {actions.shape}, expected ({n}, 3)")
                if has_est:  # the returned state estimates x(t_{k + lead})
                    eh, nh = estimate(state)  # type: ignore[misc]
                    eta_hat[k + lead] = np.asarray(eh, dtype=np.float64).reshape(n, 3)  # type: ignore[index]
                    nu_hat[k + lead] = np.asarray(nh, dtype=np.float64).reshape(n, 3)  # type: ignore[index]
            except Exception as exc:
                raise PolicyError(f"predict raised at t = {k * scn.dt:g} s: {type(exc).__name__}: {exc}") from exc
            episode_start = not_start
            finite = np.all(np.isfinite(actions), axis=1)
            for i in np.flatnonzero(alive & ~finite):
                alive[i] = False
                last[i] = k
                status[i] = "nan_action"
                error[i] = f"non-finite action {actions[i].tolist()} at t = {t[k, i]:g} s"
            if not alive.any():
                break
            actions = np.where(alive[:, None] & finite[:, None], actions, 0.0).astype(np.float32)
            obs, _, terminated, _, info = env.step(actions)
            record(k + 1, info)
            for i in np.flatnonzero(alive & np.asarray(terminated, dtype=bool)):
                alive[i] = False
                last[i] = k + 1
                status[i] = "terminated"
                err_p = float(np.hypot(*(rec["eta"][k + 1, i, :2] - rec["eta_d"][k + 1, i, :2])))
                error[i] = f"terminated at t = {t[k + 1, i]:g} s (position error {err_p:.4g} m: divergence)"
            if not alive.any():
                break
    finally:
        env.close()

    mk = scn.resolved_metric_kwargs()
    wall = (time.perf_counter() - wall0) / n
    rows = []
    for i, seed in enumerate(seeds):
        row = _row_base(scn, ps, seed)
        row.update({"status": status[i], "error": error[i], "steps": int(last[i]), "sim_time": float(t[last[i], i])})
        row.update(notes)
        sl = slice(0, last[i] + 1)
        ep = {k: v[sl, i] for k, v in rec.items()}
        ep["t"] = t[sl, i]
        if has_est:
            ep["eta_hat"] = eta_hat[sl, i]  # type: ignore[index]
            ep["nu_hat"] = nu_hat[sl, i]  # type: ignore[index]
        if status[i] == "ok":
            try:
                m = _metrics_of(ep, tau_max, mk, has_est, lead)
            except Exception as exc:  # malformed recording: report, do not crash the suite
                row["status"], row["error"] = "metric_error", f"{type(exc).__name__}: {exc}"
                m = _nan_metrics(has_est, mk.get("drift_window") is not None)
            if any(isinstance(v, float) and math.isnan(v) for v in m.values()):
                row["nan_metrics"] = sorted(k for k, v in m.items() if isinstance(v, float) and math.isnan(v))
        else:
            m = _nan_metrics(has_est, mk.get("drift_window") is not None)
        row.update(m)
        row["cost"] = episode_cost(row, cost_weights) if row["status"] == "ok" else float("nan")
        if row["status"] == "ok" and math.isnan(row["cost"]):  # a NaN in a cost term fails the episode
            row["status"] = "nan_metric"
            row["error"] = f"NaN in {', '.join(row.get('nan_metrics', []))}"
        row["wall_time"] = wall
        rows.append(row)
        if run_dir is not None and seed in save and last[i] >= 1:
            _save_trajectory(
                trajectory_path(run_dir, scn.name, ps.label, seed), ep, tau_max,
                {"scenario": scn.name, "label": ps.label, "seed": str(seed)},
            )
    return rows


def _metrics_of(
    ep: Mapping[str, np.ndarray], tau_max: np.ndarray, mk: Mapping[str, Any], has_est: bool, lead: int = 0
) -> dict:
    t = ep["t"]
    kwargs = dict(mk)
    out = M.episode_metrics(t, ep["eta"], ep["eta_d"], ep["tau"], tau_max, nu=ep["nu"], **kwargs)
    if has_est and t.size >= 3:
        # estimates exist for samples lead .. n - 1 + lead (predict(obs_k) estimates x(t_{k + lead}))
        sl = slice(1, None) if lead == 1 else slice(0, -1)
        est = M.estimation_errors(t[sl], ep["eta"][sl], ep["nu"][sl], ep["eta_hat"][sl], ep["nu_hat"][sl])
        out.update(est)
    return out


# --- a suite ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class WorkUnit:
    """A batch of seeds of one (scenario, policy) pair."""

    scenario: Scenario
    policy: PolicySpec
    seeds: tuple[int, ...]
    save_trajectories: tuple[int, ...] = ()

    @property
    def cost(self) -> int:
        return self.scenario.n_steps * (len(self.seeds) + 4)


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """Rows of an ``episodes.jsonl`` (a torn last line from an interrupted write is skipped)."""
    p = Path(path)
    if p.is_dir():
        p = p / EPISODES_FILE
    if not p.exists():
        return []
    rows = []
    with p.open() as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return rows


def plan_units(
    scenarios: Sequence[Scenario],
    policies: Sequence[PolicySpec],
    n_seeds: int | None,
    done: set[tuple[str, str, int]] = frozenset(),  # type: ignore[assignment]
    batch_size: int | None = None,
    plot_seeds: int = 1,
) -> list[WorkUnit]:
    """Work units for the (scenario, policy, seed) triples not in ``done``, largest first."""
    units = []
    for scn in scenarios:
        seeds = scn.seeds(n_seeds)
        plot = tuple(seeds[:plot_seeds])
        for ps in policies:
            todo = [s for s in seeds if (scn.name, ps.label, s) not in done]
            if not todo:
                continue
            bs = batch_size or len(todo)
            for j in range(0, len(todo), bs):
                chunk = tuple(todo[j : j + bs])
                units.append(WorkUnit(scn, ps, chunk, tuple(s for s in chunk if s in plot)))
    units.sort(key=lambda u: -u.cost)
    return units


def _run_unit(unit: WorkUnit, run_dir: str | None, cost_weights: CostWeights | None) -> list[dict[str, Any]]:
    try:
        return run_batch(unit.scenario, unit.policy, unit.seeds, unit.save_trajectories, run_dir, cost_weights)
    except Exception as exc:  # the env itself failed: every episode of the unit fails, the suite goes on
        msg = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
        return [_failed_row(unit.scenario, unit.policy, s, "error", msg, cost_weights) for s in unit.seeds]


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def _append_rows(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    with path.open("a") as f:
        for r in rows:
            f.write(json.dumps(_jsonable(r)) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _progress(total: int, desc: str, enabled: bool) -> Any:
    if enabled:
        try:
            from tqdm.auto import tqdm

            return tqdm(total=total, desc=desc, unit="ep", dynamic_ncols=True)
        except ImportError:
            pass

    class _Plain:
        def __init__(self) -> None:
            self.n = 0

        def update(self, k: int) -> None:
            self.n += k
            if enabled:
                print(f"{desc}: {self.n}/{total} episodes", flush=True)

        def close(self) -> None:
            pass

    return _Plain()


def run_suite(
    scenarios: Sequence[Scenario | str],
    policies: Sequence[PolicySpec | str],
    run_dir: str | Path,
    n_seeds: int | None = 10,
    workers: int = 2,
    batch_size: int | None = None,
    plot_seeds: int = 1,
    progress: bool = True,
    cost_weights: CostWeights | None = None,
) -> list[dict[str, Any]]:
    """Run every (scenario, policy, seed) episode missing from ``run_dir/episodes.jsonl`` and return all rows.

    Rows are appended to the file as each batch finishes (an interrupted run resumes on the same folder).
    ``workers <= 1`` runs in this process; otherwise a ``ProcessPoolExecutor`` with ``workers`` processes.
    ``batch_size`` seeds share a vector env (default: all seeds of a pair).
    """
    scns = [get_scenario(s) for s in scenarios]
    pols = [PolicySpec.parse(p) for p in policies]
    labels = [p.label for p in pols]
    if len(set(labels)) != len(labels):
        raise ValueError(f"policy labels must be unique, got {labels}")
    for p in pols:
        check_policy_spec(p.spec)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / EPISODES_FILE
    rows = read_rows(path)
    if path.exists() and path.stat().st_size > 0:
        with path.open("rb") as f:
            f.seek(-1, os.SEEK_END)
            torn = f.read(1) != b"\n"
        if torn:  # an interrupted write left a partial line: end it so that new rows start on their own line
            with path.open("a") as f:
                f.write("\n")
    done = {(r["scenario"], r["policy"], int(r["seed"])) for r in rows}
    units = plan_units(scns, pols, n_seeds, done, batch_size, plot_seeds)
    total = sum(len(u.seeds) for u in units)
    if total == 0:
        return _select(rows, scns, pols, n_seeds)
    bar = _progress(total, "dp-gym bench", progress)
    try:
        if workers <= 1:
            for u in units:
                new = _run_unit(u, str(run_dir), cost_weights)
                _append_rows(path, new)
                rows += new
                bar.update(len(new))
        else:
            pool = ProcessPoolExecutor(max_workers=min(workers, len(units)))
            try:
                pending: set[Future] = {pool.submit(_run_unit, u, str(run_dir), cost_weights) for u in units}
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        new = fut.result()
                        _append_rows(path, new)
                        rows += new
                        bar.update(len(new))
            except BaseException:
                # interrupted: finished batches are on disk; drop the queued ones and do not wait for running ones
                pool.shutdown(wait=False, cancel_futures=True)
                raise
            pool.shutdown(wait=True)
    finally:
        bar.close()
    return _select(rows, scns, pols, n_seeds)


def _select(
    rows: list[dict[str, Any]], scns: Sequence[Scenario], pols: Sequence[PolicySpec], n_seeds: int | None
) -> list[dict[str, Any]]:
    """The rows of the requested grid (one per triple, the latest if a file holds duplicates), in grid order."""
    latest = {(r["scenario"], r["policy"], int(r["seed"])): r for r in rows}
    out = []
    for scn in scns:
        for ps in pols:
            for s in scn.seeds(n_seeds):
                r = latest.get((scn.name, ps.label, s))
                if r is not None:
                    out.append(r)
    return out


def iter_trajectories(run_dir: str | Path) -> Iterator[tuple[str, str, int, dict[str, np.ndarray]]]:
    """``(scenario, label, seed, arrays)`` for every saved trajectory of a run folder."""
    for p in sorted((Path(run_dir) / TRAJECTORY_DIR).glob("*.npz")):
        if p.name.endswith(".tmp.npz"):
            continue
        scenario, label, seed = p.stem.split("__")
        with np.load(p) as z:
            yield scenario, label, int(seed), {k: z[k] for k in z.files}


__all__ = [
    "POLICY_ALIASES",
    "POLICY_LOADERS",
    "PolicyError",
    "PolicySpec",
    "WorkUnit",
    "build_policy",
    "check_policy_spec",
    "iter_trajectories",
    "plan_units",
    "read_rows",
    "register_policy_alias",
    "register_policy_loader",
    "resolve_spec",
    "run_batch",
    "run_episode",
    "run_suite",
    "trajectory_path",
]
