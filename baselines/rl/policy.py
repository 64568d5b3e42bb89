"""Learned policies: the observation pipeline shared by training and inference, and :class:`SB3Policy`.

Observation variants (``observation`` in the training config), all computed from the env's raw 14-dim
observation (docs/design.md) by :class:`ObsPipeline`, identically at training time (:class:`PipelineVecEnv`,
a ``VecEnvWrapper``) and at inference (:class:`SB3Policy`):

``raw_stack``      per-step features of the raw noisy measurement, the last ``n_stack`` frames (every
                   ``stack_stride``-th step) stacked, newest first.
``raw_recurrent``  per-step features of the raw measurement only; meant for RecurrentPPO (LSTM memory).
``observer``       per-step features plus the paper's nonlinear observer (10)-(11) estimate (eta_hat, nu_hat),
                   run on the measurement and the applied thrust: body-frame position error and heading
                   error of eta_hat, and nu_hat (body frame). Optionally stacked too.
``extended``, ``extended_integral``, ``observer_integral``: the extended (bias-estimating, wave-filtering)
                   observer's estimate and integral-of-error features, :mod:`baselines.rl.features`.

Per-step features (``features``):

``relative`` (default) ``[e_x, e_y, e_psi, cos psi_m, sin psi_m, R^T p_r_dot, psi_r_dot, R^T p_r_ddot, psi_r_ddot]``
                   with ``(e_x, e_y) = R(psi_m)^T (p_r - p_m)`` the body-frame position error [m], ``e_psi`` the
                   wrapped heading error [rad]; translation invariant (the raw observation is in absolute earth
                   coordinates, which a network generalises badly across set-points).
``raw``            the 14 raw entries unchanged.
``reference``      only the reference part of ``relative`` (``cos psi_r, sin psi_r`` and the body-frame reference
                   rates / accelerations, 8 entries): with ``observation: observer`` the policy then sees no raw
                   noisy measurement at all, only the observer's (filtered) errors and velocities.

Policy state (the ``state`` of ``predict``), one row per env, a named layout per pipeline
(:attr:`ObsPipeline.STATE`: ``observer`` (9, the layout of :class:`dp_gym.estimators.NonlinearObserver`), ``tau_prev``
(3), ``frames`` (L * F); without an observer only ``frames``), then :class:`SB3Policy`'s ``lstm`` (2 * layers *
hidden; :attr:`SB3Policy.STATE`) (float64). ``episode_start`` (or ``state=None``)
re-initialises a row from the current observation: ``eta_hat = y``, ``nu_hat = 0``, the frame buffer filled with
the first frame and the LSTM state zeroed.

The observer is :class:`dp_gym.estimators.NonlinearObserver` with the design of ``configs/reference_paper.toml``
(the same compiled equations and gains as :class:`baselines.reference.ReferencePolicy` and
:class:`dp_gym.wrappers.ObserverWrapper`), run on the measurement and the applied (clipped) thrust, with the
one sample timing of those (``observer_timing = "midpoint"``: the features at ``t_k`` include ``y_k``). Runs
trained before that convention used the one-step predictor form (the estimate at ``t_k`` from ``y_0..y_{k-1}``);
their run config has no ``observer_timing`` and they load as ``"predictor_v0"``, acting as trained.
"""

from __future__ import annotations

import copy
import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.reference import load_config
from baselines.rl.algos import ALGOS
from baselines.rl.features import EXTENDED_VARIANTS, check_spec, restart_rows
from baselines.rl.features import make_pipeline as _make_variant_pipeline
from baselines.rl.residual import ResidualPipeline, check_residual
from dp_gym.envs.config import DPEnvConfig
from dp_gym.envs.observation import OBS_DIM, SLICES, as_batch, split
from dp_gym.estimators import Estimator
from dp_gym.estimators.nonlinear import TIMINGS, NonlinearObserver
from dp_gym.layout import Layout
from dp_gym.policy import BatchedPolicy, PredictArgs, rotate_T, wrap

