"""Range checks of a whole configuration, before any work starts.

:func:`flycast_analysis.config.load_config` checks keys and shapes (unknown
keys, wrong types). The physical ranges (a negative sigma, beta outside
(0, 2], T <= 0, a joint limit <= 0, ...) are checked by the constructors that
consume each section. :func:`check_config` runs every one of them on a merged
configuration, so that one call, made by ``flycast check-config`` and by the
workflow before it schedules a job, refuses any out-of-range value with a
:class:`~flycast_analysis.errors.ConfigError` naming the dotted key and the
value.

The consumers checked:

* ``rod``: :meth:`flycast_analysis.sim.RodParams.from_config`;
* ``arm``: :meth:`flycast_analysis.sim.ArmParams.from_config`;
* ``casts.*``: :func:`flycast_analysis.sim.cast_from_config`, every entry;
* ``simulation``: :meth:`flycast_analysis.sim.SimulationSettings.from_config`
  (and its ``cast`` must be a known cast);
* ``export``: :func:`flycast_analysis.io.export_kwargs`;
* ``tracks``, ``analysis`` (with ``rod.length_mm``, the rod a take is checked against):
  :meth:`flycast_analysis.analysis.AnalysisSettings.from_config`;
* ``shaping``: :meth:`flycast_analysis.shaping.ShapingSettings.from_config`
  with both terminal keys (``terminal`` and ``robot_terminal``);
* ``limits``: :meth:`flycast_analysis.io.JointLimits.from_config`;
* ``loop``: :meth:`flycast_analysis.iteration.LoopSettings.from_config`;
* ``robot``: :meth:`flycast_analysis.io.RobotSettings.from_config`, and with a
  move-to-start segment its home within the joint limits
  (:func:`flycast_analysis.io.home_within_limits`, in the arm's reading);
* ``studies``: :func:`flycast_analysis.studies.study_settings`, and
  ``studies.montecarlo``: :meth:`flycast_analysis.studies.MonteCarloSettings.from_config`
  (its count, seed, iterations and each group's range and distribution).

A few keys are read as they are by the commands that use them (``shaping.n_max``
by ``flycast shape``, the study sizes and ranges by ``flycast study``); their
ranges are checked here (:data:`_COUNT_KEYS`, :func:`_check_studies`). Every
size-like key (counts, durations, rates, windows, time steps, list lengths)
has an upper bound (a lower one for a time step, and for
``limits.controller_rate_hz`` the least rate ``flycast shape`` designs at,
:data:`MIN_CONTROLLER_RATE_HZ`) named in the message (:func:`_check_sizes`), so
a config cannot ask for a run of hours or GBs, nor one whose shaping cannot run.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from .._validate import is_number
from ..errors import ConfigError

Config = Mapping[str, Any]

#: Integer keys read as they are by a command: dotted key -> least value.
_COUNT_KEYS: dict[str, int] = {
    "shaping.n_max": 0,
    "studies.n_max": 0,
    "studies.sweep_n_gamma": 1,
    "studies.sweep_n_beta": 1,
    "studies.sweep_n_max": 0,
    "studies.workers": 1,
    "studies.terminal_angle_n_max": 0,
    "studies.rebound_n_max": 0,
}


#: Upper bounds of size-like keys (a count, a duration, a rate, a window), with
#: the reason. Our choices: each is >= 10x the value any study of the paper
#: needs, and small enough that a run stays within minutes and a few GB
#: (measured: ``sweep_n_gamma: 100000`` took 15 GB in 60 s).
_UPPER: dict[str, tuple[float, str]] = {
    "shaping.n_max": (50, "iterations"),
    "studies.n_max": (50, "iterations"),
    "studies.sweep_n_max": (20, "iterations per sweep case"),
    "studies.terminal_angle_n_max": (50, "iterations"),
    "studies.rebound_n_max": (50, "iterations"),
    "studies.sweep_n_gamma": (101, "grid points"),
    "studies.sweep_n_beta": (101, "grid points"),
    "studies.workers": (64, "processes"),
    "studies.montecarlo.n": (100_000, "rods"),
    "simulation.duration_s": (60.0, "s"),
    "analysis.fit_window_s": (60.0, "s"),
    "analysis.window_s": (60.0, "s"),
    "analysis.shaping_interval_s": (60.0, "s"),
    "analysis.arm_stop_smooth_s": (60.0, "s"),
    "analysis.arm_stop_hold_s": (60.0, "s"),
    "analysis.max_stroke_pause_s": (60.0, "s"),
    "analysis.max_out_of_plane_m": (100.0, "m"),
    "tracks.max_gap_s": (60.0, "s"),
    "tracks.lowpass_hz": (10_000.0, "Hz"),
    "shaping.t_end_s": (60.0, "s"),
    "shaping.period_multiple": (20.0, "damped periods"),
    "export.rate_hz": (10_000.0, "Hz"),
    "limits.controller_rate_hz": (100_000.0, "Hz"),
    "robot.rate_hz": (100_000.0, "Hz"),
    "robot.move_to_start_s": (60.0, "s"),
    "studies.peak_to_peak_window_s": (60.0, "s"),
    "studies.fit_window_s": (60.0, "s"),
    "studies.sysid_rate_hz": (10_000.0, "Hz"),
}
#: Lower bounds of time steps [s]: a smaller one is a typo, not a finer grid.
_LOWER: dict[str, float] = {"simulation.dt_s": 1e-6, "shaping.grid_dt_s": 1e-6}
#: Least controller rate [Hz]: ``flycast shape`` designs the robot files on a grid of
#: step 1 / limits.controller_rate_hz, and the design grid's step is at most 0.05 s
#: (:class:`flycast_analysis.shaping.ShapingSettings`). Measured: the default casts'
#: shaped files pass their own checks (velocity column against the angle's central
#: difference, 1 deg/s) from about 400 Hz (250 Hz fails at the wrist, iteration 1).
MIN_CONTROLLER_RATE_HZ = 20.0
#: Most samples a record or a grid may have (duration / step) [count].
MAX_STEPS = 1_000_000
#: Most cases of the gamma_in x beta sweep [count] (the default grid: 225).
MAX_SWEEP_CASES = 2_601
#: Most entries of a list-valued key [count].
MAX_LIST = 1_000


def _check_sizes(cfg: Config) -> None:
    """Upper bounds of every size-like key, and the sizes they multiply to."""
    for key, (hi, unit) in _UPPER.items():
        v = _get(cfg, key)
        if v is None:  # optional (null: off)
            continue
        if not is_number(v) or not (math.isfinite(v) and v <= hi):
            raise ConfigError(f"{key} must be a finite number <= {hi:g} [{unit}], got {v!r}")
    for key, lo in _LOWER.items():
        v = _get(cfg, key)
        if not is_number(v) or not (math.isfinite(v) and v >= lo):
            raise ConfigError(f"{key} must be a finite number >= {lo:g} [s], got {v!r}")
    rate = _get(cfg, "limits.controller_rate_hz")
    if is_number(rate) and not rate >= MIN_CONTROLLER_RATE_HZ:
        raise ConfigError(
            f"limits.controller_rate_hz must be >= {MIN_CONTROLLER_RATE_HZ:g} [Hz] (flycast shape "
            "designs the robot files on a grid of step 1 / controller_rate_hz, at most "
            f"{1 / MIN_CONTROLLER_RATE_HZ:g} s), got {rate!r}"
        )
    sim = _section(cfg, "simulation")
    steps = sim["duration_s"] / sim["dt_s"]
    if steps > MAX_STEPS:
        raise ConfigError(
            f"simulation.duration_s / simulation.dt_s must be <= {MAX_STEPS} steps, got "
            f"{steps:.3g} ({sim['duration_s']!r} s / {sim['dt_s']!r} s)"
        )
    frames = sim["duration_s"] * _get(cfg, "export.rate_hz")
    if frames > MAX_STEPS:
        raise ConfigError(
            f"simulation.duration_s * export.rate_hz must be <= {MAX_STEPS} frames, "
            f"got {frames:.3g}"
        )
    cases = _get(cfg, "studies.sweep_n_gamma") * _get(cfg, "studies.sweep_n_beta")
    if cases > MAX_SWEEP_CASES:
        raise ConfigError(
            f"studies.sweep_n_gamma * studies.sweep_n_beta must be <= {MAX_SWEEP_CASES} cases, "
            f"got {cases:g}"
        )
    for name, cast in _section(cfg, "casts").items():
        t_end = cast.get("t_end_s") if isinstance(cast, Mapping) else None
        if isinstance(t_end, int | float) and not (math.isfinite(t_end) and t_end <= 60.0):
            raise ConfigError(
                f"casts.{name}.t_end_s must be a finite number <= 60 [s], got {t_end!r}"
            )
    if len(_section(cfg, "casts")) > 100:
        raise ConfigError(f"casts must name at most 100 casts, got {len(_section(cfg, 'casts'))}")
    for key in ("export.gaps", "export.stations", "studies.terminal_angle_scales_deg"):
        v = _get(cfg, key)
        if isinstance(v, list) and len(v) > MAX_LIST:
            raise ConfigError(f"{key} must have at most {MAX_LIST} entries, got {len(v)}")


def _section(cfg: Config, name: str) -> Mapping[str, Any]:
    sec = cfg.get(name)
    if not isinstance(sec, Mapping):
        raise ConfigError(f"{name} must be a mapping, got {sec!r:.60}")
    return sec


def _get(cfg: Config, dotted: str) -> Any:
    node: Any = cfg
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise ConfigError(f"{dotted} is missing")
        node = node[part]
    return node


def _check_rod(cfg: Config) -> None:
    from ..sim import RodParams

    RodParams.from_config(_section(cfg, "rod"))


def _check_arm(cfg: Config) -> None:
    from ..sim import ArmParams

    ArmParams.from_config(_section(cfg, "arm"))


def _check_casts(cfg: Config) -> None:
    from ..sim import cast_from_config

    casts = _section(cfg, "casts")
    if not casts:
        raise ConfigError("casts must name at least one cast")
    for name in casts:
        cast_from_config(cfg, name)


def _known_cast(cfg: Config, key: str, name: Any) -> None:
    casts = cfg.get("casts") or {}
    if name not in casts:
        raise ConfigError(f"{key}: unknown cast {name!r} (known casts: {', '.join(sorted(casts))})")


def _check_simulation(cfg: Config) -> None:
    from ..sim import SimulationSettings

    settings = SimulationSettings.from_config(_section(cfg, "simulation"))
    _known_cast(cfg, "simulation.cast", settings.cast)


def _check_export(cfg: Config) -> None:
    from ..io import export_kwargs

    export_kwargs(dict(_section(cfg, "export")))


def _check_analysis(cfg: Config) -> None:
    from ..analysis import AnalysisSettings

    AnalysisSettings.from_config(cfg)


def _check_shaping(cfg: Config) -> None:
    from ..shaping import ShapingSettings

    sec = _section(cfg, "shaping")
    for terminal_key in ("terminal", "robot_terminal"):
        ShapingSettings.from_config(sec, terminal_key=terminal_key)


def _check_limits(cfg: Config) -> None:
    from ..io import JointLimits

    JointLimits.from_config(_section(cfg, "limits"))


def _check_loop(cfg: Config) -> None:
    from ..iteration import LoopSettings

    LoopSettings.from_config(_section(cfg, "loop"))


def _check_robot(cfg: Config) -> None:
    from ..io import CONVENTION_OF_READING, JointLimits, RobotSettings, home_within_limits
    from ..sim import ArmParams

    settings = RobotSettings.from_config(_section(cfg, "robot"))
    if settings.move_to_start_s > 0:
        reading = ArmParams.from_config(_section(cfg, "arm")).angle_reading
        limits = JointLimits.from_config(_section(cfg, "limits"))
        home_within_limits(settings, limits, CONVENTION_OF_READING[reading])


def _check_counts(cfg: Config) -> None:
    for key, least in _COUNT_KEYS.items():
        v = _get(cfg, key)
        if not is_number(v) or int(v) != v or v < least:
            raise ConfigError(f"{key} must be an integer >= {least}, got {v!r}")


def _range(cfg: Config, key: str, lo_min: float, hi_max: float) -> None:
    """A [lo, hi] pair with lo_min < lo <= hi <= hi_max."""
    v = _get(cfg, key)
    if not (isinstance(v, list | tuple) and len(v) == 2 and all(is_number(x) for x in v)):
        raise ConfigError(f"{key} must be two numbers [lo, hi], got {v!r}")
    lo, hi = v
    if not (math.isfinite(lo) and math.isfinite(hi) and lo_min < lo <= hi <= hi_max):
        raise ConfigError(
            f"{key} must satisfy {lo_min:g} < lo <= hi <= {hi_max:g}, got {list(v)!r}"
        )


def _check_studies(cfg: Config) -> None:
    from ..studies import study_settings

    st = _section(cfg, "studies")
    if st.get("cast") is not None:
        _known_cast(cfg, "studies.cast", st["cast"])
    study_settings(cfg)
    # The sweep's axes: gamma_in > 0 and beta in (0, 2], as shaping.gamma_in
    # and shaping.beta (see ShapingDesign.from_config for the beta range).
    _range(cfg, "studies.sweep_gamma_range", 0.0, math.inf)
    _range(cfg, "studies.sweep_beta_range", 0.0, 2.0)
    scales = _get(cfg, "studies.terminal_angle_scales_deg")
    if not (
        isinstance(scales, list)
        and scales
        and all(is_number(x) and math.isfinite(x) for x in scales)
    ):
        raise ConfigError(
            f"studies.terminal_angle_scales_deg must be a non-empty list of numbers, got {scales!r}"
        )
    thr = _get(cfg, "studies.rebound_threshold_rad_s")
    if not is_number(thr) or not (math.isfinite(thr) and thr > 0):
        raise ConfigError(f"studies.rebound_threshold_rad_s must be a number > 0, got {thr!r}")
    from ..studies import MonteCarloSettings

    MonteCarloSettings.from_config(_get(cfg, "studies.montecarlo"))


#: The studies ``flycast study`` runs (``workflow.study_names`` picks from them).
STUDY_NAMES = (
    "fig6", "iterations", "sweep", "terminal-angle", "rebound", "robustness", "budget",
    "montecarlo",
)  # fmt: skip


def _check_workflow_casts(cfg: Config) -> None:
    """Each workflow.casts entry must be a preset of ``casts``; each study name a study."""
    wf = cfg.get("workflow")
    if isinstance(wf, Mapping) and isinstance(wf.get("casts"), list):
        for name in wf["casts"]:
            _known_cast(cfg, "workflow.casts", name)
    if isinstance(wf, Mapping) and isinstance(wf.get("study_names"), list):
        for name in wf["study_names"]:
            if name not in STUDY_NAMES:
                raise ConfigError(
                    f"workflow.study_names: {name!r} is no study (known: {', '.join(STUDY_NAMES)})"
                )


#: Every check, in the order of the sections in the defaults.
CHECKS: tuple[Callable[[Config], None], ...] = (
    _check_rod,
    _check_arm,
    _check_casts,
    _check_simulation,
    _check_export,
    _check_analysis,
    _check_shaping,
    _check_limits,
    _check_loop,
    _check_robot,
    _check_counts,
    _check_sizes,
    _check_studies,
    _check_workflow_casts,
)


def check_config(cfg: Config, source: str | None = None) -> None:
    """Check every range of a merged configuration; return None if it is usable.

    Parameters
    ----------
    cfg : mapping
        A merged configuration (:func:`flycast_analysis.config.load_config`).
    source : str, optional
        Where the configuration came from (a file name), put in front of the
        message.

    Raises
    ------
    ConfigError
        The first out-of-range or inconsistent value, the message naming the
        dotted key (``casts.forward.sigma_frac[0]``, ``shaping.beta``,
        ``limits.wrist.velocity_max_deg_s``, ...) and the value.
    """
    prefix = f"{source}: " if source else ""
    for check in CHECKS:
        try:
            check(cfg)
        except ConfigError as exc:
            raise ConfigError(f"{prefix}{exc}") from None
        except (TypeError, ValueError, KeyError) as exc:
            # A consumer tripped over a value load_config let through (a null
            # where a number is needed): still one line, naming the section.
            section = check.__name__.removeprefix("_check_")
            raise ConfigError(f"{prefix}{section}: bad value ({exc})") from None
