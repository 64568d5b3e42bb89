"""Classical baselines (zero thrust, nonlinear PID, gain-scheduled Kalman filter + LQR) on the real envs.

Closed-loop runs use the registered scenarios (no current or wind: calm; the default DGPS/gyro and
process noise are on). Thresholds are 2-4x the measured values so that a regression fails.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import dp_gym
from baselines.kf_lqr import N_HEADINGS, KalmanLQRPolicy
from baselines.pid import PIDPolicy
from baselines.zero import ZeroThrustPolicy
from dp_gym.vessel import MOORED_TANKER, SUPPLY_VESSEL

ENV_IDS = (
    "dp_gym/SupplyStationKeeping-v0",
    "dp_gym/SupplyTracking-v0",
    "dp_gym/TankerMooring-v0",
)
POLICIES = {"pid": PIDPolicy, "kf_lqr": KalmanLQRPolicy}


def run_episode(env: gym.Env, policy, seed: int, options: dict | None = None, steps: int | None = None) -> dict:
    """Run one episode; returns true errors, references, times, actions and the termination flag."""
    obs, info = env.reset(seed=seed, options=options)
    state, start = None, np.ones(1, dtype=bool)
    n = steps or env.spec.max_episode_steps
    pos_err, head_err, eta_d, t, actions = [], [], [], [], []
    terminated = False
    for _ in range(n):
        a, state = policy.predict(obs, state, start)
        start = np.zeros(1, dtype=bool)
        actions.append(a)
        obs, _, terminated, truncated, info = env.step(a)
        pos_err.append(info["position_error"])
        head_err.append(info["heading_error"])
        eta_d.append(info["eta_d"])
        t.append(info["t"])
        if terminated or truncated:
            break
    return {
        "pos_err": np.array(pos_err),
        "head_err": np.array(head_err),
        "eta_d": np.array(eta_d),
        "t": np.array(t),
        "actions": np.array(actions),
        "terminated": terminated,
    }


def settled_mask(res: dict, settle: float) -> np.ndarray:
    """Samples at least ``settle`` [s] after the start and after the last reference jump."""
    t, eta_d = res["t"], res["eta_d"]
    jump = np.r_[True, np.any(np.abs(np.diff(eta_d, axis=0)) > 0.5, axis=1)]  # set-point changes
    t_jump = np.maximum.accumulate(np.where(jump, t, -np.inf))
    return (t - t_jump >= settle) & (t >= settle)


_POLICY_CACHE: dict[tuple[str, str], object] = {}


def default_policy(name: str, env: gym.Env):
    """Policies keep no per-episode data on the object (it is all in ``state``), so one default
    instance per (policy, env id) is shared between tests (the KF-LQR tables take ~0.3 s)."""
    key = (name, env.spec.id)
    if key not in _POLICY_CACHE:
        _POLICY_CACHE[key] = ZeroThrustPolicy.from_env(env) if name == "zero" else POLICIES[name].from_env(env)
    return _POLICY_CACHE[key]


@pytest.fixture(scope="module")
def envs():
    made = {env_id: gym.make(env_id) for env_id in ENV_IDS}
    yield made
    for env in made.values():
        env.close()


# --- closed-loop station keeping --------------------------------------------------------------


# settle times [s] after each set-point change and RMS limits (position [m], heading [deg])
LIMITS = {
    "dp_gym/SupplyStationKeeping-v0": (70.0, 0.5, 0.5),
    "dp_gym/SupplyTracking-v0": (100.0, 0.6, 0.5),
    "dp_gym/TankerMooring-v0": (120.0, 0.6, 0.5),
}


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("name", sorted(POLICIES))
def test_holds_station_in_registered_env(envs, env_id: str, name: str) -> None:
    env = envs[env_id]
    policy = default_policy(name, env)
    res = run_episode(env, policy, seed=3)
    watch = env.unwrapped.config.watch_radius
    assert not res["terminated"], f"{name} drifted off the watch circle in {env_id}"
    assert len(res["t"]) == env.spec.max_episode_steps
    assert res["pos_err"].max() < 0.8 * watch
    settle, lim_pos, lim_head = LIMITS[env_id]
    m = settled_mask(res, settle)
    assert m.sum() > 300
    rms_pos = math.sqrt(np.mean(res["pos_err"][m] ** 2))
    rms_head = math.degrees(math.sqrt(np.mean(res["head_err"][m] ** 2)))
    assert rms_pos < lim_pos, f"{name} {env_id}: settled RMS position error {rms_pos:.3f} m"
    assert rms_head < lim_head, f"{name} {env_id}: settled RMS heading error {rms_head:.3f} deg"
    a = res["actions"]
    assert a.dtype == np.float32 and np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_beats_zero_thrust(envs, name: str) -> None:
    """Against a fixed 8 m / 20 deg offset the zero policy stays off, the controllers converge."""
    env = envs["dp_gym/SupplyStationKeeping-v0"]
    opts = {"setpoint": [8.0, -6.0, math.radians(20.0)], "eta": [0.0, 0.0, 0.0], "nu": [0.0, 0.0, 0.0]}
    zero = run_episode(env, ZeroThrustPolicy.from_env(env), seed=1, options=opts, steps=1500)
    ctrl = run_episode(env, default_policy(name, env), seed=1, options=opts, steps=1500)
    assert zero["pos_err"][-100:].mean() > 5.0
    assert ctrl["pos_err"][-300:].mean() < 0.5
    assert np.degrees(np.abs(ctrl["head_err"][-300:])).mean() < 0.5


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_heading_setpoint_across_the_wrap(envs, name: str) -> None:
    """Ship at +175 deg, set-point -175 deg: the short way (10 deg), never the long way round."""
    env = envs["dp_gym/SupplyStationKeeping-v0"]
    opts = {"setpoint": [0.0, 0.0, math.radians(-175.0)], "eta": [0.0, 0.0, math.radians(175.0)]}
    res = run_episode(env, default_policy(name, env), seed=2, options=opts, steps=1200)
    assert np.degrees(np.abs(res["head_err"])).max() < 12.0
    assert np.degrees(np.abs(res["head_err"][-300:])).mean() < 0.5


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_vessel_override_for_model_mismatch(envs, name: str) -> None:
    env = envs["dp_gym/SupplyStationKeeping-v0"]
    wrong = SUPPLY_VESSEL.with_model_error(m_scale=1.3, d_scale=0.7)
    policy = POLICIES[name].from_env(env, vessel=wrong)
    assert policy.vessel is wrong
    res = run_episode(env, policy, seed=4, options={"setpoint": [3.0, 3.0, 0.2]}, steps=1500)
    assert not res["terminated"]
    assert res["pos_err"][-300:].mean() < 1.0


# --- protocol: batching, state reset, action range ------------------------------------------


@pytest.mark.parametrize("name", [*sorted(POLICIES), "zero"])
def test_batched_predict_equals_per_env(name: str) -> None:
    """N envs through one batched call == each env through its own call (with staggered resets)."""
    env_ids = ["dp_gym/SupplyStationKeeping-v0", "dp_gym/SupplyTracking-v0", "dp_gym/SupplyStationKeeping-v0"]
    envs = [gym.make(e) for e in env_ids]
    policy = default_policy(name, envs[0])  # same vessel for all three
    obs = np.stack([e.reset(seed=10 + i)[0] for i, e in enumerate(envs)])
    state_b = None
    states_1 = [None] * 3
    start = np.ones(3, dtype=bool)
    for k in range(300):
        a_b, state_b = policy.predict(obs, state_b, start)
        assert a_b.shape == (3, 3) and a_b.dtype == np.float32
        assert state_b.shape == (3, policy.state_dim)
        for i in range(3):
            a_i, states_1[i] = policy.predict(obs[i], states_1[i], start[i : i + 1])
            assert a_i.shape == (3,)
            np.testing.assert_allclose(a_b[i], a_i, rtol=0, atol=1e-6)
            np.testing.assert_allclose(state_b[i], states_1[i][0], rtol=1e-12, atol=1e-9)
        start = np.zeros(3, dtype=bool)
        new_obs = []
        for i, e in enumerate(envs):
            o, _, term, trunc, _ = e.step(a_b[i])
            if (k in (150, 290) and i == k % 3) or term or trunc:  # staggered episode starts
                o, _ = e.reset(seed=100 + k)
                start[i] = True
            new_obs.append(o)
        obs = np.stack(new_obs)
    for e in envs:
        e.close()


@pytest.mark.parametrize("name", sorted(POLICIES))
def test_episode_start_resets_state(envs, name: str) -> None:
    env = envs["dp_gym/SupplyStationKeeping-v0"]
    policy = default_policy(name, env)
    obs, _ = env.reset(seed=5, options={"setpoint": [4.0, -4.0, 0.3]})
    state = None
    for k in range(300):
        a, state = policy.predict(obs, state, np.array([k == 0]))
        obs, *_ = env.step(a)
    obs2, _ = env.reset(seed=6, options={"eta": [-20.0, 15.0, -1.0], "setpoint": [-20.0, 15.0, -1.0]})
    a_fresh, s_fresh = policy.predict(obs2, None)
    a_reset, s_reset = policy.predict(obs2, state, np.array([True]))
    a_stale, s_stale = policy.predict(obs2, state, np.array([False]))
    np.testing.assert_array_equal(a_reset, a_fresh)
    np.testing.assert_array_equal(s_reset, s_fresh)
    assert not np.allclose(s_stale, s_fresh)
    # in a batch, only the flagged row is reset
    batch_obs = np.stack([obs2, obs2])
    batch_state = np.vstack([state, state])
    a_b, s_b = policy.predict(batch_obs, batch_state, np.array([True, False]))
    np.testing.assert_array_equal(s_b[0], s_fresh[0])
    np.testing.assert_array_equal(s_b[1], s_stale[0])
    np.testing.assert_array_equal(a_b[1], a_stale)


@pytest.mark.parametrize("name", [*sorted(POLICIES), "zero"])
def test_actions_finite_and_bounded_on_wild_observations(envs, name: str) -> None:
    env = envs["dp_gym/TankerMooring-v0"]
    policy = default_policy(name, env)
    rng = np.random.default_rng(0)
    n = 16
    state = None
    saturated = False
    for k in range(200):
        obs = np.zeros((n, 14), dtype=np.float32)
        obs[:, 0:2] = rng.normal(scale=300.0, size=(n, 2))
        psi = rng.uniform(-np.pi, np.pi, n)
        obs[:, 2], obs[:, 3] = np.cos(psi), np.sin(psi)
        obs[:, 4:6] = rng.normal(scale=300.0, size=(n, 2))
        psi_r = rng.uniform(-np.pi, np.pi, n)
        obs[:, 6], obs[:, 7] = np.cos(psi_r), np.sin(psi_r)
        obs[:, 8:14] = rng.normal(scale=1.0, size=(n, 6))
        a, state = policy.predict(obs, state, rng.random(n) < 0.1 if k else None)
        assert a.shape == (n, 3) and a.dtype == np.float32
        assert np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)
        assert np.all(np.isfinite(state))
        saturated |= bool(np.any(np.abs(a) == 1.0))
    assert saturated or name == "zero"
    with pytest.raises(ValueError):
        policy.predict(np.zeros((2, 13), dtype=np.float32))


def test_zero_policy_is_zero(envs) -> None:
    env = envs["dp_gym/SupplyStationKeeping-v0"]
    policy = ZeroThrustPolicy.from_env(env)
    obs, _ = env.reset(seed=0)
    a, state = policy.predict(obs)
    assert a.shape == (3,) and a.dtype == np.float32 and not np.any(a)
    a, state = policy.predict(np.stack([obs] * 4), state=None, episode_start=np.ones(4, bool))
    assert a.shape == (4, 3) and not np.any(a) and state.shape == (4, 0)


# --- linear designs ------------------------------------------------------------------------------


@pytest.mark.parametrize("vessel", [SUPPLY_VESSEL, MOORED_TANKER], ids=lambda v: v.name)
@pytest.mark.parametrize("schedule", ["nearest", "interpolate"])
def test_kf_lqr_gain_tables_and_closed_loop_stability(vessel, schedule: str) -> None:
    policy = KalmanLQRPolicy(vessel, 0.1, schedule=schedule)
    tables = policy.gain_tables
    assert N_HEADINGS == 36
    np.testing.assert_allclose(tables["headings"], np.radians(np.arange(36) * 10.0))
    for key, shape in {"L": (36, 9, 3), "K": (36, 3, 6), "Kb": (36, 3, 3), "Ad": (36, 9, 9), "Bd": (36, 9, 3)}.items():
        assert tables[key].shape == shape and np.all(np.isfinite(tables[key])), key
    # the gains really are scheduled: the position gains rotate with the heading
    assert not np.allclose(policy.K[0], policy.K[9])
    C = np.hstack([np.eye(3), np.zeros((3, 6))])
    for k in range(36):
        rho = np.abs(np.linalg.eigvals(policy.closed_loop_matrix(k))).max()
        assert rho < 1.0, f"{vessel.name} design {k}: closed-loop spectral radius {rho}"
        rho_kf = np.abs(np.linalg.eigvals((np.eye(9) - policy.L[k] @ C) @ policy.Ad[k])).max()
        rho_lqr = np.abs(np.linalg.eigvals(policy.Ad[k][:6, :6] - policy.Bd[k][:6] @ policy.K[k])).max()
        assert rho_kf < 1.0 and rho_lqr < 1.0


def test_kf_lqr_reads_noise_from_config() -> None:
    env = gym.make("dp_gym/SupplyStationKeeping-v0", position_std=3.0, process_noise=0.02)
    policy = KalmanLQRPolicy.from_env(env)
    assert policy.position_std == 3.0 and policy.process_noise == 0.02
    quiet = KalmanLQRPolicy.from_env(gym.make("dp_gym/SupplyStationKeeping-v0", position_std=0.5))
    # noisier DGPS -> smaller Kalman gain on the position innovation
    assert policy.L[0][0, 0] < quiet.L[0][0, 0]
    env.close()


@pytest.mark.parametrize("vessel", [SUPPLY_VESSEL, MOORED_TANKER], ids=lambda v: v.name)
def test_pid_pole_placement_and_linearised_stability(vessel) -> None:
    policy = PIDPolicy(vessel, 0.1)
    w, z, wi = policy.omega_n, policy.zeta, policy.omega_i
    # continuous design (K = 0 part): M s^3 + (D + Kd) s^2 + Kp s + Ki = M (s + wi)(s^2 + 2 z w s + w^2)
    desired = np.sort_complex(np.roots(np.polymul([1.0, wi], [1.0, 2 * z * w, w * w])))
    Minv = np.linalg.inv(vessel.M)
    companion = np.block(
        [
            [np.zeros((3, 3)), np.eye(3), np.zeros((3, 3))],
            [np.zeros((3, 3)), np.zeros((3, 3)), np.eye(3)],
            [-Minv @ policy.Ki, -Minv @ policy.Kp, -Minv @ (vessel.D + policy.Kd)],
        ]
    )
    got = np.sort_complex(np.linalg.eigvals(companion))
    for d in desired:
        assert np.sum(np.abs(got - d) < 1e-6) == 3  # each designed pole once per DOF
    for psi in np.radians(np.arange(0.0, 360.0, 10.0)):
        rho = np.abs(np.linalg.eigvals(policy.closed_loop_matrix(psi))).max()
        assert rho < 1.0, f"{vessel.name} PID linearised at {np.degrees(psi):.0f} deg: spectral radius {rho}"


def test_one_angle_wrap_convention() -> None:
    """(-pi, pi], numpy and compiled alike (the env's convention, dp_gym.dynamics.wrap_angle)."""
    from dp_gym.dynamics import wrap_angle
    from dp_gym.policy import wrap, wrap_scalar

    a = np.array([0.0, np.pi, -np.pi, np.pi - 1e-9, -np.pi + 1e-9, 3 * np.pi, -7.0, 7.0, 1e3])
    w = wrap(a)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    assert w[1] == np.pi and w[2] == np.pi
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-9)
    np.testing.assert_array_equal([wrap_scalar(x) for x in a], w)
    np.testing.assert_allclose([wrap_angle(x) for x in a], w, rtol=0, atol=1e-12)
    # bit for bit inside compiled code too, its in-range fast path included (angles in range, near the branch
    # cut, many turns away, and the special values)
    import numba

    @numba.njit
    def wrap_all(x):
        out = np.empty_like(x)
        for i in range(x.size):
            out[i] = wrap_scalar(x[i])
        return out

    rng = np.random.default_rng(0)
    b = np.concatenate([rng.uniform(-np.pi, np.pi, 20000), rng.normal(0.0, 30.0, 20000), a,
                        np.nextafter(np.pi, [0.0, 4.0]), np.nextafter(-np.pi, [0.0, -4.0]),
                        [2 * np.pi, -2 * np.pi, -0.0, 5e-324, 1e300, -1e300, np.inf, -np.inf, np.nan]])
    assert np.array_equal(wrap_all(b).view(np.int64), wrap(b).view(np.int64))


def test_registered_ids_are_the_ones_tested() -> None:
    assert set(ENV_IDS) <= set(dp_gym.ENV_IDS)
