"""Figures of the summary report (matplotlib, no pyplot state).

Every function returns a :class:`matplotlib.figure.Figure`; the HTML writer
saves it as PNG, the PDF writer as a vector page. Lengths are drawn in mm and
angles in degrees (the edges of the package); the data stay SI.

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
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from numpy.typing import NDArray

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
    views: Mapping[str, tuple[str, TrackView, float | None]],
) -> Figure:
    """Figs. 12-13 analog for one cast: rod configurations, tip paths, tip x(t) and y(t).

    Parameters
    ----------
    cast : str
        Cast name (title).
    views : mapping
        Condition (``before``/``after``) to (trial name, track view, arm stop
        time [s] or None).
    """
    fig = Figure(figsize=(11, 8), layout="constrained")
    axs = fig.subplots(2, 2)
    ax_conf, ax_path, ax_x, ax_y = axs[0, 0], axs[0, 1], axs[1, 0], axs[1, 1]
    for condition, (trial, view, t_stop) in views.items():
        colour = COLOURS.get(condition, "k")
        label = f"{condition} ({trial})"
        ia, ib = amplitude_ends(view, t_stop)
        for k, (idx, style) in enumerate(((0, ":"), (ia, "-"), (ib, "--"))):
            pts = (
                np.vstack([view.rod[idx], view.tip[idx][None, :]])
                if view.rod.shape[1]
                else (view.tip[idx][None, :])
            )
            ax_conf.plot(
                pts[:, 0] * 1e3,
                pts[:, 1] * 1e3,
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
                ax_conf.plot(arm[:, 0] * 1e3, arm[:, 1] * 1e3, style, color="0.5", lw=1)
        ax_path.plot(view.tip[:, 0] * 1e3, view.tip[:, 1] * 1e3, color=colour, lw=1, label=label)
        ax_path.plot(
            view.tip[[ia, ib], 0] * 1e3, view.tip[[ia, ib], 1] * 1e3, "x", color=colour, ms=8
        )
        ax_x.plot(view.t, view.tip[:, 0] * 1e3, color=colour, lw=1, label=label)
        ax_y.plot(view.t, view.tip[:, 1] * 1e3, color=colour, lw=1, label=label)
        for ax in (ax_x, ax_y):
            if t_stop is not None and math.isfinite(t_stop):
                ax.axvline(t_stop, color=colour, lw=0.8, ls=":")
    ax_conf.set_title("rod at the start (dotted) and at the two ends of the max amplitude")
    ax_conf.set_aspect("equal", adjustable="datalim")
    ax_path.set_title("tip path (x: the two ends of the max amplitude)")
    ax_path.set_aspect("equal", adjustable="datalim")
    for ax in (ax_conf, ax_path):
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
    ax_x.set_title("tip x (dotted: arm stop)")
    ax_y.set_title("tip y (dotted: arm stop)")
    for ax, what in ((ax_x, "x"), (ax_y, "y")):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"tip {what} [mm]")
    for ax in axs.flat:
        ax.grid(True, lw=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle(f"Cast '{cast}': before and after shaping")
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
    name: str,
    t: NDArray[np.float64],
    shaped: NDArray[np.float64],
    shaped_rate: NDArray[np.float64],
    nominal: NDArray[np.float64] | None,
    nominal_rate: NDArray[np.float64] | None,
) -> Figure:
    """Wrist angle and velocity of a shaped trajectory against the nominal cast (degrees)."""
    fig = Figure(figsize=(11, 4), layout="constrained")
    ax_a, ax_v = fig.subplots(1, 2)
    if nominal is not None and nominal_rate is not None:
        ax_a.plot(t, np.degrees(nominal), color=COLOURS["before"], label="before (nominal)")
        ax_v.plot(t, np.degrees(nominal_rate), color=COLOURS["before"], label="before (nominal)")
    ax_a.plot(t, np.degrees(shaped), color=COLOURS["after"], label="after (shaped)")
    ax_v.plot(t, np.degrees(shaped_rate), color=COLOURS["after"], label="after (shaped)")
    ax_a.set_ylabel("wrist angle θ_w [deg]")
    ax_v.set_ylabel("wrist velocity ω_w [deg/s]")
    for ax in (ax_a, ax_v):
        ax.set_xlabel("t [s]")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Shaped trajectory {name}")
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
