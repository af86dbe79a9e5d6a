"""MINPACK's ``lmder`` (Levenberg-Marquardt) as :func:`scipy.optimize.leastsq` calls it.

``import scipy.optimize`` costs about 0.25-0.5 s of CPU time (it loads
scipy.sparse, scipy.spatial, scipy.linalg and the linear-programming code),
more than ten analyses of a take. The identification needs one compiled
function of it, ``scipy.optimize._minpack._lmder``, which loads in about a
millisecond. :func:`lmder` calls that function with the arguments
``leastsq(func, x0, Dfun=jac, col_deriv=True, ...)`` gives it, so the result is
the same to the bit (``tests/test_fast_numerics.py`` checks it).

Where ``scipy.optimize`` is imported already, or where the compiled module
cannot be loaded on its own or does not behave as expected on a small
known problem (another SciPy version), :func:`scipy.optimize.leastsq` itself
is called.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

_F64 = NDArray[np.float64]
_state: dict[str, Any] = {}


def _load_minpack() -> Any:
    """The compiled ``scipy.optimize._minpack``, without running scipy.optimize's init; or None."""
    import scipy

    try:
        folder = Path(scipy.__file__).parent / "optimize"
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = folder / f"_minpack{suffix}"
            if path.is_file():
                break
        else:
            return None
        spec = importlib.util.spec_from_file_location("scipy.optimize._minpack", path)
        if spec is None or spec.loader is None:
            return None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        if not _behaves(module._lmder):
            return None
        return module
    except (ImportError, OSError, AttributeError, TypeError, ValueError):
        return None


def _behaves(lmder_c: Callable[..., Any]) -> bool:
    """The compiled function takes leastsq's arguments and solves a small line fit."""
    t = np.linspace(0.0, 1.0, 5)
    y = 2.0 + 3.0 * t
    jt = np.vstack([np.ones_like(t), t])
    x, info = lmder_c(
        lambda p: p[0] + p[1] * t - y,
        lambda p: jt,
        np.zeros(2),
        (),
        0,
        1,
        1e-12,
        1e-12,
        1e-12,
        100,
        100.0,
        None,
    )
    return bool(info in (1, 2, 3, 4) and np.allclose(x, [2.0, 3.0], rtol=0, atol=1e-10))


def lmder(
    fun: Callable[[_F64], _F64],
    jac_t: Callable[[_F64], _F64],
    x0: _F64,
    *,
    ftol: float,
    xtol: float,
    gtol: float,
    maxfev: int,
    factor: float,
    diag: _F64,
) -> _F64:
    """The point ``scipy.optimize.leastsq(fun, x0, Dfun=jac_t, col_deriv=True, ...)`` returns.

    Parameters
    ----------
    fun : callable
        Residuals r(p), shape (m,).
    jac_t : callable
        Transposed Jacobian dr/dp, shape (n, m) (``col_deriv=True``).
    x0 : ndarray, shape (n,)
        Start (not modified).
    ftol, xtol, gtol, maxfev, factor, diag
        As :func:`scipy.optimize.leastsq`.
    """
    if "minpack" not in _state and "scipy.optimize" not in sys.modules:
        _state["minpack"] = _load_minpack()
    if "scipy.optimize" in sys.modules or _state.get("minpack") is None:
        from scipy.optimize import leastsq

        x, *_ = leastsq(
            fun,
            x0,
            Dfun=jac_t,
            full_output=True,
            col_deriv=True,
            ftol=ftol,
            xtol=xtol,
            gtol=gtol,
            maxfev=maxfev,
            factor=factor,
            diag=diag,
        )
        return np.asarray(x, dtype=float)
    start = np.asarray(x0).flatten()  # leastsq's copy: MINPACK works in place
    n = start.size
    m = np.atleast_1d(fun(start[:n])).shape[0]  # leastsq's shape checks (and their calls)
    if n > m:
        raise TypeError(
            f"Improper input: func input vector length N={n} must not exceed func output "
            f"vector length M={m}"
        )
    if np.shape(jac_t(start[:n])) != (n, m):
        raise TypeError(f"lmder: the Jacobian must have shape {(n, m)} (col_deriv)")
    x, _info = _state["minpack"]._lmder(
        fun, jac_t, start, (), 0, 1, ftol, xtol, gtol, maxfev, factor, diag
    )
    return np.asarray(x, dtype=float)


__all__ = ["lmder"]
