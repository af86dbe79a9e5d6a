"""An upper bound for the robust ILC's increment (issue 11 item 5): prints one line per step.

Not a timing benchmark, and not the product's method: the simulator is used as
an oracle a lab does not have. Gauss-Newton (finite-difference Jacobians, a
trust region of |step| <= 3) on the first mode's residual at t_s + T of three
rods at once (first mode -E, 0, +E; the nominal weighted 3x), over an
increment on the robust interval (T = 3 damped periods, Bernstein degree M,
zero net wrist-rate change and, unless FREE_ANGLE, zero angle change),
starting from iteration START of the robust iteration. Each step costs
3 (dim + 1) simulations. Run
``python benchmarks/diag_robust_oracle.py [E M FREE_ANGLE START STEPS TRUST]``
(defaults 0.1 8 0 3 5 3; about 5 min on one core). STEPS = 0 prints instead the exact
Jacobian's singular values at START and how the step that zeroes all six rows does
against its linear prediction.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings

import numpy as np
import scipy.linalg
from flycast_analysis.studies._ilc import _modal_states, _Mode

from flycast_analysis import shaping
from flycast_analysis.analysis import measure_sim
from flycast_analysis.config import load_config
from flycast_analysis.errors import FlycastError
from flycast_analysis.shaping import Correction, basis_integrals, bernstein_basis, sample_on_grid
from flycast_analysis.sim import SampledTrajectory, simulate_cast
from flycast_analysis.studies import ROBUST_RECORD_S, stiffness_scale_for, study_settings
from flycast_analysis.studies._robustness import tip_p2p


def main(E: float, M: int, free_angle: bool, start: int, steps: int, trust: float = 3.0) -> None:
    cfg = load_config(None)
    st = study_settings(cfg, sysid_method="free", x0_source="measured", design="robust")
    # the ILC iteration (the studies' default robust iteration is the twin)
    st = dataclasses.replace(
        st, duration_s=max(st.duration_s, ROBUST_RECORD_S), robust_iteration="ilc"
    )
    recs = st.run(start, on_failure="stop").records
    first = recs[0].step
    t_s = first.t_s
    t_rel = shaping.design_grid(first.T_s, 1e-3)
    T = float(t_rel[-1])
    N = t_rel.size
    Phi = bernstein_basis(np.arange(N) / (N - 1), M)
    w = shaping.trapezoid_weights(t_rel)
    rows = [T * basis_integrals(M)] + ([] if free_angle else [(w * (T - t_rel)) @ Phi])
    Nb = scipy.linalg.null_space(np.vstack(rows))
    Nb = Nb / np.max(np.abs(Phi @ Nb), axis=0) * 3.0  # a unit step: ~3 rad/s^2 peak
    mode = _modal_states(recs[1].sim, recs[1].measurement.arm_stop_t_s, t_s + T, None)[0][0]
    sim0 = simulate_cast(st.rod, st.arm, st.cast, dt_s=st.dt_s, duration_s=st.cast.t_end_s + 1.7)
    handle = float(sim0.theta[-1, 0])

    def rod(e: float):
        if e == 0:
            return st.rod
        s = stiffness_scale_for(st.rod, e, handle)
        return dataclasses.replace(st.rod, stiffness=st.rod.stiffness * s)

    errs = (-0.2, -E, 0.0, E, 0.2)
    rods = {e: rod(e) for e in errs}
    base = {e: tip_p2p(rods[e], st.arm, st.cast, window_s=1.2)[0] for e in errs}
    traj0 = recs[start].trajectory

    def apply(c: np.ndarray) -> SampledTrajectory:
        a = Nb @ c
        corr = Correction(t_rel, Phi @ a, a, np.zeros(0), np.zeros(2), np.zeros(2), 1.0, 0.0, 0.0)
        t = np.arange(math.ceil(max(t_s + T, float(traj0.t_end_s)) / 1e-3 - 1e-9) + 1) * 1e-3
        q, qd, qdd = sample_on_grid(traj0, t)
        q[:, 2], qd[:, 2], qdd[:, 2] = shaping.apply_correction(
            t, q[:, 2], qd[:, 2], qdd[:, 2], t_s, corr, 1.0
        )
        return SampledTrajectory(t, q, qd, qdd)

    def zvec(tr: SampledTrajectory) -> np.ndarray:
        out = []
        for e in (-E, 0.0, E):
            sim = simulate_cast(rods[e], st.arm, tr, dt_s=1e-3, duration_s=ROBUST_RECORD_S)
            m = measure_sim(sim, tr.t_end_s, sysid_method="free", window_s=1.2, sysid_rate_hz=120.0)
            md = _Mode(mode.omega_n * (1 + e), mode.zeta)
            _, (x,) = _modal_states(sim, m.arm_stop_t_s, t_s + T, [md])
            z = md.to_z(x)
            out += [z.real, z.imag]
        return np.array(out)

    def report(label: str, tr: SampledTrajectory, z: np.ndarray) -> None:
        red = [1 - tip_p2p(rods[e], st.arm, tr, window_s=1.2)[0] / base[e] for e in errs]
        zs = " ".join(f"{v:.4f}" for v in np.hypot(z[0::2], z[1::2]))
        cells = " ".join(f"{e:+g}:{100 * r:.1f}%" for e, r in zip(errs, red, strict=True))
        print(f"{label}: |z| {zs} rad; reduction {cells}", flush=True)

    wv = np.array([1.0, 1.0, 3.0, 3.0, 1.0, 1.0])
    c = np.zeros(Nb.shape[1])
    z = zvec(traj0)
    report(f"iteration {start}", traj0, z)
    if steps == 0:
        _linear_range(zvec, apply, Phi @ Nb, z)
        return
    for it in range(steps):
        J = np.column_stack([zvec(apply(c + np.eye(c.size)[i])) - z for i in range(c.size)])
        A, b = J * wv[:, None], -z * wv
        for lam in (1e-3, 1e-2, 1e-1, 1.0, 10.0):
            dc = np.linalg.solve(A.T @ A + lam * np.eye(c.size), A.T @ b)
            if np.linalg.norm(dc) > trust:
                continue
            try:
                z_new = zvec(apply(c + dc))
            except FlycastError:  # e.g. the step broke a rod's free-decay fit
                continue
            if np.linalg.norm(z_new * wv) < np.linalg.norm(z * wv):
                break
        else:
            print("no descent step in the trust region")
            return
        c, z = c + dc, z_new
        tr = apply(c)
        peak = float(np.max(np.abs(Phi @ Nb @ c)))
        report(f"GN step {it + 1} (peak increment {peak:.1f} rad/s^2)", tr, z)


def _linear_range(zvec, apply, to_u, z: np.ndarray) -> None:
    """STEPS = 0: the exact Jacobian's singular values and whether its zeroing step is linear."""
    n = to_u.shape[1]
    for h in (0.3, 1.0, 3.0):
        J = np.column_stack([(zvec(apply(h * np.eye(n)[i])) - z) / h for i in range(n)])
        sv = np.linalg.svd(J, compute_uv=False)
        dc = np.linalg.lstsq(J, -z, rcond=None)[0]
        peak = float(np.max(np.abs(to_u @ dc)))
        print(
            f"finite-difference step {h}: singular values {np.round(sv, 4).tolist()} rad per unit; "
            f"the step zeroing all six rows: peak {peak:.1f} rad/s^2",
            flush=True,
        )
        for f in (0.25, 0.5, 1.0):
            zn = zvec(apply(f * dc))
            got = np.hypot(zn[0::2], zn[1::2])
            pred = np.hypot(*(z + f * J @ dc).reshape(3, 2).T)
            print(
                f"  {f} of it: |z| {np.round(got, 4).tolist()} rad, linear prediction "
                f"{np.round(pred, 4).tolist()} rad",
                flush=True,
            )


if __name__ == "__main__":
    a = sys.argv[1:]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        main(
            float(a[0]) if a else 0.1,
            int(a[1]) if len(a) > 1 else 8,
            (a[2] == "1") if len(a) > 2 else False,
            int(a[3]) if len(a) > 3 else 3,
            int(a[4]) if len(a) > 4 else 5,
            float(a[5]) if len(a) > 5 else 3.0,
        )
