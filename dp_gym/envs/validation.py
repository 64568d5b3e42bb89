"""Checks at the env's boundary: config fields, reset options and actions.

Every bad input is refused with an :class:`InvalidInputError` (a ``ValueError``; a wrong *type* raises
:class:`InvalidTypeError`, which is also a ``TypeError``) whose message names the field, option or action and
the allowed values. A number is an ``int``/``float`` or a NumPy integer/floating scalar (taken as its Python
value); ``bool``, ``str``, ``None`` and complex numbers are not numbers. NaN and infinities are refused, also
when given as ``np.float32``.

:data:`CONFIG_RULES` is the table of allowed values of every :class:`~dp_gym.envs.config.DPEnvConfig` field;
the reset options reuse the rules of the fields they override. Checks run before anything is drawn or
written, so a refused ``reset`` leaves the generator and a refused ``step`` the state untouched.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dp_gym.actuators import thrusters_for
from dp_gym.envs.observation import OBS_HIGH, SLICES
from dp_gym.envs.path import PATH_LIMIT_FIELDS, move_duration
from dp_gym.vessel import REDUNDANCY_GROUPS, VESSELS, Vessel, get_vessel, redundancy_groups


class InvalidInputError(ValueError):
    """A config field, reset option or action outside its allowed values (the message names it)."""


class InvalidTypeError(InvalidInputError, TypeError):
    """A config field, reset option or action of the wrong type (the message names it)."""


class UnknownKeyError(InvalidInputError, TypeError):
    """Config keys that are no field: a ``TypeError`` worded as Python's for an unknown keyword argument
    (``... got an unexpected keyword argument 'frameskip'``, which clients such as TorchRL test for to drop an
    optional argument), followed by the named list of valid keys; also a ``ValueError`` (``InvalidInputError``).
    Built by :meth:`of`; constructible from one message like any exception (Gymnasium re-raises it so)."""

    @classmethod
    def of(cls, owner: str, unknown: list[str], valid: list[str], what: str = "DP env config keys") -> UnknownKeyError:
        words = ", ".join(f"unexpected keyword argument {k!r}" for k in unknown)
        return cls(f"{owner}() got an {words} (unknown {what} {unknown}; valid keys: {valid})")


def _show(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 80 else r[:77] + "..."


def number(name: str, v: Any) -> float:
    """``v`` as a finite Python float, or a named error (bool, str, None, complex and NaN/inf refused)."""
    if isinstance(v, np.ndarray) and v.ndim == 0 and v.dtype.kind in "iuf":
        v = v[()]
    if isinstance(v, bool | np.bool_) or not isinstance(v, int | float | np.integer | np.floating):
        raise InvalidTypeError(f"{name} must be a real number, got {_show(v)} ({type(v).__name__})")
    try:
        f = float(v)
    except OverflowError:
        f = math.inf
    if not math.isfinite(f):
        raise InvalidInputError(f"{name} must be finite, got {_show(v)}")
    return f + 0.0  # -0.0 -> 0.0 (numpy refuses uniform(0.0, -0.0))


@dataclass(frozen=True)
class Real:
    """A finite real number in ``[lo, hi]`` (``lo_open`` / ``hi_open``: the bound itself excluded)."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False

    @property
    def allowed(self) -> str:
        if self.lo == -math.inf and self.hi == math.inf:
            return "a finite real number"
        if self.hi == math.inf:
            return f"a finite number {'>' if self.lo_open else '>='} {self.lo:g}"
        return (f"a number in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}")

    def __call__(self, name: str, v: Any) -> float:
        f = number(name, v)
        below = f <= self.lo if self.lo_open else f < self.lo
        above = f >= self.hi if self.hi_open else f > self.hi
        if below or above:
            raise InvalidInputError(f"{name} must be {self.allowed}, got {_show(v)}")
        return f


