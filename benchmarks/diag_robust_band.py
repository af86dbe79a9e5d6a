"""Where the robust iteration's off-nominal residual comes from (issue 11 item 5): prints JSON.

Not a timing benchmark: the measurements behind the README's "Robustness to model
error" paragraphs, with the simulator as the test bench. Run
``python benchmarks/diag_robust_band.py`` (about 1 min on one core). z is the
first mode's state at t_s + T as z = delta + i (delta' + alpha delta) / omega_d
[rad], read off each trial's free decay (:mod:`flycast_analysis.studies._ilc`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import numpy as np
from flycast_analysis.studies._ilc import _modal_states, _Mode

from flycast_analysis.analysis import measure_sim
from flycast_analysis.config import load_config
from flycast_analysis.errors import DataQualityWarning
from flycast_analysis.shaping import kernels, sample_on_grid, state_matrices, trapezoid_weights
from flycast_analysis.sim import SampledTrajectory, simulate_cast
from flycast_analysis.studies import (
    ROBUST_RECORD_S,
    stiffness_scale_for,
    study_settings,
    time_scaled,
)

ERRORS = (-0.1, -0.05, 0.0, 0.05, 0.1)


def _c(z: complex) -> list[float]:
    return [round(z.real, 4), round(z.imag, 4)]


def _model_variation(st, recs, mode, rods, t_s: float) -> dict[str, float]:
    """|z1(omega) - z1(omega0)| the linear model predicts: the measured mode and gain
    (ModalIlc's secant), the measured state at t_s on each rod, the whole input."""
    import scipy.linalg

    from flycast_analysis.analysis import tip_lag
    from flycast_analysis.studies import ModalIlc

    first = recs[0].step
    ilc = ModalIlc.start(
        st.shaping,
        first,
        (recs[0].sim, recs[0].measurement.arm_stop_t_s),
        (recs[1].sim, recs[1].measurement.arm_stop_t_s),
    )
    kap = ilc.modes[0].kappa.real
    t_rel = first.correction.t_rel
    T = float(t_rel[-1])
    u = recs[1].trajectory.evaluate(t_s + t_rel)[2][:, 2]
    w = trapezoid_weights(t_rel)

    def x_T(e: float, x0: np.ndarray) -> np.ndarray:
        md = _Mode(mode.omega_n * (1 + e), mode.zeta).model()
        A, _ = state_matrices(md)
        g, h = kernels(md, t_rel, T)
        return scipy.linalg.expm(A * T) @ x0 + kap * np.array([w @ (g * u), w @ (h * u)])

    x0 = {}
    for e in (-0.1, 0.0, 0.1):
        sim = simulate_cast(rods[e], st.arm, recs[1].trajectory, dt_s=st.dt_s, duration_s=4.5)
        lag, _, chord = tip_lag(sim)
        L2 = float(np.mean(chord[int(np.searchsorted(sim.t, t_s + T)) :]))
        rate = np.gradient(lag, sim.t)
        x0[e] = np.array([np.interp(t_s, sim.t, lag), np.interp(t_s, sim.t, rate)]) / L2
    ref = mode.to_z(x_T(0.0, x0[0.0]))
    return {
        "kappa": round(kap, 3),
        **{f"{e:+g}": round(abs(mode.to_z(x_T(e, x0[e])) - ref), 4) for e in (-0.1, 0.1)},
        **{f"x0_at_t_s{e:+g}": [round(float(v), 4) for v in x0[e]] for e in x0},
    }


def main() -> dict:
    cfg = load_config(None)
    st = study_settings(cfg, sysid_method="free", x0_source="measured", design="robust")
    # the ILC iteration (the studies' default robust iteration is the twin)
    st = dataclasses.replace(
        st, duration_s=max(st.duration_s, ROBUST_RECORD_S), robust_iteration="ilc"
    )
    res = st.run(3, on_failure="stop")
    recs = res.records
    first = recs[0].step
    t_s, t_ref = first.t_s, first.t_s + first.T_s
    sim0 = simulate_cast(st.rod, st.arm, st.cast, dt_s=st.dt_s, duration_s=st.cast.t_end_s + 1.7)
    handle = float(sim0.theta[-1, 0])
    rods = {
        e: dataclasses.replace(
            st.rod, stiffness=st.rod.stiffness * stiffness_scale_for(st.rod, e, handle)
        )
        for e in ERRORS
        if e
    }
    rods[0.0] = st.rod
    m0, _ = _modal_states(recs[1].sim, recs[1].measurement.arm_stop_t_s, t_ref, None)
    mode = m0[0]

    def z_of(rod, traj, c: float = 1.0, e: float = 0.0) -> tuple[complex, float]:
        sim = simulate_cast(rod, st.arm, traj, dt_s=st.dt_s, duration_s=ROBUST_RECORD_S * c)
        m = measure_sim(sim, traj.t_end_s, sysid_method="free", window_s=1.2, sysid_rate_hz=120.0)
        md = _Mode(mode.omega_n * (1 + e), mode.zeta)
        _, (x,) = _modal_states(sim, m.arm_stop_t_s, c * t_ref, [md])
        return md.to_z(x), float(m.p2p_stop.value_m)

    out: dict = {"mode_hz": mode.omega_n / 2 / math.pi, "t_s": t_s, "T_s": first.T_s}
    z1 = {e: z_of(rods[e], recs[1].trajectory, e=e)[0] for e in ERRORS}
    z2 = {e: z_of(rods[e], recs[2].trajectory, e=e)[0] for e in (-0.1, 0.0, 0.1)}
    out["first_design_z1"] = {f"{e:+g}": _c(z) for e, z in z1.items()}
    out["z1_minus_nominal_abs"] = {f"{e:+g}": round(abs(z - z1[0.0]), 4) for e, z in z1.items()}
    out["z1_split_at_10pct"] = {
        "first_order_abs": round(abs((z1[0.1] - z1[-0.1]) / 2), 4),
        "second_order_abs": round(abs((z1[0.1] + z1[-0.1] - 2 * z1[0.0]) / 2), 4),
    }
    out["increment_1_to_2"] = {f"{e:+g}": _c(z2[e] - z1[e]) for e in z2}
    out["minus_z1_nominal"] = _c(-z1[0.0])
    # the RSP state at the nominal t_s on each rod, and the RSP time
    rsp = {}
    for e in (-0.1, 0.0, 0.1):
        sim = simulate_cast(rods[e], st.arm, recs[1].trajectory, dt_s=st.dt_s, duration_s=4.5)
        m = measure_sim(sim, recs[1].trajectory.t_end_s, sysid_method="free", window_s=1.2)
        rsp[f"{e:+g}"] = {"rsp_time_s": round(m.rsp.t_s, 4)}
    out["rsp"] = rsp
    out["model_predicted_z1_minus_nominal_abs"] = _model_variation(st, recs, mode, rods, t_s)
    # probes: the trajectory c times slower on the nominal rod vs the stiffness-scaled rod
    probes = {}
    for n in (0, 1, 3):
        for e in (-0.1, 0.1):
            c = 1 + e
            za, pa = z_of(rods[e], recs[n].trajectory, e=e)
            zb, pb = z_of(st.rod, time_scaled(recs[n].trajectory, c), c=c)
            probes[f"n{n}{e:+g}"] = {
                "z_rod": _c(za),
                "z_probe": _c(zb),
                "p2p_rod_m": round(pa, 4),
                "p2p_probe_m": round(pb, 4),
            }
    out["probes"] = probes
    # doublets along the interval: measured / model gain and phase (unit-gain model)
    tr1 = recs[1].trajectory
    t = np.arange(math.ceil(float(tr1.t_end_s) / 1e-3 - 1e-9) + 1) * 1e-3
    Q0, QD0, QDD0 = sample_on_grid(tr1, t)
    tt = np.arange(0.0, first.T_s + 1e-9, 1e-3)
    w = trapezoid_weights(tt)
    gains = []
    A, wd = 20.0, 0.25
    Om = 2 * math.pi / wd
    for e, tk in [(e, tk) for e in (0.0, 0.1) for tk in np.arange(0.0, first.T_s - wd, 0.3)]:
        zb = z_of(rods[e], tr1, e=e)[0]
        g, h = kernels(_Mode(mode.omega_n * (1 + e), mode.zeta).model(), tt, first.T_s)
        q, qd, qdd = Q0.copy(), QD0.copy(), QDD0.copy()
        s = t - (t_s + tk)
        inw, after = (s >= 0) & (s <= wd), s > wd
        qdd[inw, 2] += A * np.sin(Om * s[inw])
        qd[inw, 2] += A / Om * (1 - np.cos(Om * s[inw]))
        q[inw, 2] += A / Om * (s[inw] - np.sin(Om * s[inw]) / Om)
        q[after, 2] += A * wd / Om
        dz = z_of(rods[e], SampledTrajectory(t, q, qd, qdd), e=e)[0] - zb
        sl = tt - tk
        u = np.where((sl >= 0) & (sl <= wd), A * np.sin(Om * sl), 0.0)
        k = dz / _Mode(mode.omega_n * (1 + e), mode.zeta).to_z(np.array([w @ (g * u), w @ (h * u)]))
        gains.append({"rod": f"{e:+g}", "tau_s": round(float(tk), 2), "gain": round(abs(k), 3),
                      "phase_deg": round(math.degrees(np.angle(k)), 1)})  # fmt: skip
    out["doublet_gain"] = gains
    return out


if __name__ == "__main__":
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        print(json.dumps(main(), indent=1))
