"""An ILC-style shaping update from the *measured* residual (issue 11 item 3).

The paper's step (:func:`flycast_analysis.iterative_step.shape_step`)
re-designs the whole correction from the model alone: once the model thinks
x(T) = 0 it adds nothing, whatever the real tip does. :class:`ModalIlc`
instead reads the residual of each of the first ``n_modes`` modes off the
free decay after the arm stop (:func:`flycast_analysis.analysis.fit_free_modes`),
carries it back to t_s + T with that mode's free dynamics (the arm holds still
in between), and designs an *increment* of the correction on the same
interval [t_s, t_s + T] that cancels it: the same Bernstein basis and cost,
one pair of rows per mode, the robust rows of the first mode (d/domega of the
increment's first-mode response = 0, so the robustness of the first design
is kept), zero net wrist-rate change, and u'(T) = 0 with the
"velocity+acceleration" terminal.

Each mode's input gain is measured, not assumed. Write a mode's state at
t_s + T as the complex number z = delta + i (delta' + alpha delta) / omega_d
(free motion rotates and shrinks it). The model with unit gain predicts the
change dz_pred that a correction makes; the trials measure dz_meas. Their
ratio kappa = dz_meas / dz_pred (a complex gain: magnitude = the input gain
gamma of that mode, phase = the model's timing error) is estimated from the
first design step (nominal cast -> first shaped cast) and refreshed after
every increment (a secant / Broyden update); the next increment targets
dz_pred = -z / kappa. With a perfect kappa this is a one-step (deadbeat)
update; with kappa off by a factor k the error contracts by |1 - k| per trial.

Band (``shaping.robust_band_pct`` = p > 0, off by default). The increments
above cancel the residual measured on the nominal rod and keep the model's
d/domega of their own response zero, and that holds on the real rods (measured,
``benchmarks/diag_robust_band.py``: the increment of iteration 2 changes the first
mode's state at t_s + T by 0.078 + 0.192j / 0.068 + 0.170j / 0.068 + 0.158j on
rods whose first mode is off by -10 / 0 / +10 %). What is not insensitive is the
*first* design's real residual: it moves by 0.15 / 0.28 rad at -10 % / +10 %,
with a second-order part larger than the first-order one, and the model (with
the measured gain and states) predicts 3-6x more variation than that.
Iterating cancels the nominal residual only, so the iterated trajectory is
tuned to the one rod. With a band, every accepted
trajectory is also played time-scaled by c = 1 -/+ p / 100
(:func:`flycast_analysis.studies.time_scaled`: the same rod then behaves like
one whose modes are off by c - 1), the first mode's residual z_j is read off
each probe's free decay, and the increment also minimises, in least squares
(weight :data:`BAND_WEIGHT`), the model's first-mode residual at
omega (1 + e_j) times kappa plus z_j, in place of the derivative rows. Two
probe trials per iteration; the secant still uses the nominal trials.
Measured (README, "Robustness to model error"): the probes reproduce the
off-nominal rods, but the increments' effect on them is mispredicted by the
linear model (the secant gain swings 0.5 ... 1.8), so the band is not the default.

The modal states are read off the lag deflection, not the bend angle the
free-decay identification fits: measured on the Table 1 rod, the bend angle
here gave 0.416 / 0.117 m at n = 2 / 3 against 0.114 / 0.089 m. What one
trajectory *can* reach on -10 / 0 / +10 % rods at once (94 / 99 / 86 %, with
hundreds of trials and 44-96 deg of correction) is in
``benchmarks/diag_robust_frontier.py`` and the README.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .. import shaping
from ..analysis import SecondOrderModel, fit_free_modes, tip_lag
from ..errors import IdentificationError, ShapingError
from ..shaping import (
    Correction,
    ShapeStep,
    ShapingSettings,
    basis_integrals,
    bernstein_basis,
    kernels,
    sample_on_grid,
    sensitivity_kernels,
    solve_kkt,
    trapezoid_weights,
)
from ..sim import JointTrajectory, SampledTrajectory, SimResult

_F64 = NDArray[np.float64]

#: Shortest simulated record for the robust iteration [s]: t_s (~0.6 s) + T
#: (3 damped periods, ~1.7 s) + W (1.2 s) + ~1 s more of free decay to read the
#: residual from (heuristic, for the Table 1 rod's ~1.8 Hz first mode).
ROBUST_RECORD_S = 4.5
#: Camera-rate subsampling of the simulated lag for the modal fit [Hz].
RATE_HZ = 120.0
#: Two measured modes are "the same" within this relative frequency difference.
MODE_TOL = 0.3
#: Bounds on |kappa| (heuristic: a gain estimate outside 1/5 ... 5 of the model's
#: comes from a change too small to measure and is not used).
KAPPA_RANGE = (0.2, 5.0)
#: Modes the ILC cancels. 1: cancelling the second (6.3 Hz) mode too with this
#: linear update was measured to diverge (its probe kicks the first mode and the
#: large 6 Hz correction is outside the linear range: 0.61 -> 3.6 m).
N_MODES = 1
#: Gain of the increment [1] (1: deadbeat with the measured kappa).
ILC_GAIN = 1.0
#: Weight of the band's least-squares rows against the increment's cost, relative to
#: trace(Q) / trace(S^T S) [1]. Heuristic, measured on the Table 1 rod (band 10 %):
#: 1 loses off-nominal (46 % at +10 %), 10 is the best measured, 100 diverges at n = 2.
#: At 10 the rows only lean the increment towards the probes (on the model they
#: cancel ~0-20 % of the probes' residual); cancelling all of it on the model
#: (weight 1e4, or equality rows) takes ~3.5x the wrist acceleration (peak 60 against
#: 17 rad/s^2) and a 140 deg terminal wrist shift, where the rod's response to the
#: increment is no longer what the linear model predicts (measured 50 to > 100 % off).
BAND_WEIGHT = 10.0


@dataclass
class _Mode:
    omega_n: float
    zeta: float
    kappa: complex = 1.0 + 0.0j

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


def _modal_states(
    sim: SimResult, t_stop: float, t_ref: float, modes: list[_Mode] | None
) -> tuple[list[_Mode], list[_F64]]:
    """Fit the free decay from t_stop; each reference mode's state at t_ref [rad, rad/s]."""
    lag, _, chord = tip_lag(sim)
    t = sim.t
    step = max(1, round(1.0 / (float(t[1] - t[0]) * RATE_HZ)))
    k = int(np.searchsorted(t, t_stop))
    L2 = float(np.mean(chord[k:]))
    fitted = fit_free_modes(t[k::step] - t[k], lag[k::step], max_modes=3)
    # slowest first: (alpha, omega_d, a, b)
    if modes is None:
        t_rec = float(t[-1] - t[k])
        amp = [math.hypot(a, b) for _, _, a, b in fitted]
        modes = [
            _Mode(math.hypot(al, w), al / math.hypot(al, w))
            for (al, w, _, _), A_k in zip(fitted, amp, strict=True)
            # heuristic: a mode must be damped, complete 1 cycle in the record and
            # reach 5 % of the largest amplitude
            if al >= 0 and w * t_rec >= 2 * math.pi and A_k >= 0.05 * max(amp)
        ]
    states = []
    for m in modes:
        wd_ref = m.omega_n * math.sqrt(1 - m.zeta**2)
        match = [f for f in fitted if abs(f[1] / wd_ref - 1.0) < MODE_TOL]
        if not match:
            states.append(np.zeros(2))  # the mode is below what the fit resolves
            continue
        al, w, a, b = match[0]
        x_stop = np.array([a / L2, (-al * a + w * b) / L2])
        A, _ = shaping.state_matrices(m.model())
        states.append(scipy.linalg.expm(A * (t_ref - float(t[k]))) @ x_stop)
    return modes, states


