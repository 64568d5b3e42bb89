"""Aggregation across seeds: interquartile mean, stratified bootstrap intervals, normalised score.

Cost of one episode (lower is better), built from :mod:`dp_gym.benchmark.metrics`::

    J = pos_rms / p_ref + heading_rms / psi_ref + w_u * thrust_mean + w_v * thrust_variation_rate

with the defaults of :class:`CostWeights`: ``p_ref = 1 m``, ``psi_ref = 1 deg`` (so 1 m RMS position error
costs as much as 1 deg RMS heading error), ``w_u = 1`` (``thrust_mean`` in [0, 3]: mean of
``sum_i |tau_i| / tau_max_i``) and ``w_v = 0.1 s`` (``thrust_variation_rate``: normalised total variation of
the thrust per second, a wear proxy).

Normalised score of a policy's episode in a scenario::

    S = 100 * (J_zero - J) / (J_zero - J_reference)

where ``J_zero`` and ``J_reference`` are the interquartile means (over the scenario's evaluation seeds) of the
cost of the zero-thrust policy and of the reference controller. The zero-thrust policy thus scores 0 and the
reference controller 100 (exactly: the IQM is affine-equivariant), higher is better, and a policy beating the
reference scores above 100. The score is NaN (undefined, reported) when ``J_zero <= J_reference`` or either
anchor is not finite.

Aggregation: the interquartile mean (IQM, Agarwal et al. 2021, "Deep RL at the edge of the statistical
precipice") of the finite/inf values, and percentile confidence intervals from a stratified bootstrap (each
stratum, e.g. a scenario, is resampled with replacement within itself). NaNs mark failed episodes: they are
counted, never averaged in.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = [
    "CostWeights",
    "episode_cost",
    "iqm",
    "normalized_score",
    "stratified_bootstrap_ci",
    "summarize",
]


@dataclass(frozen=True)
class CostWeights:
    """Weights of the episode cost ``J`` (see the module docstring)."""

    p_ref: float = 1.0
    """position scale [m]"""
    psi_ref: float = float(np.deg2rad(1.0))
    """heading scale [rad]"""
    w_thrust: float = 1.0
    """weight of ``thrust_mean`` [-]"""
    w_variation: float = 0.1
    """weight of ``thrust_variation_rate`` [s]"""

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def episode_cost(metrics: Mapping[str, Any], weights: CostWeights | None = None) -> float:
    """``J = pos_rms / p_ref + heading_rms / psi_ref + w_u thrust_mean + w_v thrust_variation_rate`` [-].

    NaN when any term is missing, None or NaN (a failed episode).
    """
    w = weights or CostWeights()
    keys = ("pos_rms", "heading_rms", "thrust_mean", "thrust_variation_rate")
    vals = []
    for k in keys:
        v = metrics.get(k)
        if v is None:
            return float("nan")
        vals.append(float(v))
    pos, hdg, use, var = vals
    return float(pos / w.p_ref + hdg / w.psi_ref + w.w_thrust * use + w.w_variation * var)


def _clean(x: Any) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64).ravel()
    return a[~np.isnan(a)]


def iqm(x: Any) -> float:
    """Interquartile mean: the mean of the sorted values after removing ``floor(n/4)`` from each end,

        ``IQM(x) = (1 / (n - 2 g)) sum_{i=g+1}^{n-g} x_(i)``,  ``g = floor(n / 4)``

    (``scipy.stats.trim_mean(x, 0.25)``, as rliable). NaNs are dropped first; ``inf`` is a valid value
    (e.g. a never-settled settling time) and only dominates if it survives the trimming. NaN if nothing is
    left.
    """
    a = np.sort(_clean(x))
    n = a.size
    if n == 0:
        return float("nan")
    g = n // 4
    core = a[g : n - g]
    with np.errstate(invalid="ignore"):
        return float(np.mean(core))


def _iqm_rows(samples: np.ndarray) -> np.ndarray:
    """Row-wise IQM of a (B, n) matrix without NaNs."""
    n = samples.shape[1]
    g = n // 4
    s = np.sort(samples, axis=1)[:, g : n - g]
    with np.errstate(invalid="ignore"):
        return s.mean(axis=1)


def stratified_bootstrap_ci(
    strata: Sequence[Any] | Mapping[str, Any],
    statistic: Callable[[np.ndarray], float] | None = None,
    n_boot: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """Point estimate and percentile bootstrap interval of ``statistic`` over pooled strata.

    Each bootstrap replicate draws, independently for every stratum ``s`` with ``n_s`` (non-NaN) values,
    ``n_s`` values with replacement from that stratum, pools all strata and applies ``statistic``
    (default :func:`iqm`). The interval is the ``(1-c)/2`` and ``(1+c)/2`` quantiles of the ``n_boot``
    replicates; the generator is ``numpy.random.default_rng(seed)``, so the interval is reproducible.
    With a single stratum this is the ordinary percentile bootstrap. Returns ``(estimate, low, high)``;
    all NaN when no stratum has a value.
    """
    groups = list(strata.values()) if isinstance(strata, Mapping) else list(strata)
    groups = [g for g in (_clean(s) for s in groups) if g.size > 0]
    if not groups:
        return float("nan"), float("nan"), float("nan")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if n_boot < 1:
        raise ValueError(f"n_boot must be >= 1, got {n_boot}")
    pooled = np.concatenate(groups)
    stat = statistic or iqm
    estimate = float(stat(pooled))
    rng = np.random.default_rng(seed)
    parts = [g[rng.integers(0, g.size, size=(n_boot, g.size))] for g in groups]
    samples = np.concatenate(parts, axis=1)
    if statistic is None:
        reps = _iqm_rows(samples)
    else:
        reps = np.array([stat(row) for row in samples])
    alpha = (1.0 - confidence) / 2.0
    with np.errstate(invalid="ignore"):
        # "inverted_cdf" picks order statistics (no interpolation), so -inf replicates (failed episodes) give -inf
        lo, hi = np.quantile(reps, [alpha, 1.0 - alpha], method="inverted_cdf")
    return estimate, float(lo), float(hi)


def normalized_score(j: Any, j_zero: float, j_reference: float) -> np.ndarray | float:
    """``S = 100 (J_zero - J) / (J_zero - J_reference)`` (elementwise for arrays).

    NaN where ``J`` is NaN, and everywhere when the anchors are not finite or ``J_zero <= J_reference``
    (the reference does not beat zero thrust, so the scale is undefined).
    """
    j_arr = np.asarray(j, dtype=np.float64)
    if not (np.isfinite(j_zero) and np.isfinite(j_reference)) or j_zero <= j_reference:
        out = np.full_like(j_arr, np.nan)
    else:
        out = 100.0 * (j_zero - j_arr) / (j_zero - j_reference)
    return float(out) if out.ndim == 0 else out


def summarize(values: Any, n_boot: int = 2000, confidence: float = 0.95, seed: int = 0) -> dict[str, float]:
    """IQM, bootstrap interval and counts of one group of per-seed values.

    Returns ``{"iqm", "ci_low", "ci_high", "n", "n_nan"}`` (``n`` counts all values, ``n_nan`` the NaNs).
    """
    a = np.asarray(values, dtype=np.float64).ravel()
    est, lo, hi = stratified_bootstrap_ci([a], n_boot=n_boot, confidence=confidence, seed=seed)
    return {"iqm": est, "ci_low": lo, "ci_high": hi, "n": int(a.size), "n_nan": int(np.isnan(a).sum())}
