"""The lab's loop: play a robot file, measure the takes, judge, design the next file.

One engine (``_engine``: :func:`loop_step`, :func:`judge`, :func:`iterate`)
over two plants (the lab's takes, measured by the analysis,
:func:`take_from_analysis`; or the bundled simulator playing the lab,
:class:`SimulatorPlant`) and an update rule picked by name (``_updates``:
:data:`UPDATES`, "paper", "ilc", "twin").

The engine runs one loop (:func:`iterate`) or several in step on one plant
(:func:`iterate_many`: a study's many loops, each iteration's takes of all of
them simulated as one batch).

* ``_take``: :class:`Take`, one measured take on its file's clock, from an
  analysis or a simulation, and :func:`align_take` (the take's clock offset
  and whether its handle follows its file).
* ``_history``: :class:`Iteration`, :class:`Design`, :class:`LoopContext`.
* ``_plan``: take names, the file each plays, and what to record next
  (:func:`iteration_takes`, :func:`parse_take_name`).
* ``_probes``: time-scaled probes (a rod whose modes are off by a factor,
  measured on the lab's own rod).
* ``_twin_model``, ``_twin``: the twin of the rod, its calibration to the
  takes, and the twin update; ``_bounds``: the arm's limits and the lab's
  correction bounds as constraints of its design.
* ``_paper``, ``_ilc``: the paper's update and the ILC.
* ``_settings``: :class:`LoopSettings` (the ``loop`` config section).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import attach

if TYPE_CHECKING:
    from ._bounds import CorrectionBounds, correction_bounds
    from ._engine import (
        LoopResult,
        LoopRun,
        Plant,
        TakeRequest,
        Update,
        Verdict,
        best_iteration,
        iterate,
        iterate_many,
        iteration_requests,
        judge,
        judge_values,
        loop_step,
        play_iteration,
    )
    from ._files import (
        REFUSED_MARK,
        TakeFiles,
        load_history,
        load_take,
        probe_path,
        read_iteration_file,
        read_sidecar,
        write_iteration,
        write_refused,
    )
    from ._history import Design, Iteration, LoopContext
    from ._paper import PaperUpdate, blend_trajectories
    from ._plan import (
        PLAN_COLUMNS,
        TRAJECTORY_DIR,
        PlannedTake,
        TakeName,
        iteration_takes,
        parse_take_name,
        trajectory_path,
    )
    from ._plants import SimulatorPlant, jittered_rod, take_seed
    from ._probes import PROBES, probe_scale, time_scaled
    from ._settings import UPDATE_NAMES, LoopSettings, TwinSettings
    from ._synthetic_lab import (
        Perturbation,
        TrialSpec,
        make_trial,
        make_trials,
        perturb_rod,
        trial_seed,
    )
    from ._take import (
        PURPOSES,
        Alignment,
        ModelEstimate,
        Take,
        align_take,
        mean_peak_to_peak,
        take_from_analysis,
        take_from_simulation,
    )
    from ._twin import TwinUpdate, stiffness_scale_for, twin_deviation
    from ._twin_model import (
        TipTrack,
        TwinCalibration,
        calibrate_twin,
        perturbed_model,
        track_for_calibration,
    )
    from ._updates import UPDATES, UpdateSpec, make_update


__all__ = [
    "PLAN_COLUMNS",
    "PROBES",
    "PURPOSES",
    "REFUSED_MARK",
    "TRAJECTORY_DIR",
    "UPDATES",
    "UPDATE_NAMES",
    "Alignment",
    "CorrectionBounds",
    "Design",
    "Iteration",
    "LoopContext",
    "LoopResult",
    "LoopRun",
    "LoopSettings",
    "ModelEstimate",
    "PaperUpdate",
    "Perturbation",
    "PlannedTake",
    "Plant",
    "SimulatorPlant",
    "Take",
    "TakeFiles",
    "TakeName",
    "TakeRequest",
    "TipTrack",
    "TrialSpec",
    "TwinCalibration",
    "TwinSettings",
    "TwinUpdate",
    "Update",
    "UpdateSpec",
    "Verdict",
    "align_take",
    "best_iteration",
    "blend_trajectories",
    "calibrate_twin",
    "correction_bounds",
    "iterate",
    "iterate_many",
    "iteration_requests",
    "iteration_takes",
    "jittered_rod",
    "judge",
    "judge_values",
    "load_history",
    "load_take",
    "loop_step",
    "make_trial",
    "make_trials",
    "make_update",
    "mean_peak_to_peak",
    "parse_take_name",
    "perturb_rod",
    "perturbed_model",
    "play_iteration",
    "probe_path",
    "probe_scale",
    "read_iteration_file",
    "read_sidecar",
    "stiffness_scale_for",
    "take_from_analysis",
    "take_from_simulation",
    "take_seed",
    "time_scaled",
    "track_for_calibration",
    "trajectory_path",
    "trial_seed",
    "twin_deviation",
    "write_iteration",
    "write_refused",
]

__getattr__, __dir__ = attach(__name__, __file__)
