"""The ILC update: the robust KKT design, then increments that cancel the measured residual.

The paper's update re-designs the whole correction from the model alone: once
the model thinks x(T) = 0 it adds nothing, whatever the real tip does. This
update first makes the robust KKT design (:func:`flycast_analysis.shaping.kkt_step`
with ``shaping.robot_design: robust``, which also zeroes d x(T) / d omega), and
then, from each later iteration, reads the residual of the rod's first mode
off the free decay after the arm stop
(:func:`flycast_analysis.analysis.fit_free_modes`), carries it back to
t_s + T with that mode's free dynamics (the arm holds still in between), and
designs an *increment* of the correction on the same interval [t_s, t_s + T]
that cancels it: the same Bernstein basis and cost, one pair of rows for the
mode, the robust rows of the first design (so its robustness is kept), zero
net wrist-rate change, and u'(T) = 0 with the "velocity+acceleration" terminal.

The mode's input gain is measured, not assumed. Write the mode's state at
t_s + T as the complex number z = delta + i (delta' + alpha delta) / omega_d
(free motion rotates and shrinks it). The model with unit gain predicts the
change dz_pred that a change of the wrist acceleration on the interval makes
(from the two files themselves, so the update needs no state of its own); the
takes measure dz_meas. Their real ratio kappa = dz_meas / dz_pred is
estimated from every pair of consecutive accepted iterations (a secant), the
latest first; the next increment targets dz_pred = -z / kappa. With a perfect
kappa this is a one-step (deadbeat) update; with kappa off by a factor k the
error contracts by |1 - k| per iteration.

The modal states are read off the lag deflection of the takes' tracks. Its
limits, measured on the Table 1 rod: the linear model mispredicts the large
increments (the gain swings 0.5 ... 1.8) and the iterated file is tuned to
the one rod; the twin update is the default.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .. import shaping
from ..analysis import SecondOrderModel, fit_free_modes
from ..errors import IdentificationError, LoopError, ShapingError
from ..shaping import (
    Correction,
    KktStep,
    basis_integrals,
    bernstein_basis,
    kernels,
    sample_on_grid,
    sensitivity_kernels,
    solve_kkt,
    trapezoid_weights,
)
from ..sim import JointTrajectory, SampledTrajectory
from ._history import Design, Iteration, LoopContext
from ._paper import PaperUpdate, blend_trajectories
from ._take import Take

_F64 = NDArray[np.float64]

#: Camera-rate subsampling of the lag for the modal fit [Hz].
RATE_HZ = 120.0
#: Two measured modes are "the same" within this relative frequency difference.
MODE_TOL = 0.3
#: Bounds on |kappa| (heuristic: a gain estimate outside 1/5 ... 5 of the model's
#: comes from a change too small to measure and is not used).
KAPPA_RANGE = (0.2, 5.0)
#: Gain of the increment [1] (1: deadbeat with the measured kappa).
ILC_GAIN = 1.0
#: Wrist column of a joint trajectory.
WRIST = 2


@dataclass(frozen=True)
class Mode:
    """One mode of the free decay: natural frequency [rad/s] and damping ratio [1]."""

    omega_n: float
    zeta: float

    def model(self) -> SecondOrderModel:
        return SecondOrderModel(self.omega_n, self.zeta, 1.0)

    def to_z(self, x: _F64) -> complex:
        a = self.zeta * self.omega_n
        wd = self.omega_n * math.sqrt(1 - self.zeta**2)
        return complex(x[0], (x[1] + a * x[0]) / wd)

    def from_z(self, z: complex) -> _F64:
        a = self.zeta * self.omega_n
        wd = self.omega_n * math.sqrt(1 - self.zeta**2)
        return np.array([z.real, z.imag * wd - a * z.real])


def first_mode(take: Take) -> Mode:
    """The slowest well-measured mode of a take's free decay after its arm stop."""
    fitted, _, _ = _fit(take)
    t_rec = float(take.t[-1] - take.arm_stop_time_s)
    amp = [math.hypot(a, b) for _, _, a, b in fitted]
    for (al, w, _, _), a_k in zip(fitted, amp, strict=True):
        # heuristic: a mode must be damped, complete 1 cycle in the record and
        # reach 5 % of the largest amplitude
        if al >= 0 and w * t_rec >= 2 * math.pi and a_k >= 0.05 * max(amp):
            return Mode(math.hypot(al, w), al / math.hypot(al, w))
    raise IdentificationError(f"{take.name}: no mode in the free decay after the arm stop")


