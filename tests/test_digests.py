"""A trajectory digest per registered id: seed 0, 300 steps (past the failure for a failure id) of a fixed
open-loop action sequence, a hash of
the observations and rewards. A change to a seed's trajectory fails here, so a version bump (``-vN``) is never
forgotten: an old id's digest must never change; a new id adds its digest to :data:`DIGESTS`.

Regenerate (only for a NEW id): ``python tests/test_digests.py`` prints the table.
"""

from __future__ import annotations

import hashlib

import gymnasium as gym
import numpy as np
import pytest

import dp_gym  # noqa: F401  (registers the ids)
from dp_gym.envs.registration import ENV_SPECS

STEPS = 300
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def steps_for(env_id: str) -> int:
    """:data:`STEPS`, or past the failure (plus 100 steps) for an id that loses thrusters later."""
    kw = ENV_SPECS[env_id][1]
    if kw.get("failed_thrusters") or kw.get("failed_group"):
        return max(STEPS, round(kw.get("failure_time", 0.0) / kw.get("dt", 0.1)) + 100)
    return STEPS


def trajectory_digest(env_id: str, steps: int | None = None) -> str:
    """sha256 (first 16 hex digits) of the float32 observations and float64 rewards of seed 0."""
    steps = steps_for(env_id) if steps is None else steps
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    h = hashlib.sha256(np.asarray(obs, dtype=np.float32).tobytes())
    n = env.action_space.shape[0]
    phase = np.arange(n, dtype=np.float64)
    for k in range(steps):
        a = (0.4 * np.sin(0.03 * k + phase)).astype(np.float32)
        obs, r, term, trunc, _ = env.step(a)
        h.update(np.asarray(obs, dtype=np.float32).tobytes())
        h.update(np.float64(r).tobytes())
        if term or trunc:
            h.update(b"end")
            obs, _ = env.reset()
    env.close()
    return h.hexdigest()[:16]


DIGESTS: dict[str, str] = {
    "dp_gym/OSVStationKeeping-v2": "d5bb6b4f60e9db99",
    "dp_gym/OSVThrusterFailure-v2": "8a9669931bc2af81",
    "dp_gym/OSVThrusterStationKeeping-v2": "4e612742eaa701e0",
    "dp_gym/SupplyCurrent-v0": "84137e62029009ef",
    "dp_gym/SupplyCurrent-v1": "a2eaee960852ac3e",
    "dp_gym/SupplyCurrent-v2": "ae4c49b3ed817b8a",
    "dp_gym/SupplyCurrentWind-v0": "b5114e36cfca6886",
    "dp_gym/SupplyCurrentWind-v1": "a01c4d28a53698da",
    "dp_gym/SupplyCurrentWind-v2": "c3d418f08920093a",
    "dp_gym/SupplyModerateSea-v0": "0823927356cb4f1d",
    "dp_gym/SupplyModerateSea-v1": "4810796d9ee0f78d",
    "dp_gym/SupplyModerateSea-v2": "ae3d5f6fd0c3093f",
    "dp_gym/SupplyRoughSea-v0": "68bc7269d9f011f0",
    "dp_gym/SupplyRoughSea-v1": "4828681ab13a269f",
    "dp_gym/SupplyRoughSea-v2": "e891f82bab8745e5",
    "dp_gym/SupplyStationKeeping-v0": "55a4843e5c1e2f03",
    "dp_gym/SupplyStationKeeping-v1": "b7d697c3106ab36b",
    "dp_gym/SupplyStationKeeping-v2": "4d43380f44616892",
    "dp_gym/SupplyThrusterFailure-v0": "1ad6cdc2bd28ebf5",
    "dp_gym/SupplyThrusterFailure-v1": "cc7f561abbc1ae99",
    "dp_gym/SupplyThrusterFailure-v2": "be617909847cc6e4",
    "dp_gym/SupplyTracking-v0": "436f7a5875e0a86c",
    "dp_gym/SupplyTracking-v1": "50c973884bafdcbb",
    "dp_gym/SupplyTracking-v2": "97bcde915b3a89a3",
    "dp_gym/TankerMooring-v0": "ceafd93861c434c7",
    "dp_gym/TankerMooring-v1": "8a55d3f40cf99c71",
    "dp_gym/TankerMooring-v2": "db107f1646d88cd3",
}


def test_every_registered_id_has_a_digest():
    assert sorted(DIGESTS) == sorted(ENV_SPECS), "add the new id's digest (python tests/test_digests.py)"


@pytest.mark.parametrize("env_id", sorted(ENV_SPECS))
def test_trajectory_digest_unchanged(env_id):
    assert trajectory_digest(env_id) == DIGESTS.get(env_id), (
        f"{env_id}: the seed-0 trajectory changed; an existing id must stay bit-identical (bump -vN instead)")


def test_npd_fits_of_the_ids_and_the_v2_suite_are_frozen(monkeypatch):
    """The -v2 gust filter's least-squares fit moves in its last digits with numpy's SIMD dispatch (AVX-512 vs
    X86-64-v3): every wind speed an id or a dp-bench-v2 scenario uses reads the frozen fit (so their trajectories are
    the same on every CPU), and each frozen entry is the live fit to 1e-6."""
    import warnings

    from dp_gym.benchmark.scenarios import SUITES
    from dp_gym.disturbances import wind_v2

    for u, v in wind_v2.NPD_FROZEN.items():
        np.testing.assert_allclose(wind_v2.fit_npd_filter(u), v, rtol=1e-6, atol=0)
        assert wind_v2.npd_filter(u) == v
    live: list[float] = []
    fit = wind_v2.fit_npd_filter
    monkeypatch.setattr(wind_v2, "fit_npd_filter", lambda u0: (live.append(u0), fit(u0))[1])
    wind_v2.npd_filter.cache_clear()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for env_id in sorted(ENV_SPECS):
                gym.make(env_id).reset(seed=0)
            for s in SUITES["dp-bench-v2"].values():
                gym.make(s.env_id, **dict(s.env_kwargs or {})).reset(seed=0)
    finally:
        wind_v2.npd_filter.cache_clear()
    assert live == [], f"wind speeds fitted live (add them to NPD_FROZEN): {sorted(set(live))}"


if __name__ == "__main__":
    for env_id in sorted(ENV_SPECS):
        print(f'    "{env_id}": "{trajectory_digest(env_id)}",')
