"""Per-study summary views: a study's JSON (and its figures) -> report blocks.

A registry as data (like Klipper's ``INPUT_SHAPERS``): :data:`STUDY_VIEWS`
maps a study name to a :class:`StudyView` whose ``summary`` turns the JSON
that ``flycast study NAME`` wrote into tables and figures with two-line
captions (what it shows; how it compares with the paper). A new study brings
its own view with :func:`register_study_view`; a study with no view gets
:func:`generic_summary` (its top-level scalars and figures). The settings
block of every study JSON is not shown here: the report prints the resolved
config once, in its Methods appendix.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ._model import Block, FigureItem, Heading, Table, Text, fixed, fmt, pct
from ._study_figures import robustness_label, robustness_order

#: Table 2 of the paper: peak-to-peak [m] after n_max = 0 ... 5 shapings.
PAPER_TABLE2_M: tuple[float, ...] = (2.804, 1.289, 0.785, 0.470, 0.542, 0.629)
#: Fig. 9 of the paper: slope of theta_w,new against theta_w(t_end) [-].
PAPER_FIG9_SLOPE = 1.261

Summary = Callable[[Mapping[str, Any], Sequence[Path]], list[Block]]


@dataclass(frozen=True)
class StudyView:
    """How the report shows one study.

    Attributes
    ----------
    name : str
        The study name (``flycast study NAME``, ``results/studies/NAME.json``).
    title : str
        The heading, naming the paper's table or figure.
    summary : callable
        ``summary(study_json, pngs) -> blocks``; ``pngs`` are the study's figures.
    """

    name: str
    title: str
    summary: Summary


#: The registered views, in the order the report shows them.
STUDY_VIEWS: dict[str, StudyView] = {}


def register_study_view(name: str, title: str) -> Callable[[Summary], Summary]:
    """Decorator: register ``summary`` as the view of study ``name``."""

    def deco(fn: Summary) -> Summary:
        STUDY_VIEWS[name] = StudyView(name, title, fn)
        return fn

    return deco


def study_blocks(name: str, obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """The heading and blocks of one study (its registered view, else the generic one).

    Each figure block is named ``study-NAME`` (``study-NAME-K`` from the second on).
    """
    view = STUDY_VIEWS.get(name)
    title = view.title if view else f"Study '{name}'"
    fn = view.summary if view else generic_summary
    blocks: list[Block] = [Heading(title)]
    k = 0
    for b in fn(obj, pngs):
        if isinstance(b, FigureItem) and not b.name:
            b = replace(b, name=f"study-{name}" + (f"-{k + 1}" if k else ""))
            k += 1
        blocks.append(b)
    return blocks


def _png(pngs: Sequence[Path], contains: str = "") -> Path | None:
    for p in pngs:
        if contains in p.name:
            return p
    return pngs[0] if pngs else None


def _figure(
    pngs: Sequence[Path], title: str, caption: str, alt: str, contains: str = "", width: float = 1.0
) -> list[Block]:
    p = _png(pngs, contains)
    if p is None:
        return [Text(f"The study wrote no figure ({title}).", "note")]
    return [FigureItem(title, p.read_bytes(), caption, alt, width)]


def _num(v: Any) -> float | None:
    if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    return None


def _map(obj: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    v = obj.get(key)
    return v if isinstance(v, Mapping) else {}


def _list(obj: Mapping[str, Any], key: str) -> list[Any]:
    v = obj.get(key)
    return list(v) if isinstance(v, list) else []


# --------------------------------------------------------------- Fig. 6
@register_study_view(
    "fig6", "Fig. 6: full rod model against the identified second-order model (5.2)"
)
def fig6_summary(obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """Fig. 6 with the fit and the two residuals in the caption."""
    fit = _map(obj, "fit")
    lag = [v for v in _list(obj, "lag_sim_m") if _num(v) is not None]
    amp = (max(lag) - min(lag)) if lag else None
    caption = (
        f"The tip's lag deflection after the RSP, full rod model against the identified "
        f"second-order model (f_d = {fixed(_num(fit.get('f_d_hz')), 3)} Hz, "
        f"ζ = {fixed(_num(fit.get('zeta')), 4)}, L2 = {fixed(_num(fit.get('L2_m')), 3)} m). "
        f"RMS difference {fixed(_num(obj.get('rmse_free_m')), 3)} m (free) and "
        f"{fixed(_num(obj.get('rmse_full_m')), 3)} m (with the input) on a "
        f"{fixed(amp, 2)} m swing; the paper reports close agreement in frequency and decay, "
        "without a number."
    )
    return _figure(
        pngs,
        "Fig. 6: lag deflection after the RSP, full model and second-order model",
        caption,
        "Line plot of tip lag deflection in metres against time from the RSP: the full rod "
        "simulation and the second-order model's free and forced responses.",
        "fig6",
        width=0.8,
    )


# --------------------------------------------------------------- Table 2 / Fig. 7
@register_study_view("iterations", "Table 2 and Fig. 7: peak-to-peak per shaping iteration (5.2)")
def iterations_summary(obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """Table 2 as the paper shows it: n_max against ours and the paper's, with reductions."""
    n = _list(obj, "n_max")
    ours = _list(obj, "peak_to_peak_m")
    paper = _list(obj, "paper_peak_to_peak_m") or list(PAPER_TABLE2_M)
    fd, zeta = _list(obj, "f_d_hz"), _list(obj, "zeta")
    base = _num(ours[0]) if ours else None
    rows = []
    for i, k in enumerate(n):
        o = _num(ours[i]) if i < len(ours) else None
        p = _num(paper[i]) if i < len(paper) else None
        rows.append(
            (
                str(k),
                fixed(o, 3),
                "reference"
                if i == 0
                else (pct(1 - o / base) if o is not None and base else "not available"),
                fixed(p, 3) if p is not None else "not in the paper",
                "reference"
                if i == 0
                else (pct(1 - p / PAPER_TABLE2_M[0]) if p is not None else "not in the paper"),
                fixed(_num(fd[i]) if i < len(fd) else None, 3),
                fixed(_num(zeta[i]) if i < len(zeta) else None, 3),
            )
        )
    best = obj.get("best_n_max")
    o_best = _num(ours[best]) if isinstance(best, int) and best < len(ours) else None
    p_best = min(range(len(PAPER_TABLE2_M)), key=lambda i: PAPER_TABLE2_M[i])
    reading = str(obj.get("peak_to_peak_reading", "arm_stop")).replace("_", " ")
    compare = (
        f"Ours is least at n_max = {best} ({fixed(o_best, 3)} m, "
        f"{pct(obj.get('reduction_at_best'))}); the paper's at n_max = {p_best} "
        f"({PAPER_TABLE2_M[p_best]:.3f} m, {pct(1 - PAPER_TABLE2_M[p_best] / PAPER_TABLE2_M[0])}), "
        "and both rise again beyond it."
    )
    blocks: list[Block] = [
        Table(
            "Table 2: peak-to-peak of the residual vibration per number of shaping iterations",
            (
                "n_max",
                "ours [m]",
                "ours vs n_max = 0",
                "paper [m]",
                "paper vs n_max = 0",
                "f_d [Hz]",
                "ζ [-]",
            ),
            tuple(rows),
            f"Peak-to-peak of the simulated tip from the {reading} over the window of the "
            f"Methods appendix; f_d and ζ: the model identified at that iteration. {compare}",
            key="table2",
        )
    ]
    blocks += _figure(
        pngs,
        "Fig. 7: rod tip paths per shaping iteration",
        "The simulated tip path of the Table 1 lifting cast for each n_max, dashed before the "
        "RSP, with the two ends of the peak-to-peak marked. " + _fig7_comparison(ours),
        "Six panels of rod tip paths in x-y metres, one per number of shaping iterations, "
        "the residual loops shrinking as n_max grows.",
        "fig7",
        width=0.85,
    )
    return blocks


