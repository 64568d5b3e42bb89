"""The dp_gym benchmark: named scenarios, metrics on the true trajectory, one runner for every policy.

* :mod:`~dp_gym.benchmark.scenarios` — :class:`Scenario`, the registry (:func:`register_scenario`,
  :func:`get_scenario`, :func:`select_scenarios`) and the built-in suite;
* :mod:`~dp_gym.benchmark.metrics` — pure metric functions (formulas in their docstrings);
* :mod:`~dp_gym.benchmark.stats` — episode cost, normalised score, IQM and stratified bootstrap;
* :mod:`~dp_gym.benchmark.runner` — policy specs (aliases, ``module:Class``, ``sb3:PATH`` loaders), batched
  episodes, the resumable parallel suite;
* :mod:`~dp_gym.benchmark.report` — scores, Markdown/CSV/JSON tables, plots;
* :mod:`~dp_gym.benchmark.cli` — ``dp-gym bench``.
"""

from dp_gym.benchmark.metrics import METRIC_NAMES, episode_metrics
from dp_gym.benchmark.runner import (
    POLICY_ALIASES,
    POLICY_LOADERS,
    PolicySpec,
    build_policy,
    register_policy_alias,
    register_policy_loader,
    run_batch,
    run_episode,
    run_suite,
)
from dp_gym.benchmark.scenarios import SCENARIOS, Scenario, get_scenario, register_scenario, select_scenarios
from dp_gym.benchmark.stats import CostWeights, episode_cost, iqm, normalized_score, stratified_bootstrap_ci

__all__ = [
    "METRIC_NAMES",
    "POLICY_ALIASES",
    "POLICY_LOADERS",
    "SCENARIOS",
    "CostWeights",
    "PolicySpec",
    "Scenario",
    "build_policy",
    "episode_cost",
    "episode_metrics",
    "get_scenario",
    "iqm",
    "normalized_score",
    "register_policy_alias",
    "register_policy_loader",
    "register_scenario",
    "run_batch",
    "run_episode",
    "run_suite",
    "select_scenarios",
    "stratified_bootstrap_ci",
]