VARIANTS = ("raw_stack", "raw_recurrent", "observer", *EXTENDED_VARIANTS)  # the last ones: baselines.rl.features
FEATURES = ("relative", "raw", "reference")
RUN_CONFIG_FILE = "config.json"
MODEL_FILE = "model.zip"
VECNORM_FILE = "vecnormalize.pkl"


@dataclass(frozen=True)
class ObsSpec:
    """Observation variant (see module doc)."""

    variant: str = "observer"
    features: str = "relative"
    n_stack: int = 1
    stack_stride: int = 1
    observer_timing: str = "midpoint"
    residual: str = "none"
    residual_scale: float = 0.3

    def __post_init__(self) -> None:
        check_residual(self.residual, self.residual_scale)
        object.__setattr__(self, "residual_scale", float(self.residual_scale))
        if self.observer_timing not in TIMINGS:
            raise ValueError(f"observer_timing must be one of {list(TIMINGS)}, got {self.observer_timing!r}")
        if self.variant not in VARIANTS:
            raise ValueError(f"observation must be one of {list(VARIANTS)}, got {self.variant!r}")
        if self.features not in FEATURES:
            raise ValueError(f"features must be one of {list(FEATURES)}, got {self.features!r}")
        if self.features == "reference" and self.variant not in ("observer", *EXTENDED_VARIANTS):
            raise ValueError("features 'reference' (no measurement) needs an observer observation "
                             f"({['observer', *EXTENDED_VARIANTS]})")
        for name in ("n_stack", "stack_stride"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        check_spec(self)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class ObsPipeline:
    """Batched, stateful map from raw observations to policy features (see module doc)."""

    def __init__(self, spec: ObsSpec, vessel: Any, dt: float, observer_config: Any = None) -> None:
        self.spec = spec
        self.vessel = vessel
        self.dt = float(dt)
        self.tau_max = np.asarray(vessel.tau_max, dtype=np.float64)
        self.frame_dim = {"relative": 11, "raw": OBS_DIM, "reference": 8}[spec.features]
        self.use_observer = spec.variant == "observer"
        self.observer: Estimator | None = None
        if self.use_observer:
            if observer_config is None:
                rcfg = load_config()
                observer_config = rcfg.observer
                if not vessel.course_stable and observer_config.resolved_design(vessel) == "paper":
                    observer_config = dataclasses.replace(observer_config, design=rcfg.course_unstable_observer)
            nonlinear = NonlinearObserver(vessel, observer_config, self.dt, timing=spec.observer_timing)
            self.observer, self.gains = nonlinear, nonlinear.gains
            self.frame_dim += 6
        self.buf_len = (spec.n_stack - 1) * spec.stack_stride + 1
        frames = self.buf_len * self.frame_dim
        blocks = (("observer", self.observer.state_size), ("tau_prev", 3)) if self.observer is not None else ()
        self.STATE = Layout(f"baselines.rl.pipeline.state[{'observer' if blocks else 'raw'},{frames}]",
                            (*blocks, ("frames", frames)))
        self.x_dim = self.STATE.off("frames")  # the columns before the frame buffer
        self.state_size = self.STATE.dim
        self.feature_dim = spec.n_stack * self.frame_dim

    # --- features ------------------------------------------------------------------------------
    def _frame(self, obs: np.ndarray, x_hat: np.ndarray | None) -> np.ndarray:
        f = split(obs, extra=True)
        if self.spec.features == "raw":
            base = as_batch(obs, extra=True)[:, :OBS_DIM]
        else:
            psi = f.y[:, 2]
            c, s = np.cos(psi), np.sin(psi)
            base = np.empty((obs.shape[0], 11))
            base[:, 0:3] = rotate_T(psi, f.eta_r - f.y)  # body-frame position error (heading replaced below)
            base[:, 2] = wrap(f.eta_r[:, 2] - psi)
            base[:, 3] = c
            base[:, 4] = s
            base[:, 5:8] = rotate_T(psi, f.eta_r_dot)
            base[:, 8:11] = rotate_T(psi, f.eta_r_ddot)
        if self.spec.features == "reference":
            base = np.concatenate([obs[:, SLICES["eta_r_cs"]].astype(np.float64), base[:, 5:]], axis=1)
        if x_hat is None:
            return base
        ph = x_hat[:, 2]
        est = np.empty((obs.shape[0], 6))
        est[:, 0:3] = rotate_T(ph, f.eta_r - x_hat[:, 0:3])
        est[:, 2] = wrap(f.eta_r[:, 2] - ph)
        est[:, 3:] = x_hat[:, 3:6]
        return np.concatenate([base, est], axis=1)

    def step_features(self, obs: np.ndarray) -> np.ndarray:
        """The per-step features (``features``) of raw observations, without the estimate or the stack
        (N, frame_dim - 6 with an observer) float64: stateless."""
        return self._frame(as_batch(obs, extra=True), None)

    @staticmethod
    def measurement(obs: np.ndarray) -> np.ndarray:
        return split(obs, extra=True).y

    def initial_state(self, obs: np.ndarray) -> np.ndarray:
        obs = as_batch(obs, extra=True)
        st = np.zeros((obs.shape[0], self.state_size))
        x_hat = None
        if self.observer is not None:
            st[:, self.STATE.sl("observer")] = self.observer.initial_state(self.measurement(obs))
            x_hat = self._x_hat(st)
        frame = self._frame(obs, x_hat)
        st[:, self.STATE.sl("frames")] = np.tile(frame, (1, self.buf_len))
        return st

    def _x_hat(self, st: np.ndarray) -> np.ndarray:
        """``[eta_hat, nu_hat]`` (N, 6) of the observer block of pipeline states ``st``."""
        eta_hat, nu_hat = NonlinearObserver.estimate(st[:, self.STATE.sl("observer")])
        return np.concatenate([eta_hat, nu_hat], axis=1)

    def observe(
        self, obs: np.ndarray, state: np.ndarray | None, episode_start: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Features (N, feature_dim) float32 for observations ``obs`` (N, >=14) and the updated state (the
        observer advanced to the sample of ``obs`` with the thrust recorded by :meth:`act`)."""
        obs = as_batch(obs, extra=True)
        n = obs.shape[0]
        st, start = restart_rows(self, obs, state, episode_start)
        keep = ~start
        if keep.any():
            x_hat = None
            if self.observer is not None:
                ob, tp = self.STATE.sl("observer"), self.STATE.sl("tau_prev")
                st[keep, ob] = self.observer.step(st[keep, ob], self.measurement(obs[keep]), st[keep, tp])
                x_hat = self._x_hat(st[keep])
            frame = self._frame(obs[keep], x_hat)
            F = self.frame_dim
            buf = st[keep, self.STATE.sl("frames")]
            if self.buf_len > 1:
                buf[:, F:] = buf[:, :-F].copy()
            buf[:, :F] = frame
            st[keep, self.STATE.sl("frames")] = buf
        F, k = self.frame_dim, self.spec.stack_stride
        buf = st[:, self.STATE.sl("frames")].reshape(n, self.buf_len, F)
        feats = buf[:, ::k].reshape(n, -1)
        return feats.astype(np.float32), st

    def act(self, state: np.ndarray, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Record the applied thrust ``clip(actions, -1, 1) * tau_max`` for the observer's next sample
        (``obs`` is accepted for the callers' convenience and not used)."""
        del obs
        if self.observer is None:
            return state
        st = np.array(state, dtype=np.float64)
        a = np.clip(np.asarray(actions, dtype=np.float64).reshape(-1, 3), -1.0, 1.0)
        st[:, self.STATE.sl("tau_prev")] = a * self.tau_max
        return st


def command(pipeline: Any, state: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The action applied to the env for the network's ``actions`` (N, 3): the pipeline's ``command`` (a
    residual pipeline adds its base controller's action), else ``clip(actions, -1, 1)``; float32."""
    if hasattr(pipeline, "command"):
        return pipeline.command(state, actions)
    return np.clip(np.asarray(actions, dtype=np.float32).reshape(-1, 3), -1.0, 1.0)


def make_pipeline(spec: ObsSpec, vessel: Any, dt: float, env_config: Any = None) -> Any:
    """The pipeline of ``spec`` (:class:`ObsPipeline`, or one of :mod:`baselines.rl.features`); ``env_config``: the
    env's config (the extended observer's wave filter reads its wave period; a residual base its reference type)."""
    if spec.residual != "none":
        inner = make_pipeline(dataclasses.replace(spec, residual="none"), vessel, dt, env_config)
        return ResidualPipeline(inner, vessel, dt, spec.residual_scale, env_config, base=spec.residual)
    if spec.variant in EXTENDED_VARIANTS:
        return _make_variant_pipeline(spec, vessel, dt, ObsPipeline, env_config)
    return ObsPipeline(spec, vessel, dt)


# --- training-time wrapper ---------------------------------------------------------------------


def _vec_env_wrapper_base() -> type:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    return VecEnvWrapper


class PipelineVecEnv(_vec_env_wrapper_base()):  # type: ignore[misc]
    """SB3 ``VecEnvWrapper`` applying an :class:`ObsPipeline` (``terminal_observation`` transformed too)."""

    def __init__(self, venv: Any, pipeline: ObsPipeline, action_rate_penalty: float = 0.0) -> None:
        from gymnasium import spaces

        self.pipeline = pipeline
        self.action_rate_penalty = float(action_rate_penalty)
        self._last_action = np.zeros((venv.num_envs, 3))
        self._action_rate = np.zeros(venv.num_envs)
        space = spaces.Box(-np.inf, np.inf, shape=(pipeline.feature_dim,), dtype=np.float32)
        super().__init__(venv, observation_space=space)
        self._state: np.ndarray | None = None
        self._raw: np.ndarray | None = None

    @property
    def raw_obs(self) -> np.ndarray:
        """The inner env's last observation (N, obs_dim), before the pipeline."""
        if self._raw is None:
            raise RuntimeError("reset the env first")
        return self._raw

    def reset(self) -> np.ndarray:
        raw = self.venv.reset()
        feats, self._state = self.pipeline.observe(raw, None)
        self._raw = raw
        self._last_action[:] = 0.0
        return feats

    def step_async(self, actions: np.ndarray) -> None:
        assert self._state is not None and self._raw is not None
        applied = command(self.pipeline, self._state, actions)
        self._state = self.pipeline.act(self._state, self._raw, actions)
        if self.action_rate_penalty:  # on the applied action (what the benchmark's variation term charges)
            a = applied.astype(np.float64)
            self._action_rate = np.abs(a - self._last_action).sum(axis=1)
            self._last_action = a
        self.venv.step_async(applied)

    def step_wait(self):
        raw, rew, dones, infos = self.venv.step_wait()
        assert self._state is not None
        if self.action_rate_penalty:  # training-only shaping: - c * sum_i |a_i(k) - a_i(k-1)|
            rew = (rew - self.action_rate_penalty * self._action_rate).astype(np.float32)
            self._last_action[dones] = 0.0
        if dones.any():
            for i in np.flatnonzero(dones):
                term = infos[i].get("terminal_observation")
                if term is not None:
                    f, _ = self.pipeline.observe(term[None], self._state[i : i + 1])
                    infos[i]["terminal_observation"] = f[0]
        feats, self._state = self.pipeline.observe(raw, self._state, dones)
        self._raw = raw
        return feats, rew, dones, infos


# --- inference --------------------------------------------------------------------------------


def spec_from_hyperparams(hp: Mapping[str, Any]) -> ObsSpec:
    """The observation / residual spec of a resolved recipe (the one place a recipe's keys become an ObsSpec)."""
    return ObsSpec(hp["observation"], hp["features"], hp["n_stack"], hp["stack_stride"],
                   residual=hp.get("residual", "none"), residual_scale=hp.get("residual_scale", 0.3))


def spec_from_run_config(cfg: dict[str, Any]) -> ObsSpec:
    """The observation variant of a run config. Runs from before the observer-timing convention carry no
    ``observer_timing``: they were trained with the one-step predictor form and load as ``"predictor_v0"``."""
    return ObsSpec(**{"observer_timing": "predictor_v0", **cfg["observation"]})


def read_run_config(path: str | Path) -> tuple[Path, dict[str, Any]]:
    """``(run_dir, resolved config)`` of a run folder (or of its ``model.zip``)."""
    p = Path(path)
    run_dir = p.parent if p.suffix == ".zip" else p
    cfg_path = run_dir / RUN_CONFIG_FILE
    if not cfg_path.exists():
        raise FileNotFoundError(f"{cfg_path} not found: {path} is not a dp-gym train run folder")
    return run_dir, json.loads(cfg_path.read_text())


class SB3Policy(BatchedPolicy):
    """A trained run as a dp_gym policy with SB3's ``predict`` on the env's raw 14-dim observation.

    Loads the run folder: the model (``model.zip``, or ``best_model.zip`` with ``which="best"``), the
    ``VecNormalize`` statistics and the observation variant; carries the pipeline state (observer, frame buffer)
    and the LSTM state (RecurrentPPO) in ``state`` (N, S) float64.
    """

    action_dim = None  # the model's own action space (checked against the env by the run's config)

    def __init__(self, run_dir: str | Path, vessel: Any, dt: float, which: str = "final", device: str = "cpu",
                 env_config: Any = None) -> None:
        import pickle

        if which not in ("final", "best"):
            raise ValueError(f"which must be 'final' or 'best', got {which!r}")
        self.run_dir, self.run_config = read_run_config(run_dir)
        cfg = self.run_config
        model_file, vn = self.run_dir / MODEL_FILE, self.run_dir / VECNORM_FILE
        if which == "best" and (self.run_dir / "best_model.zip").exists():
            model_file, vn = self.run_dir / "best_model.zip", self.run_dir / "best_vecnormalize.pkl"
        model = ALGOS[cfg["algo"]]().load(str(model_file), device=device)
        norm = None
        if vn.exists():
            with vn.open("rb") as f:
                norm = pickle.load(f)
        self._setup(model, cfg["algo"], spec_from_run_config(cfg), vessel, dt, norm, env_config)

    @classmethod
    def from_model(
        cls, model: Any, algo: str, spec: ObsSpec, vessel: Any, dt: float, vecnormalize: Any = None,
        env_config: Any = None,
    ) -> SB3Policy:
        """Wrap an in-memory model (used for evaluation during training); ``vecnormalize``: its statistics."""
        self = cls.__new__(cls)
        self.run_dir, self.run_config = None, None
        self._setup(model, algo, spec, vessel, dt, vecnormalize, env_config)
        return self

    def _setup(self, model: Any, algo: str, spec: ObsSpec, vessel: Any, dt: float, norm: Any,
               env_config: Any = None) -> None:
        import torch

        # a forward pass over a few rows is fastest on one thread; parallel runs come from processes (the
        # benchmark's workers, Ray tasks), and several processes each using every core oversubscribe them (10x
        # slower here with two workers)
        torch.set_num_threads(1)
        self.model, self.algo, self.spec = model, algo, spec
        self.pipeline = make_pipeline(spec, vessel, dt, env_config)
        self.obs_rms = None
        self.clip_obs, self.epsilon = 10.0, 1e-8
        if norm is not None:
            if getattr(norm, "norm_obs", True):
                self.obs_rms = copy.deepcopy(norm.obs_rms)
            self.clip_obs, self.epsilon = float(norm.clip_obs), float(norm.epsilon)
        self.recurrent = algo == "recurrentppo"
        if self.recurrent:
            lstm = model.policy.lstm_actor
            self.lstm_layers, self.lstm_hidden = int(lstm.num_layers), int(lstm.hidden_size)
            self.lstm_size = 2 * self.lstm_layers * self.lstm_hidden
        else:
            self.lstm_size = 0
        P = int(self.pipeline.state_size)
        self.STATE = Layout(f"baselines.rl.sb3policy.state[{P},{self.lstm_size}]",
                            (("pipeline", P), *((("lstm", self.lstm_size),) if self.lstm_size else ())))

    @classmethod
    def from_path(cls, path: str | Path, env: Any = None, **kwargs: Any) -> SB3Policy:
        """Load a run folder; the vessel and ``dt`` come from ``env`` or else from the run's env config."""
        if env is not None:
            return cls.from_env(env, path=path, **kwargs)
        _, cfg = read_run_config(path)
        ecfg = DPEnvConfig.from_dict(cfg["env_config"])
        vessel = kwargs.pop("vessel", None) or ecfg.vessel
        return cls(path, vessel, ecfg.dt, env_config=ecfg, **kwargs)

    @classmethod
    def from_env(cls, env: Any, path: str | Path | None = None, vessel: Any = None, **kwargs: Any) -> SB3Policy:
        """Load ``path`` for ``env`` (its vessel and ``dt``; ``vessel`` overrides the observer's model)."""
        if path is None:
            raise ValueError("SB3Policy.from_env needs path= (a dp-gym train run folder)")
        base = getattr(env, "unwrapped", env)
        get = (lambda n: getattr(base, n)) if hasattr(base, "vessel") else (lambda n: env.get_attr(n)[0])
        return cls(path, vessel if vessel is not None else get("vessel"), float(get("dt")),
                   env_config=getattr(base, "config", None), **kwargs)

    accepts_extra = True

    @property
    def state_size(self) -> int:  # type: ignore[override]
        return self.STATE.dim

    def normalize(self, feats: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return feats
        z = (feats - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon)
        return np.clip(z, -self.clip_obs, self.clip_obs).astype(np.float32)

    def act(self, args: PredictArgs) -> tuple[np.ndarray, np.ndarray]:
        obs, start = args.obs, args.start
        n = obs.shape[0]
        st = np.zeros((n, self.state_size)) if args.state is None else args.state
        feats, pst = self.pipeline.observe(obs, None if args.state is None else st[:, self.STATE.sl("pipeline")], start)
        x = self.normalize(feats)
        if self.recurrent:
            L, H = self.lstm_layers, self.lstm_hidden
            lstm = st[:, self.STATE.sl("lstm")].reshape(n, 2, L, H)
            lstm[start] = 0.0
            hc = (np.ascontiguousarray(lstm[:, 0].transpose(1, 0, 2)).astype(np.float32),
                  np.ascontiguousarray(lstm[:, 1].transpose(1, 0, 2)).astype(np.float32))
            actions, (h, c) = self.model.predict(x, state=hc, episode_start=start, deterministic=args.deterministic)
            new_lstm = np.stack([np.asarray(h).transpose(1, 0, 2), np.asarray(c).transpose(1, 0, 2)], axis=1)
        else:
            actions, _ = self.model.predict(x, deterministic=args.deterministic)
            new_lstm = np.zeros((n, 0))
        actions = np.clip(np.asarray(actions, dtype=np.float32).reshape(n, 3), -1.0, 1.0)
        applied = command(self.pipeline, pst, actions)
        pst = self.pipeline.act(pst, obs, actions)
        new_state = np.concatenate([pst, new_lstm.reshape(n, -1).astype(np.float64)], axis=1)
        return applied, new_state


def load_policy(path: str, env: Any, **kwargs: Any) -> SB3Policy:
    """Benchmark runner loader for ``"sb3:PATH"`` (PATH: a run folder or its ``model.zip``; ``PATH@best``
    picks ``best_model.zip``)."""
    if path.endswith("@best"):
        path, kwargs = path[: -len("@best")], {**kwargs, "which": "best"}
    return SB3Policy.from_env(env, path=path, **kwargs)


__all__ = ["FEATURES", "VARIANTS", "ObsPipeline", "ObsSpec", "PipelineVecEnv", "SB3Policy", "command", "load_policy",
           "make_pipeline", "read_run_config", "spec_from_hyperparams", "spec_from_run_config"]
