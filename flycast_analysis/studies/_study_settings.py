"""What every simulation study shares: :class:`StudySettings` and :func:`study_settings`.

The rod, arm and cast, the shaping parameters, the identification and the
record, from the ``studies``, ``shaping`` and ``simulation`` config sections;
:meth:`StudySettings.run` iterates a cast with them (the paper's and the ILC's
:func:`~._iteration.shape_iteratively`, or the twin's
:func:`~._twin.shape_with_twin`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .._validate import require_choice, require_positive
from ..analysis import PEAK_TO_PEAK_READINGS
from ..errors import ConfigError
from ..shaping import ShapingSettings, trajectory_to_dict
from ..sim import ArmParams, JointTrajectory, RodParams, cast_from_config
from ._iteration import IterationRecord, IterativeResult, measure_trajectory, shape_iteratively
from ._twin_model import TwinSettings

#: How the robust design iterates (``studies.robust_iteration``).
ROBUST_ITERATIONS: tuple[str, ...] = ("ilc", "twin")
#: Shortest record of a twin iteration's trial [s]: t_s (~0.6 s) + T (2 periods,
#: ~1.1 s) + W (1.2 s) + ~1.6 s of free decay for the identification.
TWIN_RECORD_S = 4.5


@dataclass(frozen=True)
class StudySettings:
    """What every simulation study needs besides the shaping parameters.

    Attributes
    ----------
    rod, arm : RodParams, ArmParams
    cast : JointTrajectory
        The nominal cast (``studies.cast``; the paper's Table 1 cast).
    shaping : ShapingSettings
        Designer parameters (``shaping`` section, simulation terminal).
    sysid_method : str
        Identification method ("nls", "pencil", "paper").
    sysid_rate_hz : float or None
        Identification sample rate [Hz] (None: the simulator's 1 kHz).
    x0_source : str
        Model state at the RSP: "fit" or "measured".
    fit_start : str
        Start of the identified record: "rsp" or "arm_stop".
    fit_window_s : float or None
        Length of the identified record [s] (None: to the record end).
    reading : str
        Peak-to-peak reported as ``peak_to_peak_m``: "rsp" or "arm_stop".
    window_s : float
        Peak-to-peak window from the arm stop [s].
    dt_s, duration_s : float
        Simulator step and record length [s].
    robust_iteration : str
        How ``shaping.design: robust`` iterates: "ilc" (:mod:`._ilc`) or
        "twin" (:func:`~._twin.shape_with_twin`).
    twin : TwinSettings
        The ``studies.twin`` section.
    """

    rod: RodParams
    arm: ArmParams
    cast: JointTrajectory
    shaping: ShapingSettings
    sysid_method: str = "nls"
    sysid_rate_hz: float | None = 120.0
    x0_source: str = "fit"
    fit_start: str = "rsp"
    fit_window_s: float | None = None
    reading: str = "arm_stop"
    window_s: float = 1.2
    dt_s: float = 1e-3
    duration_s: float = 2.0
    robust_iteration: str = "twin"
    twin: TwinSettings = field(default_factory=TwinSettings)

    def run(
        self,
        n_max: int,
        *,
        cast: JointTrajectory | None = None,
        shaping: ShapingSettings | None = None,
        nominal: IterationRecord | None = None,
        on_failure: str = "raise",
    ) -> IterativeResult:
        """:func:`shape_iteratively` (or, robust with a twin, :func:`shape_with_twin`)."""
        shaping = shaping if shaping is not None else self.shaping
        if shaping.design.design == "robust" and self.robust_iteration == "twin":
            if shaping.robust_band_pct:
                raise ConfigError(
                    f"shaping.robust_band_pct = {shaping.robust_band_pct:g} is the ILC's band; "
                    "with studies.robust_iteration: twin the band is studies.twin.band_pct "
                    "(set robust_band_pct: 0, or robust_iteration: ilc)"
                )
            cast = cast if cast is not None else self.cast
            return self._run_twin(n_max, cast, shaping, on_failure)
        return shape_iteratively(
            self.rod,
            self.arm,
            cast if cast is not None else self.cast,
            n_max=n_max,
            settings=shaping,
            sysid_method=self.sysid_method,
            dt_s=self.dt_s,
            duration_s=self.duration_s,
            window_s=self.window_s,
            sysid_rate_hz=self.sysid_rate_hz,
            x0_source=self.x0_source,
            fit_start=self.fit_start,
            fit_window_s=self.fit_window_s,
            nominal=nominal,
            on_failure=on_failure,  # type: ignore[arg-type]
        )

    def _run_twin(
        self, n_max: int, cast: JointTrajectory, shaping: ShapingSettings, on_failure: str
    ) -> IterativeResult:
        from ._twin import shape_with_twin

        # the record holds the 2-period correction, the window and a free decay to fit
        duration = max(self.duration_s, TWIN_RECORD_S)

        def measure(traj: JointTrajectory, n: int) -> IterationRecord:
            return measure_trajectory(
                self.rod, self.arm, traj, n,
                sysid_method=self.sysid_method, dt_s=self.dt_s, duration_s=duration,
                window_s=self.window_s, sysid_rate_hz=self.sysid_rate_hz,
                fit_start=self.fit_start, fit_window_s=self.fit_window_s,
            )  # fmt: skip

        return shape_with_twin(
            self.rod, self.arm, cast, n_max=n_max, twin=self.twin, settings=shaping,
            measure=measure, dt_s=self.dt_s, window_s=self.window_s,
            sysid_method=self.sysid_method, x0_source=self.x0_source,
            fit_start=self.fit_start, on_failure=on_failure,
        )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description (the settings block of every study JSON)."""
        return {
            "cast": trajectory_to_dict(self.cast),
            "shaping": self.shaping.to_dict(),
            "sysid_method": self.sysid_method,
            "sysid_rate_hz": self.sysid_rate_hz,
            "x0_source": self.x0_source,
            "fit_start": self.fit_start,
            "fit_window_s": self.fit_window_s,
            "peak_to_peak_reading": self.reading,
            "peak_to_peak_window_s": self.window_s,
            "dt_s": self.dt_s,
            "duration_s": self.duration_s,
            "robust_iteration": self.robust_iteration,
            "twin": self.twin.to_dict(),
        }


def study_settings(
    cfg: Mapping[str, Any], *, cast: str | None = None, **overrides: Any
) -> StudySettings:
    """Build :class:`StudySettings` from a loaded config.

    Parameters
    ----------
    cfg : mapping
        The merged config (:func:`flycast_analysis.config.load_config`).
    cast : str, optional
        Cast preset name (default ``studies.cast``).
    overrides
        ``shaping`` keys to replace (gamma_in, beta, terminal, interval_reading, ...)
        and the study keys ``sysid_method``, ``x0_source``, ``reading``.

    Raises
    ------
    ConfigError
        A bad key or value, naming the dotted key.
    """
    st = cfg.get("studies", {}) or {}
    name = cast or st.get("cast") or cfg.get("simulation", {}).get("cast", "table1")
    study_keys = {"sysid_method", "x0_source", "reading", "fit_start", "fit_window_s"}
    shaping_over = {k: v for k, v in overrides.items() if k not in study_keys and v is not None}
    shp = ShapingSettings.from_config(cfg.get("shaping", {}), **shaping_over)
    method = overrides.get("sysid_method") or st.get("sysid_method", "nls")
    require_choice(method, "studies.sysid_method", ("nls", "pencil", "paper", "free"))
    x0s = overrides.get("x0_source") or st.get("x0_source", "fit")
    require_choice(x0s, "studies.x0_source", ("fit", "measured"))
    fstart = overrides.get("fit_start") or st.get("fit_start", "rsp")
    require_choice(fstart, "studies.fit_start", ("rsp", "arm_stop"))
    reading = overrides.get("reading") or st.get("peak_to_peak_reading", "arm_stop")
    require_choice(reading, "studies.peak_to_peak_reading", PEAK_TO_PEAK_READINGS)
    fwin = overrides.get("fit_window_s")
    if fwin is None:
        fwin = st.get("fit_window_s")
    if fwin is not None:
        # 0 means "to the record end" (a YAML null cannot override a number default)
        fwin = require_positive(fwin, "studies.fit_window_s", allow_zero=True) or None
    rate = st.get("sysid_rate_hz")
    if rate is not None:
        rate = require_positive(rate, "studies.sysid_rate_hz")
    sim = cfg.get("simulation", {})
    robust_iteration = require_choice(
        st.get("robust_iteration", "twin"), "studies.robust_iteration", ROBUST_ITERATIONS
    )
    return StudySettings(
        rod=RodParams.from_config(cfg["rod"]),
        arm=ArmParams.from_config(cfg["arm"]),
        cast=cast_from_config(cfg, name),
        shaping=shp,
        sysid_method=str(method),
        sysid_rate_hz=rate,
        x0_source=str(x0s),
        fit_start=str(fstart),
        fit_window_s=fwin,
        reading=str(reading),
        window_s=require_positive(
            st.get("peak_to_peak_window_s", 1.2), "studies.peak_to_peak_window_s"
        ),
        dt_s=require_positive(sim.get("dt_s", 1e-3), "simulation.dt_s"),
        duration_s=require_positive(sim.get("duration_s", 2.0), "simulation.duration_s"),
        robust_iteration=robust_iteration,
        twin=TwinSettings.from_config(st.get("twin") or {}),
    )
