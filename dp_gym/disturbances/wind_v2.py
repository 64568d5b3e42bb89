"""-v2 wind: Blendermann's load (:func:`dp_gym.loads.wind_force`) on the relative wind, and a gust from a cited
spectrum realised as a filter.

Speed ``V_w = wind_speed + g_1 + g_2`` along ``wind_direction`` (the direction the air moves *to*); ``g_1, g_2``
two first-order Gauss-Markov components (exact AR(1) over ``dt``). With ``wind_gust_model="npd"`` their
variances and time constants are fitted (least squares on the log spectrum, 0.0005-0.5 Hz) to the NPD
(ISO 19901-1:2015, [A.7.2]; Andersen & Løvseth) spectrum of the longitudinal gust at z = 10 m for the 1-h mean
``U_0 = wind_speed``::

    S(f) = 320 (U_0/10)^2 (z/10)^0.45 / (1 + x^n)^(5/(3n)),  x = 172 f (z/10)^(2/3) (U_0/10)^-0.75,  n = 0.468

(``S`` in m^2/s^2 per Hz, ``f`` in Hz), a sum of two Lorentzians ``4 sigma^2 T / (1 + (2 pi f T)^2)``. With
``"first_order"`` one component has ``wind_gust_std`` and ``wind_gust_time_constant``. The relative air velocity
in the body frame is ``J^T(psi) V_w (cos, sin) - (u, v)``; the load is evaluated at the start of the step and held.
On with ``physics="v2"`` and ``wind_speed > 0`` (then :mod:`~dp_gym.disturbances.wind` is off). Config fields:
``wind_speed``, ``wind_direction``, ``wind_gust_model``, ``wind_gust_std``, ``wind_gust_time_constant``,
``wind_area_frontal``, ``wind_area_lateral``.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np
from scipy.optimize import least_squares

from dp_gym import loads
from dp_gym.disturbances.current import ar1
from dp_gym.disturbances.process import Process
from dp_gym.layout import Layout
from dp_gym.noise import PROCESS_SLOTS

NPD_N = 0.468  # ISO 19901-1 NPD spectrum exponent
FIT_BAND = (5e-4, 0.5)  # [Hz] the band the two-component filter is fitted over

PARAMS = Layout("disturbances.wind_v2.params", (
    ("w2_on", 1),  # the gate: physics="v2" and wind_speed > 0
    ("w2", 4),  # mean speed, cos, sin of the direction (to), unused
    ("w2_ar", 4),  # AR(1) factor and innovation std of the two gust components
    ("w2_std", 2),  # stationary std of the components (the initial draw)
    ("w2_k", loads.N_COEFFS),  # dp_gym.loads.COEFFS of the vessel
))
STATE = Layout("disturbances.wind_v2.state", (("gust2", 2),))  # the two gust components [m/s]
_W, _AR, _STD, _K = (PARAMS.off(f) for f in ("w2", "w2_ar", "w2_std", "w2_k"))


def npd_spectrum(f: np.ndarray, u0: float, z: float = 10.0) -> np.ndarray:
    """NPD (ISO 19901-1) one-sided gust spectrum [m^2/s^2/Hz] at frequency ``f`` [Hz], 1-h mean ``u0`` [m/s]."""
    f = np.asarray(f, dtype=np.float64)
    x = 172.0 * f * (z / 10.0) ** (2.0 / 3.0) * (u0 / 10.0) ** -0.75
    return 320.0 * (u0 / 10.0) ** 2 * (z / 10.0) ** 0.45 / (1.0 + x**NPD_N) ** (5.0 / (3.0 * NPD_N))


def lorentz(f: np.ndarray, std: float, T: float) -> np.ndarray:
    """One-sided spectrum [.../Hz] of a first-order Gauss-Markov process with stationary std and time constant T."""
    return 4.0 * std**2 * T / (1.0 + (2.0 * math.pi * np.asarray(f) * T) ** 2)


#: :func:`fit_npd_filter` at the wind speeds of the registered ids and the dp-bench-v2 scenarios, frozen. The fit is
#: iterative and its result moves in the 9th significant digit with numpy's SIMD dispatch (on an AVX-512 machine
#: numpy's exp, log and power differ in the last bit from its X86-64-v3 ones), which made those ids' seed-0
#: trajectories and the suite's episodes depend on the CPU. These are the fit's values on the X86-64-v3 dispatch,
#: the one every -v2 digest and dp-bench-v2 result was recorded on, regenerated on any machine by
#: ``NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL" python -m dp_gym.disturbances.wind_v2`` (and tested to equal a
#: live fit to 1e-6 relative). Other wind speeds are fitted live (CPU-dependent in the last digits).
NPD_FROZEN: dict[float, tuple[float, float, float, float]] = {
    12.0: (float.fromhex('0x1.ced4228a67e0ap-1'), float.fromhex('0x1.33fac406b5fc0p+5'),
            float.fromhex('0x1.c48fd5d673117p-1'), float.fromhex('0x1.0fefd5238170cp+1')),
    13.447968750000001: (float.fromhex('0x1.0bbbbec76579bp+0'), float.fromhex('0x1.2a4fd8c3e0628p+5'),
                          float.fromhex('0x1.0b3b59587d628p+0'), float.fromhex('0x1.095197a048431p+1')),
    17.149687500000002: (float.fromhex('0x1.6cf5a121c7a5ap+0'), float.fromhex('0x1.1690dcfdbd2a6p+5'),
                          float.fromhex('0x1.7ca02193ef5a8p+0'), float.fromhex('0x1.f6f0ee25fe492p+0')),
    18.0: (float.fromhex('0x1.84155fe082262p+0'), float.fromhex('0x1.12c754b2011a1p+5'),
            float.fromhex('0x1.984bd4cfe2596p+0'), float.fromhex('0x1.f186b6aa6b0d0p+0')),
    20.36525390625: (float.fromhex('0x1.c5c7d01a2c670p+0'), float.fromhex('0x1.09554c6333f5ep+5'),
                      float.fromhex('0x1.e83190c64f0f5p+0'), float.fromhex('0x1.e3e07eaafb149p+0')),
    20.47: (float.fromhex('0x1.c8bc0a6e49ac9p+0'), float.fromhex('0x1.08f26fe9527bfp+5'),
             float.fromhex('0x1.ebd3debe60fc1p+0'), float.fromhex('0x1.e35077a3c7f8cp+0')),
    22.045: (float.fromhex('0x1.f594a5efa1a06p+0'), float.fromhex('0x1.036cc6051599fp+5'),
              float.fromhex('0x1.11b43af312459p+1'), float.fromhex('0x1.db3b091598b43p+0')),
}


def fit_npd_filter(u0: float) -> tuple[float, float, float, float]:
    """``(std_1, T_1, std_2, T_2)`` of two first-order components whose summed spectrum fits the NPD spectrum
    at ``u0`` [m/s] (least squares on log S over :data:`FIT_BAND`, log-spaced)."""
    f = np.geomspace(*FIT_BAND, 200)
    target = np.log(npd_spectrum(f, u0))
    scale = 1.0 / (172.0 * (u0 / 10.0) ** -0.75)  # the spectrum's knee [Hz]

    def resid(p):
        s1, t1, s2, t2 = np.exp(p)
        return np.log(lorentz(f, s1, t1) + lorentz(f, s2, t2)) - target

    var = float(np.trapezoid(npd_spectrum(np.geomspace(1e-6, 50.0, 4000), u0), np.geomspace(1e-6, 50.0, 4000)))
    p0 = np.log([math.sqrt(0.7 * var), 1.0 / (2 * math.pi * scale), math.sqrt(0.3 * var), 0.1 / (2 * math.pi * scale)])
    sol = least_squares(resid, p0)
    s1, t1, s2, t2 = (float(v) for v in np.exp(sol.x))
    return (s1, t1, s2, t2) if t1 >= t2 else (s2, t2, s1, t1)


@functools.lru_cache(maxsize=64)
def npd_filter(u0: float) -> tuple[float, float, float, float]:
    """:func:`fit_npd_filter`, from :data:`NPD_FROZEN` at the wind speeds listed there (the same on every CPU)."""
    return NPD_FROZEN.get(float(u0)) or fit_npd_filter(u0)


def gust_components(cfg) -> tuple[float, float, float, float]:
    """``(std_1, T_1, std_2, T_2)`` of the gust for ``cfg`` (the second component is off for ``first_order``)."""
    if cfg.wind_gust_model == "npd":
        return npd_filter(float(cfg.wind_speed))
    return cfg.wind_gust_std, cfg.wind_gust_time_constant, 0.0, 1.0


def pack(cfg) -> dict:
    if not active(cfg):
        return {}
    s1, t1, s2, t2 = gust_components(cfg)
    a1, q1 = ar1(t1, s1, cfg.dt)
    a2, q2 = ar1(t2, s2, cfg.dt)
    return {"w2_on": 1.0, "w2": (cfg.wind_speed, math.cos(cfg.wind_direction), math.sin(cfg.wind_direction), 0.0),
            "w2_ar": (a1, q1, a2, q2), "w2_std": (s1, s2),
            "w2_k": loads.vessel_coefficients(cfg.vessel, cfg.wind_area_frontal, cfg.wind_area_lateral)}


def active(cfg) -> bool:
    return cfg.physics == "v2" and cfg.wind_speed > 0


def initial(K: np.ndarray, z: np.ndarray) -> np.ndarray:
    return K[_STD : _STD + 2] * z[:2]


@numba.njit(cache=True, inline="always")
def step(A, o, st, j, K, n, x, y, psi, c, s, u, v, r, vcx, vcy):
    """The Blendermann load of the relative wind over this step; advance the two gust components."""
    g1 = A[o + j]
    g2 = A[o + st + j]
    Vw = K[_W] + g1 + g2
    wx = Vw * K[_W + 1]
    wy = Vw * K[_W + 2]
    A[o + j] = K[_AR] * g1 + K[_AR + 1] * n[0]
    A[o + st + j] = K[_AR + 2] * g2 + K[_AR + 3] * n[1]
    return loads.wind_force(K, _K, c * wx + s * wy - u, -s * wx + c * wy - v)


PROCESS = Process(name="wind_v2", params=PARAMS, state=STATE, draws=2, init_draws=2, output="force", step=step,
                  pack=pack, active=active, initial=initial, gate="w2_on", slot=PROCESS_SLOTS["wind_v2"],
                  init_from_key=True)


if __name__ == "__main__":  # regenerate NPD_FROZEN (run it on the X86-64-v3 dispatch: see NPD_FROZEN)
    for _u in NPD_FROZEN:
        _h = [f"float.fromhex({x.hex()!r})" for x in fit_npd_filter(_u)]
        print(f"    {_u!r}: ({_h[0]}, {_h[1]},\n        {' ' * len(repr(_u))}{_h[2]}, {_h[3]}),")
