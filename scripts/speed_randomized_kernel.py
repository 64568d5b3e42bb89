"""The compiled kernel alone (``Kernel.step``), plain against randomised rows, one randomised feature at a time.

Usage: ``python scripts/speed_randomized_kernel.py [N]`` (default 1024; the recipes' watch radius, 80 m).

The last line times the allocation an ``allocated`` row runs every step (:func:`dp_gym.actuators.allocate`, the
supply vessel's six thrusters) on the rows' own random commands: what such a row costs beyond a generalised one.
"""

from __future__ import annotations

import sys
import time

import numba
import numpy as np

from dp_gym.actuators import allocate, thrusters_for
from dp_gym.envs import DPVectorEnv
from dp_gym.vessel import get_vessel

OFF = {"p_current": 0, "p_wind": 0, "p_waves": 0, "p_model_error": 0, "p_outage": 0, "p_allocated": 0,
       "thrust_time_constant": [0, 0], "reference": {"hold": 1}}
SPECS = {"plain": None, "all off": OFF, "+model error": {**OFF, "p_model_error": 1.0},
         "+lag": {**OFF, "thrust_time_constant": [0.5, 1.5]}, "+current": {**OFF, "p_current": 1.0},
         "+allocated": {**OFF, "p_allocated": 1.0, "p_thruster_failure": 0.0}, "recipes": {"p_current": 0.6}}


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1024
    rng = np.random.default_rng(0)
    acts = [rng.uniform(-1, 1, (n, 3)).astype(np.float32) for _ in range(4)]
    for name, spec in SPECS.items():
        kw = {} if spec is None else {"randomization": spec}
        env = DPVectorEnv(n, with_info=False, max_episode_steps=3000, watch_radius=80.0, **kw)
        env.reset(seed=0)
        k, best = env._kernel, 0.0
        for _ in range(3):
            t0, steps = time.perf_counter(), 0
            while time.perf_counter() - t0 < 0.4:
                for a in acts:
                    k.step(a, None, False)
                steps += 4
            best = max(best, steps * n / (time.perf_counter() - t0))
        print(f"{name}: kernel {best / 1e6:.2f} M env-steps/s", flush=True)
    th = thrusters_for(get_vessel("supply"))
    B, fmax, ok = np.ascontiguousarray(th.B).ravel(), th.f_max.copy(), np.ones(th.m)
    tau = np.concatenate(acts)[:, :3].astype(np.float64) * get_vessel("supply").tau_max
    _allocate_all(tau[:8], B, fmax, ok)
    t0 = time.perf_counter()
    _allocate_all(tau, B, fmax, ok)
    print(f"allocation: {(time.perf_counter() - t0) / len(tau) * 1e9:.0f} ns per command ({len(tau)} random commands)",
          flush=True)


@numba.njit(cache=True)
def _allocate_all(tau, B, fmax, ok):
    f = np.empty(fmax.shape[0])
    s = 0.0
    for i in range(tau.shape[0]):
        allocate(tau[i], B, fmax, ok, f)
        s += f[0]
    return s


if __name__ == "__main__":
    main()
