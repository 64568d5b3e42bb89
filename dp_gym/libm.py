"""Elementary functions for the compiled kernels: ``sincos`` and ``log`` in plain float64 arithmetic.

Why not ``math.sin`` / ``math.log``: inside a loop over environments a libm call stops LLVM from
vectorising the loop (numba only vectorises them with Intel's SVML, and SVML's results differ from
glibc's in the last bit, so the trajectories would depend on what is installed). These functions are
branch-free straight-line code (selects, no calls), so LLVM vectorises every loop that uses them, and
they give the same bits on every x86-64 / ARM machine with IEEE float64 (no fast-math, no FMA
contraction: numba compiles without either).

Algorithms and constants are fdlibm's (Sun Microsystems, 1993): ``__kernel_sin`` / ``__kernel_cos``
minimax polynomials on [-pi/4, pi/4] with a three-part Cody-Waite reduction by pi/2, and
``__ieee754_log`` (reduction to [sqrt(2)/2, sqrt(2)), ``log(1+f)`` via ``s = f / (2 + f)``). Both are
within 1 ulp of the correctly rounded result (tested against ``math`` in ``tests/test_libm.py``).

Domain: ``sincos`` for ``|x| < 2^20 pi/2`` (about 1.6e6 rad; the reduction's partial products are
exact there), NaN in -> NaN out; ``log`` for positive normal numbers (the kernels call it on
uniforms in [2^-54, 1)).
"""

from __future__ import annotations

import numba
import numpy as np
from numba.cpython.unsafe.numbers import viewer

# Cody-Waite split of pi/2 (33 + 33 + 53 bits): k * PIO2_1 and k * PIO2_2 are exact for |k| < 2^20
_INVPIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624879595063154e-21
#: fdlibm's __kernel_sin S1..S6 and __kernel_cos C1..C6
_SIN = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
        2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_COS = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
        -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)

_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
#: fdlibm's log Lg1..Lg7
_LG = (6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01, 2.222219843214978396e-01,
       1.818357216161805012e-01, 1.531383769920937332e-01, 1.479819860511658591e-01)
_SQRT2 = 1.4142135623730951
_MANT = np.uint64(0x000FFFFFFFFFFFFF)
_ONE_BITS = np.uint64(0x3FF0000000000000)
_S52 = np.uint64(52)


@numba.njit(cache=True, inline="always")
def _poly6(z: float, p: tuple) -> float:
    """``p[0] + z p[1] + ... + z^5 p[5]`` by Horner's rule (fdlibm's evaluation order)."""
    return p[0] + z * (p[1] + z * (p[2] + z * (p[3] + z * (p[4] + z * p[5]))))


@numba.njit(cache=True, inline="always")
def sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x) [-] for ``|x| < 1.6e6`` rad, within 1 ulp (fdlibm kernels, no libm call)."""
    k = np.floor(x * _INVPIO2 + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3  # |r| <= pi/4
    z = r * r
    s = r + r * z * _poly6(z, _SIN)
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * _poly6(z, _COS))
    q = k - 4.0 * np.floor(0.25 * k)  # quadrant 0..3 (exact: k is an integer below 2^20)
    sn = s if q == 0.0 else (c if q == 1.0 else (-s if q == 2.0 else -c))
    cs = c if q == 0.0 else (-s if q == 1.0 else (-c if q == 2.0 else s))
    return sn, cs


@numba.njit(cache=True, inline="always")
def log(x: float) -> float:
    """Natural logarithm of a positive normal float64, within 1 ulp (fdlibm's algorithm, no libm call)."""
    bits = viewer(x, numba.uint64)
    e = np.float64(np.int64(bits >> _S52) - 1023)
    m = viewer((bits & _MANT) | _ONE_BITS, numba.float64)  # [1, 2)
    big = m > _SQRT2
    m = 0.5 * m if big else m
    e = e + 1.0 if big else e
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG[1] + w * (_LG[3] + w * _LG[5]))
    t2 = z * (_LG[0] + w * (_LG[2] + w * (_LG[4] + w * _LG[6])))
    R = t2 + t1
    hfsq = 0.5 * f * f
    return e * _LN2_HI - ((hfsq - (s * (hfsq + R) + e * _LN2_LO)) - f)


__all__ = ["log", "sincos"]