def _fit(take: Take) -> tuple[list[tuple[float, float, float, float]], float, float]:
    """(the free decay's modes (alpha, omega_d, a, b), slowest first; L2 [m]; t0 [s])."""
    t = take.t
    k = int(np.searchsorted(t, take.arm_stop_time_s))
    step = max(1, round(1.0 / (float(np.median(np.diff(t))) * RATE_HZ)))
    _, _dx, _dy = take.relative_tip()
    chord = np.hypot(take.tip_x - take.butt_x, take.tip_y - take.butt_y)
    L2 = float(np.nanmean(chord[k:]))
    ok = np.isfinite(take.lag_m[k::step])
    tt, lag = (t[k::step] - t[k])[ok], take.lag_m[k::step][ok]
    return fit_free_modes(tt, lag, max_modes=3), L2, float(t[k])


def modal_state(take: Take, mode: Mode, t_ref: float) -> _F64:
    """The mode's state (delta [rad], delta' [rad/s]) at ``t_ref`` [s], from the free decay."""
    fitted, L2, t0 = _fit(take)
    wd_ref = mode.omega_n * math.sqrt(1 - mode.zeta**2)
    match = [f for f in fitted if abs(f[1] / wd_ref - 1.0) < MODE_TOL]
    if not match:
        return np.zeros(2)  # the mode is below what the fit resolves
    al, w, a, b = match[0]
    x_stop = np.array([a / L2, (-al * a + w * b) / L2])
    A, _ = shaping.state_matrices(mode.model())
    return np.asarray(scipy.linalg.expm(A * (t_ref - t0)) @ x_stop, dtype=np.float64)


def mean_z(takes: Sequence[Take], mode: Mode, t_ref: float) -> complex:
    """The mode's complex state at ``t_ref`` averaged over the takes (the repeats of a file)."""
    if not takes:
        raise LoopError("the ILC needs a repeat of the iteration it steps from")
    return complex(np.mean([mode.to_z(modal_state(tk, mode, t_ref)) for tk in takes]))


def predicted_change(
    mode: Mode, old: JointTrajectory, new: JointTrajectory, t_s: float, T: float, dt: float
) -> complex:
    """dz the model (unit gain) predicts at t_s + T for the wrist acceleration change old -> new."""
    t_rel = shaping.design_grid(T, dt)
    du = new.evaluate(t_s + t_rel)[2][:, WRIST] - old.evaluate(t_s + t_rel)[2][:, WRIST]
    w = trapezoid_weights(t_rel)
    g, h = kernels(mode.model(), t_rel, float(t_rel[-1]))
    return mode.to_z(np.array([w @ (g * du), w @ (h * du)]))


def secant_gain(dmeas: complex, dpred: complex, old: float) -> float:
    """The real secant gain: least squares of dmeas = kappa dpred, kappa real.

    Real, because an input gain is real (its sign included); a phase between
    dmeas and dpred is read as measurement error, not as gain. ``old`` when
    the change is not measurable or the estimate implausible (KAPPA_RANGE).
    """
    den = abs(dpred) ** 2
    if den == 0:
        return old
    k = (dmeas * dpred.conjugate()).real / den
    if not (KAPPA_RANGE[0] <= abs(k) <= KAPPA_RANGE[1]):
        return old
    return float(k)


class IlcUpdate:
    """The update ``ilc`` (module docstring)."""

    name = "ilc"
    probes: tuple[str, ...] = ()

    def __init__(self, ctx: LoopContext):
        self.ctx = ctx
        if ctx.shaping.design.design != "robust":
            raise LoopError(
                "loop.update: ilc starts from the robust KKT design: "
                "set shaping.robot_design: robust"
            )
        self._paper = PaperUpdate(ctx)

    def design(self, history: Sequence[Iteration], base: int) -> Design:
        if len(history) == 1:
            out = self._paper.design(history, 0)
            return Design(
                out.trajectory, {**out.record, "ilc": "first: the robust KKT design"}, out.details
            )
        step0 = history[1].record.get("step") or {}
        t_s, T = float(step0.get("t_s", math.nan)), float(step0.get("T_s", math.nan))
        if not (math.isfinite(t_s) and math.isfinite(T)):
            raise LoopError(
                "iteration 1's record has no correction interval (t_s, T_s) for the ILC"
            )
        t_ref = t_s + T
        mode = first_mode(history[1].repeats[0]) if history[1].repeats else None
        if mode is None:
            raise LoopError(
                "the ILC reads its mode from a repeat of iteration 1; none was accepted"
            )
        kappa, pairs = self._gain(history, mode, t_ref, t_s, T)
        z = mean_z(history[base].repeats, mode, t_ref)
        target = mode.from_z(-z / kappa) * ILC_GAIN
        step = increment(
            mode, target, history[base].trajectory, t_s, T, self.ctx,
            name=f"{self.ctx.cast}_iter{len(history)}",
        )  # fmt: skip
        record = {
            "ilc": {
                "mode_f_n_hz": mode.omega_n / (2 * math.pi),
                "mode_zeta": mode.zeta,
                "kappa": kappa,
                "secant_pairs": pairs,
                "z_base": [z.real, z.imag],
                "t_s": t_s,
                "T_s": T,
            },
            "step": step.to_dict(),
        }
        return Design(step.trajectory, record, step)

    def _gain(
        self, history: Sequence[Iteration], mode: Mode, t_ref: float, t_s: float, T: float
    ) -> tuple[float, list[list[int]]]:
        """kappa from the latest consecutive measured iterations whose change is measurable."""
        kappa = 1.0
        pairs = []
        for j in range(1, len(history)):
            a, b = history[j - 1], history[j]
            if not (a.repeats and b.repeats):
                continue
            dpred = predicted_change(mode, a.trajectory, b.trajectory, t_s, T, self.ctx.dt_s)
            dmeas = mean_z(b.repeats, mode, t_ref) - mean_z(a.repeats, mode, t_ref)
            new = secant_gain(dmeas, dpred, kappa)
            if new != kappa:
                pairs.append([j - 1, j])
            kappa = new
        return kappa, pairs

    def blend(self, history: Sequence[Iteration], base: int, last: int, fraction: float) -> Design:
        traj = blend_trajectories(
            history[base].trajectory, history[last].trajectory, fraction, self.ctx.dt_s,
            f"{self.ctx.cast}_iter{len(history)}",
        )  # fmt: skip
        return Design(traj, {"blend_of": [base, last]})


