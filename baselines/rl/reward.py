"""The RL reward ``benchmark_v2``: minus the per-step terms of the ``dp-bench-v2`` episode cost, scaled for learning.

The v2 cost of an episode (:class:`~dp_gym.benchmark.stats.CostWeightsV2`, scored phase ``t >= startup``) is

    J = pos_rms / p_ref + heading_rms / psi_ref + w_fuel fuel + w_rate thrust_rate + w_reversal reversals_per_min

built from integrals over the scored phase of duration ``D``: ``S_p = int e_p^2 dt`` and ``S_psi = int e_psi^2 dt``
(trapezoidal, :func:`~dp_gym.benchmark.metrics.error_step_terms`) and the sums of the commanded-thrust terms
(:func:`~dp_gym.benchmark.metrics.command_step_terms`, normalised by
:func:`~dp_gym.benchmark.metrics.command_metrics`). Each of them is a sum over the control intervals; the weights
are read from :func:`~dp_gym.benchmark.stats.cost_terms` (each term is linear in its metric). One implementation:
the episode metric and this reward call the same functions.

Two per-step forms (``reward_kwargs: {form: ...}``):

* ``increment`` (default): ``r_k = -scale (J_k - J_{k-1})`` with ``J_k`` the *running cost*, the cost formula on
  the integrals accumulated up to step ``k`` over the full scored duration ``D`` (``pos_rms_k = sqrt(S_p,k / D)``).
  The rewards of a full episode telescope: ``sum_k r_k = -scale J`` exactly (tested against the benchmark's own
  cost of a recorded episode). The RMS terms make it history-dependent (an error costs less once the running
  RMS is large), which the benchmark's cost is too.
* ``squared``: the RMS terms replaced by their squares (``S_p / (D p_ref^2)``, a Markov per-step cost
  ``e_p^2 dt / (D p_ref^2)``); the fuel and wear terms as above. Its sum is ``-scale J_sq`` with
  ``J_sq = (pos_rms / p_ref)^2 + (heading_rms / psi_ref)^2 + ...``: a monotone proxy, not the cost itself.
* ``log``: the running cost of ``increment`` through the score's logarithm,
  ``r_k = -scale (log2(J0 + C_k) - log2(J0 + C_{k-1}))`` with ``C_k = J_k`` plus any loss-of-position charge so
  far and ``J0 = log_offset``; the rewards of an episode telescope to ``-scale log2(1 + C / J0)``. The v2 score of
  an episode is ``100 + 100 log2(J_ref / J)`` (:func:`~dp_gym.benchmark.stats.paired_scores`), so with
  ``J0 -> 0`` and ``scale = 100`` the return is the episode's score up to the policy-independent
  ``100 + 100 log2(J_ref J0)``: a relative cut in cost is worth the same in a calm episode (J ~ 1) as in a rough
  one (J ~ 2-5), where ``increment`` weighs the absolute cut. ``J0 > 0`` keeps the first scored steps (``C_k``
  near 0) from dominating the episode: a step's weight is ``1 / (J0 + C_k)``. Monotone in ``C``, so every property
  of the loss-of-position charges below holds for it too.

A *loss of position* (the first step with ``e_p > watch_radius`` or ``|e_psi| > heading_alarm``, or a non-finite
error: a failed episode in the benchmark, the worst score) is charged once per episode, in units of ``J``, by
``lop_charge``:

* ``floor`` (default): ``lop_cost + max(B - J_k, 0) + B r_k``, with ``B`` = :func:`hold_cost_bound` (the costliest
  episode that holds station: inside the watch circle and the heading alarm the whole scored phase, full power,
  the largest thrust rate and a reversal every step; 41 J at the v2 suite's settings and ``dt = 0.1`` s), ``J_k``
  the running cost so far and ``r_k`` the share of the episode still to come (the start-up included, so that a
  policy that loses position before the start-up, where nothing else is charged, still gains by holding longer).
  Every episode that loses position then costs more than every episode that holds (at least ``lop_cost + B``), as
  in the benchmark, where a failed episode scores the floor whenever it fails; and of two that lose it, the one
  that held longer costs less (the ``B r_k`` term), so surviving longer is never penalised. Nothing is charged
  after the loss (the episode's cost is settled, as a failed episode's score is whatever follows), so driving on
  to the env's wider termination radius gains nothing.
* ``once``: ``lop_cost`` alone (the first v3 runs). Losing position early is then cheaper than holding badly:
  nothing else is charged before the start-up and the env's wider termination radius ends the episode. Pure PPO
  found that exploit with 10 J (every training episode of ``ppo_v3_pure`` seed 3 driven off within 45 s after
  1.5 M env steps), and again with 50 J (seed 5), because any episode that lost position later cost 50 J plus
  its running cost up to then.

Nothing is charged before ``startup`` (the benchmark does not score the start-up), except a loss of position
(checked from the first step on; the reset sample itself, up to 2 m / 5 deg off in the v2 suite, is not checked).

:class:`BenchmarkRewardVecEnv` applies it to the SB3 adapter :class:`~dp_gym.sb3.DPSB3VecEnv` (it must wrap the
adapter directly: the actions it sees are the env's, i.e. the commanded thrust after any residual composition).
It reads the true errors from the native vector env's *batched* info (no per-env dicts) and the commanded thrust
from the actions, with the benchmark's own conversion (generalised forces, or the env's allocation).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numba
import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

from dp_gym.actuators import allocate, thrusters_for
from dp_gym.benchmark import metrics as M
from dp_gym.benchmark.episodes import _commanded_thrust
from dp_gym.benchmark.scenarios import V2_HEADING_ALARM, V2_STARTUP, V2_WATCH_RADIUS
from dp_gym.benchmark.stats import CostWeightsV2, cost_terms
from dp_gym.sb3 import DPSB3VecEnv

REWARDS: dict[str, str] = {
    "env": "the env's own reward (bounded position / heading terms and a thrust term; dp_gym.envs)",
    "benchmark_v2": "minus the per-step terms of the dp-bench-v2 cost, scaled (baselines.rl.reward)",
}
"""The recipe key ``reward``: its values and what they mean."""
FORMS = ("increment", "squared", "log")
LOP_CHARGES = ("floor", "once")

_METRICS = ("pos_rms", "heading_rms", "fuel", "thrust_rate", "reversals_per_min")


def term_factors(weights: CostWeightsV2) -> np.ndarray:
    """The factor of each metric of :data:`_METRICS` in ``J``, read from :func:`cost_terms` (linear in each)."""
    terms = cost_terms(dict.fromkeys(_METRICS, 1.0), weights)
    return np.array([terms["position"], terms["heading"], terms["fuel"], terms["rate"], terms["reversals"]])


@dataclass(frozen=True)
class BenchmarkReward:
    """Settings of the ``benchmark_v2`` reward (recipe key ``reward_kwargs``)."""

    weights: CostWeightsV2 = field(default_factory=CostWeightsV2)
    """the cost weights (``reward_kwargs: {weights: {w_fuel: 3.0, ...}}``); the benchmark's by default"""
    startup: float = V2_STARTUP
    """start of the scored phase [s] (the v2 suite's)"""
    watch_radius: float = V2_WATCH_RADIUS
    """loss-of-position radius [m] (the v2 suite's default)"""
    heading_alarm: float = V2_HEADING_ALARM
    """loss-of-position heading error [rad]"""
    lop_cost: float = 50.0
    """the constant part of the loss-of-position charge [units of J] (module doc, ``lop_charge``)"""
    lop_charge: str = "floor"
    """``floor`` (every loss of position costs more than any holding episode; module doc) or ``once``"""
    scale: float = 100.0
    """reward = -scale x cost (a reference-like episode, J ~ 1-3, returns ~ -100 to -300)"""
    form: str = "increment"
    """``increment`` (sum = -scale J), ``squared`` (Markov; RMS terms squared) or ``log`` (sum = -scale log2(1 +
    J / log_offset): the score's logarithm)"""
    log_offset: float = 0.5
    """``J0`` of the ``log`` form [units of J] (about a third of a v2 suite episode's J, 0.8-2.5 for the extended
    policy); used by ``log`` only"""

    def __post_init__(self) -> None:
        if not isinstance(self.weights, CostWeightsV2):
            raise TypeError(f"reward_kwargs.weights must be CostWeightsV2 fields, got {self.weights!r}")
        for name, low, strict in (("startup", 0.0, False), ("watch_radius", 0.0, True),
                                  ("heading_alarm", 0.0, True), ("lop_cost", 0.0, False), ("scale", 0.0, True),
                                  ("log_offset", 0.0, True)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)) or (
                    float(v) <= low if strict else float(v) < low):
                raise ValueError(f"reward_kwargs.{name} must be a finite number {'>' if strict else '>='} {low:g}, "
                                 f"got {v!r}")
        if self.form not in FORMS:
            raise ValueError(f"reward_kwargs.form must be one of {list(FORMS)}, got {self.form!r}")
        if self.lop_charge not in LOP_CHARGES:
            raise ValueError(f"reward_kwargs.lop_charge must be one of {list(LOP_CHARGES)}, got {self.lop_charge!r}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> BenchmarkReward:
        """From a recipe's ``reward_kwargs`` mapping (unknown keys named; ``weights`` a mapping)."""
        d = dict(d or {})
        valid = [f.name for f in fields(cls)]
        bad = sorted(set(d) - set(valid))
        if bad:
            raise ValueError(f"reward_kwargs: unknown key(s) {bad}; valid: {valid}")
        if "weights" in d:
            w = d["weights"]
            if not isinstance(w, Mapping):
                raise ValueError(f"reward_kwargs.weights must be a mapping of CostWeightsV2 fields, got {w!r}")
            wf = [f.name for f in fields(CostWeightsV2)]
            badw = sorted(set(w) - set(wf))
            if badw:
                raise ValueError(f"reward_kwargs.weights: unknown key(s) {badw}; valid: {wf}")
            d["weights"] = CostWeightsV2(**w)
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: self.weights.to_dict() if f.name == "weights" else getattr(self, f.name)
                for f in fields(self)}


