"""The loop's settings: the ``loop`` config section (and its ``twin`` subsection).

Every default is in ``flycast_analysis/config/defaults.yaml``; a key missing
here is an error, not a silent fallback.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, Literal

from .._validate import is_number, require_choice, require_keys, require_positive
from ..errors import ConfigError

#: The updates by name (:mod:`._updates`).
UPDATE_NAMES: tuple[str, ...] = ("paper", "ilc", "twin")
#: How the twin design plays the band's off-nominal members (``loop.twin.band_reading``).
BAND_READINGS: tuple[str, ...] = ("time", "stiffness")

UpdateName = Literal["paper", "ilc", "twin"]
BandReading = Literal["time", "stiffness"]


def _count(v: Any, key: str, lo: int, hi: int) -> int:
    if not is_number(v) or int(v) != v or not lo <= v <= hi:
        raise ConfigError(f"{key} must be an integer in {lo} ... {hi}, got {v!r}")
    return int(v)


def _optional_positive(v: Any, key: str) -> float | None:
    return None if v is None else require_positive(v, key)


@dataclass(frozen=True)
class TwinSettings:
    """The ``loop.twin`` section: the calibrated twin and its design (see defaults.yaml).

    Attributes
    ----------
    period_multiple : float
        Correction length T in the twin's damped periods [1].
    band_pct : float
        Probe band b [%]: the probes play a file 1 -/+ b/100 times as fast.
    band_reading : str
        What the design plays for the off-nominal members: "time" (the probes'
        time scaling) or "stiffness" (twins whose first mode is off by -/+ b).
    nominal_weight : float
        Weight of the file itself against each probe [1].
    design_evaluations, update_evaluations, calibration_evaluations : int
        Twin simulations (of every member) the first design, each update and the
        calibration may spend.
    calibration_max_rms_m : float
        Largest RMS residual of the calibrated twin's tip, relative to the butt,
        against the measured takes [m]; above it the calibration is refused.
    calibration_prior_log_sd : float
        Prior sd of each joint's log stiffness scale around the uniform one [1].
    """

    period_multiple: float
    band_pct: float
    band_reading: BandReading
    nominal_weight: float
    design_evaluations: int
    update_evaluations: int
    calibration_evaluations: int
    calibration_max_rms_m: float
    calibration_prior_log_sd: float

    @property
    def band(self) -> float:
        """b as a fraction [1]."""
        return self.band_pct / 100.0

    @classmethod
    def from_config(cls, section: Mapping[str, Any], key: str = "loop.twin") -> TwinSettings:
        """Validate ``section`` (every key required); errors name ``key.<name>``."""
        require_keys(section, tuple(f.name for f in fields(cls)), key)
        band = require_positive(section["band_pct"], f"{key}.band_pct")
        if band >= 50:
            raise ConfigError(f"{key}.band_pct must be in (0, 50) %, got {band!r}")
        return cls(
            period_multiple=require_positive(section["period_multiple"], f"{key}.period_multiple"),
            band_pct=band,
            band_reading=require_choice(  # type: ignore[arg-type]
                section["band_reading"], f"{key}.band_reading", BAND_READINGS
            ),
            nominal_weight=require_positive(section["nominal_weight"], f"{key}.nominal_weight"),
            design_evaluations=_count(
                section["design_evaluations"], f"{key}.design_evaluations", 1, 1000
            ),
            update_evaluations=_count(
                section["update_evaluations"], f"{key}.update_evaluations", 1, 1000
            ),
            calibration_evaluations=_count(
                section["calibration_evaluations"], f"{key}.calibration_evaluations", 1, 1000
            ),
            calibration_max_rms_m=require_positive(
                section["calibration_max_rms_m"], f"{key}.calibration_max_rms_m"
            ),
            calibration_prior_log_sd=require_positive(
                section["calibration_prior_log_sd"], f"{key}.calibration_prior_log_sd"
            ),
        )

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class LoopSettings:
    """The ``loop`` section: which update, how many takes, when an iteration is worse.

    Attributes
    ----------
    update : str
        The update rule by name (:data:`UPDATE_NAMES`).
    repeats : int
        Takes of each iteration's file (the probes come on top).
    worse_by_points : float
        An iteration whose mean peak-to-peak exceeds the best so far by more than
        this many points (percent of iteration 0's) is refused [%].
    step_back : float
        After a refused iteration the next file keeps this fraction of the
        refused step from the best (then its square, ...) [1].
    correction_max_deg : float or None
        Bound on the wrist correction |theta_w - theta_w,commanded| [deg]; None:
        only the joint limits.
    correction_rate_max_deg_s : float or None
        Bound on the correction's rate [deg/s]; None: only the joint limits.
    twin : TwinSettings
    """

    update: UpdateName
    repeats: int
    worse_by_points: float
    step_back: float
    correction_max_deg: float | None
    correction_rate_max_deg_s: float | None
    twin: TwinSettings

    @classmethod
    def from_config(cls, section: Mapping[str, Any], key: str = "loop") -> LoopSettings:
        """Validate the ``loop`` section (every key required); errors name the dotted key."""
        known = tuple(f.name for f in fields(cls))
        require_keys(section, known, key)
        step_back = require_positive(section["step_back"], f"{key}.step_back")
        if not step_back < 1:
            raise ConfigError(f"{key}.step_back must be in (0, 1), got {step_back!r}")
        twin = section["twin"]
        if not isinstance(twin, Mapping):
            raise ConfigError(f"{key}.twin must be a mapping, got {twin!r}")
        return cls(
            update=require_choice(section["update"], f"{key}.update", UPDATE_NAMES),  # type: ignore[arg-type]
            repeats=_count(section["repeats"], f"{key}.repeats", 1, 20),
            worse_by_points=require_positive(section["worse_by_points"], f"{key}.worse_by_points"),
            step_back=step_back,
            correction_max_deg=_optional_positive(
                section["correction_max_deg"], f"{key}.correction_max_deg"
            ),
            correction_rate_max_deg_s=_optional_positive(
                section["correction_rate_max_deg_s"], f"{key}.correction_rate_max_deg_s"
            ),
            twin=TwinSettings.from_config(twin, f"{key}.twin"),
        )

    @property
    def correction_max_rad(self) -> float:
        """The correction's angle bound [rad] (inf when unbounded)."""
        return (
            math.inf if self.correction_max_deg is None else math.radians(self.correction_max_deg)
        )

    @property
    def correction_rate_max_rad_s(self) -> float:
        """The correction's rate bound [rad/s] (inf when unbounded)."""
        v = self.correction_rate_max_deg_s
        return math.inf if v is None else math.radians(v)

    def to_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["twin"] = self.twin.to_dict()
        return d