def increment(
    mode: Mode,
    target: _F64,
    traj: JointTrajectory,
    t_s: float,
    T_s: float,
    ctx: LoopContext,
    name: str,
) -> KktStep:
    """``traj`` plus the wrist increment on [t_s, t_s + T] moving the mode's state by ``target``."""
    st = ctx.shaping
    dt = st.grid_dt_s
    t_rel = shaping.design_grid(T_s, dt)
    T, N, m = float(t_rel[-1]), t_rel.size, int(st.design.m)
    Phi = bernstein_basis(np.arange(N) / (N - 1), m)
    lam0, lam1, lam2 = st.design.lambdas
    D1, D2 = np.diff(Phi, 1, axis=0), np.diff(Phi, 2, axis=0)
    Q = lam0 * Phi.T @ Phi + lam1 * D1.T @ D1 + lam2 * D2.T @ D2
    w = trapezoid_weights(t_rel)
    g, h = kernels(mode.model(), t_rel, T)
    rows: list[_F64] = [(w * g) @ Phi, (w * h) @ Phi]
    rhs: list[float] = [float(target[0]), float(target[1])]
    names = ["mode1_delta", "mode1_delta_rate"]
    for j, (dg, dh) in enumerate(
        sensitivity_kernels(mode.model(), T - t_rel, st.design.robust_order)
    ):
        rows += [(w * dg) @ Phi, (w * dh) @ Phi]
        rhs += [0.0, 0.0]
        sfx = "domega" if j == 0 else "domega2"
        names += [f"ddelta_{sfx}", f"ddelta_rate_{sfx}"]
    if st.design.terminal != "paper":
        rows.append(T * basis_integrals(m))
        rhs.append(0.0)
        names.append("wrist_rate")
    if st.design.terminal == "velocity+acceleration":
        slope = np.zeros(m + 1)
        slope[m] = -1.0 / T
        rows.append(slope)
        rhs.append(0.0)
        names.append("u_corr_slope_T")
    if len(rows) > m + 1:
        raise ShapingError(
            f"ILC: {len(rows)} rows for m + 1 = {m + 1} coefficients; raise shaping.m"
        )
    C, d = np.vstack(rows), np.asarray(rhs)
    a, nu, cond = solve_kkt(Q, C, d)
    u = Phi @ a
    corr = Correction(
        t_rel=t_rel,
        u_corr=u,
        coeffs=a,
        multipliers=nu,
        x_b=np.zeros(2),
        x_T_pred=np.asarray(target, dtype=float),
        kkt_condition=cond,
        constraint_residual=float(np.max(np.abs(C @ a - d))),
        cost=float(a @ Q @ a),
        rows=tuple(names),
        terminal=st.design.terminal,
        quadrature="trapezoid",
    )
    k_end = math.ceil(max(t_s + T, float(traj.t_end_s)) / dt - 1e-9)
    t: _F64 = np.asarray(np.arange(k_end + 1) * dt, dtype=np.float64)
    q, qd, qdd = sample_on_grid(traj, t)
    qw, qdw, qddw = shaping.apply_correction(t, q[:, 2], qd[:, 2], qdd[:, 2], t_s, corr, 1.0)
    q[:, 2], qd[:, 2], qdd[:, 2] = qw, qdw, qddw
    new = SampledTrajectory(t, q, qd, qdd, name=name)
    return KktStep(new, corr, t_s, T, (float(target[0]), float(target[1])), mode.model())
