"""What every simulation study shares: :class:`StudySettings` and :func:`study_settings`.

The rod, arm and cast, the shaping parameters, the identification and the
record, from the ``studies``, ``shaping``, ``loop`` and ``simulation`` config
sections; :meth:`StudySettings.run` plays the loop on the simulator with them
(:func:`flycast_analysis.iteration.iterate`, the lab's own engine): the paper's
update for ``shaping.design: paper`` (every iteration accepted, as Table 2
reports them), the robust design's ``studies.robust_iteration`` ("ilc" or
"twin") otherwise (never worse, as the lab's loop).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from .._validate import require_choice, require_positive, setting
from ..analysis import PEAK_TO_PEAK_READINGS
from ..io import JointLimits
from ..iteration import (
    Iteration,
    LoopContext,
    LoopRun,
    LoopSettings,
    SimulatorPlant,
    iterate_many,
    make_update,
    perturbed_model,
)
from ..shaping import ShapingSettings, trajectory_to_dict
from ..sim import ArmParams, JointTrajectory, RodParams, cast_from_config
from ._iteration import IterativeResult, result_from_loop

#: How the robust design iterates (``studies.robust_iteration``).
ROBUST_ITERATIONS: tuple[str, ...] = ("ilc", "twin")
#: Record after a robust iteration's file ends [s]: the window W (1.2 s) and ~1.3 s
#: of free decay for the free-decay identification the ILC reads.
ROBUST_AFTER_END_S = 2.5


@dataclass(frozen=True)
class StudyVariant:
    """One loop of :meth:`StudySettings.run_many`: what differs from the study's own settings.

    Attributes
    ----------
    cast : JointTrajectory, optional
        Iteration 0's file (default: the study's cast).
    shaping : ShapingSettings, optional
        The designer's parameters (default: the study's).
    nominal : Iteration, optional
        Iteration 0 already played (the paper's update only; a sweep shares it).
    """

    cast: JointTrajectory | None = None
    shaping: ShapingSettings | None = None
    nominal: Iteration | None = None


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
        Identification method ("nls", "pencil", "paper", "free").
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
        How ``shaping.design: robust`` iterates: "ilc" or "twin".
    loop : LoopSettings
        The ``loop`` section (the twin's settings, the step back).
    limits : JointLimits
        The arm's limits (constraints of the twin's design).
    twin_model_error_pct : float
        The model the twin starts from: the rod off by this [%] (:func:`perturbed_model`).
    """

    rod: RodParams
    arm: ArmParams
    cast: JointTrajectory
    shaping: ShapingSettings
    loop: LoopSettings
    limits: JointLimits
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
    twin_model_error_pct: float = 15.0

    def update_name(self, shaping: ShapingSettings | None = None) -> str:
        """The loop's update for ``shaping`` (default: this study's)."""
        shp = shaping if shaping is not None else self.shaping
        return "paper" if shp.design.design == "paper" else self.robust_iteration

    def plant(self, update: str = "paper", *, batch_always: bool = False) -> SimulatorPlant:
        """The simulator playing the lab: this study's rod, record and identification.

        The paper's iteration records ``duration_s`` (the paper's 2 s); a robust
        update's takes also record the window and a free decay past each file's end.
        ``batch_always``: see :class:`~flycast_analysis.iteration.SimulatorPlant`.
        """
        robust = update != "paper"
        return SimulatorPlant(
            self.rod, self.arm, dt_s=self.dt_s, duration_s=self.duration_s,
            after_end_s=ROBUST_AFTER_END_S if robust else 0.0, window_s=self.window_s,
            sysid_method="free" if robust else self.sysid_method,
            sysid_rate_hz=self.sysid_rate_hz, fit_start=self.fit_start,
            fit_window_s=None if robust else self.fit_window_s,
            x0_source="measured" if robust else self.x0_source, batch_always=batch_always,
        )  # fmt: skip

    def context(self, shaping: ShapingSettings, update: str) -> LoopContext:
        """The loop's context: the twin starts from the rod off by ``twin_model_error_pct``."""
        model = (
            perturbed_model(self.rod, self.twin_model_error_pct) if update == "twin" else self.rod
        )
        return LoopContext(
            model, self.arm, self.limits, self.loop, shaping, self.window_s, self.dt_s,
            getattr(self.cast, "name", "cast"),
        )  # fmt: skip

    def nominal(self) -> Iteration:
        """Iteration 0 of this study's cast, played once (a sweep shares it across its cells)."""
        take = self.plant().play(self.cast, name="nominal", purpose="repeat")
        return Iteration(0, self.cast, (take,))

    def run(
        self,
        n_max: int,
        *,
        cast: JointTrajectory | None = None,
        shaping: ShapingSettings | None = None,
        nominal: Iteration | None = None,
        on_failure: str = "raise",
        progress: Callable[[int, int], None] | None = None,
    ) -> IterativeResult:
        """The loop on the simulator for iterations 0 ... n_max (module docstring).

        ``progress(done, total)`` is called after each iteration is measured.
        """
        variant = StudyVariant(cast=cast, shaping=shaping, nominal=nominal)
        on_step = None if progress is None else (lambda it: progress(it.k + 1, n_max + 1))
        return self.run_many(
            n_max, [variant], on_failure=on_failure, on_step=on_step, batch_always=False
        )[0]

    def run_many(
        self,
        n_max: int,
        variants: Sequence[StudyVariant],
        *,
        on_failure: str = "raise",
        on_step: Callable[[Iteration], None] | None = None,
        batch_always: bool = True,
        design_after_last: bool = True,
    ) -> list[IterativeResult]:
        """:meth:`run` for each variant (its cast, shaping, nominal), the loops in step.

        The loops of one update rule run together
        (:func:`~flycast_analysis.iteration.iterate_many`): each iteration's takes
        of all of them are simulated as one batch. Each result is the one
        :meth:`run` gives that variant, to the simulator's rounding: with
        ``batch_always`` (the default) every take is played on the batch
        kernel, so the results do not depend on how a study groups its
        variants; :meth:`run` plays a lone take on the single-cast kernel.
        ``design_after_last`` False: as
        :func:`~flycast_analysis.iteration.iterate_many` (for a study that
        reads only the last iteration's peak-to-peak).
        """
        prepared = []
        for v in variants:
            shaping = v.shaping if v.shaping is not None else self.shaping
            update = self.update_name(shaping)
            prepared.append((v, shaping, update))
        loop = replace(self.loop, repeats=1)  # one take per file: the study's rod is the truth
        results: list[IterativeResult | None] = [None] * len(prepared)
        for update in dict.fromkeys(u for _, _, u in prepared):
            idx = [i for i, (_, _, u) in enumerate(prepared) if u == update]
            acceptance = "all" if update == "paper" else "never_worse"
            runs = []
            for i in idx:
                v, shaping, _ = prepared[i]
                ctx = replace(self.context(shaping, update), settings=loop)
                runs.append(
                    LoopRun(
                        make_update(update, ctx), ctx,
                        v.cast if v.cast is not None else self.cast,
                        acceptance,  # type: ignore[arg-type]
                        first=v.nominal if update == "paper" else None, on_step=on_step,
                    )
                )  # fmt: skip
            plant = self.plant(update, batch_always=batch_always)
            outs = iterate_many(
                plant, runs, n_max, on_failure=on_failure,  # type: ignore[arg-type]
                design_after_last=design_after_last,
            )  # fmt: skip
            for i, res in zip(idx, outs, strict=True):
                results[i] = result_from_loop(
                    res, prepared[i][1], update=update, worse_by_points=loop.worse_by_points,
                    acceptance=acceptance, sysid_method=str(plant.sysid_method),
                    x0_source=plant.x0_source, fit_start=self.fit_start,
                )  # fmt: skip
        return [r for r in results if r is not None]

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
            "twin_model_error_pct": self.twin_model_error_pct,
            "loop": self.loop.to_dict(),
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
    st = setting(cfg, "studies", "studies")
    sim = setting(cfg, "simulation", "simulation")
    name = cast or setting(st, "cast", "studies.cast")
    study_keys = {"sysid_method", "x0_source", "reading", "fit_start", "fit_window_s"}
    shaping_over = {k: v for k, v in overrides.items() if k not in study_keys and v is not None}
    shp = ShapingSettings.from_config(setting(cfg, "shaping", "shaping"), **shaping_over)

    def pick(override: str, key: str, choices: tuple[str, ...]) -> str:
        # a command-line override wins over the config key
        value = overrides.get(override) or setting(st, key, f"studies.{key}")
        return require_choice(value, f"studies.{key}", choices)

    method = pick("sysid_method", "sysid_method", ("nls", "pencil", "paper", "free"))
    x0s = pick("x0_source", "x0_source", ("fit", "measured"))
    fstart = pick("fit_start", "fit_start", ("rsp", "arm_stop"))
    reading = pick("reading", "peak_to_peak_reading", PEAK_TO_PEAK_READINGS)
    fwin = overrides.get("fit_window_s")
    if fwin is None:
        fwin = setting(st, "fit_window_s", "studies.fit_window_s")
    # 0 means "to the record end" (a YAML null cannot override a number default)
    fwin = require_positive(fwin, "studies.fit_window_s", allow_zero=True) or None
    rate = setting(st, "sysid_rate_hz", "studies.sysid_rate_hz")
    if rate is not None:
        rate = require_positive(rate, "studies.sysid_rate_hz")
    robust_iteration = pick("", "robust_iteration", ROBUST_ITERATIONS)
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
            setting(st, "peak_to_peak_window_s", "studies.peak_to_peak_window_s"),
            "studies.peak_to_peak_window_s",
        ),
        dt_s=require_positive(setting(sim, "dt_s", "simulation.dt_s"), "simulation.dt_s"),
        duration_s=require_positive(
            setting(sim, "duration_s", "simulation.duration_s"), "simulation.duration_s"
        ),
        robust_iteration=robust_iteration,
        loop=LoopSettings.from_config(cfg["loop"]),
        limits=JointLimits.from_config(cfg["limits"]),
        twin_model_error_pct=require_positive(
            st["twin_model_error_pct"], "studies.twin_model_error_pct", allow_zero=True
        ),
    )
