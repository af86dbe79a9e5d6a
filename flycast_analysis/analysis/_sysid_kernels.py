"""Compiled residual and Jacobian of the modes model, for :func:`nls_modes`.

The Levenberg-Marquardt fit of the identification calls the residual and
the Jacobian a few hundred times on ~100 samples, where numpy's per-call
overhead is most of the cost. These kernels do the products and sums of
:func:`flycast_analysis.analysis._sysid_methods._model_from_terms` and
``_jacobian_t_from_terms`` in one pass, in the same order and with the same
IEEE operations (no fast-math, so no reassociation or fused multiply-adds),
so the values are bitwise those of the numpy code; the exponentials and
sinusoids stay numpy's. Imported on first use so that numba does not load
with :mod:`flycast_analysis.analysis`.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True, error_model="numpy")
def residual_kernel(
    p: NDArray[np.float64],
    t: NDArray[np.float64],
    y: NDArray[np.float64],
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    e: NDArray[np.float64],
    c: NDArray[np.float64],
    s: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Model minus data [m]: p0 + p1 t + sum_k e_k (a_k c_k + b_k s_k) - y."""
    n_modes, n = e.shape
    out = np.empty(n)
    for i in range(n):
        v = p[0] + p[1] * t[i]
        for k in range(n_modes):
            v = v + e[k, i] * (a[k] * c[k, i] + b[k] * s[k, i])
        out[i] = v - y[i]
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def jacobian_t_kernel(
    n_par: int,
    t: NDArray[np.float64],
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    e: NDArray[np.float64],
    c: NDArray[np.float64],
    s: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Transposed Jacobian (n_par, N), rows in the order of the parameter vector."""
    n_modes, n = e.shape
    JT = np.empty((n_par, n))
    for i in range(n):
        ti = t[i]
        JT[0, i] = 1.0
        JT[1, i] = ti
        for k in range(n_modes):
            ek, ck, sk = e[k, i], c[k, i], s[k, i]
            r = 2 + 4 * k
            JT[r, i] = ek * ck
            JT[r + 1, i] = ek * sk
            JT[r + 2, i] = (-ti * ek) * (a[k] * ck + b[k] * sk)
            JT[r + 3, i] = (ek * ti) * (-a[k] * sk + b[k] * ck)
    return JT
