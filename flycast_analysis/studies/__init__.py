"""The paper's simulation studies and the studies beyond it, all on the bundled simulator.

Every study that iterates calls the loop engine (:mod:`flycast_analysis.iteration`)
with the simulator as the plant; none keeps a copy of the loop.

* ``_study_settings``: :class:`StudySettings` from the config (what every study
  shares) and its ``run`` (the loop on the simulator);
* ``_iteration``: :class:`IterativeResult`, a study's view of a loop run (one
  :class:`IterationRecord` per iteration, the Table 2 analog);
* ``_paper_studies``: the studies of Table 2 and Figs. 6, 7, 9 and 10;
* ``_sweep``: the gamma_in x beta sweep of Fig. 8; ``_sweep_chunks`` runs it in
  chunks of cells (one Snakemake job each) and gathers them;
* ``_robustness``: every method's trajectory played unchanged on rods whose
  first mode or damping is off;
* ``_montecarlo``: the robot's design and the classic shapers played on N rods
  drawn from a stated spread of stiffness, damping, mass and length;
* ``_budget``: the twin's first design against a bound on the wrist correction.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import attach

if TYPE_CHECKING:
    from ._budget import BOUNDS_DEG, BudgetStudy, budget_study
    from ._iteration import IterationRecord, IterativeResult, result_from_loop
    from ._montecarlo import (
        GROUPS,
        MonteCarloSettings,
        MonteCarloStudy,
        draw_scales,
        montecarlo_study,
        scaled_rod,
    )
    from ._paper_studies import (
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
    from ._robustness import (
        RobustnessStudy,
        robustness_study,
        robustness_table,
        tip_p2p,
        tip_p2p_batch,
    )
    from ._study_settings import ROBUST_ITERATIONS, StudySettings, StudyVariant, study_settings
    from ._sweep import SweepResult, grid_axis, sweep_study
    from ._sweep_chunks import SweepChunk, chunk_cells, gather_sweep, sweep_chunk


__all__ = [
    "BOUNDS_DEG",
    "GROUPS",
    "ROBUST_ITERATIONS",
    "BudgetStudy",
    "IterationRecord",
    "IterationsStudy",
    "IterativeResult",
    "ModelComparison",
    "MonteCarloSettings",
    "MonteCarloStudy",
    "ReboundStudy",
    "RobustnessStudy",
    "StudySettings",
    "StudyVariant",
    "SweepChunk",
    "SweepResult",
    "TerminalAngleStudy",
    "budget_study",
    "chunk_cells",
    "detect_rebound",
    "draw_scales",
    "gather_sweep",
    "grid_axis",
    "iterations_study",
    "model_comparison",
    "montecarlo_study",
    "rebound_study",
    "result_from_loop",
    "robustness_study",
    "robustness_table",
    "scaled_rod",
    "study_settings",
    "sweep_chunk",
    "sweep_study",
    "terminal_angle_study",
    "tip_p2p",
    "tip_p2p_batch",
]

__getattr__, __dir__ = attach(__name__, __file__)
