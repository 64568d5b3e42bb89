"""IQM, stratified bootstrap and the normalised score."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from dp_gym.benchmark import stats as st


def test_iqm_known_values() -> None:
    assert st.iqm(np.arange(10.0)) == pytest.approx(4.5)  # mean of 2..7
    assert st.iqm([1.0, 2.0, 3.0, 100.0]) == pytest.approx(2.5)
    assert st.iqm([7.0]) == 7.0
    assert np.isnan(st.iqm([]))
    rng = np.random.default_rng(1)
    for n in (5, 8, 13, 40):
        x = rng.standard_cauchy(n)
        assert st.iqm(x) == pytest.approx(sps.trim_mean(x, 0.25))


def test_iqm_drops_nan_and_trims_inf() -> None:
    x = [1.0, 2.0, 3.0, 4.0, np.nan, np.inf, np.nan, 5.0, 6.0, 7.0]
    # 8 non-NaN values: trim 2 each side of [1..7, inf] -> mean(3, 4, 5, 6)
    assert st.iqm(x) == pytest.approx(4.5)
    assert st.iqm([np.inf, np.inf, 1.0]) == np.inf


def test_bootstrap_is_seeded_and_brackets_estimate() -> None:
    x = np.random.default_rng(2).normal(3.0, 1.0, 30)
    a = st.stratified_bootstrap_ci([x], seed=5)
    b = st.stratified_bootstrap_ci([x], seed=5)
    c = st.stratified_bootstrap_ci([x], seed=6)
    assert a == b
    assert a != c
    est, lo, hi = a
    assert est == pytest.approx(st.iqm(x))
    assert lo < est < hi
    assert st.stratified_bootstrap_ci([np.full(10, 2.0)]) == (2.0, 2.0, 2.0)


def test_bootstrap_is_stratified() -> None:
    # strata {0 x 10} and {1 x 10}: every stratified replicate pools 10 zeros and 10 ones, IQM = 0.5
    # exactly; an unstratified resample of the pooled 20 values would vary.
    strata = {"a": np.zeros(10), "b": np.ones(10)}
    assert st.stratified_bootstrap_ci(strata, n_boot=500) == (0.5, 0.5, 0.5)
    _, lo, hi = st.stratified_bootstrap_ci([np.r_[np.zeros(10), np.ones(10)]], n_boot=500)
    assert hi - lo > 0.1


def test_bootstrap_custom_statistic_and_coverage() -> None:
    rng = np.random.default_rng(3)
    est, lo, hi = st.stratified_bootstrap_ci([rng.normal(size=50)], statistic=np.median, n_boot=300)
    assert lo <= est <= hi
    # the 95 % interval of the IQM of N(0, 1) samples (true IQM 0) covers 0 about 95 % of the time
    hits = 0
    reps = 200
    for i in range(reps):
        _, lo, hi = st.stratified_bootstrap_ci([rng.normal(size=20)], n_boot=400, seed=i)
        hits += lo <= 0.0 <= hi
    assert 0.85 <= hits / reps <= 0.99


def test_normalized_score_anchors() -> None:
    assert st.normalized_score(10.0, 10.0, 2.0) == 0.0
    assert st.normalized_score(2.0, 10.0, 2.0) == 100.0
    assert st.normalized_score(0.0, 10.0, 2.0) == 125.0
    np.testing.assert_allclose(st.normalized_score(np.array([6.0, np.nan]), 10.0, 2.0), [50.0, np.nan])
    assert np.isnan(st.normalized_score(1.0, 2.0, 2.0))  # reference no better than zero thrust
    assert np.isnan(st.normalized_score(1.0, np.nan, 2.0))


def test_reference_iqm_score_is_exactly_100() -> None:
    rng = np.random.default_rng(4)
    j_zero, j_ref = rng.uniform(20, 30, 10), rng.uniform(1, 3, 10)
    s_ref = st.normalized_score(j_ref, st.iqm(j_zero), st.iqm(j_ref))
    s_zero = st.normalized_score(j_zero, st.iqm(j_zero), st.iqm(j_ref))
    assert st.iqm(s_ref) == pytest.approx(100.0)
    assert st.iqm(s_zero) == pytest.approx(0.0, abs=1e-9)


def test_episode_cost_formula() -> None:
    metrics = {"pos_rms": 2.0, "heading_rms": np.deg2rad(3.0), "thrust_mean": 0.5, "thrust_variation_rate": 4.0}
    assert st.episode_cost(metrics) == pytest.approx(2.0 + 3.0 + 0.5 + 0.4)
    w = st.CostWeights(p_ref=2.0, psi_ref=np.deg2rad(3.0), w_thrust=0.0, w_variation=1.0)
    assert st.episode_cost(metrics, w) == pytest.approx(1.0 + 1.0 + 4.0)
    assert np.isnan(st.episode_cost({**metrics, "pos_rms": np.nan}))
    assert np.isnan(st.episode_cost({"pos_rms": 1.0}))


def test_summarize_counts_nan() -> None:
    out = st.summarize([1.0, 2.0, np.nan, 3.0])
    assert out["n"] == 4 and out["n_nan"] == 1
    assert out["iqm"] == pytest.approx(2.0)
