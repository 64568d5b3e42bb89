"""Counter-based Gaussian noise streams for sensors, process noise and disturbances.

Every episode draws one 64-bit key from the env's ``self.np_random`` at ``reset``; the noise of
draw ``i`` in that episode is then a pure function ``normal(key, i)``: a SplitMix64 hash of
``(key, i)`` gives independent uniforms and Marsaglia's polar method turns each accepted pair
into two standard normal numbers. This makes the noise

* reproducible under ``reset(seed=...)`` (the key comes from ``np_random``),
* identical between the single env and the native vector env (no shared generator state, so a
  vector env of N sub-envs seeded ``s + i`` equals N single envs seeded ``s + i`` exactly),
* cheap inside compiled code (no buffers, no Python calls, 16 bytes of state per env).

Draw addresses: the time index ``k`` owns ``SLOTS_PER_STEP`` consecutive draws
(``i = SLOTS_PER_STEP * k + slot``); the slot constants below say which process uses which.
"""

from __future__ import annotations

import math

import numba
import numpy as np

SLOTS_PER_STEP = 32
SLOT_PROCESS = 0  # 3 draws: body-frame process-noise force over [t_k, t_k+1)
SLOT_MEAS = 4  # 3 draws: DGPS x, y and gyro heading noise at t_k
SLOT_DIST = 8  # 6 draws: current speed, direction, bias (3), gust
SLOT_WAVE = 14  # 6 draws: wave-frequency filters (2 per DOF)
# slots 20..31 are reserved

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2^-53


@numba.njit(cache=True, inline="always")
def _splitmix(key, i):
    z = key + (i + np.uint64(1)) * _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@numba.njit(cache=True, inline="always")
def uniform(key, i):
    """Uniform number in (0, 1) for draw ``i`` of stream ``key`` (53-bit resolution)."""
    return ((_splitmix(key, np.uint64(i)) >> _S11) + 0.5) * _INV53


@numba.njit(cache=True, inline="always")
def normal_pair(key, i):
    """Standard normal numbers for draws ``i`` and ``i + 1`` (``i`` even), by Marsaglia's polar method.

    Attempt ``j`` uses the uniforms at addresses ``64 i + 2 j`` and ``64 i + 2 j + 1``, so the
    rejection loop stays a pure function of ``(key, i)``.
    """
    base = np.int64(i) * np.int64(64)
    for j in range(32):
        u = 2.0 * uniform(key, base + np.int64(2 * j)) - 1.0
        v = 2.0 * uniform(key, base + np.int64(2 * j + 1)) - 1.0
        q = u * u + v * v
        if 0.0 < q < 1.0:
            f = math.sqrt(-2.0 * math.log(q) / q)
            return u * f, v * f
    return 0.0, 0.0  # probability 0.2146^32 < 1e-21


@numba.njit(cache=True)
def normals(key, k, slot, out):
    """Fill ``out`` (n,) with the normals of time index ``k`` from ``slot`` on (``slot`` even)."""
    base = np.int64(SLOTS_PER_STEP * k + slot)
    n = out.shape[0]
    j = 0
    while j < n:
        a, b = normal_pair(key, base + j)
        out[j] = a
        if j + 1 < n:
            out[j + 1] = b
        j += 2


def draw_key(rng: np.random.Generator) -> int:
    """A fresh stream key in [0, 2^53) drawn from ``rng`` (the env's ``np_random``).

    53 bits so that the key is stored exactly in the env's float64 state row.
    """
    return int(rng.integers(0, 2**53, dtype=np.int64))


def sample_normals(key: int, k: int, slot: int, n: int) -> np.ndarray:
    """Python access to the stream (for tests and analysis)."""
    out = np.empty(n)
    normals(np.uint64(key), np.int64(k), np.int64(slot), out)
    return out


__all__ = [
    "SLOTS_PER_STEP",
    "SLOT_DIST",
    "SLOT_MEAS",
    "SLOT_PROCESS",
    "SLOT_WAVE",
    "draw_key",
    "normal_pair",
    "normals",
    "sample_normals",
    "uniform",
]
