"""The analysis's settings: the ``tracks`` and ``analysis`` config sections, one frozen object.

:class:`AnalysisSettings` holds every setting of the per-take pipeline; its
field defaults are the package defaults (``defaults.yaml``), which
:meth:`AnalysisSettings.from_config` reads and checks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .._validate import require_choice, require_positive, setting
from ..errors import ConfigError
from ._events import ARM_STOP_SMOOTH_S, ARM_STOP_THRESHOLD_RAD_S
from ._metrics import WINDOW_S
from ._sysid import METHODS, Method
from ._tracks import MAX_GAP_S, TIP_FALLBACKS

#: The Table 1 rod of the default config, sum(rod.length_mm) [m].
ROD_LENGTH_M = 2.658
#: Its handle link J0-J1, rod.length_mm[0] [m].
HANDLE_LENGTH_M = 0.328
#: Default largest |Export Frame Rate / Time-column rate - 1| [-]. The Time
#: column, even rounded to 1 ms (late 1.23 files), gives the rate to 3e-6 on a
#: 2 s take and 4e-5 on 0.5 s (synthetic 1.23 exports at 120 and 360 Hz); the
#: closest standard rates a header can be confused with, 240 and 250 Hz, differ
#: by 4 % (100 and 120 Hz by 17 %).
MAX_RATE_MISMATCH = 0.01
#: Default relative tolerance of the measured rod length [-] (defaults.yaml gives the reason).
ROD_LENGTH_TOLERANCE = 0.2
#: Default bound of the rod markers' RMS distance from the casting plane [m]
#: (module docstring): 500 x what 0.1 mm marker noise gives, 11 x below the
#: wrong up axis at the export's 30 deg yaw; admits a casting plane tilted up to
#: ~3.5 deg from vertical (``benchmarks/diag_plausibility.py`` prints the numbers).
MAX_OUT_OF_PLANE_M = 0.05
#: Default longest pause of the handle inside one cast [s] (module docstring:
#: shaped casts <= 0.025 s, two casts back to back 0.32 s).
MAX_STROKE_PAUSE_S = 0.15

#: Default identification record after the RSP [s]: ~1.8 cycles of the
#: 1.8 Hz first mode of the Table 1 rod (our choice; 1.5-2 cycles suit NLS).
FIT_WINDOW_S = 1.0
#: Default shaping interval T for the arm-stop fallback t_RSP + T [s]: about
#: one damped period of the ~1.8 Hz first mode (our choice; the paper gives none).
SHAPING_INTERVAL_S = 0.5
#: Default least maximum bend of a cast [deg].
MIN_BEND_DEG = 3.0


@dataclass(frozen=True)
class AnalysisSettings:
    """Every setting of the per-trial pipeline (config sections ``tracks`` and ``analysis``).

    Attributes
    ----------
    tip_marker, handle_markers, handle_rigid_body : str, sequence of 2 str, str or None
        Marker choice of :func:`flycast_analysis.analysis.extract_track` (None: its
        heuristics); ``handle_markers`` and ``handle_rigid_body`` are exclusive.
    max_gap_s : float
        Longest occlusion filled by a spline [s].
    lowpass_hz : float or None
        Zero-phase low-pass of the marker paths [Hz]; None = off.
    up_axis : {"Y", "Z"}
        The capture volume's up axis.
    tip_fallback : {"refuse", "farthest"}
        With no marker named like *tip* and none given: refuse the take, or
        take the marker farthest from the others with a warning.
    method : {"nls", "pencil", "paper"}
        Identification method (:func:`flycast_analysis.analysis.fit_second_order`).
    fit_window_s : float
        Identification record length after the RSP [s] (clipped to the record).
    window_s : float
        Residual-vibration window W [s].
    shaping_interval_s : float
        T of the arm-stop fallback t_RSP + T [s].
    min_bend_deg : float
        Least maximum bend of a cast [deg].
    arm_stop_threshold_rad_s, arm_stop_smooth_s, arm_stop_hold_s : float
        Passed to :func:`flycast_analysis.analysis.detect_arm_stop` [rad/s], [s],
        [s] (hold None: its default).
    max_rate_mismatch : float
        Largest |Export Frame Rate / Time-column rate - 1| [-].
    rod_length_tolerance : float
        Relative tolerance of the measured rod length, in (0, 1) [-].
    max_out_of_plane_m : float
        Largest RMS distance of the rod markers from the casting plane [m].
    max_stroke_pause_s : float
        Longest pause of the handle inside one cast [s].
    rod_length_m, handle_length_m : float
        The configured rod, ``sum(rod.length_mm)`` and ``rod.length_mm[0]``
        [m] (defaults: the Table 1 rod of the default config).

    The last six are the thresholds of
    :func:`flycast_analysis.analysis.check_plausibility` (``_plausibility``).
    """

    tip_marker: str | None = None
    handle_markers: Sequence[str] | None = None
    handle_rigid_body: str | None = None
    max_gap_s: float = MAX_GAP_S
    lowpass_hz: float | None = None
    up_axis: str = "Y"
    tip_fallback: str = "refuse"
    method: Method = "free"
    fit_window_s: float = FIT_WINDOW_S
    window_s: float = WINDOW_S
    shaping_interval_s: float = SHAPING_INTERVAL_S
    min_bend_deg: float = MIN_BEND_DEG
    arm_stop_threshold_rad_s: float = ARM_STOP_THRESHOLD_RAD_S
    arm_stop_smooth_s: float = ARM_STOP_SMOOTH_S
    arm_stop_hold_s: float | None = None
    max_rate_mismatch: float = MAX_RATE_MISMATCH
    rod_length_tolerance: float = ROD_LENGTH_TOLERANCE
    max_out_of_plane_m: float = MAX_OUT_OF_PLANE_M
    max_stroke_pause_s: float = MAX_STROKE_PAUSE_S
    rod_length_m: float = ROD_LENGTH_M
    handle_length_m: float = HANDLE_LENGTH_M

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> AnalysisSettings:
        """The settings from the ``tracks`` and ``analysis`` sections (and ``rod.length_mm``).

        Raises
        ------
        ConfigError
            A value of the wrong type or out of range (names the dotted key).
        """
        return cls(**settings_from_config(cfg))


_TRACK_KEYS = (
    "tip_marker",
    "handle_markers",
    "handle_rigid_body",
    "max_gap_s",
    "lowpass_hz",
    "up_axis",
    "tip_fallback",
)
_ANALYSIS_KEYS = (
    "method",
    "fit_window_s",
    "window_s",
    "shaping_interval_s",
    "min_bend_deg",
    "arm_stop_threshold_rad_s",
    "arm_stop_smooth_s",
    "arm_stop_hold_s",
    "max_rate_mismatch",
    "rod_length_tolerance",
    "max_out_of_plane_m",
    "max_stroke_pause_s",
)


def settings_from_config(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The fields of :class:`AnalysisSettings` from the ``tracks`` and ``analysis`` sections."""
    tr = dict(cfg.get("tracks") or {})
    an = dict(cfg.get("analysis") or {})
    out: dict[str, Any] = {}
    for key in ("tip_marker", "handle_rigid_body"):
        v = tr.get(key)
        if v is not None and not isinstance(v, str):
            raise ConfigError(f"tracks.{key} must be a marker name or null, got {v!r}")
        out[key] = v
    hm = tr.get("handle_markers")
    if hm is not None:
        if isinstance(hm, str):
            hm = [s.strip() for s in hm.split(",")]
        if not (isinstance(hm, list) and len(hm) == 2 and all(isinstance(s, str) for s in hm)):
            raise ConfigError(f"tracks.handle_markers must be two marker names or null, got {hm!r}")
    out["handle_markers"] = hm
    if hm is not None and out["handle_rigid_body"] is not None:
        raise ConfigError("tracks.handle_markers and tracks.handle_rigid_body are exclusive")
    out["max_gap_s"] = require_positive(
        setting(tr, "max_gap_s", "tracks.max_gap_s"), "tracks.max_gap_s", allow_zero=True
    )
    lp = tr.get("lowpass_hz")
    out["lowpass_hz"] = None if lp is None else require_positive(lp, "tracks.lowpass_hz")
    out["up_axis"] = require_choice(
        setting(tr, "up_axis", "tracks.up_axis"), "tracks.up_axis", ("Y", "Z")
    )
    out["tip_fallback"] = require_choice(
        setting(tr, "tip_fallback", "tracks.tip_fallback"), "tracks.tip_fallback", TIP_FALLBACKS
    )
    out["method"] = require_choice(
        setting(an, "method", "analysis.method"), "analysis.method", METHODS
    )
    for key in (
        "fit_window_s",
        "window_s",
        "shaping_interval_s",
        "min_bend_deg",
        "arm_stop_threshold_rad_s",
        "arm_stop_smooth_s",
        "max_out_of_plane_m",
        "max_stroke_pause_s",
    ):
        out[key] = require_positive(setting(an, key, f"analysis.{key}"), f"analysis.{key}")
    hold = an.get("arm_stop_hold_s")
    out["arm_stop_hold_s"] = (
        None if hold is None else require_positive(hold, "analysis.arm_stop_hold_s")
    )
    for key in ("max_rate_mismatch", "rod_length_tolerance"):
        v = require_positive(setting(an, key, f"analysis.{key}"), f"analysis.{key}")
        if not v < 1:  # a relative tolerance of 1 or more lets a zero or absent length pass
            raise ConfigError(f"analysis.{key} must be in (0, 1), got {an.get(key)!r}")
        out[key] = v
    out["rod_length_m"], out["handle_length_m"] = _rod_lengths(cfg.get("rod") or {})
    unknown = sorted(set(tr) - set(_TRACK_KEYS)) + sorted(set(an) - set(_ANALYSIS_KEYS))
    if unknown:
        raise ConfigError(f"unknown tracks/analysis config key {unknown[0]!r}")
    return out


def _rod_lengths(rod: Mapping[str, Any]) -> tuple[float, float]:
    """(sum of ``rod.length_mm``, its first link) [m]; the Table 1 rod when absent."""
    lengths = rod.get("length_mm")
    if lengths is None:
        return ROD_LENGTH_M, HANDLE_LENGTH_M
    if not (isinstance(lengths, list | tuple) and lengths):
        raise ConfigError(f"rod.length_mm must be a list of link lengths [mm], got {lengths!r}")
    mm = [require_positive(v, f"rod.length_mm[{i}]") for i, v in enumerate(lengths)]
    return math.fsum(mm) / 1000.0, mm[0] / 1000.0
