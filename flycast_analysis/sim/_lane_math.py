"""Branch-free sin/cos, exp and normal CDF for the batch kernel's lane loops.

A call into libm cannot be vectorised, so a lane loop that calls ``sin``,
``exp`` or ``erf`` runs scalar (:mod:`._batch_kernel`, Notes, point 4). These
are the same algorithms written without branches or calls (every case
evaluated, one selected), inlined into the kernel:

* :func:`sincos`: fdlibm's ``__kernel_sin``/``__kernel_cos`` after a
  Cody-Waite reduction by pi/2; within 1 ulp of libm (exact for ~97 % of
  arguments, measured over |x| < 1e4).
* :func:`exp`: fdlibm's ``__ieee754_exp`` (Cody-Waite reduction by ln 2, its
  rational form of the remainder, 2**k built from bits); within 1 ulp of
  numpy's and libm's (exact for ~90 %, measured over [-745, 0]).
* :func:`ndtr`: cephes' ``ndtr`` as scipy computes it, the erf and both
  erfc rational forms evaluated and one selected; within 4 ulp of scipy's
  (exact for ~96 %, measured over [-40, 40]; the differences come from exp).

``tests/sim/test_fast_math.py`` measures these bounds. numba's disk cache of
the kernel checks only the kernel's own source file, so the kernel keys its
cache on :data:`SOURCE_DIGEST` of this one as well.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic

__all__ = ["SOURCE_DIGEST", "exp", "ndtr", "sincos"]

#: SHA-256 of this file: a cell of the kernel's closure, so that a change
#: here recompiles the cached kernel.
SOURCE_DIGEST = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


# Constants of fdlibm's e_rem_pio2.c (medium case), k_sin.c and k_cos.c
# (Copyright (C) 1993 by Sun Microsystems, Inc.: "Permission to use, copy,
# modify, and distribute this software is freely granted, provided that this
# notice is preserved.").
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of pi/2
_PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
_PIO2_3 = 2.02226624871116645580e-21  # next 33 bits
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@numba.njit(inline="always", error_model="numpy")
def sincos(x):  # type: ignore[no-untyped-def]
    """(sin x, cos x) without branches or calls, so a loop of it vectorises (module docstring).

    Valid for |x| < 2**19 pi/2 (j * _PIO2_1 exact); a rod's link angles stay
    within a few turns.
    """
    j = np.floor(x * _TWO_OVER_PI + 0.5)
    # x - j pi/2 in two doubles (y, yy), fdlibm's second iteration
    r = x - j * _PIO2_1
    w = j * _PIO2_2
    y0 = r - w
    w = j * _PIO2_3 - ((r - y0) - w)
    y = y0 - w
    yy = (y0 - y) - w
    z = y * y
    v = z * y
    zz = z * z
    rs = _S2 + z * (_S3 + z * _S4) + z * zz * (_S5 + z * _S6)
    s = y - ((z * (0.5 * yy - v * rs) - yy) - v * _S1)
    rc = z * (_C1 + z * (_C2 + z * _C3)) + zz * zz * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    one_hz = 1.0 - hz
    c = one_hz + (((1.0 - one_hz) - hz) + (z * rc - y * yy))
    quadrant = j - 4.0 * np.floor(j * 0.25)
    odd = quadrant == 1.0 or quadrant == 3.0
    sin_x = c if odd else s
    cos_x = s if odd else c
    sin_x = -sin_x if quadrant >= 2.0 else sin_x
    cos_x = -cos_x if (quadrant == 1.0 or quadrant == 2.0) else cos_x
    return sin_x, cos_x


@intrinsic
def _f64_from_bits(typingctx: Any, bits: Any) -> Any:
    """The float64 whose IEEE 754 bit pattern is the integer ``bits`` (a bitcast, no conversion)."""
    if not isinstance(bits, types.Integer):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        word = context.cast(builder, args[0], bits, types.int64)
        return builder.bitcast(word, context.get_value_type(types.float64))

    return types.float64(bits), codegen


# Constants of fdlibm's e_exp.c (same notice as above): ln 2 in two parts
# (the high part has 32 trailing zero bits, so k * _LN2_HI is exact) and the
# minimax polynomial of the remainder.
_INV_LN2 = 1.44269504088896338700e00
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_P1 = 1.66666666666666019037e-01
_P2 = -2.77777777770155933842e-03
_P3 = 6.61375632143793436117e-05
_P4 = -1.65339022054652515390e-06
_P5 = 4.13813679705723846039e-08


@numba.njit(inline="always", error_model="numpy")
def exp(x):  # type: ignore[no-untyped-def]
    """exp x without branches or calls, so a loop of it vectorises (module docstring).

    fdlibm's ``__ieee754_exp``: x = k ln 2 + r with |r| <= ln 2 / 2, exp r
    from the rational form of its polynomial, times 2**k. Overflows to inf
    above ~709.78 and underflows (through the subnormals, rounded once) to 0
    below ~-745.13, as libm; NaN stays NaN.
    """
    # beyond these exp is inf or 0 whatever k is; the clip keeps 2**k's
    # exponent fields below in range
    x = min(max(x, -746.0), 710.0)
    k = np.floor(x * _INV_LN2 + 0.5)
    hi = x - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    # 2**k in two normal factors (k in [-1076, 1024]): the first product is
    # exact, the second rounds once, also when the result is subnormal or
    # overflows
    ki = np.int64(k)
    k1 = ki >> 1
    k2 = ki - k1
    return (y * _f64_from_bits((k1 + 1023) << 52)) * _f64_from_bits((k2 + 1023) << 52)


# Constants of cephes ndtr.c (Cephes Math Library Release 2.2, Copyright
# 1984, 1987, 1988, 1992 by Stephen L. Moshier), as scipy.special.ndtr
# uses them: erf x = x T(x²) / U(x²) for |x| < 1; erfc x = exp(-x²) P(x) / Q(x)
# for 1 <= x < 8, exp(-x²) R(x) / S(x) beyond. Highest power first; U, Q and
# S have an implicit leading 1.
_NDTR_P = (
    2.46196981473530512524e-10,
    5.64189564831068821977e-1,
    7.46321056442269912687e0,
    4.86371970985681366614e1,
    1.96520832956077098242e2,
    5.26445194995477358631e2,
    9.34528527171957607540e2,
    1.02755188689515710272e3,
    5.57535335369399327526e2,
)
_NDTR_Q = (
    1.32281951154744992508e1,
    8.67072140885989742329e1,
    3.54937778887819891062e2,
    9.75708501743205489753e2,
    1.82390916687909736289e3,
    2.24633760818710981792e3,
    1.65666309194161350182e3,
    5.57535340817727675546e2,
)
_NDTR_R = (
    5.64189583547755073984e-1,
    1.27536670759978104416e0,
    5.01905042251180477414e0,
    6.16021097993053585195e0,
    7.40974269950448939160e0,
    2.97886665372100240670e0,
)
_NDTR_S = (
    2.26052863220117276590e0,
    9.39603524938001434673e0,
    1.20489539808096656605e1,
    1.70814450747565897222e1,
    9.60896809063285878198e0,
    3.36907645100081516050e0,
)
_NDTR_T = (
    9.60497373987051638749e0,
    9.00260197203842689217e1,
    2.23200534594684319226e3,
    7.00332514112805075473e3,
    5.55923013010394962768e4,
)
_NDTR_U = (
    3.35617141647503099647e1,
    5.21357949780152679795e2,
    4.59432382970980127987e3,
    2.26290000613890934246e4,
    4.92673942608635921086e4,
)
#: cephes MAXLOG, ln of the largest double: erfc underflows to 0 beyond.
_MAXLOG = 7.09782712893383996843e2
_SQRT1_2 = 0.70710678118654752440


@numba.njit(inline="always", error_model="numpy")
def _polevl(x, coef):  # type: ignore[no-untyped-def]
    """cephes polevl: the polynomial with coefficients ``coef`` (highest power first) at x."""
    y = coef[0]
    for i in range(1, len(coef)):
        y = y * x + coef[i]
    return y


@numba.njit(inline="always", error_model="numpy")
def _p1evl(x, coef):  # type: ignore[no-untyped-def]
    """cephes p1evl: as :func:`_polevl` with an implicit leading coefficient 1."""
    y = x + coef[0]
    for i in range(1, len(coef)):
        y = y * x + coef[i]
    return y


@numba.njit(inline="always", error_model="numpy")
def ndtr(a):  # type: ignore[no-untyped-def]
    """The standard normal CDF as scipy.special.ndtr (cephes) computes it, without branches.

    Branch- and call-free so that a loop of it vectorises (module docstring).
    ndtr a = 0.5 + 0.5 erf(x) for |x| < 1, else 0.5 erfc(|x|) or 1 minus
    that, x = a / sqrt 2. (cephes switches to erfc at |x| = 1/sqrt 2, but its
    erfc is 1 - erf below 1, which gives the same bits.) All the rational
    forms are evaluated and one is selected, with a single division.
    """
    x = a * _SQRT1_2
    z = abs(x)
    w = x * x
    num_erf = x * _polevl(w, _NDTR_T)
    den_erf = _p1evl(w, _NDTR_U)
    near = z < 8.0
    num_erfc = exp(-z * z) * (_polevl(z, _NDTR_P) if near else _polevl(z, _NDTR_R))
    den_erfc = _p1evl(z, _NDTR_Q) if near else _p1evl(z, _NDTR_S)
    small = z < 1.0
    y = 0.5 * ((num_erf if small else num_erfc) / (den_erf if small else den_erfc))
    # cephes returns 0 where exp(-z²) would underflow (also keeps inf / inf
    # out for infinite a)
    y = 0.0 if z * z > _MAXLOG else y
    tail = 1.0 - y if x > 0.0 else y
    return 0.5 + y if small else tail
