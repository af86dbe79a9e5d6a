"""The correction budget: what the twin's first design reaches for each bound a lab puts on it.

A lab may bound the wrist correction itself (``loop.correction_max_deg``: the
largest |theta_w - theta_w,commanded|; ``loop.correction_rate_max_deg_s``: its
rate), besides the joint limits. The bound is a constraint of the twin's
design (:mod:`flycast_analysis.iteration._bounds`), so a tighter bound costs
reduction. :func:`budget_study` shows the trade on the simulator: iteration 0
is played once (the cast and its two probes, on the configured rod), the twin
is calibrated once, and for each bound the first design is made and played on
the configured rod and on rods whose first mode is off by -/+ ``band_pct``.
Each reduction is against the unshaped cast on the same rod.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ..errors import FlycastError
from ..iteration import TwinUpdate, loop_step, play_iteration, stiffness_scale_for
from ._robustness import tip_p2p
from ._study_settings import StudySettings

#: The bounds on the correction's angle shown by default [deg] (None: only the joint limits).
BOUNDS_DEG: tuple[float | None, ...] = (None, 90.0, 60.0, 45.0, 30.0, 20.0, 10.0)


@dataclass(frozen=True)
class BudgetStudy:
    """Reduction per bound on the correction, on the configured rod and on rods off by -/+ band.

    Attributes
    ----------
    bounds_deg : tuple
        The bounds [deg]; None: only the joint limits.
    rods : tuple of str
        The rods' labels ("omega-10", "omega+0", "omega+10").
    reduction : dict of str to list
        Per rod, the reduction per bound [1] (None where it could not be measured).
    peak_correction_deg, peak_correction_rate_deg_s : list of float
        The designed correction's largest |angle| [deg] and |rate| [deg/s] per bound.
    binding : list of str or None
        The bound the design met (None: none was binding).
    notes : list of str
    settings : dict
    """

    bounds_deg: tuple[float | None, ...]
    rods: tuple[str, ...]
    reduction: dict[str, list[float | None]]
    peak_correction_deg: list[float | None]
    peak_correction_rate_deg_s: list[float | None]
    binding: list[str | None]
    notes: list[str]
    settings: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        return {
            "bounds_deg": list(self.bounds_deg),
            "rods": list(self.rods),
            "reduction": self.reduction,
            "peak_correction_deg": self.peak_correction_deg,
            "peak_correction_rate_deg_s": self.peak_correction_rate_deg_s,
            "binding": self.binding,
            "notes": self.notes,
            "settings": self.settings,
        }


def budget_study(
    st: StudySettings,
    bounds_deg: Sequence[float | None] = BOUNDS_DEG,
    progress: Callable[[int, int], None] | None = None,
) -> BudgetStudy:
    """Run the study (module docstring) with the study's twin settings (``loop.twin``);
    ``progress(done, total)`` after each bound."""
    shaping = st.shaping
    ctx = st.context(shaping, "twin")
    ctx = replace(ctx, settings=replace(ctx.settings, repeats=1))
    plant = st.plant("twin")
    cast = st.cast
    update = TwinUpdate(ctx)
    it0 = play_iteration(plant, 0, cast, update, ctx)
    first = loop_step([it0], update, ctx)
    # the twin is calibrated once; every bound's design restores it from this record
    it0 = replace(it0, record={"twin": first.record["twin"]})
    handle = float(first.record["twin"]["handle_angle_rad"])
    band = ctx.settings.twin.band
    rods = []
    for e in (-band, 0.0, band):
        s = stiffness_scale_for(st.rod, e, handle) if e else 1.0
        rods.append((f"omega{100 * e:+g}", replace(st.rod, stiffness=st.rod.stiffness * s)))
    base = {label: tip_p2p(r, st.arm, cast, window_s=st.window_s)[0] for label, r in rods}
    reduction: dict[str, list[float | None]] = {label: [] for label, _ in rods}
    peaks: list[float | None] = []
    rates: list[float | None] = []
    binding: list[str | None] = []
    notes: list[str] = []
    for i, b in enumerate(bounds_deg):
        if progress is not None:
            progress(i, len(bounds_deg))
        c = replace(ctx, settings=replace(ctx.settings, correction_max_deg=b))
        try:
            d = loop_step([it0], TwinUpdate(c), c)
        except FlycastError as exc:
            notes.append(f"bound {b}: {exc}")
            for label, _ in rods:
                reduction[label].append(None)
            peaks.append(None)
            rates.append(None)
            binding.append(None)
            continue
        peaks.append(float(d.record["peak_correction_deg"]))
        rates.append(float(d.record["peak_correction_rate_deg_s"]))
        binding.append(d.record["design"].get("binding_bound"))
        for label, r in rods:
            try:
                p = tip_p2p(r, st.arm, d.trajectory, window_s=st.window_s)[0]
                reduction[label].append(1.0 - p / base[label] if base[label] > 0 else None)
            except FlycastError as exc:
                notes.append(f"bound {b} on rod {label}: {exc}")
                reduction[label].append(None)
    return BudgetStudy(
        bounds_deg=tuple(bounds_deg),
        rods=tuple(label for label, _ in rods),
        reduction=reduction,
        peak_correction_deg=peaks,
        peak_correction_rate_deg_s=rates,
        binding=binding,
        notes=notes,
        settings={
            "cast": getattr(cast, "name", "cast"),
            "twin": ctx.settings.twin.to_dict(),
            "twin_model_error_pct": st.twin_model_error_pct,
            "window_s": st.window_s,
            "what": "iteration 1 of the twin update per bound, played on the configured rod and "
            "on rods whose first mode is off by -/+ loop.twin.band_pct",
            "bound_rate_deg_s": ctx.settings.correction_rate_max_deg_s,
        },
    )
