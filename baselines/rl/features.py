"""Observation variants for disturbed DP: the extended observer's estimate and integral-of-error features.

Registered as ``observation`` values in :data:`baselines.rl.policy.VARIANTS`; :func:`baselines.rl.policy.
make_pipeline` (the one place that maps an ``ObsSpec`` to a pipeline) builds them with :func:`make_pipeline`. Each
pipeline has the
:class:`~baselines.rl.policy.ObsPipeline` interface (``feature_dim``, ``state_size``, ``initial_state``,
``observe(obs, state, episode_start)``, ``act(state, obs, actions)``) and runs identically in training
(:class:`~baselines.rl.policy.PipelineVecEnv`) and at inference (:class:`~baselines.rl.policy.SB3Policy`).
``n_stack`` must be 1 (the estimators are the memory); ``features`` is ``reference`` (no raw measurement in the
features: recommended in waves, where the raw fix carries the wave-frequency motion) or ``relative``.

* ``extended``: per-step base features (``features``) plus the passive observer's (Fossen & Strand 1999,
  :mod:`dp_gym.estimators.passive`, the estimator of :class:`baselines.extended.ExtendedReferencePolicy`)
  wave-filtered estimate: body-frame position error and heading error of ``eta_hat`` [m, m, rad], ``nu_hat``
  [m/s, m/s, rad/s] and the bias estimate in the body frame as a fraction of the thrust limits,
  ``J^T(psi_hat) b_hat / tau_max`` (what a feedforward must cancel: the current / wind / drift force). Wave
  filter: ``w0 = 2 pi / T_p`` from the observation's context column (:mod:`baselines.rl.randomization`) or else
  from the env config, as the extended baseline; no waves -> the pure bias observer.
* ``extended_integral``: ``extended`` plus integral-of-error features (below) on ``eta_hat``.
* ``observer_integral``: the paper-observer variant ``observer`` (10)-(11) plus integral-of-error features on
  its ``eta_hat``: the classical remedy for the offset the paper's law keeps in a current.

Integral of error (earth frame, anti-windup by clipping the integrand and a leak)::

    z_{k+1} = (1 - dt / T_I) z_k + dt * clip(eta_d - eta_hat, -e_max, e_max)      T_I = 200 s,
    e_max = (2 m, 2 m, 5 deg); feature = [R(psi_hat)^T z_xy, z_psi] / T_I          [m, m, rad]

(the feature is the leaky mean error over ~T_I: a set-point jump adds at most e_max, the clip keeps large jumps
from winding it up.) State per row: :data:`EXTENDED_STATE` ``[x_hat (15) | y_prev (3) | tau_prev (3) | w0 | z (3)]``
(extended; ``z`` only for extended_integral) or ``[ObsPipeline state | z (3)]`` (observer_integral), float64.

Timing: the one observer timing ("midpoint", :data:`dp_gym.estimators.nonlinear.TIMINGS`): ``observe(obs_k)``
advances the estimate ``t_{k-1} -> t_k`` with the force applied since (``tau_{k-1}``, stored by ``act``) and the
midpoint measurement ``(y_{k-1} + y_k) / 2`` held (:func:`dp_gym.estimators.passive_rows.passive_step_rows`), so
the features at ``t_k`` have used ``y_k``; ``act`` advances the integral and stores the clipped command. The
extended pipelines' state is :data:`EXTENDED_STATE`. Runs trained before this timing load with
``observer_timing="predictor_v0"`` and act as trained (``act`` advances the estimate over ``[t_k, t_{k+1}]`` with
``y_k`` held).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from baselines.rl.randomization import context, fix_valid
from dp_gym.envs.observation import split
from dp_gym.estimators import passive
from dp_gym.estimators.passive_rows import passive_constants, passive_step_rows
from dp_gym.layout import Layout
from dp_gym.policy import rotate_T, wrap

EXTENDED_VARIANTS = ("extended", "extended_integral", "observer_integral")
INTEGRAL_TIME = 200.0  # T_I [s]
INTEGRAL_CLIP = np.array([2.0, 2.0, math.radians(5.0)])  # e_max [m, m, rad]
INTEGRAL_DIM = 3
#: the extended pipelines' state per row (the integral only for ``extended_integral``)
EXTENDED_STATE = Layout("baselines.rl.features.extended_state", (
    *passive.STATE.fields,  # the passive observer's state: x_hat (15) and y_prev (3), midpoint timing
    ("tau_prev", 3),  # the force applied since the last observation [N, N, N m]
    ("w0", 1),  # the row's wave peak frequency [rad/s] (0: no wave filter)
    ("z", INTEGRAL_DIM),  # the integral of error (extended_integral)
))


def restart_rows(pipeline: Any, obs: np.ndarray, state: np.ndarray | None,
                 episode_start: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The pipeline interface's state rule, one place for every pipeline: ``(state, start)`` with ``state`` an
    (N, ``pipeline.state_size``) float64 copy whose starting rows (``start``: all rows when ``state`` is None,
    else ``episode_start``) are re-initialised by ``pipeline.initial_state`` from their observation."""
    n = obs.shape[0]
    if state is None:
        return pipeline.initial_state(obs), np.ones(n, bool)
    st = np.array(state, dtype=np.float64).reshape(n, pipeline.state_size)
    start = np.zeros(n, bool) if episode_start is None else np.asarray(episode_start, bool).reshape(n)
    if start.any():
        st[start] = pipeline.initial_state(obs[start])
    return st, start