@dataclass
class ModalIlc:
    """State of the modal ILC across trials (see the module doc).

    Attributes
    ----------
    settings : ShapingSettings
    t_s, T_s : float
        The correction interval of the first design [s].
    modes : list
        Reference modes (from the nominal cast's free decay) with their kappa.
    last : list of ndarray
        The measured state of each mode at t_s + T after the last trial.
    pending : list of complex or None
        dz_pred of the increment just applied, for the secant update.
    history : list of dict
        kappa and residual per update (for the JSON).
    """

    settings: ShapingSettings
    t_s: float
    T_s: float
    modes: list[_Mode]
    last: list[_F64]
    pending: list[complex] | None = None
    history: list[dict[str, object]] = field(default_factory=list)
    #: relative first-mode offsets e_j of the probe trials (empty: no band)
    band: tuple[float, ...] = ()
    #: the first mode's residual z_j measured on each probe of the accepted trajectory
    band_z: list[complex] = field(default_factory=list)

    @classmethod
    def start(
        cls,
        settings: ShapingSettings,
        first: ShapeStep,
        nominal: tuple[SimResult, float],
        shaped: tuple[SimResult, float],
        n_modes: int = N_MODES,
    ) -> ModalIlc:
        """kappa of each mode from the first design step (nominal trial -> first shaped trial)."""
        t_ref = first.t_s + first.T_s
        # reference modes from the first shaped trial: its ringing is small, so
        # linear (the nominal's +-50 deg ringing shifts the frequencies)
        modes, x_1 = _modal_states(shaped[0], shaped[1], t_ref, None)
        modes, x_1 = modes[:n_modes], x_1[:n_modes]
        if not modes:
            raise IdentificationError("modal ILC: no mode in the first shaped trial's free decay")
        _, x_nom = _modal_states(nominal[0], nominal[1], t_ref, modes)
        beta = settings.design.beta
        t_rel = first.correction.t_rel
        u = beta * first.correction.u_corr
        w = trapezoid_weights(t_rel)
        g, h = kernels(modes[0].model(), t_rel, float(t_rel[-1]))
        dpred = modes[0].to_z(np.array([w @ (g * u), w @ (h * u)]))
        modes[0].kappa = secant_gain(modes[0].to_z(x_1[0]) - modes[0].to_z(x_nom[0]), dpred, 1.0)
        # The higher modes' nominal states are not usable (their frequency shifts
        # in the nominal's large ringing, and ~1 s of propagation turns that into
        # a phase error of radians): start them at the first mode's gain, a probe
        # that the secant corrects after the next trial (sign included).
        for m in modes[1:]:
            m.kappa = modes[0].kappa
        p = settings.robust_band_pct / 100.0
        ilc = cls(settings, first.t_s, first.T_s, modes, x_1, band=(-p, p) if p > 0 else ())
        ilc.history.append({"kappa": [m.kappa for m in modes], "state": [x.tolist() for x in x_1]})
        return ilc

    def observe(self, sim: SimResult, t_stop: float) -> None:
        """Measure a trial played after :meth:`step`; refresh each kappa by the secant."""
        _, x = _modal_states(sim, t_stop, self.t_s + self.T_s, self.modes)
        if self.pending is not None:
            for m, xo, xn, dp in zip(self.modes, self.last, x, self.pending, strict=True):
                m.kappa = secant_gain(m.to_z(xn) - m.to_z(xo), dp, m.kappa)
        self.last = x
        self.history.append(
            {"kappa": [m.kappa for m in self.modes], "state": [v.tolist() for v in x]}
        )

    def observe_band(self, probes: list[tuple[SimResult, float]]) -> None:
        """Measure the accepted trajectory's probe trials, one (sim, arm stop [s]) per
        ``band`` entry e_j, each played c_j = 1 + e_j times slower (:func:`time_scaled`).

        The first mode's state is read at c_j (t_s + T) (the probe's clock)
        with the nominal mode; z is the same on the virtual rod whose first
        mode is c_j omega_n (z is invariant under time scaling).
        """
        if len(probes) != len(self.band):
            raise ShapingError(
                f"modal ILC: {len(probes)} probe trials for {len(self.band)} offsets"
            )
        m0 = self.modes[0]
        out = []
        for e, (sim, t_stop) in zip(self.band, probes, strict=True):
            _, (x,) = _modal_states(sim, t_stop, (1.0 + e) * (self.t_s + self.T_s), [m0])
            out.append(m0.to_z(x))
        self.band_z = out
        self.history.append({"band": list(self.band), "probe_z": [[z.real, z.imag] for z in out]})

    def revert(self, accepted: list[_F64]) -> None:
        """After a rejected trial (kappa already refreshed by :meth:`observe`): restore the
        accepted trial's residual as the one the next increment cancels."""
        self.last = [np.asarray(x, dtype=float).copy() for x in accepted]
        self.pending = None

    def step(self, traj: JointTrajectory, name: str = "shaped_ilc") -> ShapeStep:
        """The next trajectory: ``traj`` plus the increment that cancels the measured residual."""
        st = self.settings
        dt = st.grid_dt_s
        t_rel = shaping.design_grid(self.T_s, dt)
        T, N, m = float(t_rel[-1]), t_rel.size, int(st.design.m)
        Phi = bernstein_basis(np.arange(N) / (N - 1), m)
        lam0, lam1, lam2 = st.design.lambdas
        D1, D2 = np.diff(Phi, 1, axis=0), np.diff(Phi, 2, axis=0)
        Q = lam0 * Phi.T @ Phi + lam1 * D1.T @ D1 + lam2 * D2.T @ D2
        w = trapezoid_weights(t_rel)
        rows: list[_F64] = []
        rhs: list[float] = []
        names: list[str] = []
        targets = []
        soft: list[_F64] = []
        soft_rhs: list[float] = []
        for k, (md, x) in enumerate(zip(self.modes, self.last, strict=True)):
            g, h = kernels(md.model(), t_rel, T)
            target = md.from_z(-md.to_z(x) / md.kappa) * ILC_GAIN
            targets.append(target)
            rows += [(w * g) @ Phi, (w * h) @ Phi]
            rhs += [float(target[0]), float(target[1])]
            names += [f"mode{k + 1}_delta", f"mode{k + 1}_delta_rate"]
        if self.band and self.band_z:
            m0 = self.modes[0]
            for e, z in zip(self.band, self.band_z, strict=True):
                # the probe's virtual rod: first mode (1 + e) omega_n, same zeta and kappa
                mj = _Mode(m0.omega_n * (1.0 + e), m0.zeta, m0.kappa)
                g, h = kernels(mj.model(), t_rel, T)
                target = mj.from_z(-z / m0.kappa) * ILC_GAIN
                soft += [(w * g) @ Phi, (w * h) @ Phi]
                soft_rhs += [float(target[0]), float(target[1])]
        elif st.design.design == "robust":
            order = st.design.robust_order
            ks = sensitivity_kernels(self.modes[0].model(), T - t_rel, order)
            for j, (dg, dh) in enumerate(ks):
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
                f"modal ILC: {len(rows)} rows for m + 1 = {m + 1} coefficients; raise shaping.m"
            )
        C, d = np.vstack(rows), np.asarray(rhs)
        if soft:
            S, r = np.vstack(soft), np.asarray(soft_rhs)
            a, nu, cond = solve_weighted(Q, C, d, S, r, weight=BAND_WEIGHT)
        else:
            a, nu, cond = solve_kkt(Q, C, d)
        u = Phi @ a
        self.pending = [
            md.to_z(np.array([w @ (kernels(md.model(), t_rel, T)[0] * u),
                              w @ (kernels(md.model(), t_rel, T)[1] * u)]))
            for md in self.modes
        ]  # fmt: skip
        corr = Correction(
            t_rel=t_rel,
            u_corr=u,
            coeffs=a,
            multipliers=nu,
            x_b=np.zeros(2),
            x_T_pred=np.asarray(targets[0], dtype=float),
            kkt_condition=cond,
            constraint_residual=float(np.max(np.abs(C @ a - d))),
            cost=float(a @ Q @ a),
            rows=tuple(names),
            terminal=st.design.terminal,
            quadrature="trapezoid",
        )
        k_end = math.ceil(max(self.t_s + T, float(traj.t_end_s)) / dt - 1e-9)
        t: _F64 = np.asarray(np.arange(k_end + 1) * dt, dtype=np.float64)
        q, qd, qdd = sample_on_grid(traj, t)
        qw, qdw, qddw = shaping.apply_correction(
            t, q[:, 2], qd[:, 2], qdd[:, 2], self.t_s, corr, 1.0
        )
        q[:, 2], qd[:, 2], qdd[:, 2] = qw, qdw, qddw
        new = SampledTrajectory(t, q, qd, qdd, name=name)
        m1 = self.modes[0]
        x1 = self.last[0]
        return ShapeStep(
            new,
            corr,
            self.t_s,
            T,
            (float(x1[0]), float(x1[1])),
            SecondOrderModel(m1.omega_n, m1.zeta, abs(m1.kappa)),
        )


def secant_gain(dmeas: complex, dpred: complex, old: complex) -> complex:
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
    return complex(k, 0.0)


def solve_weighted(
    Q: _F64, C: _F64, d: _F64, S: _F64, r: _F64, weight: float = BAND_WEIGHT
) -> tuple[_F64, _F64, float]:
    """Minimise a^T Q a + W |S a - r|^2 subject to C a = d: (a, nu, condition).

    W = ``weight`` trace(Q) / trace(S^T S) [1], so the weight is relative to the
    cost's scale. With Q' = Q + W S^T S and a_r = W Q'^-1 S^T r (the
    unconstrained minimiser), a = a_r + b where b minimises b^T Q' b subject to
    C b = d - C a_r (:func:`flycast_analysis.shaping.solve_kkt`): the same
    optimum, since a^T Q' a - 2 W r^T S a = (a - a_r)^T Q' (a - a_r) + const.
    """
    W = weight * float(np.trace(Q)) / float(np.trace(S.T @ S))
    Qp = Q + W * S.T @ S
    a_r = np.linalg.solve(Qp, W * S.T @ r)
    b, nu, cond = solve_kkt(Qp, C, d - C @ a_r)
    return a_r + b, nu, cond
