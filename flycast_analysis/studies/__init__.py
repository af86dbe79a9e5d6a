"""The paper's simulation studies and the synthetic trials, all on the bundled simulator.

* ``_iteration``: :func:`shape_iteratively` (paper section 4.6): simulate,
  measure, shape, repeat; every iteration kept as an :class:`IterationRecord`.
* ``_study_settings``: :class:`StudySettings` from the config (what every study
  shares) and its ``run``; ``_studies``: the studies of Table 2 and Figs. 6, 7,
  9 and 10.
* ``_sweep``: the gamma_in x beta sweep of Fig. 8; ``_sweep_chunks`` runs it in
  chunks of cells (one Snakemake job each) and gathers them.
* ``_synthetic_trials``: the synthetic Motive takes of the default workflow.
* ``_ilc``, ``_probes``: the robust design's ILC iteration and its time-scaled
  probe trials (a rod whose modes are off by a factor, played on the rod itself).
* ``_twin_model``, ``_twin``: a nonlinear twin of the rod calibrated to measured
  tip tracks, and the robust iteration built on it (the studies' default).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import attach

if TYPE_CHECKING:
    from ._ilc import ROBUST_RECORD_S, ModalIlc
    from ._iteration import IterationRecord, IterativeResult, measure_trajectory, shape_iteratively
    from ._probes import time_scaled
    from ._robustness import (
        RobustnessStudy,
        robustness_study,
        robustness_table,
        stiffness_scale_for,
    )
    from ._studies import (
        IterationsStudy,
        ModelComparison,
        ReboundStudy,
        TerminalAngleStudy,
        detect_rebound,
        iterations_study,
        model_comparison,
        rebound_study,
        terminal_angle_study,
    )
    from ._study_settings import StudySettings, study_settings
    from ._sweep import SweepResult, grid_axis, sweep_study
    from ._sweep_chunks import SweepChunk, chunk_cells, gather_sweep, sweep_chunk
    from ._twin import shape_with_twin, tip_deviation
    from ._twin_model import (
        TipTrack,
        TwinCalibration,
        TwinSettings,
        calibrate_twin,
        perturbed_model,
        tip_track,
    )


__all__ = [
    "ROBUST_RECORD_S",
    "IterationRecord",
    "IterationsStudy",
    "IterativeResult",
    "ModalIlc",
    "ModelComparison",
    "ReboundStudy",
    "RobustnessStudy",
    "StudySettings",
    "SweepChunk",
    "SweepResult",
    "TerminalAngleStudy",
    "TipTrack",
    "TwinCalibration",
    "TwinSettings",
    "calibrate_twin",
    "chunk_cells",
    "detect_rebound",
    "gather_sweep",
    "grid_axis",
    "iterations_study",
    "measure_trajectory",
    "model_comparison",
    "perturbed_model",
    "rebound_study",
    "robustness_study",
    "robustness_table",
    "shape_iteratively",
    "shape_with_twin",
    "stiffness_scale_for",
    "study_settings",
    "sweep_chunk",
    "sweep_study",
    "terminal_angle_study",
    "time_scaled",
    "tip_deviation",
    "tip_track",
]

__getattr__, __dir__ = attach(__name__, __file__)