def check_spec(spec: Any) -> None:
    """Refuse specs these variants cannot run (named)."""
    if spec.variant in EXTENDED_VARIANTS:
        if spec.n_stack != 1:
            raise ValueError(f"observation {spec.variant!r} needs n_stack 1 (the estimator is the memory), "
                             f"got {spec.n_stack}")
        if spec.features not in ("reference", "relative"):
            raise ValueError(f"observation {spec.variant!r} needs features 'reference' or 'relative', "
                             f"got {spec.features!r}")


def make_pipeline(spec: Any, vessel: Any, dt: float, base_pipeline: type, env_config: Any = None) -> Any:
    """The pipeline of an ``ObsSpec`` of one of :data:`EXTENDED_VARIANTS` for ``vessel`` (the policy's model) and
    ``dt``. ``base_pipeline``: the :class:`~baselines.rl.policy.ObsPipeline` class (passed in, so this module does
    not import ``policy``, which registers these variants); ``env_config`` supplies the default wave peak frequency
    of the extended observer (the context column of the observation overrides it)."""
    check_spec(spec)
    if spec.variant == "observer_integral":
        return IntegralObserverPipeline(spec, vessel, dt, base_pipeline)
    return ExtendedPipeline(spec, vessel, dt, base_pipeline, env_config, integral=spec.variant == "extended_integral")


def _error(obs: np.ndarray, eta_hat: np.ndarray) -> np.ndarray:
    """``eta_r - eta_hat`` (N, 3) in the earth frame, the heading wrapped [m, m, rad]."""
    e = split(obs, extra=True).eta_r - eta_hat
    e[:, 2] = wrap(e[:, 2])
    return e


def _integral_step(z: np.ndarray, obs: np.ndarray, eta_hat: np.ndarray, dt: float) -> np.ndarray:
    return (1.0 - dt / INTEGRAL_TIME) * z + dt * np.clip(_error(obs, eta_hat), -INTEGRAL_CLIP, INTEGRAL_CLIP)


def _integral_features(z: np.ndarray, psi_hat: np.ndarray) -> np.ndarray:
    return rotate_T(psi_hat, z) / INTEGRAL_TIME


