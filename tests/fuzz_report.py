"""Fuzz report: how the env answers a fixed list of bad config values, reset options and actions.

Run ``python tests/fuzz_report.py`` (``--verbose`` lists every case that is not a clear error). Each case is
classified as

* **clear**: refused with an error whose message names the offending field / option / "action"
  (and, for the vector env, the sub-env index of a bad row);
* **unnamed**: refused, but the message does not name it;
* **accepted**: not refused (the env was built, reset and stepped).

For reset options it also counts refusals that advanced the generator (the next ``reset()`` differs from a
twin env's); for actions, refusals that changed the state. The lists are independent of
``dp_gym.envs.validation`` so that the script runs unchanged on older code (it measured the "before" figures).
"""

from __future__ import annotations

import argparse
import math
import warnings
from collections import Counter
from typing import Any

import numpy as np

from dp_gym.envs import DPEnv, DPVectorEnv

POSITIVE = ("dt", "setpoint_interval", "position_rate_hz", "heading_rate_hz", "watch_radius", "position_scale",
            "heading_scale", "current_time_constant", "bias_time_constant", "wind_gust_time_constant", "wave_period",
            "wave_damping")
NONNEG = ("setpoint_range", "setpoint_heading_range", "trajectory_jitter", "init_position_range",
          "init_heading_range", "position_std", "heading_std", "process_noise", "current_speed", "current_speed_std",
          "current_direction_std", "wind_speed", "wind_gust_std", "wind_area_frontal", "wind_area_lateral",
          "wave_height", "thrust_time_constant", "thrust_rate_limit", "outage_start", "outage_end", "failure_time")
REAL = ("current_direction", "wind_direction")
# fields with a physical upper bound (1e300 is nonsense there: it overflows the float32 observation or the
# integrator, or exceeds a half-turn)
BOUNDED = ("dt", "setpoint_range", "setpoint_heading_range", "init_position_range", "init_heading_range",
           "position_std", "heading_std", "process_noise", "current_speed", "current_speed_std",
           "current_direction_std", "wind_speed", "wind_gust_std", "wave_height", "wind_area_frontal",
           "wind_area_lateral", "trajectory_jitter", "heading_scale", "wave_damping")
VEC3 = {"trajectory_amplitude": "real", "trajectory_period": "positive", "init_velocity_range": "nonneg",
        "bias_mean": "real", "bias_std": "nonneg", "reward_weights": "nonneg"}

NOT_A_NUMBER: list[Any] = [True, False, np.bool_(True), None, "0.1", "abc", [1.0], (1.0,), {}, 1 + 0j, object()]
NON_FINITE: list[Any] = [math.nan, math.inf, -math.inf, np.float32("nan"), np.float64("-inf")]

SUPPLY = {"name": "x", "L": 76.2, "mass": 6e6, "M": [[1.1274, 0, 0], [0, 1.8902, -0.0744], [0, -0.0744, 0.1278]],
          "D": [[0.0358, 0, 0], [0, 0.1183, -0.0124], [0, -0.0041, 0.0308]], "tau_max": [1.6e6, 0.8e6, 2.1e7]}


