"""Figures of the summary report (matplotlib, no pyplot state).

Every function returns a :class:`matplotlib.figure.Figure`; the HTML writer
saves it as PNG, the PDF writer places that PNG. Lengths are drawn in metres,
the unit of every table and of the paper's peak-to-peak values (one unit for
the whole report: a tip path of 2.6 m and a residual of 0.03 m both read on
a metre axis, and a reader never converts between a figure and a table);
angles are drawn in degrees (the edges of the package); the data stay SI.

A track (``results/tracks/{trial}.parquet``) is read for the columns ``t``
[s], ``tip_x``/``tip_y`` [m] (else the marker whose name contains "tip"),
and the marker columns ``m_<name>_x``/``m_<name>_y`` [m] in the casting
plane; a zero-row track (a rejected trial) is skipped.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ._loop_state import CastState

#: Colours of the two conditions (colour-blind safe pair).
COLOURS = {"before": "#d55e00", "after": "#0072b2"}
_MARKER_RE = re.compile(r"^m_(?P<name>.+)_x$")


@dataclass(frozen=True)
class TrackView:
    """The columns of a track the figures need.

    Attributes
    ----------
    t : ndarray
        Time [s].
    tip : ndarray, shape (N, 2)
        Rod tip (x, y) in the casting plane [m].
    rod : ndarray, shape (N, M, 2)
        Rod markers, base to tip [m] (M may be 0).
    arm : ndarray, shape (N, K, 2)
        Arm markers (names starting with ``Arm``) [m].
    """

    t: NDArray[np.float64]
    tip: NDArray[np.float64]
    rod: NDArray[np.float64]
    arm: NDArray[np.float64]


def track_view(frame: pd.DataFrame) -> TrackView | None:
    """The figure columns of a track; ``None`` if it has no rows or no tip."""
    if frame.empty or "t" not in frame:
        return None
    names = [m["name"] for c in frame.columns if (m := _MARKER_RE.match(str(c)))]
    names = [n for n in names if f"m_{n}_y" in frame]
    if "tip_x" in frame and "tip_y" in frame:
        tip = frame[["tip_x", "tip_y"]].to_numpy(np.float64)
    else:
        tips = [n for n in names if "tip" in n.lower()]
        if not tips:
            return None
        tip = frame[[f"m_{tips[0]}_x", f"m_{tips[0]}_y"]].to_numpy(np.float64)
    arm_names = [n for n in names if n.lower().startswith("arm")]
    rod_names = [n for n in names if n not in arm_names]
    # Base to tip: the tip marker last, the others in their column order.
    rod_names.sort(key=lambda n: "tip" in n.lower())

    def stack(ns: Sequence[str]) -> NDArray[np.float64]:
        if not ns:
            return np.zeros((len(frame), 0, 2))
        return np.stack([frame[[f"m_{n}_x", f"m_{n}_y"]].to_numpy(np.float64) for n in ns], axis=1)

    return TrackView(frame["t"].to_numpy(np.float64), tip, stack(rod_names), stack(arm_names))


def amplitude_ends(view: TrackView, t_start_s: float | None) -> tuple[int, int]:
    """Sample indices of the two ends of the largest residual vibration.

    The peak-to-peak definition of :func:`flycast_analysis.analysis.residual_peak_to_peak`
    (the diameter of the tip positions in the window from ``t_start_s``, the
    arm stop); without a start time, from the middle of the record (heuristic).
    """
    from ..analysis import residual_peak_to_peak

    t0 = (
        t_start_s
        if t_start_s is not None and math.isfinite(t_start_s)
        else float(view.t[len(view.t) // 2])
    )
    try:
        p2p = residual_peak_to_peak(view.tip[:, 0], view.tip[:, 1], view.t, t0)
        return int(p2p.i_a), int(p2p.i_b)
    except ValueError:  # a too-short record: fall back (a figure must not stop the report)
        sel = np.flatnonzero(view.t >= t0)
        y = view.tip[sel, 1]
        if sel.size == 0 or not np.isfinite(y).any():
            return 0, len(view.t) - 1
        return int(sel[np.nanargmax(y)]), int(sel[np.nanargmin(y)])


def cast_figure(
    cast: str,
    views: Sequence[tuple[str, str, TrackView, float | None]],
    window_s: float,
) -> Figure:
    """Figs. 12-13 analog for one cast: rod configurations, tip paths, tip x(t) and y(t).

    Parameters
    ----------
    cast : str
        Cast name (title).
    views : sequence of (label, trial, view, arm stop [s] or None)
        The takes to draw, the first in the "before" colour, the second in the
        "after" one (e.g. iteration 0 and the best iteration).
    window_s : float
        W, the measurement window from the arm stop [s] (``analysis.window_s``):
        shaded on the x(t) and y(t) panels, so a swing before it (a shaped
        take's correction, which ends later) reads as outside the measurement.
    """
    fig = Figure(figsize=(11, 6.6), layout="constrained")
    axs = fig.subplots(2, 2)
    ax_conf, ax_path, ax_x, ax_y = axs[0, 0], axs[0, 1], axs[1, 0], axs[1, 1]
    palette = (COLOURS["before"], COLOURS["after"], "#009e73", "#cc79a7")
    for i, (what, trial, view, t_stop) in enumerate(views):
        colour = palette[i % len(palette)]
        label = f"{what} ({trial})"
        ia, ib = amplitude_ends(view, t_stop)
        for k, (idx, style) in enumerate(((0, ":"), (ia, "-"), (ib, "--"))):
            pts = (
                np.vstack([view.rod[idx], view.tip[idx][None, :]])
                if view.rod.shape[1]
                else (view.tip[idx][None, :])
            )
            ax_conf.plot(
                pts[:, 0],
                pts[:, 1],
                style,
                color=colour,
                marker="o",
                ms=3,
                label=label if k == 1 else None,
            )
            if view.arm.shape[1]:
                arm = (
                    np.vstack([view.arm[idx], view.rod[idx][:1]])
                    if view.rod.shape[1]
                    else (view.arm[idx])
                )
                ax_conf.plot(arm[:, 0], arm[:, 1], style, color="0.5", lw=1)
        ax_path.plot(view.tip[:, 0], view.tip[:, 1], color=colour, lw=1, label=label)
        ax_path.plot(view.tip[[ia, ib], 0], view.tip[[ia, ib], 1], "x", color=colour, ms=8)
        ax_x.plot(view.t, view.tip[:, 0], color=colour, lw=1, label=label)
        ax_y.plot(view.t, view.tip[:, 1], color=colour, lw=1, label=label)
        if t_stop is not None and math.isfinite(t_stop):
            for ax in (ax_x, ax_y):
                ax.axvline(t_stop, color=colour, lw=0.8, ls=":")
                ax.axvspan(
                    t_stop,
                    t_stop + window_s,
                    color=colour,
                    alpha=0.13,
                    lw=0,
                    label=f"window of {trial}" if ax is ax_x else None,
                )
    ax_conf.set_title("rod at the start (dotted) and at the two ends of the max amplitude")
    ax_conf.set_aspect("equal", adjustable="datalim")
    ax_path.set_title("tip path (x: the two ends of the max amplitude)")
    ax_path.set_aspect("equal", adjustable="datalim")
    for ax in (ax_conf, ax_path):
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    shade = f"shaded: W = {window_s:g} s from the arm stop (dotted)"
    ax_x.set_title(f"tip x ({shade})", fontsize=9)
    ax_y.set_title(f"tip y ({shade})", fontsize=9)
    for ax, what in ((ax_x, "x"), (ax_y, "y")):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"tip {what} [m]")
    for ax in axs.flat:
        ax.grid(True, lw=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle(f"Cast '{cast}': " + " against ".join(v[0] for v in views))
    return fig


def loop_figure(
    casts: Sequence[CastState],
    references: Mapping[str, tuple[float, float, str]],
) -> Figure:
    """Peak-to-peak against iteration, one panel per cast (the first page's figure).

    Each repeat take is a point, each iteration's mean a bar joined by a line;
    a refused iteration is crossed, the best one starred, the file to play
    next and a refused step marked by vertical lines. ``references`` gives per
    cast (before [m], after [m], source) drawn as horizontal reference lines
    (the paper's prototype). The axis is logarithmic: shaping takes the
    peak-to-peak down by two decades.
    """
    n = max(1, len(casts))
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(4.6 * cols, 3.4 * rows + 0.5), layout="constrained")
    axs = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax in axs[len(casts) :]:
        ax.set_axis_off()
    for ax, st in zip(axs, casts, strict=False):
        measured = [it for it in st.iterations if it.measured]
        ks = [it.k for it in st.iterations] + (
            [st.next_iteration] if st.next_iteration is not None else []
        )
        for it in measured:
            colour = COLOURS["before"] if it.k == 0 else COLOURS["after"]
            vals = np.asarray(it.values_m or (it.mean_m,), dtype=np.float64)
            # deterministic spread of the points around the iteration
            dx = np.linspace(-0.12, 0.12, vals.size) if vals.size > 1 else np.zeros(1)
            ax.plot(it.k + dx, vals, "o", color=colour, ms=4, alpha=0.75, mew=0)
            ax.plot([it.k - 0.25, it.k + 0.25], [it.mean_m] * 2, "-", color=colour, lw=2.2)
            if it.status == "refused":
                ax.plot(it.k, it.mean_m, "x", color="#c0392b", ms=13, mew=2.4)
                ax.annotate(
                    "refused", (it.k, it.mean_m), xytext=(8, 6), textcoords="offset points",
                    color="#c0392b", fontsize=8,
                )  # fmt: skip
        ok = [it for it in measured if it.status != "refused"]
        if ok:
            ax.plot([i.k for i in ok], [i.mean_m for i in ok], "-", color="0.55", lw=0.8, zorder=0)
        best = st.iteration(st.best)
        if best is not None and best.measured:
            ax.plot(best.k, best.mean_m, "*", color="#e69f00", ms=15, mec="k", mew=0.6, zorder=5)
            ax.annotate(
                f"best: {best.k}", (best.k, best.mean_m), xytext=(7, 5),
                textcoords="offset points", fontsize=8,
            )  # fmt: skip
        if st.next_iteration is not None:
            ax.axvline(st.next_iteration, color="#009e73", ls="--", lw=1.2)
            ax.annotate(
                "play next", (st.next_iteration, 1.0), xycoords=("data", "axes fraction"),
                xytext=(-3, -12), textcoords="offset points", color="#009e73", fontsize=8,
                ha="right",
            )  # fmt: skip
        if st.refused_step is not None:
            ax.axvline(st.refused_step.k, color="#c0392b", ls=":", lw=1.2)
            ax.annotate(
                "step refused", (st.refused_step.k, 0.0), xycoords=("data", "axes fraction"),
                xytext=(4, 6), textcoords="offset points", color="#c0392b", fontsize=8,
            )  # fmt: skip
        ref = references.get(st.cast)
        if ref is not None:
            before, after, source = ref
            for level, cond in ((before, "before"), (after, "after")):
                ax.axhline(level, color=COLOURS[cond], ls=":", lw=1)
                ax.annotate(
                    f"paper {cond}, {source}: {level:.3g} m", (0.0, level),
                    xycoords=("axes fraction", "data"), xytext=(3, 2),
                    textcoords="offset points", fontsize=7, color=COLOURS[cond],
                )  # fmt: skip
        ax.set_yscale("log")
        lo, hi = (min(ks), max(ks)) if ks else (0, 1)
        ax.set_xlim(lo - 0.6, hi + 0.6)
        ax.set_xticks(range(lo, hi + 1))
        ax.set_xlabel("iteration (0: the commanded cast)")
        ax.set_ylabel("peak-to-peak over W [m]")
        ax.set_title(f"Cast '{st.cast}'")
        ax.grid(True, which="both", lw=0.3, alpha=0.6)
        if not measured:
            ax.text(0.5, 0.5, "no take measured yet", transform=ax.transAxes, ha="center")
    # one legend for every panel, below them: the marks mean the same in each
    from matplotlib.lines import Line2D

    keys = [
        Line2D([], [], ls="", marker="o", color=COLOURS["before"], label="take, iteration 0"),
        Line2D([], [], ls="", marker="o", color=COLOURS["after"], label="take, shaped file"),
        Line2D([], [], ls="-", lw=2.2, color="0.3", label="mean of the repeats"),
        Line2D([], [], ls="", marker="*", ms=11, color="#e69f00", mec="k", label="best so far"),
        Line2D([], [], ls="--", color="#009e73", label="file to play next"),
    ]
    if any(st.refused_step or any(i.status == "refused" for i in st.iterations) for st in casts):
        keys.append(
            Line2D([], [], ls="", marker="x", mew=2, color="#c0392b", label="refused by the loop")
        )
    if any(st.cast in references for st in casts):
        keys += [
            Line2D([], [], ls=":", color=COLOURS["before"], label="paper, before shaping"),
            Line2D([], [], ls=":", color=COLOURS["after"], label="paper, after shaping"),
        ]
    fig.legend(handles=keys, loc="outside lower center", ncol=4, fontsize=7, frameon=False)
    return fig


def _get(rec: Mapping[str, Any], *keys: str) -> float:
    for key in keys:
        v = rec.get(key)
        if isinstance(v, int | float) and not isinstance(v, bool):
            return float(v)
    return math.nan


def modal_values(rec: Mapping[str, Any]) -> tuple[float, float, float, float]:
    """(omega_n [rad/s], its standard error, zeta [-], its standard error) of an analysis record."""
    se = rec.get("stderr") or {}
    wn = _get(rec, "omega_n_rad_s", "wn_rad_s")
    if not math.isfinite(wn):
        wn = 2 * math.pi * _get(rec, "f_n_hz")
    wn_se = _get(se, "omega_n_rad_s", "wn_rad_s")
    if not math.isfinite(wn_se):
        wn_se = 2 * math.pi * _get(se, "f_n_hz")
    return wn, wn_se, _get(rec, "zeta"), _get(se, "zeta")


def modal_figure(records: Sequence[Mapping[str, Any]], labels: Sequence[str]) -> Figure:
    """omega_n and zeta per trial with one-standard-error bars."""
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    ax_w, ax_z = fig.subplots(1, 2)
    vals = np.array([modal_values(r) for r in records], dtype=np.float64).reshape(-1, 4)
    x = np.arange(len(records))
    colours = [COLOURS.get(str(r.get("_condition")), "k") for r in records]
    for ax, col, se_col, title, unit in (
        (ax_w, 0, 1, "natural frequency ω_n", "[rad/s]"),
        (ax_z, 2, 3, "damping ratio ζ", "[-]"),
    ):
        for i in range(len(records)):
            err = vals[i, se_col] if math.isfinite(vals[i, se_col]) else None
            ax.errorbar(x[i], vals[i, col], yerr=err, fmt="o", color=colours[i], capsize=4)
        ax.set_xticks(x, labels, rotation=60, ha="right", fontsize=7)
        ax.set_title(f"{title} (bars: ±1 standard error)")
        ax.set_ylabel(f"{title.split()[-1]} {unit}")
        ax.grid(True, lw=0.3)
    return fig


def trajectory_figure(
    cast: str,
    files: Sequence[tuple[int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]],
) -> Figure:
    """Wrist angle and velocity of every iteration file of a cast (degrees).

    ``files``: (iteration, t [s], wrist angle [rad], wrist velocity [rad/s]);
    iteration 0 (the commanded cast) in the "before" colour, the designed files
    in shades of the "after" colour, darker for later iterations.
    """
    from matplotlib import colormaps

    fig = Figure(figsize=(11, 4), layout="constrained")
    ax_a, ax_v = fig.subplots(1, 2)
    later = [k for k, *_ in files if k > 0]
    cmap = colormaps["Blues"]
    for k, t, angle, rate in files:
        colour: Any = COLOURS["before"]
        label = "iteration 0 (commanded)"
        if k > 0:
            colour = cmap(0.35 + 0.6 * (later.index(k) + 1) / len(later))
            label = f"iteration {k}"
        ax_a.plot(t, np.degrees(angle), color=colour, label=label, lw=1.1)
        ax_v.plot(t, np.degrees(rate), color=colour, label=label, lw=1.1)
    ax_a.set_ylabel("wrist angle θ_w [deg]")
    ax_v.set_ylabel("wrist velocity ω_w [deg/s]")
    for ax in (ax_a, ax_v):
        ax.set_xlabel("t [s]")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Cast '{cast}': the wrist in every iteration's robot file")
    return fig


def image_figure(png: bytes, title: str) -> Figure:
    """A PNG (a study's own figure) on a page, for the PDF."""
    import io

    from matplotlib.image import imread

    img = imread(io.BytesIO(png), format="png")
    fig = Figure(figsize=(11, 8.5), layout="constrained")
    ax = fig.subplots()
    ax.imshow(img)
    ax.set_axis_off()
    ax.set_title(title)
    return fig
