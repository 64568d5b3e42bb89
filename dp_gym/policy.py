"""The policy contract of dp_gym and the helpers every policy shares.

* :class:`PolicyPredictor` — the protocol (Stable-Baselines3's): ``predict(observation, state=None,
  episode_start=None, deterministic=True) -> (actions, state)``, batched over N envs, every piece of
  memory carried in ``state`` (N, S) float64. :class:`BatchedPolicy` implements ``predict`` once
  (argument parsing, the single-observation case); a policy writes only :meth:`BatchedPolicy.act`.
* :func:`parse_predict_args` — the one parser of ``predict`` arguments; observations are decoded only
  through :mod:`dp_gym.envs.observation` (``split``, ``as_batch``), in the observation version the policy was
  built for (:attr:`BatchedPolicy.observation_version`, the env's ``observation_version`` read by
  :func:`observation_version`; never guessed from the array width).
* Angles: :func:`wrap` / :func:`wrap_scalar` (compiled) map to **(-pi, pi]** (the env's convention),
  :func:`unwrap_to` picks the branch nearest a reference.
* Rotations: :func:`rotate` (``J(psi) v``), :func:`rotate_T` (``J(psi)^T v``); the matrix is
  :func:`dp_gym.dynamics.rotation`.
* :func:`env_attr` — ``env.unwrapped.<name>`` for a gymnasium env or an SB3 VecEnv of dp_gym envs.

This module imports nothing from ``baselines`` (``baselines`` imports ``dp_gym``, never the reverse).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numba
import numpy as np

from dp_gym.dynamics import rotation
from dp_gym.envs.observation import VERSIONS, Observation, as_batch, get_version, split

ACT_DIM = 3
_TWO_PI = 2.0 * math.pi


# --- angles and rotations -----------------------------------------------------------------------


def wrap(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to (-pi, pi] [rad] (numpy, any shape)."""
    return np.pi - np.remainder(np.pi - np.asarray(a, dtype=np.float64), _TWO_PI)


@numba.njit(cache=True, inline="always", error_model="numpy")
def wrap_scalar(a: float) -> float:
    """:func:`wrap` for one float inside compiled code (the same formula). ``b % 2 pi`` is ``b`` itself for ``0 <= b <
    2 pi`` (Python's float modulo, exactly), so that case skips the modulo: the same bits, a few times faster."""
    b = math.pi - a
    if 0.0 <= b < _TWO_PI:
        return math.pi - b
    return math.pi - (b % _TWO_PI)