def config_cases() -> list[tuple[str, dict[str, Any]]]:
    """(field, kwargs) pairs, every one of them a bad configuration."""
    cases: list[tuple[str, dict[str, Any]]] = []
    for name in POSITIVE + NONNEG + REAL:
        bad = NOT_A_NUMBER + NON_FINITE
        if name in POSITIVE:
            bad = [*bad, 0.0, -1.0, np.float64(-2.0)]
        if name in NONNEG:
            bad = [*bad, -1.0, -1e-9, np.int64(-3)]
        if name in BOUNDED:
            bad = [*bad, 1e300]
        cases += [(name, {name: v}) for v in bad]
    for name, kind in VEC3.items():
        bad: list[Any] = [None, 1.0, "abc", (1.0, 2.0), (1.0, 2.0, 3.0, 4.0), (True, 0.0, 0.0), (math.nan, 0.0, 0.0),
                          (np.float32("nan"), 1.0, 1.0), (math.inf, 0.0, 0.0), ("1", 0.0, 0.0), (None, 0.0, 0.0),
                          [[1.0, 1.0, 1.0]], {"a": 1}, (1 + 1j, 0.0, 0.0)]
        if kind in ("positive", "nonneg"):
            bad += [(-1.0, 1.0, 1.0), (1.0, 1.0, -1e-3)]
        if kind == "positive":
            bad += [(0.0, 1.0, 1.0)]
        cases += [(name, {name: v}) for v in bad]
    for v in [0, -1, 1.5, True, "2", None, 2**63, 10**6, np.float64(2.5), 2.0, (1,), math.nan]:
        cases.append(("substeps", {"substeps": v}))
    for name in ("reference", "actuation"):
        for v in [1, None, "", "Setpoint", True, ["setpoint"], b"setpoint", 0.5]:
            cases.append((name, {name: v}))
    for v in [(1.7,), (True,), (-1,), (6,), "0", None, (0, 0), 1.5, (np.float64(1.0),), ((0, 1),), (math.nan,)]:
        cases.append(("failed_thrusters", {"actuation": "allocated", "failed_thrusters": v}))
    cases.append(("failed_thrusters", {"actuation": "allocated", "failed_thrusters": (0, 1, 2, 3, 4, 5)}))
    cases.append(("failed_thrusters", {"actuation": "thrusters", "failed_thrusters": (0, 1, 2, 3, 4, 5)}))
    cases.append(("failed_thrusters", {"actuation": "generalized", "failed_thrusters": (0,)}))
    for v in [None, [1, 2], 1, True, "ferry", 1.5, b"supply"]:
        cases.append(("vessel", {"vessel": v}))
    neg_d = [[-0.0358, 0, 0], [0, 0.1183, -0.0124], [0, -0.0041, 0.0308]]
    dicts = [
        {**SUPPLY, "D": neg_d},
        {**SUPPLY, "M": [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]},
        {**SUPPLY, "M": [[1, 0, 0], [0, 1, 2], [0, 2, 1]]},
        {**SUPPLY, "L": "76.2"},
        {**SUPPLY, "L": True},
        {**SUPPLY, "mass": None},
        {**SUPPLY, "mass": np.float32("nan")},
        {**SUPPLY, "M": "abc"},
        {**SUPPLY, "D": [[1, 2], [3, 4]]},
        {**SUPPLY, "D": [[True, 0, 0], [0, 1, 0], [0, 0, 1]]},
        {**SUPPLY, "tau_max": [1, 1]},
        {**SUPPLY, "tau_max": [True, 1, 1]},
        {**SUPPLY, "tau_max": ["1", 1, 1]},
        {**SUPPLY, "name": 5},
        {**SUPPLY, "colour": "red"},
        {k: v for k, v in SUPPLY.items() if k != "D"},
        {**SUPPLY, "K": [[-1, 0, 0], [0, 0, 0], [0, 0, 0]]},
        {**SUPPLY, "K": [[1, 0, 0], [0, 1, 0], [0, 0, True]]},
    ]
    cases += [("vessel", {"vessel": d}) for d in dicts]
    # cross-field: rates that do not divide the control rate; RK4 far outside its stability region (a
    # heavily damped custom hull: |eig| ~ 30 rad/s, so h = 0.1 s gives h |lambda| ~ 3 > 2.785)
    stiff = {**SUPPLY, "D": [[100.0, 0, 0], [0, 100.0, 0], [0, 0, 10.0]]}
    cases += [("position_rate_hz", {"position_rate_hz": 3.0}), ("heading_rate_hz", {"heading_rate_hz": 20.0}),
              ("dt", {"vessel": stiff, "dt": 0.1})]
    return cases


