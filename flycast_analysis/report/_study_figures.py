"""Figures of the simulation studies (the paper's Figs. 6-10), PNG and PDF.

Each ``figN`` function takes a study result of :mod:`flycast_analysis.studies`
(or :mod:`flycast_analysis.studies`) and returns a
:class:`matplotlib.figure.Figure` (no pyplot state); :func:`save_figure`
writes it as ``<base>.png`` and ``<base>.pdf`` atomically. Data stay SI;
angles are drawn in degrees.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from ..io import atomic_path

if TYPE_CHECKING:
    from ..studies import (
        IterationsStudy,
        ModelComparison,
        ReboundStudy,
        RobustnessStudy,
        SweepResult,
        TerminalAngleStudy,
    )

#: Link colours of Fig. 10 (as the paper: upper arm red, forearm blue, handle green).
LINK_COLOURS = ("#d62728", "#1f77b4", "#2ca02c")


def save_figure(fig: Figure, base: str | Path, *, dpi: int = 150) -> list[Path]:
    """Write ``fig`` to ``base``.png and ``base``.pdf atomically; return the two paths."""
    base = Path(base)
    out = []
    for ext in ("png", "pdf"):
        target = base.with_name(f"{base.name}.{ext}")
        # No creation date (PDF) and no version stamp (PNG): the same figure
        # gives the same bytes, so two runs of the workflow compare equal.
        meta = {"CreationDate": None} if ext == "pdf" else {"Software": None}
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format=ext, dpi=dpi, bbox_inches="tight", metadata=meta)
        out.append(target)
    return out


def fig6_model_comparison(cmp: ModelComparison) -> Figure:
    """Fig. 6: simulated lag deflection after the RSP vs the identified second-order model."""
    fig = Figure(figsize=(7, 3.6))
    ax = fig.add_subplot()
    ax.plot(cmp.t_rel, cmp.lag_sim_m, color="#1f77b4", label="full rod model (simulation)")
    ax.plot(
        cmp.t_rel,
        cmp.model_full_m,
        color="#d62728",
        label=f"second-order model, free + forced (γ_in = {cmp.gamma_in:g})",
    )
    ax.plot(cmp.t_rel, cmp.model_free_m, color="#d62728", ls=":", label="second-order model, free")
    f = cmp.fit
    ax.set_title(
        f"After the RSP: f_d = {f['f_d_hz']:.3f} Hz, ζ = {f['zeta']:.4f}, L2 = {f['L2_m']:.3f} m",
        fontsize=9,
    )
    ax.set_xlabel("time from the RSP [s]")
    ax.set_ylabel("tip lag deflection [m]")
    ax.axhline(0, color="0.7", lw=0.5)
    ax.legend(fontsize=7, loc="upper right")
    return fig


def fig7_tip_paths(study: IterationsStudy) -> Figure:
    """Fig. 7: the tip path per iteration, dashed before the RSP, solid after,
    with the two end points of the peak-to-peak marked."""
    recs = study.result.records
    n = len(recs)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(3.3 * cols, 3.1 * rows))
    reading = study.settings.reading
    for i, r in enumerate(recs):
        ax = fig.add_subplot(rows, cols, i + 1)
        sim, m = r.sim, r.measurement
        k = int(np.searchsorted(sim.t, m.rsp.t_s))
        ax.plot(sim.tip_x[: k + 1], sim.tip_y[: k + 1], "--", color="0.45", lw=0.9)
        ax.plot(sim.tip_x[k:], sim.tip_y[k:], "-", color="#1f77b4", lw=0.9)
        p = m.p2p_rsp if reading == "rsp" else m.p2p_stop
        ax.plot(*p.point_a, "o", color="#d62728", ms=5)
        ax.plot(*p.point_b, "o", color="#e6c229", ms=5, mec="k", mew=0.4)
        ax.set_title(f"n_max = {r.n}: {p.value_m:.3f} m", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=7)
        if i % cols == 0:
            ax.set_ylabel("y [m]", fontsize=8)
        if i >= n - cols:
            ax.set_xlabel("x [m]", fontsize=8)
    fig.suptitle(
        f"Rod tip paths per shaping iteration (peak-to-peak from the {reading})", fontsize=10
    )
    return fig


def fig8_sweep(sweep: SweepResult) -> Figure:
    """Fig. 8: peak-to-peak over the gamma_in x beta grid (failed cases blank), best marked."""
    arr = np.array(
        [[np.nan if v is None else v for v in row] for row in sweep.peak_to_peak_m], dtype=float
    )
    fig = Figure(figsize=(6, 4.6))
    ax = fig.add_subplot()
    g, b = np.asarray(sweep.gamma_in), np.asarray(sweep.beta)

    def edges(v: np.ndarray) -> np.ndarray:
        if v.size == 1:
            return np.array([v[0] - 0.5, v[0] + 0.5])
        mid = 0.5 * (v[1:] + v[:-1])
        return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])

    mesh = ax.pcolormesh(
        edges(b), edges(g), np.ma.masked_invalid(arr), cmap="viridis", shading="flat"
    )
    fig.colorbar(mesh, ax=ax, label="peak-to-peak [m]")
    best = sweep.best()
    if best["gamma_in"] is not None:
        ax.plot(
            best["beta"],
            best["gamma_in"],
            "r*",
            ms=12,
            label=f"best: γ_in = {best['gamma_in']:.3g}, β = {best['beta']:.3g}, "
            f"{best['peak_to_peak_m']:.3f} m",
        )
        ax.legend(fontsize=7, loc="upper right")
    ax.set_xlabel("β")
    ax.set_ylabel("γ_in")
    ax.set_title(f"Peak-to-peak after n_max = {sweep.n_max} (blank: shaping failed)", fontsize=9)
    return fig


def fig9_terminal_angle(study: TerminalAngleStudy) -> Figure:
    """Fig. 9: theta_w,new against theta_w(t_end), with the fitted line and its slope."""
    fig = Figure(figsize=(5, 4))
    ax = fig.add_subplot()
    x = np.array(study.theta_w_end_deg)
    y = np.array([np.nan if v is None else v for v in study.theta_w_new_deg])
    ax.plot(x, y, "o", color="#1f77b4", label="after shaping")
    xs = np.linspace(np.nanmin(x), np.nanmax(x), 2)
    ax.plot(
        xs,
        study.slope * xs + study.intercept_deg,
        "-",
        color="#d62728",
        label=f"fit: slope {study.slope:.3f} (paper 1.261)",
    )
    ax.set_xlabel("θ_w(t_end) [deg]")
    ax.set_ylabel("θ_w,new [deg]")
    ax.legend(fontsize=8)
    ax.set_title(f"Terminal wrist angle after n_max = {study.n_max} shapings", fontsize=9)
    return fig


def fig10_rebound(study: ReboundStudy) -> Figure:
    """Fig. 10: angular velocity of upper arm, forearm and handle, before (dashed) and
    after (solid) shaping, with the RSP marked."""
    fig = Figure(figsize=(7, 3.8))
    ax = fig.add_subplot()
    names = ("upper arm", "forearm", "rod handle")
    for k in range(3):
        ax.plot(
            study.t,
            study.omega_nominal[:, k],
            "--",
            color=LINK_COLOURS[k],
            lw=1,
            label=f"{names[k]}, before",
        )
        ax.plot(
            study.t,
            study.omega_shaped[:, k],
            "-",
            color=LINK_COLOURS[k],
            lw=1.2,
            label=f"{names[k]}, after",
        )
    ax.axvline(study.rsp_time_s, color="k", ls="--", lw=0.8, label="RSP")
    reb = study.rebound_shaped
    if reb["t_min_s"] is not None:
        ax.plot(reb["t_min_s"], reb["omega_min_rad_s"], "kv", ms=6)
    ax.set_xlim(0, max(study.t[-1] * 0.6, study.rsp_time_s + 0.6))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("angular velocity [rad/s]")
    ax.set_title(
        f"Link angular velocities (n_max = {study.n_max}); rebound: "
        f"{'yes' if reb['rebound'] else 'no'}",
        fontsize=9,
    )
    ax.legend(fontsize=7, ncol=2)
    return fig


#: The robustness study's methods in words, with their line style (colour by family:
#: the paper's update, the robust design with the ILC, the twin, the input shapers).
ROBUSTNESS_METHODS: dict[str, tuple[str, str, str]] = {
    "paper_1": ("paper's update, 1 iteration", "#e69f00", "--"),
    "paper_n": ("paper's update, {n} iterations", "#e69f00", "-"),
    "robust_1": ("robust design + ILC, 1 iteration", "#009e73", "--"),
    "robust_n": ("robust design + ILC, {n} iterations", "#009e73", "-"),
    "twin_1": ("twin update, 1 iteration", "#0072b2", "--"),
    "twin_n": ("twin update, {n} iterations", "#0072b2", "-"),
    "zv": ("ZV shaper", "#999999", ":"),
    "zvd": ("ZVD shaper", "#555555", ":"),
    "ei": ("EI shaper", "#cc79a7", ":"),
}


def robustness_order(names: Iterable[str]) -> list[str]:
    """The methods in the registry's order (paper, robust, twin, shapers), then any other."""
    names = list(names)
    return [m for m in ROBUSTNESS_METHODS if m in names] + sorted(
        m for m in names if m not in ROBUSTNESS_METHODS
    )


