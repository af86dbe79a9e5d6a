"""What one post-RSP trajectory can reach on -10, 0 and +10 % rods at once : prints JSON.

Not a timing benchmark, and not the product's method: a least-squares search
(scipy.optimize.least_squares, finite-difference Jacobians) that spends far
more trials than a lab would. It answers one question: is "≥ 97 % on the
nominal rod and ≥ 85 % at ±10 % with the same trajectory" out of reach of the
physics, or of our iteration?

The correction is the post-RSP wrist polynomial
(:class:`flycast_analysis.shaping.WristPolynomial`): the wrist angle only,
from the nominal cast's RSP t_s for T = ``PERIODS`` damped periods of the
nominal cast's free-decay mode,

    d theta_w(s) = c_0 (6 s^5 - 15 s^4 + 10 s^3) + s^3 (1 - s)^3 sum_k c_k B_k,8(s),
    s = (t - t_s) / T,

so angle, rate and acceleration join the cast and the final hold (C^2), the
arm ends at rest, and c_0 is a free terminal shift (ten coefficients [rad]).
The objective is the tip's deviation from its mean over W = 1.2 s from the
trajectory end (x and y every 20 ms) on three rods, the nominal one weighted
``NOMINAL_WEIGHT``. The three rods are either the real off-nominal rods (every
k_i scaled, ``--band rods``: a simulator a lab does not have) or, as a lab
could measure them, time-scaled probe trials on the one rod (``--band probes``:
the trajectory played 1 -/+ E times as fast, :func:`flycast_analysis.iteration.time_scaled`).
Either way the result is played *unchanged* on the real rods -20 ... +20 %.

``--start nominal`` begins the three-rod search from the nominal rod's own
optimum (a first least squares on the nominal rod alone, 40 evaluations; its
trials are counted in ``start_trials``), the best starting point a lab's
iteration could hand over. It asks how many exact-Jacobian steps separate that
point from the corner: measured (``--max-nfev 2 / 5 / 8 / 12 / 16``), 2 / 3 /
6 / 8 / 12 Jacobians (66-408 trials) reach 36 / 92 / 65, 48 / 91 / 74,
70 / 96 / 89, 76 / 94 / 91 and 85 / 96 / 92 % at -10 / 0 / +10 %: about a
dozen exact Gauss-Newton steps, where a lab's iteration has three to five;
``--x-scale jac`` shortens it to seven (4 / 7 Jacobians: 68 / 90 / 89 and
80 / 97 / 89 %).

Run ``python research/robust_frontier.py [--band probes|rods]
[--periods 2] [--nominal-weight 3] [--max-nfev 40] [--start zero|nominal] [--x-scale 0.5|jac]``
(about 10 s per 40 evaluations on one core; each evaluation and each Jacobian
column is three trials, counted in ``trials``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import warnings

import numpy as np
import scipy.optimize

from flycast_analysis.analysis import measure_sim
from flycast_analysis.config import load_config
from flycast_analysis.iteration import stiffness_scale_for, time_scaled
from flycast_analysis.shaping import WristPolynomial, sample_on_grid
from flycast_analysis.sim import SampledTrajectory, simulate_cast
from flycast_analysis.studies import study_settings, tip_p2p

#: Bernstein degree of the free middle part of the correction.
DEGREE = 8
#: Rods the result is played on [relative first-mode error].
TEST_ERRORS = (-0.2, -0.1, -0.05, 0.0, 0.05, 0.1, 0.2)
#: Camera-like sampling of the objective [s] and its window [s].
SAMPLE_S, WINDOW_S = 0.02, 1.2


def main(
    band: str,
    periods: float,
    nominal_weight: float,
    error: float,
    max_nfev: int,
    start: str,
    x_scale: str = "0.5",
) -> dict:
    cfg = load_config(None)
    st = study_settings(cfg)
    rod, arm, cast = st.rod, st.arm, st.cast
    sim0 = simulate_cast(rod, arm, cast, dt_s=1e-3, duration_s=cast.t_end_s + 2.5)
    m0 = measure_sim(sim0, cast.t_end_s, sysid_method="free", window_s=1.2, sysid_rate_hz=120.0)
    t_s, T = m0.rsp.t_s, periods / m0.fit.f_d_hz
    handle = float(sim0.theta[-1, 0])

    def off(e: float):
        if e == 0:
            return rod
        return dataclasses.replace(
            rod, stiffness=rod.stiffness * stiffness_scale_for(rod, e, handle)
        )

    t = np.arange(math.ceil(max(t_s + T, cast.t_end_s) / 1e-3) + 1) * 1e-3
    q0, qd0, qdd0 = sample_on_grid(cast, t)
    b0, b1, b2 = WristPolynomial(t_s, T, DEGREE).basis(t)

    def traj(c: np.ndarray) -> SampledTrajectory:
        q, qd, qdd = q0.copy(), qd0.copy(), qdd0.copy()
        q[:, 2] += b0 @ c
        qd[:, 2] += b1 @ c
        qdd[:, 2] += b2 @ c
        return SampledTrajectory(t, q, qd, qdd)

    band_rods = {e: off(e) for e in (-error, error)} if band == "rods" else {}
    trials = [0]

    def deviation(tr: SampledTrajectory, e: float) -> np.ndarray:
        trials[0] += 1
        if band == "probes" and e:
            tr, r, c = time_scaled(tr, 1.0 + e), rod, 1.0 + e  # measured on the one rod
        else:
            r, c = band_rods.get(e, rod), 1.0
        t_end = float(tr.t_end_s)
        sim = simulate_cast(r, arm, tr, dt_s=1e-3, duration_s=t_end + WINDOW_S * c + 0.1)
        tt = t_end + np.arange(round(WINDOW_S / SAMPLE_S)) * SAMPLE_S * c
        x, y = np.interp(tt, sim.t, sim.tip_x), np.interp(tt, sim.t, sim.tip_y)
        return np.concatenate([x - x.mean(), y - y.mean()])

    weights = {-error: 1.0, 0.0: nominal_weight, error: 1.0}

    def residual(c: np.ndarray) -> np.ndarray:
        tr = traj(c)
        return np.concatenate([w * deviation(tr, e) for e, w in weights.items()])

    c_start = np.zeros(DEGREE + 2)
    if start == "nominal":
        c_start = scipy.optimize.least_squares(
            lambda c: deviation(traj(c), 0.0), c_start, diff_step=1e-3, max_nfev=40, x_scale=0.5
        ).x
    start_trials, trials[0] = trials[0], 0
    fit = scipy.optimize.least_squares(
        residual,
        c_start,
        diff_step=1e-3,
        max_nfev=max_nfev,
        x_scale=x_scale if x_scale == "jac" else float(x_scale),
    )
    best = traj(fit.x)
    reduction = {}
    for e in TEST_ERRORS:
        r = off(e)
        reduction[f"{100 * e:+g}"] = round(
            1.0
            - tip_p2p(r, arm, best, window_s=WINDOW_S)[0]
            / tip_p2p(r, arm, cast, window_s=WINDOW_S)[0],
            4,
        )
    return {
        "band": band,
        "band_error": error,
        "interval_s": round(T, 4),
        "t_s": round(t_s, 4),
        "nominal_weight": nominal_weight,
        "reduction_by_first_mode_error_pct": reduction,
        "terminal_wrist_shift_deg": round(math.degrees(fit.x[0]), 1),
        "peak_correction_deg": round(math.degrees(float(np.max(np.abs(b0 @ fit.x)))), 1),
        "peak_correction_acc_rad_s2": round(float(np.max(np.abs(b2 @ fit.x))), 1),
        "peak_wrist_acc_rad_s2": round(float(np.max(np.abs(best.qdd[:, 2]))), 1),
        "cast_peak_wrist_acc_rad_s2": round(float(np.max(np.abs(qdd0[:, 2]))), 1),
        "evaluations": int(fit.nfev),
        "jacobians": int(fit.njev or 0),
        "trials": trials[0],
        "start": start,
        "start_trials": start_trials,
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--band", choices=("probes", "rods"), default="probes")
    ap.add_argument("--periods", type=float, default=2.0)
    ap.add_argument("--nominal-weight", type=float, default=3.0)
    ap.add_argument("--error", type=float, default=0.1)
    ap.add_argument("--max-nfev", type=int, default=40)
    ap.add_argument("--start", choices=("zero", "nominal"), default="zero")
    ap.add_argument(
        "--x-scale", default="0.5", help="least_squares x_scale: a number [rad] or 'jac'"
    )
    a = ap.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = main(a.band, a.periods, a.nominal_weight, a.error, a.max_nfev, a.start, a.x_scale)
    print(json.dumps(out, indent=1))