def hold_cost_bound(spec: BenchmarkReward, dt: float) -> float:
    """The largest cost ``J`` [-] of an episode that never loses position under ``spec`` with control step ``dt``
    [s]: position and heading errors at the watch radius and the heading alarm throughout, full power on every
    actuator (``fuel = 1``), every command swinging from one limit to the other each step (``thrust_rate =
    2 / dt`` [1/s]) and reversing sign each step (``60 / dt`` reversals per minute). A ``lop_cost`` above it makes
    every loss of position costlier than any holding episode."""
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number of seconds > 0, got {dt!r}")
    terms = cost_terms({"pos_rms": spec.watch_radius, "heading_rms": spec.heading_alarm, "fuel": 1.0,
                        "thrust_rate": 2.0 / dt, "reversals_per_min": 60.0 / dt}, spec.weights)
    if spec.form == "squared":  # the RMS terms enter squared
        terms["position"] **= 2
        terms["heading"] **= 2
    return float(sum(terms.values()))


class RunningCost:
    """The per-row state of the ``benchmark_v2`` cost over the episodes of ``n`` rows (pure numpy, batched).

    Args:
        spec: the reward settings.
        n: rows.
        dt: control step [s].
        episode_steps: steps of a full episode (the scored duration is ``D = (episode_steps - k0) dt`` with ``k0``
            the first sample at or after ``startup``).
        thrust_max: limits of the ``m`` commanded actuators (m,).
    """

    def __init__(self, spec: BenchmarkReward, n: int, dt: float, episode_steps: int, thrust_max: Any) -> None:
        self.spec, self.n, self.dt = spec, int(n), float(dt)
        self.thrust_max = np.asarray(thrust_max, dtype=np.float64).ravel()
        self.m = self.thrust_max.size
        self.groups: list[np.ndarray] = [self.thrust_max]  # the limits of each actuation group (m_g,), m_g <= m
        self.group = np.zeros(self.n, dtype=np.int64)  # each row's group (set_groups)
        self.k0 = math.ceil(spec.startup / self.dt - 1e-9)
        if int(episode_steps) <= self.k0:
            raise ValueError(f"episodes of {episode_steps} steps ({episode_steps * self.dt:g} s) have no scored phase "
                             f"after the start-up ({spec.startup:g} s): lower reward_kwargs.startup")
        self.duration = (int(episode_steps) - self.k0) * self.dt
        self.steps = int(episode_steps)
        self.bound = hold_cost_bound(spec, self.dt)
        self.factors = term_factors(spec.weights)
        self.k = np.zeros(self.n, dtype=np.int64)
        self.e_prev = np.zeros((self.n, 2))
        self.T_prev = np.zeros((self.n, self.m))
        self.held = np.zeros((self.n, self.m))
        self.sums = np.zeros((self.n, 5))  # S_p, S_psi, sum power dt, sum rate, sum reversals
        self.J = np.zeros(self.n)
        self.lop = np.zeros(self.n, dtype=bool)
        self.charge = np.zeros(self.n)  # the loss-of-position charge of the episode [units of J]

    def set_groups(self, limits: list[Any], group: Any) -> None:
        """Rows of different actuation (randomised actuation: generalised forces, or thrusters where the env
        allocates): ``limits[g]`` the limits (m_g,) of group ``g`` (``m_g <= m``; the commanded thrust of a row of
        group ``g`` is in its first ``m_g`` columns) and ``group`` (n,) each row's group. Each group's terms come
        from :func:`~dp_gym.benchmark.metrics.command_step_terms` of its own ``m_g`` actuators, as the benchmark
        computes an episode of that actuation."""
        self.groups = [np.asarray(t, dtype=np.float64).ravel() for t in limits]
        if any(t.size > self.m for t in self.groups):
            raise ValueError(f"a group has more than the {self.m} actuator columns")
        self.group = np.asarray(group, dtype=np.int64).reshape(self.n)

    def reset_rows(self, rows: np.ndarray, e_p: Any, e_psi: Any) -> None:
        """Start new episodes in ``rows`` (bool mask or indices) at the reset sample's errors."""
        self.k[rows] = 0
        self.e_prev[rows, 0] = np.asarray(e_p, dtype=np.float64)[rows]
        self.e_prev[rows, 1] = np.asarray(e_psi, dtype=np.float64)[rows]
        self.T_prev[rows] = 0.0  # the runner's command before the first interval
        self.held[rows] = 0.0
        self.sums[rows] = 0.0
        self.J[rows] = 0.0
        self.lop[rows] = False
        self.charge[rows] = 0.0

    def cost_of(self, sums: np.ndarray) -> np.ndarray:
        """The running cost of accumulated sums (n, 5) over the scored duration (the form's)."""
        D = self.duration
        m = np.array([t.size for t in self.groups], dtype=np.float64)[self.group]  # each row's actuator count
        wear = M.command_metrics(sums[:, 2], sums[:, 3], sums[:, 4], D, m)
        if self.spec.form != "squared":
            err = np.sqrt(sums[:, :2] / D) * self.factors[:2]
        else:
            err = sums[:, :2] / D * self.factors[:2] ** 2
        return err.sum(axis=1) + (np.stack([wear["fuel"], wear["thrust_rate"], wear["reversals_per_min"]], axis=1)
                                  * self.factors[2:]).sum(axis=1)

    def step(self, e_p: Any, e_psi: Any, thrust: Any) -> np.ndarray:
        """One interval of every row: errors at its end sample, the command ``thrust`` (n, m) held over it.
        Returns the cost increment (n,) [units of J] (``J_k - J_{k-1}``, plus the loss-of-position charge at a first
        loss); of the ``log`` form, the increment of ``log2(1 + C_k / J0)`` (``C_k`` = :attr:`total`)."""
        before = self.J + self.charge if self.spec.form == "log" else None
        e_p = np.asarray(e_p, dtype=np.float64)
        e_psi = np.asarray(e_psi, dtype=np.float64)
        T = np.asarray(thrust, dtype=np.float64).reshape(self.n, self.m)
        self.k += 1
        at_k0 = (self.k == self.k0)[:, None]
        scored = self.k - 1 >= self.k0
        held_prev = np.where(at_k0, 0.0, self.held)
        if len(self.groups) == 1 and self.groups[0].size == self.m:
            power, rate, rev, held = M.command_step_terms(T, self.T_prev, self.thrust_max, held_prev)
        else:
            power, rate, rev = np.zeros(self.n), np.zeros(self.n), np.zeros(self.n)
            held = np.zeros_like(held_prev)
            for g, tmax in enumerate(self.groups):
                r, mg = np.flatnonzero(self.group == g), tmax.size
                if r.size:
                    power[r], rate[r], rev[r], held[r, :mg] = M.command_step_terms(
                        T[r, :mg], self.T_prev[r, :mg], tmax, held_prev[r, :mg])
        s_p, s_h = M.error_step_terms(self.e_prev[:, 0], e_p, self.e_prev[:, 1], e_psi, self.dt)
        inc = np.stack([s_p, s_h, power * self.dt, rate, rev], axis=1)
        self.sums += np.where(scored[:, None], np.nan_to_num(inc, nan=0.0, posinf=0.0), 0.0)
        self.held, self.T_prev = held, T
        self.e_prev[:, 0], self.e_prev[:, 1] = e_p, e_psi
        J = self.cost_of(self.sums)
        if self.spec.lop_charge == "floor":  # a failed episode's cost is settled at its loss: nothing more after it
            J = np.where(self.lop, self.J, J)
        out = J - self.J
        self.J = J
        lost = ~((e_p <= self.spec.watch_radius) & (np.abs(e_psi) <= self.spec.heading_alarm)) & ~self.lop
        self.lop |= lost
        charge = self.lop_charge(J) * lost
        self.charge += charge
        if before is not None:  # log2(J0 + C_k) - log2(J0 + C_{k-1}), C_k - C_{k-1} = out + charge
            return np.log1p((out + charge) / (self.spec.log_offset + before)) / math.log(2.0)
        return out + charge

    @property
    def total(self) -> np.ndarray:
        """The episode's cost so far (n,) [units of J]: the running cost plus the loss-of-position charge."""
        return self.J + self.charge

    def lop_charge(self, J: np.ndarray) -> np.ndarray:
        """The charge (n,) [units of J] of a loss of position at the current step of each row, after its running
        cost ``J`` (module doc, ``lop_charge``)."""
        if self.spec.lop_charge == "once":
            return np.full(self.n, float(self.spec.lop_cost))
        remaining = np.clip((self.steps - self.k) / self.steps, 0.0, 1.0)  # of the episode, start-up included
        return self.spec.lop_cost + np.maximum(self.bound - J, 0.0) + self.bound * remaining