def robustness_label(name: str, n: int | None = None) -> str:
    """A robustness method in words (``twin_n`` -> "twin update, 3 iterations")."""
    label = ROBUSTNESS_METHODS.get(name, (name, "", ""))[0]
    return label.replace("{n}", str(n) if n is not None else "n")


def robustness_sensitivity(study: RobustnessStudy) -> Figure:
    """Reduction vs first-mode error, one line per method (an input shaper's sensitivity curve).

    The methods are named in words (:func:`robustness_label`), the y axis
    spans the data (with the goals drawn where they fall inside it).
    """
    fig = Figure(figsize=(7.6, 4.0), layout="constrained")
    ax = fig.subplots()
    x = list(study.omega_error_pct)
    n = study.settings.get("n") if isinstance(study.settings, dict) else None
    ys: list[float] = []
    for name in robustness_order(study.methods):
        d = study.methods[name]
        y = [np.nan if v is None else 100.0 * v for v in d["reduction"]]
        ys += [v for v in y if np.isfinite(v)]
        _, colour, style = ROBUSTNESS_METHODS.get(name, (name, None, "-"))
        ax.plot(x, y, marker="o", ms=4, ls=style, color=colour, label=robustness_label(name, n))
    lo, hi = (min(ys), max(ys)) if ys else (0.0, 100.0)
    pad = max(2.0, 0.05 * (hi - lo))
    lo, hi = lo - pad, min(100.0 + pad / 2, hi + pad)
    for level, style, what in (
        (97.0, ":", "goal on the nominal rod"),
        (85.0, "--", "goal at ±10 %"),
    ):
        if lo <= level <= hi:
            ax.axhline(level, color="0.6", lw=0.8, ls=style, label=f"{level:.0f} %: {what}")
    ax.set_ylim(lo, hi)
    ax.set_xlabel("first-mode error of the played rod [%]")
    ax.set_ylabel("reduction of the tip peak-to-peak [%]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5), handlelength=3.2)
    return fig


def budget_figure(study: Mapping[str, Any]) -> Figure:
    """The budget study (its JSON): reduction against the bound on the wrist correction, per rod.

    "Only the joint limits" (no bound) is drawn at the unbounded design's own peak correction.
    """
    bounds, peaks = study["bounds_deg"], study["peak_correction_deg"]
    x = [
        b if b is not None else (p if p is not None else math.nan)
        for b, p in zip(bounds, peaks, strict=True)
    ]
    names = {
        "omega-10": "rod with its first mode -10 %",
        "omega+0": "the configured rod",
        "omega+10": "rod with its first mode +10 %",
    }
    fig = Figure(figsize=(6.4, 3.6))
    ax = fig.add_subplot()
    values = []
    for label, red in study["reduction"].items():
        y = [100.0 * v if v is not None else math.nan for v in red]
        values += [v for v in y if math.isfinite(v)]
        ax.plot(x, y, "o-", label=names.get(label, label))
    ax.set_xlabel("bound on the wrist correction |θ_w − θ_w,commanded| [deg]")
    ax.set_ylabel("reduction of the peak-to-peak [%]")
    lo = min(values, default=90.0)
    ax.set_ylim(max(0.0, lo - 5.0), 100.5)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


#: Colours of the Monte Carlo study's methods (the robot's design first).
MONTECARLO_COLOURS = {"robot": "#d62728", "zvd": "#1f77b4", "ei": "#2ca02c"}
#: Labels of the Monte Carlo study's methods.
MONTECARLO_LABELS = {"robot": "robot's design", "zvd": "ZVD shaper", "ei": "EI shaper"}


def montecarlo_figure(study: Mapping[str, Any]) -> Figure:
    """The Monte Carlo study (its JSON): each method's reduction as a CDF over the drawn rods.

    The share of the rods [%] whose reduction is at most x, per method; the
    thresholds the study reports (85 %, 95 %) as dashed lines, and each
    method's reduction on the nominal rod as a dot on its curve. Rods whose
    casts could not be measured are left out (their count is in the legend).
    """
    per_rod = study["per_rod"]["reduction_pct"]
    thresholds = study.get("settings", {}).get("thresholds_pct", [85.0, 95.0])
    nominal = study.get("nominal_rod", {}).get("reduction_pct", {})
    fig = Figure(figsize=(6.4, 3.8))
    ax = fig.add_subplot()
    lows = []
    order = [m for m in MONTECARLO_LABELS if m in per_rod] + sorted(
        m for m in per_rod if m not in MONTECARLO_LABELS
    )
    for name in order:
        values = per_rod[name]
        r = np.sort(np.array([v for v in values if v is not None], dtype=float))
        if r.size == 0:
            continue
        share = 100.0 * np.arange(1, r.size + 1) / r.size
        missing = len(values) - r.size
        label = str(MONTECARLO_LABELS.get(name, name)) + (
            f" ({missing} not measured)" if missing else ""
        )
        colour = MONTECARLO_COLOURS.get(name)
        ax.step(r, share, where="post", color=colour, label=label)
        nom = nominal.get(name)
        if nom is not None:
            ax.plot(
                [nom], [100.0 * np.searchsorted(r, nom, side="right") / r.size], "o",
                color=colour, markersize=4,
            )  # fmt: skip
        lows.append(float(r[0]))
    for thr in thresholds:
        ax.axvline(float(thr), color="0.5", linestyle="--", linewidth=0.8)
    ax.set_xlabel("reduction of the peak-to-peak on a drawn rod [%]")
    ax.set_ylabel("rods with at most this reduction [%]")
    ax.set_xlim(max(0.0, min(lows, default=80.0) - 2.0), 100.0)
    ax.set_ylim(0.0, 100.0)
    ax.set_title(f"{study.get('n_rods', '?')} rods drawn; dots: the nominal rod", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="center left", fontsize=8)
    fig.tight_layout()
    return fig
