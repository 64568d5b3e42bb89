"""Metrics on trajectories whose value is known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from dp_gym.benchmark import metrics as m


def _grid(T: float = 100.0, dt: float = 0.1) -> np.ndarray:
    return np.arange(0.0, T + 0.5 * dt, dt)


def _still(t: np.ndarray) -> np.ndarray:
    return np.zeros((t.size, 3))


TAU_MAX = np.array([2.0e6, 1.0e6, 3.0e7])


def test_constant_offset_rms_iae_max() -> None:
    t = _grid()
    eta_d = _still(t)
    eta = eta_d + np.array([3.0, 4.0, 0.0])
    e = m.position_error(eta, eta_d)
    np.testing.assert_allclose(e, 5.0)
    assert m.rms(t, e) == pytest.approx(5.0)
    assert m.iae(t, e) == pytest.approx(5.0 * 100.0)
    assert m.max_abs(e) == pytest.approx(5.0)


def test_linear_error_closed_form() -> None:
    # e(t) = a t on [0, T]: IAE = a T^2 / 2 (trapezoid exact), RMS = a T / sqrt(3), max = a T
    a, T = 0.2, 50.0
    t = _grid(T, 0.01)
    eta = np.column_stack([a * t, np.zeros_like(t), np.zeros_like(t)])
    e = m.position_error(eta, _still(t))
    assert m.iae(t, e) == pytest.approx(a * T**2 / 2, rel=1e-9)
    assert m.rms(t, e) == pytest.approx(a * T / np.sqrt(3.0), rel=1e-5)
    assert m.max_abs(e) == pytest.approx(a * T)


def test_sinusoidal_heading_error() -> None:
    # e(t) = A sin(w t) over 5 full periods: RMS = A / sqrt 2, IAE = 2 A T / pi, max = A
    A, period = np.deg2rad(3.0), 20.0
    T = 5 * period
    t = _grid(T, 0.005)
    eta = np.column_stack([np.zeros_like(t), np.zeros_like(t), A * np.sin(2 * np.pi * t / period)])
    e = m.heading_error(eta, _still(t))
    assert m.rms(t, e) == pytest.approx(A / np.sqrt(2.0), rel=1e-5)
    assert m.iae(t, e) == pytest.approx(2 * A * T / np.pi, rel=1e-5)
    assert m.max_abs(e) == pytest.approx(A, rel=1e-6)


def test_heading_error_wraps() -> None:
    eta = np.array([[0.0, 0.0, np.pi - 0.1], [0.0, 0.0, -np.pi + 0.05]])
    eta_d = np.array([[0.0, 0.0, -np.pi + 0.1], [0.0, 0.0, np.pi - 0.05]])
    np.testing.assert_allclose(m.heading_error(eta, eta_d), [-0.2, 0.1], atol=1e-12)


def test_settling_time_first_order_decay() -> None:
    # e(t) = e0 exp(-t / Tc) after the start: settles at Tc ln(e0 / tol)
    e0, Tc, tol, dt = 10.0, 15.0, 1.0, 0.01
    t = _grid(200.0, dt)
    e_p = e0 * np.exp(-t / Tc)
    ts = m.settling_times(t, e_p, np.zeros_like(t), [], tol, 1.0)
    assert ts.shape == (1,)
    assert ts[0] == pytest.approx(Tc * np.log(e0 / tol), abs=dt)


def test_settling_time_after_detected_setpoint_change() -> None:
    dt, Tc = 0.1, 5.0
    t = _grid(200.0, dt)
    eta_d = _still(t)
    eta_d[t >= 100.0, 0] = 20.0  # a 20 m step at t = 100 s
    changes = m.setpoint_change_times(t, eta_d)
    np.testing.assert_allclose(changes, [100.0])
    x = np.where(t < 100.0, 0.0, 20.0 * (1.0 - np.exp(-(t - 100.0) / Tc)))
    eta = np.column_stack([x, np.zeros_like(t), np.zeros_like(t)])
    e_p, e_psi = m.position_error(eta, eta_d), m.heading_error(eta, eta_d)
    ts = m.settling_times(t, e_p, e_psi, changes, 0.5, 0.1)
    assert ts[0] == 0.0  # at the set-point from the start
    assert ts[1] == pytest.approx(Tc * np.log(20.0 / 0.5), abs=dt)
    assert m.settling_time(ts) == pytest.approx(ts[1])


def test_settling_requires_heading_too_and_reports_never_settled() -> None:
    t = _grid(50.0, 0.1)
    e_p = np.zeros_like(t)
    e_psi = np.full_like(t, 0.2)
    assert m.settling_time(m.settling_times(t, e_p, e_psi, [], 1.0, 0.1)) == np.inf
    # a re-excursion resets the clock: settled, leaves the band at 30 s for one sample, settled again
    e_psi = np.zeros_like(t)
    e_p = np.zeros_like(t)
    e_p[np.argmin(np.abs(t - 30.0))] = 5.0
    assert m.settling_time(m.settling_times(t, e_p, e_psi, [], 1.0, 0.1)) == pytest.approx(30.1)


def test_smooth_trajectory_has_no_setpoint_changes() -> None:
    t = _grid(300.0, 0.1)
    eta_d = np.column_stack([0.5 * t, np.zeros_like(t), np.deg2rad(0.1) * t])  # 0.5 m/s, 0.1 deg/s
    assert m.setpoint_change_times(t, eta_d).size == 0


def test_watch_circle_fraction() -> None:
    # e_p = t on [0, 10]: inside R = 4 for 40 % of the time
    t = _grid(10.0, 0.001)
    e_p = t.copy()
    assert m.watch_circle_fraction(t, e_p, 4.0) == pytest.approx(0.4, abs=2e-3)
    assert m.watch_circle_fraction(t, np.zeros_like(t), 4.0) == 1.0
    assert m.watch_circle_fraction(t, np.full_like(t, 9.0), 4.0) == 0.0


def test_drift_off_in_window() -> None:
    # constant drift 0.3 m/s in x and 0.4 m/s in y from t = 20 s: in [40, 70] the drift is 0.5 * 30 = 15 m
    t = _grid(100.0, 0.1)
    s = np.clip(t - 20.0, 0.0, None)
    eta = np.column_stack([5.0 + 0.3 * s, -2.0 + 0.4 * s, np.zeros_like(t)])
    assert m.drift_off(t, eta, (40.0, 70.0)) == pytest.approx(15.0, rel=1e-9)
    assert m.drift_off(t, eta) == pytest.approx(0.5 * 80.0, rel=1e-9)
    assert np.isnan(m.drift_off(t, eta, (200.0, 300.0)))


def test_thrust_use_constant_and_variation_of_sine() -> None:
    T, dt = 100.0, 0.01
    t = _grid(T, dt)
    tau = np.tile(0.5 * TAU_MAX, (t.size, 1))
    tau[0] = 0.0  # before the first interval; not part of the integral
    assert m.thrust_use(t, tau, TAU_MAX) == pytest.approx(1.5 * T, rel=1e-12)
    # variation: the initial jump 0 -> 0.5 in three DOFs = 1.5, then constant
    assert m.thrust_variation(tau, TAU_MAX) == pytest.approx(1.5)
    # a sine of amplitude A (fraction of tau_max) in sway over n periods has total variation 4 A n
    A, n = 0.3, 4
    tau = np.zeros((t.size, 3))
    tau[:, 1] = A * TAU_MAX[1] * np.sin(2 * np.pi * n * t / T)
    assert m.thrust_variation(tau, TAU_MAX) == pytest.approx(4 * A * n, rel=1e-4)
    assert m.thrust_use(t, tau, TAU_MAX) == pytest.approx(A * T * 2 / np.pi, rel=1e-3)


def test_estimation_errors() -> None:
    t = _grid(20.0, 0.1)
    rng = np.random.default_rng(0)
    eta = rng.normal(size=(t.size, 3))
    nu = rng.normal(size=(t.size, 3))
    eta_hat = eta - np.array([0.6, 0.8, 0.05])
    nu_hat = nu + np.array([0.0, 0.2, -0.01])
    out = m.estimation_errors(t, eta, nu, eta_hat, nu_hat)
    assert out["est_position_rms"] == pytest.approx(1.0)
    assert out["est_heading_rms"] == pytest.approx(0.05)
    assert out["est_velocity_rms"] == pytest.approx(0.2)
    assert out["est_yaw_rate_rms"] == pytest.approx(0.01)


def test_episode_metrics_keys_and_consistency() -> None:
    t = _grid(60.0, 0.1)
    eta_d = _still(t)
    eta = eta_d + np.array([1.0, 0.0, 0.01])
    tau = np.tile(0.1 * TAU_MAX, (t.size, 1))
    out = m.episode_metrics(t, eta, eta_d, tau, TAU_MAX, watch_radius=2.0)
    assert set(out) == set(m.METRIC_NAMES) - {k for k in m.METRIC_NAMES if k.startswith("est_")} - {"drift_off"}
    assert out["pos_rms"] == pytest.approx(1.0)
    assert out["heading_max"] == pytest.approx(0.01)
    assert out["watch_fraction"] == 1.0
    assert out["settling_time"] == 0.0
    assert out["thrust_mean"] == pytest.approx(0.3)
    with_est = m.episode_metrics(t, eta, eta_d, tau, TAU_MAX, eta_hat=eta, nu=eta, nu_hat=eta)
    assert with_est["est_position_rms"] == 0.0


def test_nan_is_reported_not_dropped() -> None:
    t = _grid(10.0, 0.1)
    eta_d = _still(t)
    eta = eta_d.copy()
    eta[37, 0] = np.nan
    out = m.episode_metrics(t, eta, eta_d, np.zeros((t.size, 3)), TAU_MAX, drift_window="episode")
    for k in ("pos_rms", "pos_iae", "pos_max", "watch_fraction", "settling_time", "drift_off"):
        assert np.isnan(out[k]), k
    assert out["heading_rms"] == 0.0  # heading itself is clean


def test_bad_shapes_raise() -> None:
    t = _grid(1.0, 0.1)
    with pytest.raises(ValueError):
        m.rms(t, np.zeros(t.size + 1))
    with pytest.raises(ValueError):
        m.rms(t[::-1], np.zeros(t.size))
    with pytest.raises(ValueError):
        m.position_error(np.zeros((3, 2)), np.zeros((3, 2)))


def test_episode_settling_counts_start_only_without_setpoint_changes() -> None:
    # a 3 m initial offset removed at 1 m/s, then a 10 m set-point step at t = 50 s reached at once:
    # with a change, the initial transient is not a settling event (settling_time = 0 after the step)
    t = _grid(100.0, 0.1)
    eta_d = _still(t)
    eta = _still(t)
    eta[:, 0] = np.clip(3.0 - t, 0.0, None)
    tau = np.zeros((t.size, 3))
    out = m.episode_metrics(t, eta, eta_d, tau, TAU_MAX, settle_position_tol=1.0)
    assert out["settling_time"] == pytest.approx(2.0, abs=0.1 + 1e-9)  # e_p = 3 - t reaches the 1 m band at 2 s
    eta_d[t >= 50.0, 0] = 10.0
    eta[t >= 50.0, 0] = 10.0
    out = m.episode_metrics(t, eta, eta_d, tau, TAU_MAX, settle_position_tol=1.0)
    assert out["settling_time"] == 0.0
    out = m.episode_metrics(t, eta, eta_d, tau, TAU_MAX, drift_window=(40.0, 60.0))
    assert out["drift_off"] == pytest.approx(10.0)
    with pytest.raises(ValueError):
        m.episode_metrics(t, eta, eta_d, tau, TAU_MAX, drift_window="outage")