@dataclass(frozen=True)
class Integer:
    """A Python or NumPy integer (not bool, not a float) in ``[lo, hi]``."""

    lo: int
    hi: int

    @property
    def allowed(self) -> str:
        return f"an integer in [{self.lo}, {self.hi}]"

    def __call__(self, name: str, v: Any) -> int:
        if isinstance(v, bool | np.bool_) or not isinstance(v, int | np.integer):
            raise InvalidTypeError(f"{name} must be {self.allowed}, got {_show(v)} ({type(v).__name__})")
        if not self.lo <= int(v) <= self.hi:
            raise InvalidInputError(f"{name} must be {self.allowed}, got {_show(v)}")
        return int(v)


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of strings."""

    options: tuple[str, ...]

    @property
    def allowed(self) -> str:
        return "one of " + ", ".join(repr(o) for o in self.options)

    def __call__(self, name: str, v: Any) -> str:
        if not isinstance(v, str) or v not in self.options:
            raise InvalidInputError(f"{name} must be {self.allowed}, got {_show(v)}")
        return v


def sequence(name: str, v: Any, n: int | None = None) -> list[Any]:
    """A flat list from a list, tuple or 1-D array (of ``n`` entries when given), or a named error."""
    if isinstance(v, np.ndarray):
        if v.ndim != 1:
            raise InvalidInputError(f"{name} must be a sequence of {n or 'some'} numbers, got an array of shape "
                                    f"{v.shape}")
        v = list(v)
    if not isinstance(v, list | tuple):
        raise InvalidTypeError(f"{name} must be a sequence of {n or 'some'} numbers, got {_show(v)} "
                               f"({type(v).__name__})")
    if n is not None and len(v) != n:
        raise InvalidInputError(f"{name} must have {n} entries, got {len(v)}: {_show(v)}")
    return list(v)


@dataclass(frozen=True)
class Vector:
    """A tuple of ``len(entries)`` numbers, entry ``i`` checked by ``entries[i]`` (optionally a positive sum)."""

    entries: tuple[Real, ...]
    positive_sum: bool = False

    @property
    def allowed(self) -> str:
        parts = ", ".join(e.allowed for e in self.entries)
        return f"{len(self.entries)} numbers ({parts}){' with a positive sum' if self.positive_sum else ''}"

    def __call__(self, name: str, v: Any) -> tuple[float, ...]:
        items = sequence(name, v, len(self.entries))
        out = tuple(rule(f"{name}[{i}]", x) for i, (rule, x) in enumerate(zip(self.entries, items, strict=True)))
        if self.positive_sum and not sum(out) > 0:
            raise InvalidInputError(f"{name} must be {self.allowed}, got {_show(v)}")
        return out


def vec3(rule: Real, positive_sum: bool = False) -> Vector:
    return Vector((rule, rule, rule), positive_sum)


@dataclass(frozen=True)
class Indices:
    """Distinct non-negative integers (a tuple); the upper bound depends on the vessel (checked later)."""

    @property
    def allowed(self) -> str:
        return "a sequence of distinct thruster indices (integers >= 0)"

    def __call__(self, name: str, v: Any) -> tuple[int, ...]:
        if isinstance(v, np.ndarray) and v.ndim == 1 and v.dtype.kind in "iu":
            v = list(v)
        if not isinstance(v, list | tuple):
            raise InvalidTypeError(f"{name} must be {self.allowed}, got {_show(v)} ({type(v).__name__})")
        out = tuple(Integer(0, 10**6)(f"{name}[{i}]", x) for i, x in enumerate(v))
        if len(set(out)) != len(out):
            raise InvalidInputError(f"{name} must be {self.allowed} (no repeats), got {_show(v)}")
        return out


@dataclass(frozen=True)
class VesselRule:
    """A built-in vessel name, a :class:`Vessel`, or a mapping for :meth:`Vessel.from_dict`."""

    @property
    def allowed(self) -> str:
        return f"a vessel name ({', '.join(sorted(VESSELS))}), a Vessel, or a dict for Vessel.from_dict"

    def __call__(self, name: str, v: Any) -> Vessel:
        if isinstance(v, Vessel):
            return v
        if isinstance(v, str | Mapping):
            try:
                return get_vessel(v)
            except (TypeError, ValueError) as e:
                err = InvalidTypeError if isinstance(e, TypeError) else InvalidInputError
                raise err(f"{name}: {e}") from e
        raise InvalidTypeError(f"{name} must be {self.allowed}, got {_show(v)} ({type(v).__name__})")


# --- physical ranges (SI / rad) -------------------------------------------------------------------
ANGLE = Real(-2.0 * math.pi, 2.0 * math.pi)  # a heading or direction [rad]
HALF_TURN = Real(0.0, math.pi)  # a non-negative angle range or scale [rad]
POSITION = Real(-1e5, 1e5)  # [m] (float32 observations keep centimetres up to 1e5 m)
LENGTH = Real(0.0, 1e4)  # a distance range [m]
SPEED = Real(0.0, 20.0)  # a ship or current speed [m/s]
YAW_RATE = Real(0.0, 1.0)  # [rad/s]
TIME = Real(0.0, 1e9)  # a time [s] (about 30 years)
TIME_CONSTANT = Real(0.0, 1e9, lo_open=True)  # [s]
V2_VESSELS = ("supply", "tanker", "osv")  # the vessels with hull data for the -v2 loads (dp_gym.loads.BLENDERMANN_TYPE)
FORCE_FRACTION = Real(-2.0, 2.0)  # of tau_max (twice the thrust capacity: far past any DP design case)

CONFIG_RULES: dict[str, Any] = {
    "vessel": VesselRule(),
    "physics": Choice(("paper", "v2")),
    "dt": Real(1e-4, 10.0),
    "substeps": Integer(1, 1000),
    "reference": Choice(("setpoint", "trajectory", "path")),
    "path_speed": Real(1e-3, 5.0),
    "path_accel": Real(1e-4, 1.0),
    "path_turn_rate": Real(1e-4, 0.5),
    "path_turn_accel": Real(1e-5, 0.5),
    "setpoint_range": LENGTH,
    "setpoint_heading_range": HALF_TURN,
    "setpoint_interval": TIME_CONSTANT,
    "trajectory_amplitude": Vector((Real(-1e4, 1e4), Real(-1e4, 1e4), Real(-math.pi, math.pi))),
    "trajectory_period": vec3(Real(1.0, 1e9)),
    "trajectory_jitter": Real(0.0, 1.0, hi_open=True),
    "init_position_range": LENGTH,
    "init_heading_range": HALF_TURN,
    "init_velocity_range": Vector((SPEED, SPEED, YAW_RATE)),
    "position_std": Real(0.0, 1e3),
    "heading_std": HALF_TURN,
    "position_bias_std": Real(0.0, 1e3),
    "position_bias_time_constant": TIME_CONSTANT,
    "position_rate_hz": Real(1e-3, 1e3),
    "heading_rate_hz": Real(1e-3, 1e3),
    "outage_start": TIME,
    "outage_end": TIME,
    "process_noise": Real(0.0, 2.0),
    "current_speed": Real(0.0, 10.0),
    "current_direction": ANGLE,
    "current_speed_std": Real(0.0, 10.0),
    "current_direction_std": HALF_TURN,
    "current_time_constant": TIME_CONSTANT,
    "bias_mean": vec3(FORCE_FRACTION),
    "bias_std": vec3(Real(0.0, 2.0)),
    "bias_time_constant": TIME_CONSTANT,
    "wind_speed": Real(0.0, 50.0),
    "wind_direction": ANGLE,
    "wind_gust_std": Real(0.0, 20.0),
    "wind_gust_time_constant": TIME_CONSTANT,
    "wind_gust_model": Choice(("first_order", "npd")),
    "wind_area_frontal": Real(0.0, 1e5),  # and <= L^2 of the vessel (checked across fields)
    "wind_area_lateral": Real(0.0, 1e5),
    "wave_height": Real(0.0, 30.0),
    "wave_period": Real(1.0, 100.0),
    "wave_damping": Real(0.01, 10.0),
    "wave_direction": ANGLE,
    "actuation": Choice(("generalized", "allocated", "thrusters")),
    "thrust_time_constant": Real(0.0, 1e4),
    "thrust_rate_limit": Real(0.0, 1e3),
    "failed_thrusters": Indices(),
    "failure_time": TIME,
    "failed_group": Choice(("", *sorted({g for groups in REDUNDANCY_GROUPS.values() for g in groups}))),
    "watch_radius": Real(0.0, 1e5, lo_open=True),
    "reward_weights": vec3(Real(0.0, 1e3), positive_sum=True),
    "position_scale": Real(0.0, 1e5, lo_open=True),
    "heading_scale": Real(0.0, math.pi, lo_open=True),
}
"""Allowed values of every ``DPEnvConfig`` field (each rule returns the field's canonical Python value)."""

RK4_STABILITY = 2.5
"""Bound on ``h |lambda|_max`` for RK4 (its real-axis stability limit is 2.785)."""
MAX_RK4_STEP = 1.0
"""Longest RK4 step ``dt / substeps`` [s]: the kinematics rotate at the yaw rate r, and RK4 stays stable for
``h r < 2.8``; forces within the ranges above keep r well below 2.8 rad/s."""


def resolve_failed_group(cfg: Any) -> tuple[int, ...]:
    """The thrusters of ``cfg.failed_group`` on ``cfg.vessel`` (named errors: unknown group, or a different
    ``failed_thrusters`` given as well)."""
    groups = redundancy_groups(cfg.vessel)
    if cfg.failed_group not in groups:
        raise InvalidInputError(f"failed_group must be one of {sorted(groups)} for vessel {cfg.vessel.name!r} "
                                f"(dp_gym.vessel.REDUNDANCY_GROUPS), got {cfg.failed_group!r}")
    idx = tuple(sorted(groups[cfg.failed_group]))
    if cfg.failed_thrusters and tuple(sorted(cfg.failed_thrusters)) != idx:
        raise InvalidInputError(f"failed_group {cfg.failed_group!r} loses thrusters {list(idx)}; failed_thrusters "
                                f"must then be empty or the same, got {list(cfg.failed_thrusters)}")
    return idx
def check_trajectory(amplitude: Any, period: Any, jitter: float, name: str) -> None:
    """Refuse a sinusoidal reference whose rates or accelerations leave the observation space (the
    ``eta_r_dot`` / ``eta_r_ddot`` bounds of :mod:`dp_gym.envs.observation`): with the jitter at its extremes,
    ``|a| (1 + j) w`` and ``|a| (1 + j) w^2``, ``w = 2 pi / (T (1 - j))``, per axis."""
    a = np.abs(np.asarray(amplitude, dtype=np.float64)) * (1.0 + jitter)
    w = 2.0 * math.pi / (np.asarray(period, dtype=np.float64) * (1.0 - jitter))
    for field, value, unit in (("eta_r_dot", a * w, "m/s, m/s, rad/s"), ("eta_r_ddot", a * w * w,
                                                                          "m/s^2, m/s^2, rad/s^2")):
        high = OBS_HIGH[SLICES[field]].astype(np.float64)
        if np.any(value > high):
            raise InvalidInputError(
                f"{name}: amplitude {np.asarray(amplitude).tolist()} with period {np.asarray(period).tolist()} s "
                f"(jitter {jitter:g}) gives reference {'rates' if field == 'eta_r_dot' else 'accelerations'} up to "
                f"{value.tolist()} [{unit}], beyond the observation bounds {high.tolist()}: lower the amplitude "
                f"or lengthen the period")


def check_config_consistency(cfg: Any) -> None:
    """Checks that involve several fields of a ``DPEnvConfig`` whose fields are already canonical."""
    if cfg.reference == "trajectory":
        check_trajectory(cfg.trajectory_amplitude, cfg.trajectory_period, cfg.trajectory_jitter,
                         "reference='trajectory' with trajectory_amplitude / trajectory_period / trajectory_jitter")
    for name in ("position_rate_hz", "heading_rate_hz"):
        cfg.measurement_period(name)  # names the field and the allowed rates
    v: Vessel = cfg.vessel
    h = cfg.dt / cfg.substeps
    lam = v.fastest_mode
    h_max = MAX_RK4_STEP if lam == 0.0 else min(MAX_RK4_STEP, RK4_STABILITY / lam)  # lam = 0: D = K = 0
    if h > h_max:
        raise InvalidInputError(
            f"dt / substeps = {h:g} s is too long for RK4 on vessel {v.name!r} (fastest mode {lam:g} rad/s, at most "
            f"{MAX_RK4_STEP:g} s for the rotation): raise substeps or lower dt so that dt / substeps <= {h_max:g} s"
        )
    for name in ("wind_area_frontal", "wind_area_lateral"):
        if getattr(cfg, name) > v.L**2:
            raise InvalidInputError(f"{name} must be <= L^2 = {v.L**2:g} m^2 for vessel {v.name!r} (0 gives the "
                                    f"default 0.03 L^2 / 0.12 L^2), got {getattr(cfg, name):g}")
    if cfg.physics == "v2" and (v.name not in V2_VESSELS or get_vessel(v.name).M_bis.tolist() != v.M_bis.tolist()):
        raise InvalidInputError(f"physics='v2' needs a built-in vessel ({', '.join(V2_VESSELS)}): its loads use the "
                                f"vessel's hull data (dp_gym.capability.vessels); got vessel {v.name!r}")
    if cfg.wind_gust_model == "npd" and (cfg.physics != "v2" or cfg.wind_gust_std != 0.0):
        raise InvalidInputError(f"wind_gust_model='npd' needs physics='v2' and wind_gust_std=0 (the spectrum sets "
                                f"the gust), got physics={cfg.physics!r}, wind_gust_std={cfg.wind_gust_std:g}")
    if cfg.reference == "path":  # the longest random move must end before the next random set-point
        limits = [getattr(cfg, f) for f in PATH_LIMIT_FIELDS]
        worst = move_duration(2.0 * math.sqrt(2.0) * cfg.setpoint_range, min(math.pi, 2.0 * cfg.setpoint_heading_range),
                              limits)
        if worst > cfg.setpoint_interval:
            raise InvalidInputError(
                f"reference='path': the longest random move (setpoint_range {cfg.setpoint_range:g} m, "
                f"setpoint_heading_range {cfg.setpoint_heading_range:g} rad) takes {worst:.1f} s under the path "
                f"limits, more than setpoint_interval = {cfg.setpoint_interval:g} s; raise setpoint_interval to "
                f">= {worst:.1f} s or the path limits")
    if cfg.failed_thrusters and cfg.actuation == "generalized":
        what = f"failed_group {cfg.failed_group!r}" if cfg.failed_group else "failed_thrusters"
        raise InvalidInputError(f"{what} needs actuation='allocated' or 'thrusters' (got 'generalized')")
    if cfg.actuation != "generalized" or cfg.failed_thrusters:
        m = thrusters_for(v).m
        bad = [i for i in cfg.failed_thrusters if not 0 <= i < m]
        if bad:
            raise InvalidInputError(f"failed_thrusters {bad} out of range: vessel {v.name!r} has thrusters 0..{m - 1}")
        if len(cfg.failed_thrusters) == m:
            raise InvalidInputError(
                f"failed_thrusters {list(cfg.failed_thrusters)} leaves no working thruster (vessel {v.name!r} has "
                f"{m}); at most {m - 1} may fail"
            )


# --- reset options ---------------------------------------------------------------------------------
RESET_OPTIONS = ("eta", "nu", "setpoint", "setpoints", "trajectory", "position_std", "heading_std", "process_noise",
                 "outage", "current")
ETA = Vector((POSITION, POSITION, ANGLE))
NU = Vector((Real(-20.0, 20.0), Real(-20.0, 20.0), Real(-1.0, 1.0)))
SETPOINT_ROW = Vector((TIME, POSITION, POSITION, ANGLE))


def reset_options(options: Any, max_setpoints: int) -> dict[str, Any]:
    """The checked ``reset(options=...)`` of a DP env, with canonical values (see ``core.reset_row``).

    Everything is checked before the caller draws from its generator. ``setpoint`` together with
    ``setpoints``, and ``setpoints`` with ``trajectory``, are refused (one would silently win).
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise InvalidTypeError(f"reset options must be a dict (or None), got {_show(options)} "
                               f"({type(options).__name__})")
    unknown = sorted(str(k) for k in set(options) - set(RESET_OPTIONS))
    if unknown:
        raise InvalidInputError(f"unknown reset options {unknown}; valid options: {sorted(RESET_OPTIONS)}")
    for a, b in (("setpoint", "setpoints"), ("setpoints", "trajectory")):
        if a in options and b in options:
            raise InvalidInputError(f"reset options {a!r} and {b!r} exclude each other; give one of them")
    out: dict[str, Any] = {}
    for key, v in options.items():
        name = f"reset option {key!r}"
        if key in ("eta", "setpoint"):
            out[key] = ETA(name, v)
        elif key == "nu":
            out[key] = NU(name, v)
        elif key in ("position_std", "heading_std", "process_noise"):
            out[key] = CONFIG_RULES[key](name, v)
        elif key == "outage":
            s, e = sequence(name, v, 2)
            out[key] = (CONFIG_RULES["outage_start"](f"{name}[0] (start)", s),
                        CONFIG_RULES["outage_end"](f"{name}[1] (end)", e))
        elif key == "current":
            s, d = sequence(name, v, 2)
            out[key] = (CONFIG_RULES["current_speed"](f"{name}[0] (speed)", s),
                        CONFIG_RULES["current_direction"](f"{name}[1] (direction)", d))
        elif key == "setpoints":
            out[key] = _setpoints(name, v, max_setpoints)
        else:  # trajectory
            out[key] = _trajectory(name, v)
    return out


def _setpoints(name: str, v: Any, max_rows: int) -> list[tuple[float, ...]]:
    if isinstance(v, np.ndarray) and v.ndim == 2:
        v = list(v)
    rows = sequence(f"{name} (rows (t, x, y, psi))", v)
    if not 1 <= len(rows) <= max_rows:
        raise InvalidInputError(f"{name} must have 1..{max_rows} rows (t, x, y, psi), got {len(rows)}")
    out = [SETPOINT_ROW(f"{name}[{i}] (t, x, y, psi)", r) for i, r in enumerate(rows)]
    t = [r[0] for r in out]
    if t[0] != 0.0 or any(b <= a for a, b in itertools.pairwise(t)):
        raise InvalidInputError(f"{name} needs t[0] = 0 and strictly increasing times, got t = {t}")
    return out


def _trajectory(name: str, v: Any) -> dict[str, tuple[float, ...]]:
    if not isinstance(v, Mapping):
        raise InvalidTypeError(f"{name} must be a dict with keys center, amplitude, period, got {_show(v)}")
    bad = sorted(str(k) for k in set(v) - {"center", "amplitude", "period"})
    if bad:
        raise InvalidInputError(f"{name}: unknown keys {bad}; valid: ['amplitude', 'center', 'period']")
    rules = {"center": ETA, "amplitude": CONFIG_RULES["trajectory_amplitude"],
             "period": CONFIG_RULES["trajectory_period"]}
    return {k: rules[k](f"{name}[{k!r}]", x) for k, x in v.items()}


# --- actions -------------------------------------------------------------------------------------
_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))
_F32, _F64 = _FLOATS  # native float32 / float64 dtypes are singletons: ``is`` tests faster than equality


def _array(name: str, a: Any, shape: tuple[int, ...]) -> np.ndarray:
    """A float array of ``shape`` from an int/float array, or (1-D) from a list of real numbers; else a named error."""
    if isinstance(a, np.ndarray):
        kind = a.dtype.kind
        if kind not in "iuf":
            what = {"b": "bool", "c": "complex", "U": "str", "S": "bytes", "O": "object"}.get(kind, str(a.dtype))
            raise InvalidTypeError(f"{name} must be real numbers (float32 or float64), got a {what} array")
        if a.shape != shape:
            raise InvalidInputError(f"{name} must have shape {shape}, got {a.shape}")
        return a if a.dtype in _FLOATS else a.astype(np.float64)
    if len(shape) == 1:
        items = sequence(name, a)
        if len(items) != shape[0]:
            raise InvalidInputError(f"{name} must have shape {shape}, got {len(items)} entries: {_show(a)}")
        out = np.empty(shape)
        for j, x in enumerate(items):
            out[j] = number(f"{name}[{j}]", x)
        return out
    raise InvalidTypeError(f"{name} must be an array of shape {shape}, got {_show(a)} ({type(a).__name__})")


def action(a: Any, n_actions: int) -> np.ndarray:
    """One env's action as a float array of shape ``(n_actions,)`` (NaN/inf are refused by the kernel)."""
    if type(a) is np.ndarray and (a.dtype is _F32 or a.dtype is _F64) and a.shape == (n_actions,):
        return a
    return _array("action", a, (n_actions,))


def actions(a: Any, num_envs: int, n_actions: int) -> np.ndarray:
    """A vector env's actions as a float array ``(num_envs, n_actions)``; a bad row is named by sub-env."""
    if type(a) is np.ndarray and (a.dtype is _F32 or a.dtype is _F64) and a.shape == (num_envs, n_actions):
        return a
    if isinstance(a, np.ndarray):
        return _array("actions", a, (num_envs, n_actions))
    rows = sequence(f"actions (one row per sub-env, {num_envs} rows)", a)
    if len(rows) != num_envs:
        raise InvalidInputError(f"actions must have shape ({num_envs}, {n_actions}): one row per sub-env, "
                                f"got {len(rows)} rows")
    return np.stack([_array(f"sub-env {i} action", r, (n_actions,)) for i, r in enumerate(rows)]).astype(
        np.float64, copy=False)


__all__ = [
    "CONFIG_RULES",
    "Choice",
    "Indices",
    "Integer",
    "InvalidInputError",
    "InvalidTypeError",
    "RESET_OPTIONS",
    "Real",
    "UnknownKeyError",
    "Vector",
    "VesselRule",
    "action",
    "actions",
    "check_config_consistency",
    "check_trajectory",
    "resolve_failed_group",
    "number",
    "reset_options",
    "sequence",
]
