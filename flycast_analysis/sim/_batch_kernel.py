"""The compiled kernels of the batch simulator: one cast per SIMD lane, chunks of casts per core.

:func:`batch_kernel` returns, for a number of links n, the numba function
that integrates a batch of casts (each its own rod and trajectory, one arm,
one step, one length) from each cast's static equilibrium. The front end,
:func:`~flycast_analysis.sim.simulate_batch`, packs the casts for it.

Notes
-----
*Layout.* Every per-cast array has the casts on its last axis, padded to a
multiple of the chunk width (:data:`LANES`, or :data:`NARROW_LANES` for a
small batch). A chunk of that many consecutive casts is one
``prange`` iteration (the chunks share the cores); inside a chunk every loop
over the casts ("lanes") is innermost and of constant trip count, so LLVM
turns it into vector instructions, one cast per vector element.

*What makes the lane loops vectorise* (each point was found by reading the
generated assembly: without it the loop stays scalar, ~3x slower):

1. The link count is a compile-time constant. :func:`batch_kernel` builds
   the kernel in a closure over ``n`` (cached on disk per n: numba keys the
   cache of a closure on its cell values), so the loops over links and joints
   unroll completely and a lane's mass matrix, right-hand side and stage
   slopes become registers.
2. Per-lane temporaries are fixed-size stack arrays (:func:`_stack`, an
   ``alloca``) that LLVM's SROA promotes to registers once those loops are
   unrolled; the loop nests are written rectangular (``if q < p`` rather
   than ``range(p)``) and split into small nests so the unroller accepts them.
3. A lane loop stores only into stack arrays (the chunk's state and base
   samples), never into an argument: LLVM cannot prove that two numba array
   arguments do not overlap and gives up when it would need more than a
   handful of run-time overlap checks. Results reach the output arrays in
   separate copy loops.
4. No libm calls, which cannot be vectorised: sin and cos, the Gaussian
   cast's exp and its normal CDF are the branch-free versions of
   :mod:`._lane_math` (:func:`~._lane_math.sincos`, :func:`~._lane_math.exp`,
   :func:`~._lane_math.ndtr`), within a few ulp of libm's, numpy's and
   scipy's.
5. A lane loop does not branch on a lane's trajectory kind: the quintic
   Hermite and the Gaussian are each evaluated on every lane of a chunk and
   selected per lane. A chunk of one kind skips the other kind's loops, so a
   Gaussian lane costs about what a table lane does (the front end groups
   the casts by kind, so that most chunks hold one).

The arithmetic of each lane is that of the single-cast path in the same order
(:func:`~flycast_analysis.sim.free_accelerations_kernel`, the RK4 of
:func:`~flycast_analysis.sim.simulate_rod`, the quintic Hermite of
:meth:`~flycast_analysis.sim.SampledTrajectory.evaluate`, the closed forms of
:func:`~flycast_analysis.sim.hand_kinematics` and of
:meth:`~flycast_analysis.sim.GaussianCast.evaluate`); only sin, cos, exp and
the normal CDF may differ from numpy's and scipy's in the last bits.

*Base samples* (the handle motion on the half-step grid) are evaluated inside
the kernel, :data:`BLOCK` integration steps at a time into stack buffers, so
no (casts x samples) base array is ever built.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cache
from typing import Any

import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ._lane_math import SOURCE_DIGEST, exp, ndtr, sincos

__all__ = [
    "ANGLE_LIMIT_RAD",
    "BLOCK",
    "KIND_GAUSSIAN",
    "KIND_HERMITE",
    "LANES",
    "NARROW_LANES",
    "batch_kernel",
]

#: Casts per chunk (the trip count of every lane loop): four 4-double vectors
#: (LLVM prefers 256-bit vectors even on AVX-512 machines). Measured on the
#: 2 s Table 1 cast: 0.54 ms of CPU per cast at 4 lanes, 0.46 at 8, 0.36 at
#: 16 and 32.
LANES = 16
#: The narrow chunk, for batches of a few casts: at 8 lanes a 16-cast batch is
#: two chunks, one per core, where at 16 it is one chunk on one core.
NARROW_LANES = 8
#: Integration steps per block of base samples (2 BLOCK + 1 half-step rows
#: per field on the stack, ~50 kB for all fields at 16 lanes).
BLOCK = 8
#: A link angle beyond this [rad] (16,000 turns) means the cast has blown
#: up: :func:`~._lane_math.sincos` reduces exactly only below 2**19 pi/2 ~ 8e5 rad, and a
#: physical cast stays within a few turns.
ANGLE_LIMIT_RAD = 1e5
#: Trajectory kinds of the packed casts.
KIND_GAUSSIAN = 0
KIND_HERMITE = 1

_ROWS = 2 * BLOCK + 1
# stack sizes must be plain constants where _stack is called
_Q_ROWS = 3 * _ROWS
_BASE_FIELDS = 11
_BASE_ROWS = _BASE_FIELDS * _ROWS
# Rows of the base-sample buffer (fields x _ROWS half steps, lanes inner):
# J0 acceleration x, y [m/s²]; handle angle [rad], rate [rad/s], acceleration
# [rad/s²]; J0 position x, y [m]; elbow x, y [m]; sin and cos of the handle
# angle. (2-D, not reshaped to 3-D: a reshaped stack array no longer
# vectorises.)
_AX, _AY, _TH, _OM, _AL, _WX, _WY, _EX, _EY, _SH, _CH = (f * _ROWS for f in range(_BASE_FIELDS))


@intrinsic
def _stack(typingctx: Any, rows: Any, cols: Any) -> Any:
    """A C-contiguous float64 array on the stack, shape (rows,) if cols == 0 else (rows, cols).

    Both sizes must be compile-time integer constants. The array lives as long
    as the calling (inlined) function; it has no meminfo, so numba does not
    reference-count it.
    """
    if not (isinstance(rows, types.IntegerLiteral) and isinstance(cols, types.IntegerLiteral)):
        return None
    shape = tuple(d for d in (rows.literal_value, cols.literal_value) if d > 0)
    arrty = types.Array(types.float64, len(shape), "C")

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        count = int(np.prod(shape))
        data = cgutils.alloca_once(builder, context.get_value_type(types.float64), size=count)
        ary = context.make_array(arrty)(context, builder)
        strides = [8 * int(np.prod(shape[i + 1 :])) for i in range(len(shape))]
        intp = types.intp
        context.populate_array(
            ary,
            data=data,
            shape=[context.get_constant(intp, s) for s in shape],
            strides=[context.get_constant(intp, s) for s in strides],
            itemsize=context.get_constant(intp, 8),
            meminfo=None,
        )
        return ary._getvalue()

    return arrty(rows, cols), codegen


# Rows of the per-lane Hermite state (_HERM_ROWS x lanes): the quintic's
# coefficients c0 ... c5 of the current knot interval per joint (rows 6 j +
# i), its start t_k and width h, and the cast's hold values (first and last
# knot angles per joint, first and last knot time).
_H_T0, _H_H = 18, 19
_H_QFIRST, _H_QLAST = 20, 23
_H_TFIRST, _H_TLAST = 26, 27
_HERM_ROWS = 28


@numba.njit(inline="always", error_model="numpy")
def _eval_row(  # type: ignore[no-untyped-def]
    lanes,
    t,
    row,
    c0,
    kind,
    gauss,
    knot_off,
    knot_num,
    kt,
    kq,
    kqd,
    kqdd,
    kidx,
    herm,
    tables,
    gaussians,
    upper,
    fore,
    relative,
    q,
    qd,
    qdd,
    base,
):
    """The arm at time ``t`` [s] for the chunk's lanes, into half-step row ``row``.

    ``lanes`` is the chunk's width (a compile-time constant of the caller).
    ``q``, ``qd``, ``qdd`` (3 ROWS, lanes) receive the commanded angles, rates
    and accelerations, ``base`` (_BASE_ROWS, lanes) the handle motion (the
    ``_AX`` ... rows). ``kidx`` (lanes,) is each lane's knot interval (-1
    before the first call) and ``herm`` its Hermite state; both advance here
    (t only increases). ``tables`` and ``gaussians`` say whether the chunk
    has table and Gaussian lanes: each kind is evaluated on every lane (the
    lanes of the other kind discard it), so a chunk of one kind skips the
    other's loops.
    """
    if tables:
        # knot interval k = searchsorted(t_knots, t, "right") - 1 clipped to
        # [0, n - 2], as SampledTrajectory.evaluate; on a new interval the
        # quintic's coefficients, by the same expressions (scalar: a gather)
        for lane in range(lanes):
            c = c0 + lane
            off = knot_off[c]
            last = knot_num[c] - 2
            k_old = kidx[lane]
            k = max(k_old, 0)
            while k < last and kt[off + k + 1] <= t:
                k += 1
            if k != k_old:
                kidx[lane] = k
                i0 = off + k
                t0 = kt[i0]
                h = kt[i0 + 1] - t0
                herm[_H_T0, lane] = t0
                herm[_H_H, lane] = h
                for j in range(3):
                    p0 = kq[j, i0]
                    p1 = kq[j, i0 + 1]
                    v0 = kqd[j, i0] * h
                    v1 = kqd[j, i0 + 1] * h
                    a0 = kqdd[j, i0] * h * h
                    a1 = kqdd[j, i0 + 1] * h * h
                    d = p1 - p0
                    herm[6 * j, lane] = p0
                    herm[6 * j + 1, lane] = v0
                    herm[6 * j + 2, lane] = 0.5 * a0
                    herm[6 * j + 3, lane] = 10.0 * d - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1
                    herm[6 * j + 4, lane] = -15.0 * d + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1
                    herm[6 * j + 5, lane] = 6.0 * d - 3.0 * (v0 + v1) - 0.5 * (a0 - a1)
                if k_old < 0:
                    for j in range(3):
                        herm[_H_QFIRST + j, lane] = kq[j, off]
                        herm[_H_QLAST + j, lane] = kq[j, off + knot_num[c] - 1]
                    herm[_H_TFIRST, lane] = kt[off]
                    herm[_H_TLAST, lane] = kt[off + knot_num[c] - 1]
        # the quintic Hermite on every lane (Gaussian lanes carry a dummy table
        # and are overwritten below)
        for lane in range(lanes):
            h = herm[_H_H, lane]
            u = min(max((t - herm[_H_T0, lane]) / h, 0.0), 1.0)
            before = t < herm[_H_TFIRST, lane]
            after = t > herm[_H_TLAST, lane]
            hold = before or after
            for j in range(3):
                c0_ = herm[6 * j, lane]
                c1 = herm[6 * j + 1, lane]
                c2 = herm[6 * j + 2, lane]
                c3 = herm[6 * j + 3, lane]
                c4 = herm[6 * j + 4, lane]
                c5 = herm[6 * j + 5, lane]
                qv = c0_ + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
                qdv = (c1 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)))) / h
                qddv = (2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5))) / (h * h)
                qv = herm[_H_QFIRST + j, lane] if before else qv
                qv = herm[_H_QLAST + j, lane] if after else qv
                q[j * _ROWS + row, lane] = qv
                qd[j * _ROWS + row, lane] = 0.0 if hold else qdv
                qdd[j * _ROWS + row, lane] = 0.0 if hold else qddv
    if gaussians:
        # Gaussian lanes, as GaussianCast.evaluate: evaluated on every lane (the
        # others carry finite dummy parameters) and selected, so the loop
        # vectorises (Notes, point 4); lanes inside joints, as a three-joint body
        # is too large for the unroller
        for j in range(3):
            for lane in range(lanes):
                c = c0 + lane
                gaussian = kind[c] == KIND_GAUSSIAN
                t_end = gauss[6, 0, c]
                tc = min(max(t, 0.0), t_end)
                hold = t < 0.0 or t > t_end
                mu = gauss[2, j, c]
                sigma = gauss[3, j, c]
                z = (tc - mu) / sigma
                rate = gauss[4, j, c] * exp(-0.5 * z * z)
                qv = gauss[0, j, c] + gauss[1, j, c] * (ndtr(z) - gauss[5, j, c])
                qdv = 0.0 if hold else rate
                qddv = 0.0 if hold else -rate * (tc - mu) / (sigma * sigma)
                i = j * _ROWS + row
                q[i, lane] = qv if gaussian else q[i, lane]
                qd[i, lane] = qdv if gaussian else qd[i, lane]
                qdd[i, lane] = qddv if gaussian else qdd[i, lane]
    # arm kinematics, as hand_kinematics
    for lane in range(lanes):
        pu = q[row, lane]
        wu = qd[row, lane]
        au = qdd[row, lane]
        pf = q[_ROWS + row, lane]
        wf = qd[_ROWS + row, lane]
        af = qdd[_ROWS + row, lane]
        pw = q[2 * _ROWS + row, lane]
        ww = qd[2 * _ROWS + row, lane]
        aw = qdd[2 * _ROWS + row, lane]
        # relative joint angles: cumulative sums (np.cumsum's order)
        pf_r = pu + pf
        wf_r = wu + wf
        af_r = au + af
        pf = pf_r if relative else pf
        wf = wf_r if relative else wf
        af = af_r if relative else af
        pw = (pf_r + pw) if relative else pw
        ww = (wf_r + ww) if relative else ww
        aw = (af_r + aw) if relative else aw
        su, cu = sincos(pu)
        sf, cf = sincos(pf)
        sw, cw = sincos(pw)
        ex = upper * cu
        ey = upper * su
        base[_AX + row, lane] = upper * (-su * au - cu * wu * wu) + fore * (-sf * af - cf * wf * wf)
        base[_AY + row, lane] = upper * (cu * au - su * wu * wu) + fore * (cf * af - sf * wf * wf)
        base[_TH + row, lane] = pw
        base[_OM + row, lane] = ww
        base[_AL + row, lane] = aw
        base[_WX + row, lane] = ex + fore * cf
        base[_WY + row, lane] = ey + fore * sf
        base[_EX + row, lane] = ex
        base[_EY + row, lane] = ey
        base[_SH + row, lane] = sw
        base[_CH + row, lane] = cw


@numba.njit(error_model="numpy")
def _static_equilibrium(c, handle, S, k, gravity, theta, jac, rhs):  # type: ignore[no-untyped-def]
    """static_equilibrium for cast ``c`` into ``theta`` (n,); False if Newton did not converge.

    The same iteration (gravity ramped in 8 steps, Newton until the step is
    below 1e-14 rad, at most 50 iterations per step), with the residual from
    joint angle differences and the (tridiagonal) Jacobian solved by Gaussian
    elimination with partial pivoting, so the root agrees to rounding.
    ``jac`` (m, m) and ``rhs`` (m,) are work arrays.
    """
    n = theta.shape[0]
    m = n - 1
    for i in range(n):
        theta[i] = handle
    for level in range(1, 9):  # np.linspace(0, g, 9)[1:]
        g = gravity[c] if level == 8 else level * (gravity[c] / 8.0)
        converged = False
        for _ in range(50):
            for r in range(m):
                for col in range(m):
                    jac[r, col] = 0.0
            for j in range(1, n):
                # (K theta)_j from the joints on either side of link j
                ktheta = k[j - 1, c] * (theta[j] - theta[j - 1])
                diag = -k[j - 1, c] + S[j, c] * g * math.sin(theta[j])
                if j < m:
                    ktheta -= k[j, c] * (theta[j + 1] - theta[j])
                    diag -= k[j, c]
                    jac[j - 1, j] = k[j, c]
                if j > 1:
                    jac[j - 1, j - 2] = k[j - 1, c]
                jac[j - 1, j - 1] = diag
                rhs[j - 1] = ktheta + S[j, c] * g * math.cos(theta[j])  # minus the residual
            for p in range(m):
                piv = p
                for r in range(p + 1, m):
                    if abs(jac[r, p]) > abs(jac[piv, p]):
                        piv = r
                if piv != p:
                    for col in range(m):
                        jac[p, col], jac[piv, col] = jac[piv, col], jac[p, col]
                    rhs[p], rhs[piv] = rhs[piv], rhs[p]
                for r in range(p + 1, m):
                    f = jac[r, p] / jac[p, p]
                    for col in range(p, m):
                        jac[r, col] -= f * jac[p, col]
                    rhs[r] -= f * rhs[p]
            biggest = 0.0
            for pb in range(m):
                p = m - 1 - pb
                s = rhs[p]
                for col in range(p + 1, m):
                    s -= jac[p, col] * rhs[col]
                rhs[p] = s / jac[p, p]
                theta[p + 1] += rhs[p]
                biggest = max(biggest, abs(rhs[p]))
            if biggest < 1e-14:
                converged = True
                break
        if not converged:
            return False
    return True


@numba.njit(inline="always", error_model="numpy")
def _accelerations(
    n, m, lane, c, th, om, sn, cs, ax, ay, alpha1, A, S, inertia, k, damp, g, M, rhs
):  # type: ignore[no-untyped-def]
    """free_accelerations_kernel for one lane into ``rhs`` (m,), ``M`` (m, m) a work array.

    The same operations in the same order, split into small loop nests so each
    unrolls (Notes, point 2); only the divisions by the Cholesky pivots are
    multiplications by their reciprocals.
    """
    agy = ay + g[c]
    for j in range(1, n):
        acc = 0.0
        for i in range(n):
            if i != j:
                acc -= (
                    A[j, i, c]
                    * (sn[j, lane] * cs[i, lane] - cs[j, lane] * sn[i, lane])
                    * om[i, lane]
                    * om[i, lane]
                )
        rhs[j - 1] = acc
    for j in range(1, n):
        acc = rhs[j - 1]
        acc -= S[j, c] * (-sn[j, lane] * ax + cs[j, lane] * agy)
        acc -= k[j - 1, c] * (th[j, lane] - th[j - 1, lane]) + damp[j - 1, c] * (
            om[j, lane] - om[j - 1, lane]
        )
        rhs[j - 1] = acc
    for j in range(1, m):
        rhs[j - 1] += k[j, c] * (th[j + 1, lane] - th[j, lane]) + damp[j, c] * (
            om[j + 1, lane] - om[j, lane]
        )
    for j in range(1, n):
        rhs[j - 1] -= A[j, 0, c] * (cs[j, lane] * cs[0, lane] + sn[j, lane] * sn[0, lane]) * alpha1
    for j in range(1, n):
        for i in range(1, n):
            if i <= j:
                M[j - 1, i - 1] = A[j, i, c] * (
                    cs[j, lane] * cs[i, lane] + sn[j, lane] * sn[i, lane]
                )
    for j in range(1, n):
        M[j - 1, j - 1] += inertia[j, c]
    # Cholesky of the lower triangle, forward and back substitution. The
    # diagonal keeps 1 / L_pp: a multiply where the single-cast kernel
    # divides (4 divisions per evaluation instead of 14; vector division is
    # the slowest operation here, and each quotient differs at most in the
    # last bit)
    for p in range(m):
        s = M[p, p]
        for q2 in range(m):
            if q2 < p:
                s -= M[p, q2] * M[p, q2]
        inv = 1.0 / np.sqrt(s)
        M[p, p] = inv
        for r2 in range(m):
            if r2 > p:
                s2 = M[r2, p]
                for q2 in range(m):
                    if q2 < p:
                        s2 -= M[r2, q2] * M[p, q2]
                M[r2, p] = s2 * inv
    for p in range(m):
        s = rhs[p]
        for q2 in range(m):
            if q2 < p:
                s -= M[p, q2] * rhs[q2]
        rhs[p] = s * M[p, p]
    for pb in range(m):
        p = m - 1 - pb
        s = rhs[p]
        for q2 in range(m):
            if q2 > p:
                s -= M[q2, p] * rhs[q2]
        rhs[p] = s * M[p, p]


@numba.njit(error_model="numpy")
def _emit(  # type: ignore[no-untyped-def]
    step,
    row,
    c0,
    stride,
    length,
    th,
    om,
    sn,
    cs,
    q,
    qd,
    qdd,
    base,
    failed,
    dest,
    tip,
    wrist,
    full,
    out_th,
    out_om,
    out_q,
    out_qd,
    out_qdd,
    out_arm,
):
    """The outputs of the state at ``step`` (``th``, ``om`` and their ``sn``, ``cs``).

    Slot c's outputs go to row ``dest[c]``. Not hot (once per step), so not
    inlined: one compiled copy.
    """
    n = th.shape[0]
    if step % stride == 0:
        out = step // stride
        for lane in range(th.shape[1]):
            c = c0 + lane
            # J0 + cumsum(length * cos(theta)), in np.cumsum's order
            dx = length[0, c] * cs[0, lane]
            dy = length[0, c] * sn[0, lane]
            for i in range(1, n):
                dx += length[i, c] * cs[i, lane]
                dy += length[i, c] * sn[i, lane]
            gone = failed[c] >= 0
            d = dest[c]
            tip[0, d, out] = np.nan if gone else base[_WX + row, lane] + dx
            tip[1, d, out] = np.nan if gone else base[_WY + row, lane] + dy
            wrist[0, d, out] = base[_WX + row, lane]
            wrist[1, d, out] = base[_WY + row, lane]
    if full:
        for lane in range(th.shape[1]):
            c = dest[c0 + lane]
            for i in range(n):
                out_th[c, step, i] = th[i, lane]
                out_om[c, step, i] = om[i, lane]
            for j in range(3):
                out_q[c, step, j] = q[j * _ROWS + row, lane]
                out_qd[c, step, j] = qd[j * _ROWS + row, lane]
                out_qdd[c, step, j] = qdd[j * _ROWS + row, lane]
            out_arm[c, step, 0] = base[_EX + row, lane]
            out_arm[c, step, 1] = base[_EY + row, lane]
            out_arm[c, step, 2] = base[_WX + row, lane]
            out_arm[c, step, 3] = base[_WY + row, lane]


def batch_kernel(n_links: int, threaded: bool = True, lanes: int = LANES) -> Callable[..., Any]:
    """The compiled batch integrator for rods of ``n_links`` links (compiled once per n, cached).

    ``threaded`` False builds the same kernel without the threading layer (the
    chunks one after another on the calling thread): for a worker process
    forked from one that has run the threaded kernel, where GNU OpenMP, the
    threading layer, would abort the worker. ``lanes`` is the chunk's width
    (:data:`LANES`, or :data:`NARROW_LANES` for a batch too small to give
    every core a chunk of ``LANES``); every lane computes the same numbers at
    any width.

    Call signature (P = padded number of casts, a multiple of ``lanes``; S =
    number of output samples; every per-cast array has the casts last)::

        kernel(n_steps, dt, stride, A (n, n, P), S (n, P), inertia (n, P),
               length (n, P), k (n-1, P), c (n-1, P), g (P,),
               kind (P,), gauss (7, 3, P), knot_off (P,), knot_num (P,),
               kt (K,), kq (3, K), kqd (3, K), kqdd (3, K),
               upper, fore, relative,
               tip (2, P, S), wrist (2, P, S), failed (P,), dest (P,),
               full, theta (F, N+1, n), omega (F, N+1, n), q (F, N+1, 3),
               qd (F, N+1, 3), qdd (F, N+1, 3), arm (F, N+1, 4))

    ``gauss`` rows: theta0, theta_scale, mu, sigma, theta_scale / (sqrt(2 pi)
    sigma), ndtr(-mu / sigma) per joint, and t_end (row 6, joint 0). Each
    cast starts in the static equilibrium at its handle angle at t = 0,
    rotating with the handle's rate. The tip and wrist are written every
    ``stride`` steps. ``failed[c]`` receives -1, or the first step whose state
    is not finite or has a link angle beyond :data:`ANGLE_LIMIT_RAD` (the
    cast's later tip samples are NaN), or 0 if the static equilibrium did not
    converge (every tip sample NaN). With ``full`` the
    state, the commanded angles and ``arm`` (elbow x, y, wrist x, y) are
    written at every step (F = P), else those arrays may be empty. The
    outputs of slot c (all but ``failed``) go to row ``dest[c]`` (a
    permutation of 0 ... P-1), so that a batch regrouped by kind comes back
    in its caller's order without a copy.
    """
    if lanes not in (LANES, NARROW_LANES):
        raise ValueError(f"lanes must be {LANES} or {NARROW_LANES}, got {lanes!r}")
    # one build per (n, threaded, lanes) however the arguments are spelled
    return _compiled_kernel(int(n_links), bool(threaded), int(lanes))


@cache
def _compiled_kernel(n: int, threads: bool, lanes: int) -> Callable[..., Any]:
    """:func:`batch_kernel` for normalised arguments (built once per process)."""
    m = n - 1
    # the lane math is inlined from another file, which numba's cache does not check
    lane_math = int(SOURCE_DIGEST[:15], 16)

    @numba.njit(parallel=threads, cache=True, error_model="numpy")
    def kernel(  # type: ignore[no-untyped-def]
        n_steps,
        dt,
        stride,
        A,
        S,
        inertia,
        length,
        k,
        damp,
        g,
        kind,
        gauss,
        knot_off,
        knot_num,
        kt,
        kq,
        kqd,
        kqdd,
        upper,
        fore,
        relative,
        tip,
        wrist,
        failed,
        dest,
        full,
        out_th,
        out_om,
        out_q,
        out_qd,
        out_qdd,
        out_arm,
    ):
        # ``threads`` and ``lane_math`` are read so that they are cells of the
        # closure (as ``lanes`` is): numba keys its disk cache on the cells'
        # values, which keeps the builds apart and recompiles after a change
        # of the lane math
        keyed = threads or lane_math > 0
        n_chunks = A.shape[2] // lanes if keyed else A.shape[2] // lanes  # noqa: RUF034
        h2 = 0.5 * dt
        dt6 = dt / 6.0
        for chunk in numba.prange(n_chunks):
            c0 = chunk * lanes
            # the chunk's state, lane-inner, on the stack (Notes, point 3)
            y = _stack(m, lanes)
            w = _stack(m, lanes)
            ky = _stack(m, lanes)
            kw = _stack(m, lanes)
            th = _stack(n, lanes)
            om = _stack(n, lanes)
            sn = _stack(n, lanes)
            cs = _stack(n, lanes)
            q = _stack(_Q_ROWS, lanes)
            qd = _stack(_Q_ROWS, lanes)
            qdd = _stack(_Q_ROWS, lanes)
            base = _stack(_BASE_ROWS, lanes)
            herm = _stack(_HERM_ROWS, lanes)
            kidx = np.full(lanes, -1, dtype=np.int64)
            n_gauss = 0
            for lane in range(lanes):
                n_gauss += 1 if kind[c0 + lane] == KIND_GAUSSIAN else 0
            tables = n_gauss < lanes
            gaussians = n_gauss > 0
            eq = np.empty(n)
            jac = np.empty((m, m))
            rhs = np.empty(m)
            nb = 0
            for s0 in range(0, n_steps, BLOCK):
                nb = min(BLOCK, n_steps - s0)
                if s0 > 0:  # the last row of the previous block is this block's row 0
                    for f in range(_BASE_FIELDS):
                        for lane in range(lanes):
                            base[f * _ROWS, lane] = base[f * _ROWS + 2 * BLOCK, lane]
                    for j in range(3):
                        for lane in range(lanes):
                            q[j * _ROWS, lane] = q[j * _ROWS + 2 * BLOCK, lane]
                            qd[j * _ROWS, lane] = qd[j * _ROWS + 2 * BLOCK, lane]
                            qdd[j * _ROWS, lane] = qdd[j * _ROWS + 2 * BLOCK, lane]
                for r in range(0 if s0 == 0 else 1, 2 * nb + 1):
                    _eval_row(
                        lanes,
                        (2 * s0 + r) * h2,
                        r,
                        c0,
                        kind,
                        gauss,
                        knot_off,
                        knot_num,
                        kt,
                        kq,
                        kqd,
                        kqdd,
                        kidx,
                        herm,
                        tables,
                        gaussians,
                        upper,
                        fore,
                        relative,
                        q,
                        qd,
                        qdd,
                        base,
                    )
                if s0 == 0:
                    # initial state: static equilibrium at the handle angle at
                    # t = 0, every link rotating with the handle's rate
                    for lane in range(lanes):
                        c = c0 + lane
                        ok = _static_equilibrium(c, base[_TH, lane], S, k, g, eq, jac, rhs)
                        failed[c] = -1 if ok else 0
                        for i in range(m):
                            y[i, lane] = eq[i + 1] if ok else base[_TH, lane]
                            w[i, lane] = base[_OM, lane]
                            ky[i, lane] = 0.0
                            kw[i, lane] = 0.0
                for st in range(nb):
                    step = s0 + st
                    for stage in range(4):
                        row = 2 * st + (stage + 1) // 2
                        for lane in range(lanes):
                            th[0, lane] = base[_TH + row, lane]
                            om[0, lane] = base[_OM + row, lane]
                            sn[0, lane] = base[_SH + row, lane]
                            cs[0, lane] = base[_CH + row, lane]
                        if stage == 0:
                            for i in range(m):
                                for lane in range(lanes):
                                    th[i + 1, lane] = y[i, lane]
                                    om[i + 1, lane] = w[i, lane]
                        for i in range(1, n):
                            for lane in range(lanes):
                                s_, c_ = sincos(th[i, lane])
                                sn[i, lane] = s_
                                cs[i, lane] = c_
                        if stage == 0:
                            _emit(
                                step,
                                row,
                                c0,
                                stride,
                                length,
                                th,
                                om,
                                sn,
                                cs,
                                q,
                                qd,
                                qdd,
                                base,
                                failed,
                                dest,
                                tip,
                                wrist,
                                full,
                                out_th,
                                out_om,
                                out_q,
                                out_qd,
                                out_qdd,
                                out_arm,
                            )
                        # RK4 as simulate_rod: slopes weighted 1, 2, 2, 1; the
                        # next stage at y + h/2, y + h/2, y + h; the step's end
                        # after stage 3 (selects, not branches, so it vectorises)
                        weight = 2.0 if (stage == 1 or stage == 2) else 1.0
                        keep = 0.0 if stage == 0 else 1.0
                        hs = dt if stage == 2 else h2
                        last = stage == 3
                        for lane in range(lanes):
                            c = c0 + lane
                            M = _stack(m, m)
                            acc = _stack(m, 0)
                            _accelerations(
                                n,
                                m,
                                lane,
                                c,
                                th,
                                om,
                                sn,
                                cs,
                                base[_AX + row, lane],
                                base[_AY + row, lane],
                                base[_AL + row, lane],
                                A,
                                S,
                                inertia,
                                k,
                                damp,
                                g,
                                M,
                                acc,
                            )
                            for i in range(m):
                                v = om[i + 1, lane]
                                a = acc[i]
                                # keep * ky: ky (stages 1-3) or 0 (stage 0, ky finite)
                                kyn = keep * ky[i, lane] + weight * v
                                kwn = keep * kw[i, lane] + weight * a
                                ky[i, lane] = kyn
                                kw[i, lane] = kwn
                                yn = y[i, lane] + dt6 * kyn
                                wn = w[i, lane] + dt6 * kwn
                                th[i + 1, lane] = yn if last else y[i, lane] + hs * v
                                om[i + 1, lane] = wn if last else w[i, lane] + hs * a
                                y[i, lane] = yn if last else y[i, lane]
                                w[i, lane] = wn if last else w[i, lane]
                    for lane in range(lanes):
                        c = c0 + lane
                        sane = True
                        for i in range(m):
                            # False for NaN too
                            sane = sane and abs(y[i, lane]) < ANGLE_LIMIT_RAD
                            sane = sane and math.isfinite(w[i, lane])
                        if not sane and failed[c] < 0:
                            failed[c] = step + 1
            # the state at the last step
            row = 2 * nb
            for lane in range(lanes):
                th[0, lane] = base[_TH + row, lane]
                om[0, lane] = base[_OM + row, lane]
                sn[0, lane] = base[_SH + row, lane]
                cs[0, lane] = base[_CH + row, lane]
            for i in range(m):
                for lane in range(lanes):
                    th[i + 1, lane] = y[i, lane]
                    om[i + 1, lane] = w[i, lane]
            for i in range(1, n):
                for lane in range(lanes):
                    s_, c_ = sincos(th[i, lane])
                    sn[i, lane] = s_
                    cs[i, lane] = c_
            _emit(
                n_steps,
                row,
                c0,
                stride,
                length,
                th,
                om,
                sn,
                cs,
                q,
                qd,
                qdd,
                base,
                failed,
                dest,
                tip,
                wrist,
                full,
                out_th,
                out_om,
                out_q,
                out_qd,
                out_qdd,
                out_arm,
            )

    return kernel  # type: ignore[no-any-return]