class _InfoTap:
    """Stands in for the adapter's native vector env and keeps the batched ``info`` of its last reset / step."""

    def __init__(self, native: Any) -> None:
        self.__dict__["_native"] = native
        self.__dict__["last_info"] = None

    def reset(self, *args: Any, **kwargs: Any) -> Any:
        out = self._native.reset(*args, **kwargs)
        self.__dict__["last_info"] = out[1]
        return out

    def step(self, actions: Any) -> Any:
        out = self._native.step(actions)
        self.__dict__["last_info"] = out[4]
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self._native, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._native, name, value)


class BenchmarkRewardVecEnv(VecEnvWrapper):
    """SB3 ``VecEnvWrapper`` replacing the adapter's reward by ``benchmark_v2`` (module doc).

    ``venv`` must be a :class:`~dp_gym.sb3.DPSB3VecEnv` with a time limit. Its native env is made to write the
    batched info (the adapter itself keeps ``with_info`` as it was: no per-env dicts). ``infos[i]["benchmark_cost"]``
    holds the episode's running cost ``J`` (plus the loss-of-position cost) at its last step.
    """

    def __init__(self, venv: Any, spec: BenchmarkReward | Mapping[str, Any] | None = None) -> None:
        if not isinstance(venv, DPSB3VecEnv):
            raise TypeError(f"BenchmarkRewardVecEnv wraps the SB3 adapter DPSB3VecEnv directly (its actions are the "
                            f"commanded thrust), got {type(venv).__name__}")
        if venv.max_episode_steps is None:
            raise ValueError("the benchmark_v2 reward needs a time limit (max_episode_steps) for its scored duration")
        super().__init__(venv)
        self.reward_spec = spec if isinstance(spec, BenchmarkReward) else BenchmarkReward.from_dict(spec)
        if not isinstance(venv.venv, _InfoTap):
            venv.venv = _InfoTap(venv.venv)
        venv.venv.with_info = True  # the native env's batched info (errors); the adapter's own flag is untouched
        self.cfg = venv.config
        self.tau_max = np.asarray(venv.vessel.tau_max, dtype=np.float64)
        self._kinds: dict[Any, int] = {}  # actuation key -> group index
        self._limits: list[np.ndarray] = []
        self._rows = _RowActuation(self.num_envs)
        _, thrust_max = self._thrust(np.zeros((self.num_envs, 3)), np.zeros(self.num_envs))
        self.cost = RunningCost(self.reward_spec, self.num_envs, venv.dt, venv.max_episode_steps, thrust_max)
        self._actions = np.zeros((self.num_envs, 3))
        self._t_cmd = np.zeros(self.num_envs)

    def _group(self, cfg: Any) -> int:
        """The actuation group of a row config (its actuator limits)."""
        key = (cfg.actuation, cfg.vessel.name)
        if key not in self._kinds:
            _, tmax = _commanded_thrust(cfg, self.tau_max, np.zeros((2, 1, 3)), np.zeros((2, 1)))
            self._kinds[key] = len(self._limits)
            self._limits.append(np.asarray(tmax, dtype=np.float64))
        return self._kinds[key]

    def _read_rows(self, rows: np.ndarray) -> None:
        """Read the actuation of the rows' current episodes (at their reset; randomised rows draw their own)."""
        cfgs = self.venv.venv.row_configs
        for i in np.flatnonzero(rows):
            c = cfgs[i]
            self._rows.set(i, c, self._group(c))
        width = max(t.size for t in self._limits)
        if width > self.cost.m:
            raise ValueError(f"a row's actuation has {width} actuators, more than the first episodes' "
                             f"{self.cost.m}")
        self.cost.set_groups(self._limits, self._rows.group)

    def _thrust(self, actions: np.ndarray, t_cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The commanded thrust (n, m) of clipped env ``actions`` issued at ``t_cmd``, each row with its own
        episode's actuation: the benchmark's conversion (:func:`dp_gym.benchmark.episodes._commanded_thrust`:
        ``a tau_max``, ``a f_max``, or the env's allocation with the failed thrusters removed from
        ``failure_time`` on). Before the first reset: every row as the base config (sizes the columns)."""
        if not self._limits:  # construction: the widest actuation a row can draw sizes the columns
            widest = max((_commanded_thrust(c, self.tau_max, np.zeros((2, 1, 3)), np.zeros((2, 1)))[1]
                          for c in (self.cfg, *_allocated_variants(self.cfg))), key=len)
            return np.zeros((self.num_envs, widest.size)), widest
        return self._rows.thrust(actions, t_cmd, self.tau_max, self.cost.m), self._limits[0]

    def _errors(self, info: Mapping[str, Any], final: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        e_p = np.array(info["position_error"], dtype=np.float64)
        e_h = np.array(info["heading_error"], dtype=np.float64)
        t = np.array(info["t"], dtype=np.float64)
        if final is not None and final.any():
            fi = info["final_info"]
            e_p[final], e_h[final], t[final] = fi["position_error"][final], fi["heading_error"][final], fi["t"][final]
        return e_p, e_h, t

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        e_p, e_h, t = self._errors(self.venv.venv.last_info)
        self._read_rows(np.ones(self.num_envs, dtype=bool))
        self.cost.reset_rows(np.ones(self.num_envs, dtype=bool), e_p, e_h)
        self._t_cmd = t
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 3), -1.0, 1.0)
        self.venv.step_async(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, _, dones, infos = self.venv.step_wait()
        info = self.venv.venv.last_info
        thrust, _ = self._thrust(self._actions, self._t_cmd)
        e_p, e_h, _ = self._errors(info, dones)
        reward = -self.reward_spec.scale * self.cost.step(e_p, e_h, thrust)
        fresh_p, fresh_h, t_now = self._errors(info)  # done rows: the next episode's reset sample
        if dones.any():
            for i in np.flatnonzero(dones):
                infos[i]["benchmark_cost"] = float(self.cost.J[i] + self.cost.charge[i])
            self._read_rows(dones)
            self.cost.reset_rows(dones, fresh_p, fresh_h)
        self._t_cmd = t_now
        return obs, reward.astype(np.float32), dones, infos


def _allocated_variants(cfg: Any) -> tuple[Any, ...]:
    """The base config as allocated (a randomised row may draw thruster-level allocation: its columns)."""
    if cfg.actuation != "generalized":
        return ()
    try:
        return (cfg.replace(actuation="allocated"),)
    except (ValueError, TypeError):  # a vessel without a thruster layout
        return ()


@numba.njit(cache=True)
def _allocate_rows(tau, rows, B, f_max, healthy, out):  # pragma: no cover - compiled
    """:func:`dp_gym.actuators.allocate` of ``tau[r]`` for each row ``r`` of ``rows`` (B (R, 3 m), f_max (R, m),
    healthy (R, m) per row) into ``out[r, :m]``."""
    m = f_max.shape[1]
    f = np.empty(m)
    for k in range(rows.shape[0]):
        r = rows[k]
        allocate(tau[r], B[r], f_max[r], healthy[r], f)
        for j in range(m):
            out[r, j] = f[j]


class _RowActuation:
    """Each row's actuation of its current episode, as arrays for the batched commanded-thrust conversion."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.mode = np.zeros(n, dtype=np.int64)  # 0 generalized, 1 thrusters, 2 allocated
        self.group = np.zeros(n, dtype=np.int64)
        self.failure_time = np.full(n, np.inf)
        self.B: np.ndarray | None = None
        self.f_max: np.ndarray | None = None
        self.ok0: np.ndarray | None = None
        self.ok1: np.ndarray | None = None

    def set(self, i: int, cfg: Any, group: int) -> None:
        self.group[i] = group
        self.mode[i] = {"generalized": 0, "thrusters": 1, "allocated": 2}[cfg.actuation]
        if cfg.actuation == "generalized":
            return
        th = thrusters_for(cfg.vessel)
        if self.B is None or self.B.shape[1] != 3 * th.m:
            self.B, self.f_max = np.zeros((self.n, 3 * th.m)), np.ones((self.n, th.m))
            self.ok0, self.ok1 = np.ones((self.n, th.m)), np.ones((self.n, th.m))
        assert self.f_max is not None and self.ok0 is not None and self.ok1 is not None
        self.B[i] = np.ascontiguousarray(th.B).ravel()
        self.f_max[i] = th.f_max
        failed = list(cfg.failed_thrusters)
        self.ok0[i], self.ok1[i] = 1.0, 1.0
        self.ok1[i, failed] = 0.0
        self.failure_time[i] = float(cfg.failure_time) if failed else np.inf

    def thrust(self, actions: np.ndarray, t_cmd: np.ndarray, tau_max: np.ndarray, width: int) -> np.ndarray:
        out = np.zeros((self.n, width))
        gen = self.mode == 0
        out[gen, :3] = actions[gen] * tau_max
        thr = self.mode == 1
        if thr.any():
            assert self.f_max is not None
            out[thr, : self.f_max.shape[1]] = actions[thr] * self.f_max[thr]
        rows = np.flatnonzero(self.mode == 2)
        if rows.size:
            bad = ~np.all(np.isfinite(actions[rows]), axis=1)
            healthy = np.where((t_cmd >= self.failure_time)[:, None], self.ok1, self.ok0)
            tau = np.ascontiguousarray(actions * tau_max)
            _allocate_rows(tau, rows[~bad].astype(np.int64), self.B, self.f_max, healthy, out)
            out[rows[bad]] = np.nan
        return out


def wrap_reward(venv: Any, reward: str, reward_kwargs: Mapping[str, Any] | None = None) -> Any:
    """The training env with the recipe's reward: ``venv`` itself for ``env``, else a reward wrapper."""
    if reward not in REWARDS:
        raise ValueError(f"reward must be one of {list(REWARDS)}, got {reward!r}")
    if reward == "env":
        return venv
    return BenchmarkRewardVecEnv(venv, BenchmarkReward.from_dict(reward_kwargs))


__all__ = ["FORMS", "LOP_CHARGES", "REWARDS", "BenchmarkReward", "BenchmarkRewardVecEnv", "RunningCost",
           "hold_cost_bound", "term_factors", "wrap_reward"]