def unwrap_to(angle: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The branch of ``angle`` closest to ``reference`` [rad]: ``reference + wrap(angle - reference)``."""
    reference = np.asarray(reference, dtype=np.float64)
    return reference + wrap(np.asarray(angle, dtype=np.float64) - reference)


def rotate(psi: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``J(psi) v`` for a batch: psi (N,), v (N, 3) -> (N, 3) (body -> earth)."""
    c, s = np.cos(psi), np.sin(psi)
    out = np.empty_like(v)
    out[:, 0] = c * v[:, 0] - s * v[:, 1]
    out[:, 1] = s * v[:, 0] + c * v[:, 1]
    out[:, 2] = v[:, 2]
    return out


def rotate_T(psi: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``J(psi)^T v`` for a batch: psi (N,), v (N, 3) -> (N, 3) (earth -> body)."""
    c, s = np.cos(psi), np.sin(psi)
    out = np.empty_like(v)
    out[:, 0] = c * v[:, 0] + s * v[:, 1]
    out[:, 1] = -s * v[:, 0] + c * v[:, 1]
    out[:, 2] = v[:, 2]
    return out


# --- the contract -------------------------------------------------------------------------------


@runtime_checkable
class PolicyPredictor(Protocol):
    """What the benchmark runner, the speed benchmark and SB3's ``evaluate_policy`` call.

    Optional extras the runner uses when present: ``estimate(state) -> (eta_hat, nu_hat)`` and
    ``estimate_lead`` (0: the returned state estimates ``x(t_k)``; 1: ``x(t_{k+1})``).
    """

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray | None]: ...


@dataclass(frozen=True, eq=False)
class PredictArgs:
    """Parsed ``predict`` arguments (see :func:`parse_predict_args`)."""

    obs: np.ndarray  # (N, OBS_DIM [+ extra]) float64
    state: np.ndarray | None  # (N, S) float64 copy, None when the caller passed state=None
    start: np.ndarray  # (N,) bool: rows whose episode starts (all rows when state is None)
    single: bool  # one observation of shape (OBS_DIM,) was given
    extra: bool = False  # trailing columns were allowed
    deterministic: bool = True  # SB3's flag (only stochastic policies read it)
    version: str = "v0"  # observation version (dp_gym.envs.observation.VERSIONS), as the policy was built for

    @functools.cached_property
    def fields(self) -> Observation:
        """The decoded SI fields (y, eta_r, eta_r_dot, eta_r_ddot, extra; -v1: fix_age, fix_valid, tau_fb),
        computed on first use."""
        return split(self.obs, extra=self.extra, version=self.version)


def fix_mask(fields: Observation) -> np.ndarray:
    """(N,) bool: rows with a valid DGPS fix (all True for a ``-v0`` observation, which has no flag)."""
    if fields.fix_valid is None:
        return np.ones(fields.y.shape[0], dtype=np.bool_)
    return np.ascontiguousarray(fields.fix_valid, dtype=np.bool_)


def parse_predict_args(
    observation: np.ndarray,
    state: np.ndarray | None,
    episode_start: np.ndarray | None,
    state_size: int,
    *,
    extra: bool = False,
    version: str = "v0",
) -> PredictArgs:
    """Validate the SB3 ``predict`` arguments of a policy whose state has ``state_size`` columns.

    The observation follows the one shape rule of :func:`dp_gym.envs.observation.as_batch` for observation
    ``version`` (the env's, passed by the policy; ``extra``: accept trailing columns, e.g. an estimate appended
    by :class:`dp_gym.wrappers.ObserverWrapper`); non-finite entries are refused. ``state`` must be
    (N, state_size) (or (state_size,) for N = 1) and ``episode_start`` (N,). Errors name the argument and the
    expected shape.
    """
    get_version(version)
    obs = as_batch(observation, extra=extra, version=version)
    if not np.all(np.isfinite(obs)):
        raise ValueError("observation has non-finite entries")
    single = np.ndim(observation) == 1
    n = obs.shape[0]
    if state is None:
        return PredictArgs(obs, None, np.ones(n, dtype=bool), single, extra, version=version)
    st = np.array(state, dtype=np.float64)
    if st.ndim == 1 and n == 1:
        st = st[None, :]
    if st.shape != (n, state_size):
        raise ValueError(f"state must have shape ({n}, {state_size}), got {np.shape(state)}")
    if episode_start is None:
        start = np.zeros(n, dtype=bool)
    else:
        start = np.asarray(episode_start, dtype=bool).reshape(-1)
        if start.shape != (n,):
            raise ValueError(f"episode_start must have shape ({n},), got {np.shape(episode_start)}")
    return PredictArgs(obs, st, start, single, extra, version=version)


def observation_version(env: Any) -> str:
    """The observation version (a key of :data:`dp_gym.envs.observation.VERSIONS`) of a dp_gym env, a wrapper
    of one or an SB3 VecEnv of them (its ``observation_version``)."""
    v = env_attr(env, "observation_version")
    if v not in VERSIONS:
        raise ValueError(f"env observation_version must be one of {sorted(VERSIONS)}, got {v!r}")
    return str(v)


def check_action_space(cls: type, env: Any) -> None:
    """Refuse, naming both, an env whose action is not the policy's: the baselines emit ``tau / tau_max``
    (:data:`ACT_DIM` = 3 columns); an env with thruster-level actions (``actuation = "thrusters"``) takes one
    column per thrust and azimuth command. A policy class whose ``action_dim`` is ``None`` (a learned model,
    whose action space is its own) is not checked here."""
    dim = getattr(cls, "action_dim", None)
    space = getattr(env, "single_action_space", getattr(env, "action_space", None))  # a gymnasium VectorEnv: per env
    shape = getattr(space, "shape", None)
    if dim is None or shape is None or tuple(shape) == (dim,):
        return
    actuation = getattr(env_attr(env, "config"), "actuation", "?")
    raise ValueError(
        f"{cls.__name__} emits generalized-force actions of shape ({dim},) (tau / tau_max); this env's action "
        f"space has shape {tuple(shape)} (actuation = {actuation!r}). Use the env's 'generalized' or 'allocated' "
        f"twin (e.g. dp_gym/OSVStationKeeping-v2 for dp_gym/OSVThrusterStationKeeping-v2, the same vessel with "
        f"the thrust allocation in the env), or allocate outside the env with dp_gym.allocation.allocate_step."
    )


def _binding_from_env(build: Any) -> Any:
    """``from_env`` that also sets the built policy's :attr:`BatchedPolicy.observation_version` to the env's."""

    @functools.wraps(build)
    def from_env(cls: type, env: Any, *args: Any, **kwargs: Any) -> Any:
        check_action_space(cls, env)
        policy = build(cls, env, *args, **kwargs)
        if isinstance(policy, BatchedPolicy):
            policy.observation_version = observation_version(env)
        return policy

    from_env.binds_observation_version = True  # type: ignore[attr-defined]
    return from_env


class BatchedPolicy:
    """Base of the dp_gym baselines: SB3's ``predict`` written once.

    Subclasses set :attr:`state_size` and implement :meth:`act`; ``accepts_extra`` lets a policy take
    observations with trailing columns (they are ignored by the decoding). :attr:`observation_version` is the
    layout ``predict`` decodes: a subclass's ``from_env(env, ...)`` sets it to the env's (the base class wraps
    every ``from_env`` a subclass defines, so that no policy module repeats it); a policy built directly
    decodes ``"v0"`` unless its ``observation_version`` is set.
    """

    state_size: int = 0
    accepts_extra: bool = False
    action_dim: int | None = ACT_DIM  # columns of the action ``act`` returns; None: the policy's own (a model)
    observation_version: str = "v0"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        own = cls.__dict__.get("from_env")
        if isinstance(own, classmethod) and not getattr(own.__func__, "binds_observation_version", False):
            cls.from_env = classmethod(_binding_from_env(own.__func__))  # type: ignore[attr-defined]

    def act(self, args: PredictArgs) -> tuple[np.ndarray, np.ndarray]:
        """Actions (N, 3) float32 in [-1, 1] and the next state (N, state_size) for parsed arguments."""
        raise NotImplementedError

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """SB3's ``predict``: actions (N, 3) float32 in [-1, 1] (or (3,) for one observation) and the next
        state (N, state_size). ``deterministic`` reaches :meth:`act` in ``args`` (the classical baselines ignore it)."""
        args = parse_predict_args(observation, state, episode_start, self.state_size, extra=self.accepts_extra,
                                  version=self.observation_version)
        args = dataclasses.replace(args, deterministic=bool(deterministic))
        actions, new_state = self.act(args)
        return (actions[0] if args.single else actions), new_state


def env_attr(env: Any, name: str) -> Any:
    """``env.unwrapped.<name>`` for a gymnasium env, or the first sub-env's attribute for an SB3 VecEnv."""
    base = getattr(env, "unwrapped", env)
    if hasattr(base, name):
        return getattr(base, name)
    if hasattr(env, "get_attr"):
        return env.get_attr(name)[0]
    raise AttributeError(f"env has no attribute {name!r} (expected a dp_gym env)")


__all__ = [
    "fix_mask",
    "ACT_DIM",
    "BatchedPolicy",
    "check_action_space",
    "PolicyPredictor",
    "PredictArgs",
    "env_attr",
    "observation_version",
    "parse_predict_args",
    "rotate",
    "rotate_T",
    "rotation",
    "unwrap_to",
    "wrap",
    "wrap_scalar",
]
