"""Compiled, batched policies and estimators (issue 24) against their numpy oracles to 1e-10: the passive observer
row step (vs the 15 x 15 ``F_matrix`` form) and the extended policy along closed-loop runs (vs tests/oracle)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracle.extended_policy import oracle_predict

import dp_gym  # noqa: F401
from baselines.extended import TAU_PREV, ExtendedReferencePolicy
from dp_gym.envs import DPVectorEnv
from dp_gym.envs.registration import ENV_SPECS
from dp_gym.estimators.passive import PassiveObserver, PassiveObserverConfig, observer_step
from dp_gym.estimators.passive_rows import observer_step_rows, passive_constants, passive_step_rows
from dp_gym.vessel import get_vessel


def _close(a: np.ndarray, b: np.ndarray, tol: float = 1e-10) -> None:
    """Every column equal to ``tol`` relative to the column's scale."""
    err = np.abs(a - b) / np.maximum(np.abs(b).max(axis=0), 1e-300)
    assert err.max() <= tol, f"relative error {err.max():.3g} in column {int(np.argmax(err.max(axis=0)))}"


@pytest.mark.parametrize("vessel", ["supply", "tanker"])
@pytest.mark.parametrize("w0", [None, 2 * math.pi / 8, 2 * math.pi / 11])
def test_passive_row_step_equals_the_matrix_form(vessel, w0):
    est = PassiveObserver(get_vessel(vessel), PassiveObserverConfig(w0=w0), 0.1)
    rng = np.random.default_rng(1)
    n = 64
    y0 = rng.normal(0, 5, (n, 3))
    y0[:, 2] = rng.uniform(-7, 7, n)  # headings on every branch
    st = est.initial_state(y0)
    scale = np.r_[np.full(6, 0.3), np.full(3, 2.0), np.full(3, 1e4), 0.5, 0.5, 0.01, np.full(3, 1.0)]
    st += rng.normal(0, 1, st.shape) * scale
    y = y0 + rng.normal(0, 1, (n, 3)) * [1.0, 1.0, 0.05]
    y[:5, 2] += 2 * math.pi  # a measurement on another branch
    tau = rng.normal(0, 1, (n, 3)) * est.vessel.tau_max
    g = est.gains
    fix = rng.random(n) < 0.6  # the others in a DGPS outage: dead reckoning in position
    out = np.empty_like(st)
    passive_step_rows(st, y, tau, passive_constants(g), 0.1 / g.substeps, g.substeps, out, fix)
    ref = est.step(st, y, tau, fix)
    _close(out, ref)
    assert not np.allclose(ref[~fix], est.step(st, y, tau)[~fix])  # the outage rows differ from a valid fix's
    x = np.ascontiguousarray(st[:, :15])
    out15 = np.empty_like(x)
    observer_step_rows(x, y, tau, passive_constants(g), 0.1 / g.substeps, g.substeps, out15, fix)
    ref15 = observer_step(x, y, tau, 0.1, g, fix)
    _close(out15, ref15)


@pytest.mark.parametrize("env_id", ["dp_gym/SupplyRoughSea-v0", "dp_gym/SupplyStationKeeping-v1",
                                    "dp_gym/TankerMooring-v0"])