def option_cases() -> list[tuple[str, Any]]:
    """(option name, options) pairs, every one a bad ``reset(options=...)``."""
    vec_bad: list[Any] = [None, 1.0, "abc", [0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [True, 0.0, 0.0], [math.nan, 0, 0],
                          [np.float32("nan"), 0, 0], [math.inf, 0, 0], ["1", 0, 0], [[0.0, 0.0, 0.0]],
                          [1 + 1j, 0, 0], [1e300, 0.0, 0.0]]
    cases: list[tuple[str, Any]] = []
    for key in ("eta", "nu", "setpoint"):
        cases += [(key, {key: v}) for v in vec_bad]
    sp_bad: list[Any] = [None, "abc", [], [[0, 0, 0]], [[1, 0, 0, 0]], [[0, 0, 0, 0], [0, 1, 1, 1]],
                         [[0, 0, 0, 0], [math.nan, 1, 1, 1]], [[0, 0, 0, 0], [10, "a", 1, 1]],
                         [[0, 0, 0, 0]] + [[i + 1, 0, 0, 0] for i in range(16)], [[0, True, 0, 0]],
                         [[0, 0, 0, 0], [5, 1, 1]]]
    cases += [("setpoints", {"setpoints": v}) for v in sp_bad]
    tr_bad: list[Any] = [None, "abc", [1, 2], {"colour": 1}, {"period": (0, 1, 1)}, {"period": (math.nan, 1, 1)},
                         {"amplitude": (1, 2)}, {"center": "abc"}, {"period": (True, 1, 1)},
                         {"amplitude": (1e300, 0, 0)}]
    cases += [("trajectory", {"trajectory": v}) for v in tr_bad]
    for key in ("position_std", "heading_std", "process_noise"):
        cases += [(key, {key: v}) for v in (-1.0, math.nan, "1", True, None, math.inf, [1.0], np.float32("nan"))]
    for key in ("outage", "current"):
        cases += [(key, {key: v}) for v in ((1.0,), "ab", (math.nan, 0.0), (True, 1.0), None, (1, 2, 3), 5.0)]
    cases += [("current", {"current": (-1.0, 0.0)}), ("outage", {"outage": (-5.0, 10.0)})]
    cases += [("speed", {"speed": 3}), ("setpoints", {"setpoint": [0, 0, 0], "setpoints": [[0, 1, 1, 0]]}),
              ("setpoints", {"setpoints": [[0, 1, 1, 0]], "trajectory": {}}), ("options", [1, 2]),
              ("options", "setpoint")]
    return cases


def action_cases() -> list[Any]:
    return [np.array([True, False, True]), True, [True, False, True], np.array([1 + 1j, 0, 0]), [1j, 0, 0],
            "abc", ["a", "b", "c"], np.array(["1", "0", "0"]), np.array([0, 0, 0], dtype=object), None,
            [[0, 0, 0]], [0.0, 0.0], [[0.0], [0.0, 0.0]], {"a": 1}, np.array([np.nan, 0, 0]), [0, math.inf, 0],
            np.zeros((1, 3)), np.float64(0.5), [None, 0, 0], np.array([0, 0, 0], dtype=np.float16) * np.nan]


def vector_action_cases() -> list[tuple[int | None, Any]]:
    """(index of the bad sub-env or None, actions) for a 3-env vector env."""
    z = [0.0, 0.0, 0.0]
    return [(1, [z, [0.0, 0.0], z]), (2, [z, z, "abc"]), (1, [z, [True, False, True], z]), (0, [[1j, 0, 0], z, z]),
            (None, np.zeros((3, 3), dtype=bool)), (None, np.zeros((3, 3), dtype=complex)), (None, "abc"),
            (None, np.zeros((2, 3))), (None, [z, z]), (2, [z, z, [0.0, math.nan, 0.0]]), (1, [z, None, z]),
            (None, np.zeros((3, 3), dtype=object)), (0, [[0.0, 0.0, 0.0, 0.0], z, z])]


def _classify(exc: BaseException | None, names: tuple[str, ...]) -> str:
    if exc is None:
        return "accepted"
    msg = str(exc)
    return "clear" if all(n in msg for n in names) else "unnamed"


def run_config(verbose: bool) -> Counter:
    counts: Counter = Counter()
    for name, kwargs in config_cases():
        exc = None
        try:
            env = DPEnv(**kwargs)
            env.reset(seed=0)
            env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        except Exception as e:
            exc = e
        kind = _classify(exc, ("vessel",) if name == "vessel" else (name,))
        counts[kind] += 1
        if verbose and kind != "clear":
            print(f"  config {kind:8s} {kwargs!r:.90s} -> {type(exc).__name__ if exc else ''}: {str(exc)[:90]}")
    return counts


def run_options(verbose: bool) -> Counter:
    counts: Counter = Counter()
    for name, options in option_cases():
        env, twin = DPEnv(), DPEnv()
        env.reset(seed=0)
        twin.reset(seed=0)
        exc = None
        try:
            env.reset(options=options)
        except Exception as e:
            exc = e
        kind = _classify(exc, (name,) if name not in ("speed", "options") else ("option",))
        counts[kind] += 1
        if exc is not None and not np.array_equal(env.reset()[0], twin.reset()[0]):
            counts["refused but generator advanced"] += 1
        if verbose and kind != "clear":
            print(f"  option {kind:8s} {options!r:.90s} -> {type(exc).__name__ if exc else ''}: {str(exc)[:90]}")
    return counts


def _refusal(env: Any, action: Any) -> tuple[BaseException | None, bool]:
    """The exception ``env.step(action)`` raised (None: accepted) and whether the env's state changed anyway."""
    before = env._kernel.b.S.copy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            env.step(action)
        except Exception as e:
            return e, not np.array_equal(env._kernel.b.S, before)
    return None, False


def run_actions(verbose: bool) -> Counter:
    counts: Counter = Counter()
    cases = [(DPEnv, None, a) for a in action_cases()] + [(lambda: DPVectorEnv(3), idx, a)
                                                          for idx, a in vector_action_cases()]
    for make, idx, a in cases:
        env = make()
        env.reset(seed=0)
        exc, changed = _refusal(env, a)
        kind = _classify(exc, ("action",) if idx is None else ("action", f"sub-env {idx}"))
        counts[kind] += 1
        counts["refused but state changed"] += changed
        if verbose and kind != "clear":
            label = "vector" if isinstance(env, DPVectorEnv) else "action"
            print(f"  {label} {kind:8s} {a!r:.60s} -> {type(exc).__name__ if exc else ''}: {str(exc)[:90]}")
    return +counts


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--verbose", action="store_true", help="list every case that is not a clear error")
    args = p.parse_args()
    for title, fn in (("config values", run_config), ("reset options", run_options), ("actions", run_actions)):
        c = fn(args.verbose)
        total = c["clear"] + c["unnamed"] + c["accepted"]
        extra = "".join(f", {k}: {v}" for k, v in c.items() if k not in ("clear", "unnamed", "accepted"))
        print(f"{title}: {total} bad inputs: {c['clear']} clear errors, {c['unnamed']} unnamed errors, "
              f"{c['accepted']} silently accepted{extra}")


if __name__ == "__main__":
    main()
