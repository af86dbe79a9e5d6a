"""Automatic choice of the tip, rod and handle markers of a take (heuristics).

:func:`choose_markers` is the part of :func:`flycast_analysis.analysis.extract_track`
that decides which markers (or rigid body) make the rod: names given by the
caller are checked against the take (the error lists the available ones);
otherwise the tip is the first marker named like ``*tip*`` (else the marker
farthest on average from the others), the rod markers are the labeled markers
of the tip's asset, and the handle axis is the only rigid body, or markers
named ``*J0*``/``*J1*`` or ``*butt*``/``*handle*``, or (heuristic) the rod
marker farthest from the tip and its nearest near-rigid partner. Every choice
is explained in the returned notes (``TrackInfo.choices``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import TrackError
from ..io import column_keys, list_markers, marker_positions

# `data` below: a take, MotiveTake or DataFrame (flycast_analysis.io.column_keys reads both).


def labeled_markers(data: Any) -> list[str]:
    return [n for n in list_markers(data, "Marker") if not n.lower().startswith("unlabeled")]


def _rigid_bodies(data: Any) -> list[str]:
    return list(dict.fromkeys(k[1] for k in column_keys(data) if k[0] == "Rigid Body"))


def _mean_dist(a: NDArray, b: NDArray) -> tuple[float, float]:
    d = np.linalg.norm(a - b, axis=1)
    d = d[np.isfinite(d)]
    return (float(d.mean()), float(d.std())) if d.size else (math.nan, math.nan)


def short_name(name: str) -> str:
    return name.rsplit(":", 1)[-1].lower()


def _no_tip_reason(labeled: Sequence[str]) -> str:
    """Why a take without a marker named like *tip* is refused, naming what it has."""
    shown = ", ".join(labeled[:8]) + (f", ... ({len(labeled)} in all)" if len(labeled) > 8 else "")
    rod_like = [n for n in labeled if "rod" in n.lower() or re.search(r"j\d+$", short_name(n))]
    what = "no rod tip marker" if rod_like else "no rod markers"
    return (
        f"{what}: no labeled marker is named like *tip* (found: {shown}); give the tip "
        "marker (tracks.tip_marker or the trials sheet's tip_marker), or set "
        "tracks.tip_fallback: farthest to take the marker farthest from the others"
    )


def choose_markers(
    data: Any,
    src: str,
    tip_marker: str | None,
    handle_markers: Sequence[str] | None,
    handle_rigid_body: str | None,
    tip_fallback: str = "farthest",
) -> tuple[str, list[str], tuple[str, ...], str, list[str]]:
    """Tip, rod markers, handle markers, handle rigid body, and the explanation.

    ``tip_fallback`` says what happens when no tip is given and no labeled
    marker is named like ``*tip*``: ``"refuse"`` raises :class:`TrackError`
    naming the markers found (a take that lost its tip marker, or has no rod
    markers at all); ``"farthest"`` takes the marker farthest on average from
    the others (a heuristic: on a take without its tip marker it is another
    rod marker, and the amplitudes are wrong; the note says so).
    """
    labeled = labeled_markers(data)
    bodies = _rigid_bodies(data)
    if not labeled:
        n_assets = data.shape[1]
        what = "no markers in take" if n_assets == 0 else "no labeled markers in take"
        raise TrackError(f"{src}: {what} (the rod tip needs a labeled marker)")
    pos = {n: marker_positions(data, n) for n in labeled}
    tip, tip_note = _choose_tip(src, labeled, pos, tip_marker, tip_fallback)
    rod, rod_note = _rod_markers(labeled, tip)
    hm, rb, handle_note = _choose_handle(
        src, labeled, bodies, pos, tip, rod, handle_markers, handle_rigid_body
    )
    for n in hm:
        if n not in rod:
            rod.append(n)
    return tip, rod, hm, rb, [tip_note, rod_note, handle_note]


_Positions = dict[str, NDArray]


def _choose_tip(
    src: str,
    labeled: list[str],
    pos: _Positions,
    tip_marker: str | None,
    tip_fallback: str,
) -> tuple[str, str]:
    """The tip marker (given, named like ``*tip*``, or the fallback) and its note."""
    if tip_marker is not None:
        if tip_marker not in pos:
            raise TrackError(
                f"{src}: tip marker {tip_marker!r} not in the take; available markers: "
                + ", ".join(repr(n) for n in labeled)
            )
        return tip_marker, f"tip = {tip_marker} (given)"
    named = [n for n in labeled if "tip" in short_name(n)]
    if named:
        tip = named[0]
        return tip, f"tip = {tip} (automatic: the first labeled marker named like *tip*)"
    if tip_fallback == "refuse":
        raise TrackError(f"{src}: {_no_tip_reason(labeled)}")
    if len(labeled) < 2:
        raise TrackError(f"{src}: one labeled marker ({labeled[0]!r}) cannot give a rod")
    tip = _farthest_on_average(src, labeled, pos)
    return tip, (
        f"tip = {tip} (heuristic: no marker named *tip*; the marker farthest on "
        "average from the others)"
    )


def _farthest_on_average(src: str, labeled: list[str], pos: _Positions) -> str:
    """The labeled marker farthest on average from the others (heuristic tip)."""
    score = {}
    for n in labeled:
        d = np.asarray([_mean_dist(pos[n], pos[m])[0] for m in labeled if m != n])
        if np.isfinite(d).any():
            score[n] = float(np.nanmean(d))
    if not score:
        raise TrackError(
            f"{src}: cannot choose the tip automatically: no two labeled markers are "
            "ever tracked together; give tip_marker"
        )
    return max(score, key=lambda n: score[n])


def _rod_markers(labeled: list[str], tip: str) -> tuple[list[str], str]:
    """The rod markers (the labeled markers of the tip's asset, else all) and their note."""
    prefix = tip.split(":", 1)[0] + ":" if ":" in tip else None
    rod = [n for n in labeled if prefix is None or n.startswith(prefix)]
    note = f"rod markers = {', '.join(rod)} " + (
        f"(labeled markers of asset {prefix[:-1]})" if prefix else "(all labeled markers)"
    )
    return rod, note


def _choose_handle(
    src: str,
    labeled: list[str],
    bodies: list[str],
    pos: _Positions,
    tip: str,
    rod: list[str],
    handle_markers: Sequence[str] | None,
    handle_rigid_body: str | None,
) -> tuple[tuple[str, ...], str, str]:
    """Handle markers, handle rigid body ("" if none) and the note: given, else automatic."""
    if handle_rigid_body is not None:
        if handle_rigid_body not in bodies:
            raise TrackError(
                f"{src}: handle rigid body {handle_rigid_body!r} not in the take; available "
                "rigid bodies: " + (", ".join(repr(n) for n in bodies) or "none")
            )
        rb = handle_rigid_body
        return (), rb, f"handle = rigid body {rb} local +X (given)"
    if handle_markers is not None:
        hm = tuple(handle_markers)
        if len(hm) != 2 or hm[0] == hm[1]:
            raise TrackError(f"{src}: handle_markers must name two markers, got {hm!r}")
        for n in hm:
            if n not in pos:
                raise TrackError(
                    f"{src}: handle marker {n!r} not in the take; available markers: "
                    + ", ".join(repr(m) for m in labeled)
                )
        return hm, "", f"handle = {hm[0]} -> {hm[1]} (given)"
    if len(bodies) == 1:
        rb = bodies[0]
        return (), rb, f"handle = rigid body {rb} local +X (automatic: the only rigid body)"
    hm, note = _automatic_handle_markers(src, labeled, bodies, pos, tip, rod)
    return hm, "", note


def _automatic_handle_markers(
    src: str, labeled: list[str], bodies: list[str], pos: _Positions, tip: str, rod: list[str]
) -> tuple[tuple[str, str], str]:
    """Two rod markers for the handle axis, by name (*J0*/*J1*, *butt*/*handle*) or geometry."""
    cands = [n for n in rod if n != tip]
    j0 = [n for n in cands if re.search(r"(^|[^0-9a-z])j0$", short_name(n))]
    j1 = [n for n in cands if re.search(r"(^|[^0-9a-z])j1$", short_name(n))]
    butt = [n for n in cands if "butt" in short_name(n)]
    hnd = [n for n in cands if "handle" in short_name(n) and "butt" not in short_name(n)]
    if j0 and j1:
        hm = (j0[0], j1[0])
        return hm, f"handle = {hm[0]} -> {hm[1]} (automatic: markers named *J0*/*J1*)"
    if butt and hnd:
        hm = (butt[0], hnd[0])
        return hm, f"handle = {hm[0]} -> {hm[1]} (automatic: markers named *butt*/*handle*)"
    if len(cands) < 2:
        raise TrackError(
            f"{src}: cannot find the handle axis: give handle_markers or handle_rigid_body "
            f"(markers: {', '.join(labeled)}; rigid bodies: {', '.join(bodies) or 'none'})"
        )
    b0, b1 = _handle_axis_by_geometry(src, labeled, pos, tip, cands)
    return (b0, b1), (
        f"handle = {b0} -> {b1} (heuristic: {b0} is the rod marker farthest from the "
        f"tip, {b1} the nearest one at a near-constant distance from it)"
    )


def _handle_axis_by_geometry(
    src: str, labeled: list[str], pos: _Positions, tip: str, cands: list[str]
) -> tuple[str, str]:
    """Heuristic handle axis (butt, far end) from the candidates' distances [m].

    The butt is the candidate farthest on average from the tip; the far end is
    the candidate nearest the butt among those at a near-constant distance from it.
    """
    far = {n: _mean_dist(pos[n], pos[tip])[0] for n in cands}
    far = {n: d for n, d in far.items() if math.isfinite(d)}
    b0 = max(far, key=lambda n: far[n]) if far else cands[0]

    others = [n for n in cands if n != b0]
    stats = {n: _mean_dist(pos[n], pos[b0]) for n in others}
    # partners never seen together with the butt (or coincident with it) cannot
    # define an axis
    stats = {n: v for n, v in stats.items() if math.isfinite(v[1]) and v[0] > 0}
    if not far or not stats:
        raise TrackError(
            f"{src}: cannot find the handle axis automatically (no two rod markers "
            "tracked together at distinct positions): give handle_markers or "
            f"handle_rigid_body (markers: {', '.join(labeled)})"
        )
    # "rigid" partners: distance sd within 3x the most constant one (or 1 mm);
    # of those, the nearest to the butt is the handle's far end
    sd_min = min(s for _, s in stats.values())
    rigid = [n for n in stats if stats[n][1] <= max(3 * sd_min, 1e-3)]
    b1 = min(rigid, key=lambda n: stats[n][0])
    return b0, b1