def test_compiled_extended_policy_equals_the_oracle_along_a_run(env_id):
    if env_id not in ENV_SPECS:
        pytest.skip(f"{env_id} not registered")
    n = 6
    spec = dict(ENV_SPECS[env_id][1])
    env = DPVectorEnv(n, max_episode_steps=70, with_info=False, **spec)
    p = ExtendedReferencePolicy.from_env(env)
    obs, _ = env.reset(seed=3, options={"outage": (1.0, 3.0)} if spec.get("observation") == "v1" else None)
    state, start = None, np.ones(n, dtype=bool)
    for _ in range(160):
        a_ref, s_ref, t_ref = oracle_predict(p, obs, state, start)
        a, s = p.predict(obs, state=state, episode_start=start, deterministic=True)
        np.testing.assert_allclose(p.last_tau_command, t_ref, rtol=1e-10, atol=1e-6)
        np.testing.assert_allclose(a, a_ref, rtol=0, atol=2e-7)
        keep = np.ones(s.shape[1], dtype=bool)
        keep[TAU_PREV] = False
        np.testing.assert_allclose(s[:, keep], s_ref[:, keep], rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(s[:, TAU_PREV], s_ref[:, TAU_PREV], rtol=1e-6, atol=1e-3)
        obs, _, te, tr, _ = env.step(a)
        state, start = s, te | tr


@pytest.mark.parametrize("env_id, kwargs", [
    ("dp_gym/SupplyTracking-v0", {}),
    ("dp_gym/SupplyCurrentWind-v0", {"anti_windup": "back_calculation"}),
    ("dp_gym/TankerMooring-v0", {"integral_limit": 0.01}),  # the clamp acts
    ("dp_gym/SupplyStationKeeping-v1", {"feedforward": False}),
])
def test_compiled_pid_policy_equals_the_oracle_along_a_run(env_id, kwargs):
    from oracle.pid_policy import oracle_predict as pid_oracle

    from baselines.pid import PIDPolicy

    _run_against_the_oracle(PIDPolicy, pid_oracle, env_id, kwargs, seed=5)


def _run_against_the_oracle(policy_cls, oracle, env_id, kwargs, seed):
    """130 steps (past episode ends) of 5 envs of ``env_id`` driven by ``policy_cls``: its action and state equal
    the numpy ``oracle``'s from the same observation and state (a DGPS outage on the -v1 ids)."""
    n = 5
    spec = dict(ENV_SPECS[env_id][1])
    env = DPVectorEnv(n, max_episode_steps=60, with_info=False, **spec)
    p = policy_cls.from_env(env, **kwargs)
    opts = {"outage": (1.0, 3.0)} if spec.get("observation") == "v1" else None
    obs, _ = env.reset(seed=seed, options=opts)
    state, start = None, np.ones(n, dtype=bool)
    for _ in range(130):
        a_ref, s_ref = oracle(p, obs, state, start)
        a, s = p.predict(obs, state=None if state is None else state.copy(), episode_start=start,
                         deterministic=True)
        np.testing.assert_allclose(a, a_ref, rtol=0, atol=2e-7)
        _close(s, s_ref)
        obs, _, te, tr, _ = env.step(a)
        state, start = s, te | tr


def test_compiled_tracking_model_equals_its_numpy_methods():
    from baselines.classical import tracking_reset, tracking_update
    from baselines.reference_models import TrackingSmooth3

    ref = TrackingSmooth3(0.15, np.array([1.0, 1.0, 0.05]), np.array([0.05, 0.05, 0.002]), 0.1)
    rng = np.random.default_rng(2)
    n = 50
    eta0, r, rd, rdd = (rng.normal(0, s, (n, 3)) for s in (5.0, 5.0, 0.5, 0.05))
    eta0[:, 2] = rng.uniform(-7, 7, n)
    r[:, 2] = rng.uniform(-7, 7, n)
    _close(tracking_reset(ref, eta0, r, rd, rdd), ref.reset(eta0, r, rd, rdd))
    st = ref.reset(eta0, r, rd, rdd) + rng.normal(0, 0.5, (n, 18))
    for got, want in zip(tracking_update(ref, st, r + 3.0, rd, rdd), ref.update(st, r + 3.0, rd, rdd), strict=True):
        _close(got, want)


@pytest.mark.parametrize("env_id, kwargs", [
    ("dp_gym/SupplyTracking-v0", {}),
    ("dp_gym/SupplyCurrentWind-v0", {"schedule": "interpolate"}),
    ("dp_gym/TankerMooring-v0", {"bias": False}),
    ("dp_gym/SupplyStationKeeping-v1", {"feedforward": False}),
])
def test_compiled_kf_lqr_policy_equals_the_oracle_along_a_run(env_id, kwargs):
    from oracle.kf_lqr_policy import oracle_predict as kf_oracle

    from baselines.kf_lqr import KalmanLQRPolicy

    _run_against_the_oracle(KalmanLQRPolicy, kf_oracle, env_id, kwargs, seed=6)
