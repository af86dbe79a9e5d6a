"""Robustness of the shaping methods to model error (``flycast study robustness``).

Every method designs its trajectory on the nominal rod (the paper's
iteration, the robust design's iteration, or a classic input shaper tuned to
the mode identified from the nominal cast's free decay); the trajectory is
then played *unchanged* on rods whose first mode is off by
``omega_error_pct`` (every k_i scaled by one factor, found so that the
linear first mode at the final handle angle moves by exactly that much) and
on rods whose damping is scaled (every c_i times ``zeta_scales``). The
reduction is 1 - p2p(method, rod) / p2p(nominal cast, rod): each rod against
its own unshaped cast. p2p is the tip's peak-to-peak over W from the arm stop.

A cell that cannot be computed (no RSP, the arm never stops in the record)
is a null with its reason in ``notes``, never a crash.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..analysis import measure_sim
from ..errors import DataQualityWarning, FlycastError, SimulationError
from ..iteration import stiffness_scale_for
from ..shaping import SHAPERS, convolve_cast, shaper
from ..sim import JointTrajectory, RodParams, SimResult, simulate_batch, simulate_cast

#: Errors of the model's first-mode frequency the study plays [%].
OMEGA_ERRORS_PCT: tuple[float, ...] = (-20.0, -10.0, -5.0, 0.0, 5.0, 10.0, 20.0)
#: Scales of the model's damping the study plays [1].
ZETA_SCALES: tuple[float, ...] = (0.5, 2.0)
#: Methods in the JSON's order.
METHODS: tuple[str, ...] = (
    "paper_1",
    "paper_n",
    "robust_1",
    "robust_n",
    "twin_1",
    "twin_n",
    "zv",
    "zvd",
    "ei",
)


def tip_p2p(
    rod: RodParams,
    arm: Any,
    traj: JointTrajectory,
    *,
    window_s: float,
    dt_s: float = 1e-3,
    extra_s: float = 0.5,
) -> tuple[float, dict[str, float]]:
    """Simulated tip p2p [m] over W from the arm stop, and the cast's cost numbers.

    The record lasts t_end + W + ``extra_s`` [s], so the window always fits
    once the arm stops at its trajectory end.
    """
    duration = float(traj.t_end_s) + window_s + extra_s
    sim = simulate_cast(rod, arm, traj, dt_s=dt_s, duration_s=duration)
    return _p2p_and_cost(sim, traj, window_s, identify=True)


def tip_p2p_batch(
    casts: Sequence[tuple[RodParams, JointTrajectory, bool]],
    arm: Any,
    *,
    window_s: float,
    dt_s: float = 1e-3,
    extra_s: float = 0.5,
) -> list[tuple[float, dict[str, float]] | FlycastError]:
    """:func:`tip_p2p` of every ``(rod, trajectory, identify)`` cast, simulated in one batch.

    Each cast's record is its own t_end + W + ``extra_s`` [s]. ``identify``
    False leaves out the free-decay identification (the cost numbers then
    have no ``f_n_hz``, ``zeta``): it is most of a measurement's time, and the
    peak-to-peak does not depend on it. A cast that cannot be measured (its
    simulation fails, no RSP, ...) gives its error instead of a result.
    """
    if not casts:
        return []
    trajs = [tr for _, tr, _ in casts]
    batch = simulate_batch(
        [rod for rod, _, _ in casts], arm, trajs, dt_s=dt_s,
        duration_s=[float(tr.t_end_s) + window_s + extra_s for tr in trajs], full=True,
    )  # fmt: skip
    assert batch.results is not None
    out: list[tuple[float, dict[str, float]] | FlycastError] = []
    for c, (_, traj, identify) in enumerate(casts):
        sim = batch.results[c]
        if sim is None:
            out.append(SimulationError(str(batch.failure(c))))
            continue
        try:
            out.append(_p2p_and_cost(sim, traj, window_s, identify=identify))
        except FlycastError as exc:
            out.append(exc)
    return out


def _p2p_and_cost(
    sim: SimResult, traj: JointTrajectory, window_s: float, *, identify: bool
) -> tuple[float, dict[str, float]]:
    """The p2p [m] and cost numbers of one simulated cast (:func:`tip_p2p`)."""
    meas = measure_sim(
        sim, traj.t_end_s, sysid_method="free" if identify else None, window_s=window_s,
        sysid_rate_hz=120.0,
    )  # fmt: skip
    k = int(np.searchsorted(sim.t, meas.rsp.t_s))
    vx = np.gradient(sim.tip_x, sim.t)
    vy = np.gradient(sim.tip_y, sim.t)
    cost = {
        "tip_speed_at_rsp_m_s": float(math.hypot(vx[k], vy[k])),
        "rsp_time_s": float(meas.rsp.t_s),
        "peak_wrist_rate_rad_s": float(np.max(np.abs(sim.qd[:, 2]))),
        "peak_wrist_acc_rad_s2": float(np.max(np.abs(sim.qdd[:, 2]))),
        "trajectory_end_s": float(traj.t_end_s),
        "arm_stop_s": float(meas.arm_stop_t_s),
    }
    if meas.fit is not None:
        cost["f_n_hz"], cost["zeta"] = meas.fit.f_n_hz, meas.fit.zeta
    return float(meas.p2p_stop.value_m), cost


@dataclass(frozen=True)
class RobustnessStudy:
    """Reductions per method and rod; :meth:`to_dict` is the study's JSON."""

    omega_error_pct: tuple[float, ...]
    zeta_scales: tuple[float, ...]
    baseline_m: dict[str, list[float | None]]
    methods: dict[str, dict[str, list[float | None]]]
    cast_cost: dict[str, dict[str, float]]
    identified: dict[str, float]
    notes: list[str]
    settings: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        return {
            "omega_error_pct": list(self.omega_error_pct),
            "zeta_scale": list(self.zeta_scales),
            "methods": self.methods,
            "cast_cost": self.cast_cost,
            "nominal_cast_peak_to_peak_m": self.baseline_m,
            "identified_mode": self.identified,
            "notes": self.notes,
            "settings": self.settings,
        }