class IntegralObserverPipeline:
    """``observer_integral``: the paper-observer pipeline plus integral-of-error features (module doc)."""

    def __init__(self, spec: Any, vessel: Any, dt: float, base_pipeline: type) -> None:
        self.spec = spec
        self.dt = float(dt)
        self.inner = base_pipeline(dataclasses.replace(spec, variant="observer"), vessel, dt)
        self.P = self.inner.state_size
        self.state_size = self.P + INTEGRAL_DIM
        self.feature_dim = self.inner.feature_dim + INTEGRAL_DIM

    def initial_state(self, obs: np.ndarray) -> np.ndarray:
        inner = self.inner.initial_state(obs)
        return np.concatenate([inner, np.zeros((inner.shape[0], INTEGRAL_DIM))], axis=1)

    def observe(self, obs: np.ndarray, state: np.ndarray | None,
                episode_start: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        st, start = restart_rows(self, obs, state, episode_start)
        feats, inner_new = self.inner.observe(obs, st[:, : self.P], start)
        st = np.concatenate([inner_new, st[:, self.P :]], axis=1)
        fi = _integral_features(st[:, self.P :], st[:, 2])  # x_hat = inner state[:, :6] (ObsPipeline layout)
        return np.concatenate([feats, fi.astype(np.float32)], axis=1), st

    def act(self, state: np.ndarray, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        st = np.array(state, dtype=np.float64)
        st[:, self.P :] = _integral_step(st[:, self.P :], obs, st[:, :3], self.dt)
        st[:, : self.P] = self.inner.act(st[:, : self.P], obs, actions)
        return st


class ExtendedPipeline:
    """``extended`` / ``extended_integral``: base features + the passive observer's estimate (module doc)."""

    EST = slice(0, passive.STATE.dim)  # the observer's state [x_hat, y_prev]
    X = slice(0, passive.STATE_DIM)
    TAU = EXTENDED_STATE.sl("tau_prev")
    W0 = EXTENDED_STATE.off("w0")
    Z = EXTENDED_STATE.sl("z")

    def __init__(self, spec: Any, vessel: Any, dt: float, base_pipeline: type, env_config: Any = None,
                 integral: bool = False) -> None:
        self.spec = spec
        self.vessel = vessel
        self.dt = float(dt)
        self.tau_max = np.asarray(vessel.tau_max, dtype=np.float64)
        self.integral = bool(integral)
        # base features: the first columns of the paper-observer pipeline's frame (stateless part)
        self.base = base_pipeline(dataclasses.replace(spec, variant="observer"), vessel, dt)
        self.measurement = base_pipeline.measurement
        self.base_dim = self.base.frame_dim - 6
        self.default_w0 = 0.0
        if env_config is not None and float(getattr(env_config, "wave_height", 0.0)) > 0:
            self.default_w0 = 2.0 * math.pi / float(env_config.wave_period)
        self._gains: dict[float, Any] = {}
        #: "midpoint" (the one timing), or "predictor_v0": runs trained before it (their run config has no
        #: observer_timing) act as trained, the estimate advanced in ``act`` with ``y_k`` held
        self.timing = getattr(spec, "observer_timing", "midpoint")
        self.state_size = EXTENDED_STATE.dim - (0 if self.integral else INTEGRAL_DIM)
        self.feature_dim = self.base_dim + 9 + (INTEGRAL_DIM if self.integral else 0)

    def gains(self, w0: float) -> Any:
        key = round(float(w0), 9)
        if key not in self._gains:
            cfg = passive.PassiveObserverConfig(w0=key if key > 0 else None)
            self._gains[key] = passive.passive_observer_gains(self.vessel, cfg, self.dt)
        return self._gains[key]

    def _context_w0(self, obs: np.ndarray) -> np.ndarray:
        w0 = context(obs, "w0")  # a randomised training env's context column; an evaluation env has none
        if w0 is not None:
            return w0.astype(np.float64)
        return np.full(obs.shape[0], self.default_w0)

    def initial_state(self, obs: np.ndarray) -> np.ndarray:
        """Rows at the measurement of ``obs``: ``eta_hat = y_prev = y``, the rest zero, the row's wave frequency."""
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        st = np.zeros((obs.shape[0], self.state_size))
        y = self.measurement(obs)
        st[:, self.X] = passive.initial_state(y)
        st[:, self.X.stop : self.EST.stop] = y
        st[:, self.W0] = self._context_w0(obs)
        return st

    def _advance(self, st: np.ndarray, y: np.ndarray, rows: np.ndarray, fix: np.ndarray) -> None:
        """The observer of ``rows`` advanced ``t_{k-1} -> t_k`` in place (midpoint timing), per wave filter; ``fix``
        (N,) bool: rows with a valid DGPS fix (the others dead-reckon in position)."""
        w0 = st[rows, self.W0]
        for w in np.unique(w0):
            sel = rows[w0 == w]
            g = self.gains(float(w))
            out = np.empty((sel.size, self.EST.stop))
            whole = sel.size == st.shape[0]  # every row, one wave filter (rows ascending): slices, no gathering
            pick = slice(None) if whole else sel
            passive_step_rows(np.ascontiguousarray(st[pick, self.EST]), np.ascontiguousarray(y[pick]),
                              np.ascontiguousarray(st[pick, self.TAU]), passive_constants(g), self.dt / g.substeps,
                              g.substeps, out, np.ascontiguousarray(fix[pick]))
            st[pick, self.EST] = out

    def observe(self, obs: np.ndarray, state: np.ndarray | None,
                episode_start: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        st, start = restart_rows(self, obs, state, episode_start)
        if self.timing == "midpoint" and state is not None and not start.all():  # starting rows: at y_k already
            self._advance(st, np.ascontiguousarray(self.measurement(obs), dtype=np.float64), np.flatnonzero(~start),
                          fix_valid(obs))
        base = self.base.step_features(obs)  # stateless: no observer initialisation per step
        eta_hat, nu_hat, b_hat = passive.split_state(st[:, self.X])
        ph = eta_hat[:, 2]
        est = np.empty((obs.shape[0], 9))
        est[:, 0:3] = rotate_T(ph, _error(obs, eta_hat))  # body-frame position error; heading error unrotated
        est[:, 3:6] = nu_hat
        est[:, 6:9] = rotate_T(ph, b_hat) / self.tau_max  # J^T(psi_hat) b_hat / tau_max
        parts = [base[:, : self.base_dim], est]
        if self.integral:
            parts.append(_integral_features(st[:, self.Z], ph))
        return np.concatenate(parts, axis=1).astype(np.float32), st

    def act(self, state: np.ndarray, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """After ``actions`` for ``obs``: the integral advanced with the estimate at ``t_k`` and the applied force
        (the clipped command) stored for the observer's next sample."""
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        st = np.array(state, dtype=np.float64)
        if self.integral:
            eta_hat, _, _ = passive.split_state(st[:, self.X])
            st[:, self.Z] = _integral_step(st[:, self.Z], obs, eta_hat, self.dt)
        st[:, self.TAU] = np.clip(np.asarray(actions, dtype=np.float64).reshape(-1, 3), -1.0, 1.0) * self.tau_max
        if self.timing != "midpoint":  # predictor_v0: over [t_k, t_{k+1}] with y_k held (midpoint of y_k, y_k)
            y = np.ascontiguousarray(self.measurement(obs), dtype=np.float64)
            st[:, self.X.stop : self.EST.stop] = y
            self._advance(st, y, np.arange(st.shape[0]), np.ones(st.shape[0], dtype=np.bool_))  # as trained (RL v1)
        return st


__all__ = ["EXTENDED_STATE", "EXTENDED_VARIANTS", "ExtendedPipeline", "IntegralObserverPipeline", "check_spec",
           "make_pipeline", "restart_rows"]