def _fig7_comparison(ours: Sequence[Any]) -> str:
    """Ours at n_max = 0, 1 and the largest from n_max = 2, against the paper's reading."""
    vals = [_num(v) for v in ours]
    if len(vals) < 3 or any(v is None for v in vals[:2]):
        return (
            "The paper's Fig. 7 shows the vibration of n_max = 0 and 1 suppressed from n_max = 2."
        )
    later = [v for v in vals[2:] if v is not None]
    tail = f" and at most {max(later):.3f} m from n_max = 2" if later else ""
    return (
        f"Ours: {vals[0]:.3f} and {vals[1]:.3f} m at n_max = 0 and 1{tail}; the paper's Fig. 7 "
        "shows the vibration of n_max = 0 and 1 suppressed from n_max = 2."
    )


# --------------------------------------------------------------- Fig. 8
@register_study_view("sweep", "Fig. 8: peak-to-peak over γ_in × β (5.3.1)")
def sweep_summary(obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """Fig. 8 heat map and the best grid point."""
    best = _map(obj, "best")
    g, b = _list(obj, "gamma_in"), _list(obj, "beta")
    cases, failed = obj.get("cases"), obj.get("failed_cases")
    rng = (
        f"γ_in ∈ [{min(g):.2f}, {max(g):.2f}] × β ∈ [{min(b):.2f}, {max(b):.2f}]"
        if g and b
        else "the grid"
    )
    caption = (
        f"Peak-to-peak after n_max = {obj.get('n_max')} shapings over {len(g)} × {len(b)} "
        f"cases of {rng} (blank: shaping failed, {failed} of {cases}). Least "
        f"{fixed(_num(best.get('peak_to_peak_m')), 3)} m at "
        f"γ_in = {fixed(_num(best.get('gamma_in')), 3)}, "
        f"β = {fixed(_num(best.get('beta')), 3)} ({pct(best.get('reduction'))} from "
        f"{fixed(_num(obj.get('nominal_peak_to_peak_m')), 3)} m); the paper's Fig. 8 shows "
        "a convex valley with one minimum, without numbers."
    )
    return _figure(
        pngs,
        "Fig. 8: peak-to-peak for each pair of γ_in and β",
        caption,
        "Heat map of the peak-to-peak in metres over gamma_in (vertical) and beta "
        "(horizontal), failed cases blank, the best cell starred.",
        "fig8",
        width=0.75,
    )


# --------------------------------------------------------------- Fig. 9
@register_study_view("terminal-angle", "Fig. 9: terminal wrist angle after shaping (5.3.2)")
def terminal_angle_summary(obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """Fig. 9 with the slope against the paper's 1.261, and the cases that failed."""
    slope = _num(obj.get("slope"))
    paper = _num(obj.get("paper_slope")) or PAPER_FIG9_SLOPE
    scales = _list(obj, "theta_w_scale_deg")
    fails = _list(obj, "failures")
    n_fail = sum(1 for f in fails if f)
    diff = f"{100 * (slope / paper - 1):+.0f} %".replace("-", "−") if slope else "not available"
    caption = (
        f"θ_w,new after n_max = {obj.get('n_max')} shapings against θ_w(t_end) for "
        f"{len(scales)} wrist rotations θ_w,scale, with the least-squares line. Slope "
        f"{fixed(slope, 3)} against the paper's {paper:.3f} ({diff}); "
        f"{n_fail} of {len(scales)} cases failed to shape (table below)."
    )
    blocks = _figure(
        pngs,
        "Fig. 9: θ_w,new against θ_w(t_end)",
        caption,
        "Scatter of the shaped terminal wrist angle against the nominal one in degrees, "
        "with a fitted straight line.",
        "fig9",
        width=0.6,
    )
    if n_fail:
        end, new = _list(obj, "theta_w_end_deg"), _list(obj, "theta_w_new_deg")
        rows = tuple(
            (
                fixed(_num(scales[i]), 0),
                fixed(_num(end[i]) if i < len(end) else None, 2),
                str(fails[i]) if fails[i] else f"shaped: θ_w,new = {fixed(_num(new[i]), 2)}",
            )
            for i in range(len(scales))
            if i < len(fails)
        )
        blocks.append(
            Table(
                "Fig. 9 cases",
                ("θ_w,scale [deg]", "θ_w(t_end) [deg]", "result"),
                rows,
                "A failed case is left out of the fit.",
                key="fig9-cases",
            )
        )
    return blocks


# --------------------------------------------------------------- Fig. 10
@register_study_view("rebound", "Fig. 10: the rebound of the rod handle (5.4)")
def rebound_summary(obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """Fig. 10 with the rebound test of the shaped and the nominal handle velocity."""
    sh = _map(obj, "shaped")
    p2p = _map(obj, "peak_to_peak")
    if sh.get("rebound"):
        what = (
            f"the shaped handle slows to {fixed(_num(sh.get('omega_min_rad_s')), 2)} rad/s at "
            f"{fixed(_num(sh.get('t_min_s')), 3)} s and re-accelerates by "
            f"{fixed(_num(sh.get('rise_rad_s')), 2)} rad/s (threshold "
            f"{fixed(_num(sh.get('threshold_rad_s')), 2)}): the rebound"
        )
    else:
        what = "the shaped handle shows no rebound by the test (a rise above the threshold)"
    nominal = "the nominal's does too" if obj.get("rebound_nominal") else "the nominal's does not"
    caption = (
        f"Angular velocities of upper arm, forearm and rod handle before (dashed) and after "
        f"(solid) n_max = {obj.get('n_max')} shapings, RSP at "
        f"{fixed(_num(obj.get('rsp_time_s')), 3)} s; peak-to-peak "
        f"{fixed(_num(p2p.get('nominal_m')), 3)} → {fixed(_num(p2p.get('shaped_m')), 3)} m. "
        f"After the RSP {what}; {nominal}"
        + (
            ", as in the paper's Fig. 10."
            if sh.get("rebound") and not obj.get("rebound_nominal")
            else ", unlike the paper's Fig. 10 (only its shaped handle re-accelerates)."
        )
    )
    return _figure(
        pngs,
        "Fig. 10: link angular velocities before and after shaping",
        caption,
        "Line plot of the angular velocity in rad/s of upper arm (red), forearm (blue) and "
        "rod handle (green) against time, dashed before and solid after shaping, RSP marked.",
        "fig10",
        width=0.8,
    )


# ----------------------------------------------------------------------- robustness
_COST_COLUMNS: tuple[tuple[str, str, int], ...] = (
    ("tip_speed_at_rsp_m_s", "tip speed at RSP [m/s]", 2),
    ("rsp_time_s", "t_RSP [s]", 3),
    ("added_duration_s", "added duration [s]", 3),
    ("peak_wrist_rate_rad_s", "peak wrist rate [rad/s]", 1),
    ("peak_wrist_acc_rad_s2", "peak wrist acc. [rad/s²]", 0),
)


def _less(reduction: Any) -> str:
    """A reduction [fraction] as "87 % less" (a minus sign would read as the error columns')."""
    v = _num(reduction)
    return "not measured" if v is None else f"{100 * v:.0f} % less"


@register_study_view(
    "robustness", "Robustness: residual vibration on rods the model does not match"
)
def robustness_summary(obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """The sensitivity figure and table of the robustness study.

    Reads ``omega_error_pct`` [%], ``methods`` {name: {``peak_to_peak_m`` [m],
    ``reduction`` [-, a fraction: 0.9 is 90 % less]}} and ``cast_cost``
    {name: {tip speed at the RSP [m/s], RSP time [s], added duration [s],
    peak wrist rate [rad/s], peak wrist acceleration [rad/s²]}}.
    """
    err = _list(obj, "omega_error_pct")
    methods = _map(obj, "methods")
    names = robustness_order(methods)  # paper, robust (ILC), twin, the classic shapers
    n_raw = _map(obj, "settings").get("n")
    n_it = int(n_raw) if isinstance(n_raw, int) else None
    zeta_scales = _list(obj, "zeta_scale")
    # one row per method (as an input shaper's sensitivity table): the reduction on
    # each played rod, first-mode errors first, then the damping scales if present
    cols = ["method"] + [
        (f"{e:+.0f} %".replace("-", "−") if _num(e) else "0 %") if _num(e) is not None else str(e)
        for e in err
    ]
    cols += [f"ζ × {z:g}" for z in zeta_scales if _num(z) is not None]
    rows = []
    for m in names:
        r = _list(methods[m], "reduction")
        zr = _list(methods[m], "zeta_reduction")
        cells = [robustness_label(str(m), n_it)] + [
            _less(r[i] if i < len(r) else None) for i in range(len(err))
        ]
        cells += [
            _less(zr[i] if i < len(zr) else None)
            for i, z in enumerate(zeta_scales)
            if _num(z) is not None
        ]
        rows.append(tuple(cells))
    worst = []
    for m in names:
        red = [v for v in (_num(x) for x in _list(methods[m], "reduction")) if v is not None]
        if red:
            worst.append(
                f"{robustness_label(str(m), n_it)} keeps ≥ {100 * min(red):.0f} % "
                f"(mean {100 * statistics.fmean(red):.0f} %)"
            )
    span = (
        f"from {min(err):+.0f} to {max(err):+.0f} %".replace("-", "−")
        if err and all(_num(e) is not None for e in err)
        else ""
    )
    caption = (
        f"Reduction of the tip's peak-to-peak when the rod's first mode is off the model's by "
        f"{span} (every trajectory designed on the nominal rod, played unchanged); "
        f"{'; '.join(worst) or 'no reduction recorded'}. The paper has no robustness study; "
        "it attributes the residual left after n_max ≥ 3 to modelling error (5.2)."
    )
    blocks = _figure(
        pngs,
        "Robustness: reduction against the error of the rod's first mode",
        caption,
        "Line plot of the reduction of the residual peak-to-peak in percent against the "
        "error of the rod's first mode from the model's in percent, one line per method.",
        "",
        width=0.8,
    )
    if rows:
        blocks.append(
            Table(
                "Robustness: reduction per first-mode error of the played rod",
                tuple(cols),
                tuple(rows),
                "reduction: against each rod's own unshaped cast (1 − shaped / nominal); "
                "the peak-to-peak values are in the study's JSON.",
                key="robustness",
            )
        )
    cost = _map(obj, "cast_cost")
    if cost:
        crow = tuple(
            (
                robustness_label(str(m), n_it) if m != "nominal" else "commanded cast",
                *(fixed(_num((cost[m] or {}).get(k)), d) for k, _, d in _COST_COLUMNS),
            )
            for m in [m for m in ("nominal", *names) if m in cost]
            + sorted(m for m in cost if m != "nominal" and m not in names)
        )
        blocks.append(
            Table(
                "Robustness: what each method costs the cast",
                ("method", *(label for _, label, _ in _COST_COLUMNS)),
                crow,
                "Per method at the nominal ω_n: the tip speed at the RSP (the cast's "
                "purpose), the time the correction adds, and the wrist effort.",
                key="robustness-cost",
            )
        )
    return blocks


# -------------------------------------------------------------------- budget
#: The budget study's rods, in the order the table shows them.
_BUDGET_RODS = (
    ("omega-10", "first mode −10 %"),
    ("omega+0", "nominal"),
    ("omega+10", "first mode +10 %"),
)


@register_study_view(
    "budget", "Correction budget: reduction against a bound on the wrist correction"
)
def budget_summary(obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """The budget study's figure and table.

    Reads ``bounds_deg`` (None: no bound) [deg], ``reduction`` {rod: [fraction per
    bound]}, ``peak_correction_deg`` [deg] and ``binding`` (the bound that binds).
    """
    bounds = _list(obj, "bounds_deg")
    red = _map(obj, "reduction")
    peak = _list(obj, "peak_correction_deg")
    cols = (
        "bound on |θ_w − θ_w,commanded|",
        *(label for _, label in _BUDGET_RODS),
        "peak correction",
    )
    rows = []
    for i, b in enumerate(bounds):
        cells = ["none" if _num(b) is None else f"{_num(b):.0f}°"]
        for rod, _ in _BUDGET_RODS:
            r = _list(red, rod)
            v = _num(r[i]) if i < len(r) else None
            cells.append("not measured" if v is None else f"{100 * v:.1f} %")
        pk = _num(peak[i]) if i < len(peak) else None
        cells.append("" if pk is None else f"{pk:.0f}°")
        rows.append(tuple(cells))
    caption = (
        "The first design of the twin update under each bound on the wrist correction, played on "
        "the configured rod and on rods whose first mode is off by ∓10 %: where the reduction "
        "falls, the bound costs what the lab's arm saves. The paper bounds nothing."
    )
    blocks = _figure(
        pngs,
        "Correction budget: reduction against the bound",
        caption,
        "Line plot of the reduction in percent against the bound on the wrist correction in "
        "degrees, one line per rod.",
        "budget",
        width=0.8,
    )
    if rows:
        blocks.append(
            Table(
                "Correction budget: reduction per bound",
                cols,
                tuple(rows),
                "reduction: against each rod's own unshaped cast; set the bound with "
                "loop.correction_max_deg.",
                key="budget",
            )
        )
    return blocks


# --------------------------------------------------------------- Monte Carlo
@register_study_view("montecarlo", "Monte Carlo: the reduction over a population of rods")
def montecarlo_summary(obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """The Monte Carlo study's CDF and its percentiles per method.

    Reads ``methods`` {name: {``percentiles_pct`` {p5 ... p95} [%],
    ``fraction_above_85_pct`` / ``_95_pct`` [fraction], ``worst_rod`` {``scales``,
    ``reduction_pct``}}}, ``n_rods`` and ``settings.montecarlo`` (the distribution).
    """
    methods = _map(obj, "methods")
    dist = _map(_map(obj, "settings"), "montecarlo")
    groups = {g: _map(dist, g) for g in ("stiffness", "damping", "mass", "length")}
    spread = ", ".join(
        f"{g} ±{_num(d.get('range_pct')) or 0:g} % ({d.get('distribution')})"
        for g, d in groups.items()
        if d
    )
    label = {"robot": "the robot's design (twin)", "zvd": "ZVD shaper", "ei": "EI shaper"}
    cols = ("method", "5th pct", "median", "95th pct", "rods > 85 %", "rods > 95 %", "worst rod")
    rows = []
    for m, summ in methods.items():
        pct = _map(summ, "percentiles_pct")
        worst = _map(summ, "worst_rod")
        scales = _map(worst, "scales")
        w = ", ".join(f"{g[0]} ×{_num(v):.2f}" for g, v in scales.items() if _num(v) is not None)
        wr = _num(worst.get("reduction_pct"))
        rows.append(
            (
                label.get(str(m), str(m)),
                *(
                    "" if _num(pct.get(k)) is None else f"{_num(pct.get(k)):.1f} %"
                    for k in ("p5", "p50", "p95")
                ),
                *(
                    "" if _num(summ.get(k)) is None else f"{100 * _num(summ.get(k)):.1f} %"  # type: ignore[operator]
                    for k in ("fraction_above_85_pct", "fraction_above_95_pct")
                ),
                ("" if wr is None else f"{wr:.1f} % ({w})"),
            )
        )
    n = obj.get("n_rods")
    caption = (
        f"The share of {n} rods drawn around the model ({spread}) whose reduction is at most x, "
        "per method, one trajectory each, designed on the nominal rod. The classic shapers are "
        "not the same cast: they cut the tip speed at the RSP (robustness study)."
    )
    blocks = _figure(
        pngs,
        "Monte Carlo: distribution of the reduction",
        caption,
        "Cumulative distribution of the reduction in percent over the drawn rods, one line per "
        "method, with dashed lines at 85 and 95 %.",
        "cdf",
        width=0.8,
    )
    if rows:
        blocks.append(
            Table(
                "Monte Carlo: the reduction's distribution per method",
                cols,
                tuple(rows),
                "worst rod: its scales of stiffness (s), damping (d), mass (m) and length (l).",
                key="montecarlo",
            )
        )
    return blocks


# --------------------------------------------------------------- fallback
def generic_summary(obj: Mapping[str, Any], pngs: Sequence[Path]) -> list[Block]:
    """A study with no registered view: its top-level numbers and text, and its figures."""
    rows = tuple(
        (str(k), fmt(v))
        for k, v in sorted(obj.items())
        if k != "settings" and (isinstance(v, str | int | float) and not isinstance(v, bool))
    )
    blocks: list[Block] = [
        Text("No summary view is registered for this study: its top-level values.", "note")
    ]
    if rows:
        blocks.append(Table("Top-level values", ("key", "value"), rows))
    for p in pngs:
        blocks.append(FigureItem(p.name, p.read_bytes(), f"Figure {p.name} of the study.", p.name))
    return blocks