def robustness_study(
    st_paper: Any,
    st_robust: Any,
    st_twin: Any | None = None,
    *,
    n: int = 3,
    omega_errors_pct: Sequence[float] = OMEGA_ERRORS_PCT,
    zeta_scales: Sequence[float] = ZETA_SCALES,
    methods: Sequence[str] = METHODS,
    progress: Callable[[int, int], None] | None = None,
) -> RobustnessStudy:
    """Run the study.

    Parameters
    ----------
    st_paper, st_robust : StudySettings
        Settings of the paper's iteration (``shaping.design: paper``) and of the
        robust one (``design: robust``, free-decay identification, its
        ``robust_iteration`` as given: ``robust_1``, ``robust_n``).
    st_twin : StudySettings, optional
        The robust design iterated with the twin (``twin_1``, ``twin_n``);
        None leaves those methods without a trajectory.
    n : int
        Iterations of ``paper_n``, ``robust_n`` and ``twin_n``.
    progress : callable, optional
        ``progress(done, total)`` after each of the three loops and each method's rods.
    """
    total = 3 + len(methods)
    done = [0]

    def tick() -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    rod, arm, cast, W = st_paper.rod, st_paper.arm, st_paper.cast, st_paper.window_s
    notes: list[str] = []
    trajs: dict[str, JointTrajectory] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        for tag, st in (("paper", st_paper), ("robust", st_robust), ("twin", st_twin)):
            if st is None or not any(m.startswith(tag) for m in methods):
                continue
            res = st.run(n, on_failure="stop")
            tick()
            if res.stopped:
                notes.append(f"{tag}: {res.stopped}")
            recs = res.records
            trajs[f"{tag}_1"] = recs[min(1, len(recs) - 1)].trajectory
            trajs[f"{tag}_n"] = recs[min(n, len(recs) - 1)].trajectory
            if len(recs) - 1 < n:
                notes.append(f"{tag}_n: iteration {recs[-1].n} is the last accepted, used for n")
        # the classic shapers: tuned to the nominal cast's free-decay mode
        sim0 = simulate_cast(rod, arm, cast, dt_s=st_paper.dt_s, duration_s=cast.t_end_s + W + 0.5)
        m0 = measure_sim(sim0, cast.t_end_s, sysid_method="free", window_s=W, sysid_rate_hz=120.0)
        ident: dict[str, float] = {}
        if m0.fit is None:
            notes.append(
                f"input shapers: the nominal cast's mode was not identified: {m0.fit_error}"
            )
        else:
            ident = {"f_n_hz": m0.fit.f_n_hz, "zeta": m0.fit.zeta, "f_d_hz": m0.fit.f_d_hz}
            for name in SHAPERS:
                if name in methods:
                    A, ti = shaper(name, m0.fit.f_n_hz, m0.fit.zeta)
                    trajs[name] = convolve_cast(
                        cast, A, ti, st_paper.dt_s, name=f"{cast.name}_{name}"
                    )
        final_handle = float(sim0.theta[-1, 0])
        rods: list[tuple[str, RodParams]] = []
        for e in omega_errors_pct:
            s = stiffness_scale_for(rod, e / 100.0, final_handle) if e else 1.0
            rods.append((f"omega{e:+g}", replace(rod, stiffness=rod.stiffness * s)))
        for zs in zeta_scales:
            rods.append((f"zeta_x{zs:g}", replace(rod, damping=rod.damping * zs)))
        # every (trajectory, rod) cast in one batch; only the casts whose cost
        # numbers keep the identified mode (the nominal rod's) are identified
        names = [name for name in methods if name in trajs]
        casts: list[tuple[RodParams, JointTrajectory, bool]] = [(rod, cast, True)]
        casts += [(r, cast, False) for _, r in rods]
        for name in names:
            casts += [(r, trajs[name], label == "omega+0") for label, r in rods]
        measured = tip_p2p_batch(casts, arm, window_s=W)
        nominal, rest = measured[0], measured[1:]
        base: list[float | None] = []
        for (label, _), m in zip(rods, rest[: len(rods)], strict=True):
            if isinstance(m, FlycastError):
                base.append(None)
                notes.append(f"nominal cast on rod {label}: {m}")
            else:
                base.append(m[0])
        out: dict[str, dict[str, list[float | None]]] = {}
        cost: dict[str, dict[str, float]] = {}
        if isinstance(nominal, FlycastError):
            raise nominal
        cost["nominal"] = {**nominal[1], "added_duration_s": 0.0}
        by_method = {
            name: rest[len(rods) * (1 + i) : len(rods) * (2 + i)] for i, name in enumerate(names)
        }
        for name in methods:
            p2ps: list[float | None] = []
            red: list[float | None] = []
            if name not in trajs:
                out[name] = {"peak_to_peak_m": [None] * len(rods), "reduction": [None] * len(rods)}
                notes.append(f"{name}: no trajectory (see the notes above)")
                continue
            tr = trajs[name]
            tick()
            for (label, _), b, m in zip(rods, base, by_method[name], strict=True):
                if isinstance(m, FlycastError):
                    notes.append(f"{name} on rod {label}: {m}")
                    p2ps.append(None)
                    red.append(None)
                    continue
                p, c = m
                p2ps.append(p)
                red.append(None if b is None or b <= 0 else 1.0 - p / b)
                if label == "omega+0":
                    cost[name] = {
                        **c,
                        "added_duration_s": max(0.0, float(tr.t_end_s) - float(cast.t_end_s)),
                    }
            k = len(omega_errors_pct)
            out[name] = {
                "peak_to_peak_m": p2ps[:k],
                "reduction": red[:k],
                "zeta_peak_to_peak_m": p2ps[k:],
                "zeta_reduction": red[k:],
            }
    k = len(omega_errors_pct)
    return RobustnessStudy(
        omega_error_pct=tuple(float(e) for e in omega_errors_pct),
        zeta_scales=tuple(float(z) for z in zeta_scales),
        baseline_m={"omega": base[:k], "zeta": base[k:]},
        methods=out,
        cast_cost=cost,
        identified=ident,
        notes=notes,
        settings={
            "n": n,
            "window_s": W,
            "paper": st_paper.to_dict(),
            "robust": st_robust.to_dict(),
            "twin": st_twin.to_dict() if st_twin is not None else None,
            "record": "t_end + W + 0.5 s per trajectory",
            "rods": [label for label, _ in rods],
        },
    )


def robustness_table(study: RobustnessStudy) -> str:
    """The reductions as a Markdown table: per method, first-mode errors then zeta scales."""
    hdr = ["method"] + [f"{e:+g} %" if e else "0" for e in study.omega_error_pct]
    hdr += [f"zeta x {z:g}" for z in study.zeta_scales]
    lines = ["| " + " | ".join(hdr) + " |", "|" + "---|" * len(hdr)]
    for name, d in study.methods.items():
        vals = list(d["reduction"]) + list(d.get("zeta_reduction", []))
        cells = ["-" if v is None else f"{100 * v:.0f} %" for v in vals]
        lines.append("| " + " | ".join([name, *cells]) + " |")
    return "\n".join(lines)
