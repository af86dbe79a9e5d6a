"""Trajectory shaping (paper section 4): a correction of the wrist acceleration that
zeroes the identified model's terminal state, and its application to a trajectory.

The model shaped against is the identification's own
:class:`flycast_analysis.analysis.SecondOrderModel` (eq. 10).

* ``_kkt``: the model's state matrices and kernels, the Bernstein basis, the
  difference penalties and the KKT solve; :class:`ShapingDesign` holds the
  design parameters.
* ``_design``: :func:`design_correction` (one correction on a grid),
  :func:`apply_correction`, :func:`interval_T`, :func:`residual_state`.
* ``_step``: :class:`ShapingSettings` from the config, :func:`kkt_step` (one
  correction of a joint trajectory from an RSP and a model).
* ``_wrist_poly``: :class:`WristPolynomial`, a post-RSP wrist correction with its
  C^2 joins built in (for designs searched against a simulator), and
  :class:`WristCorrector`, which applies it to a cast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import attach

if TYPE_CHECKING:
    from ._design import (
        apply_correction,
        design_correction,
        design_grid,
        interval_T,
        residual_state,
    )
    from ._input_shapers import SHAPERS, Shaper, convolve_cast, residual_ratio, shaper
    from ._kkt import (
        Correction,
        ShapingDesign,
        basis_integrals,
        bernstein_basis,
        difference_matrix,
        kernels,
        propagate_piecewise_linear,
        solve_kkt,
        state_matrices,
        trapezoid_weights,
    )
    from ._robust import (
        DESIGNS,
        robust_rows,
        sensitivity_kernels,
        transition_sensitivity,
        x0_sensitivity,
    )
    from ._step import (
        TRIAL_FIELDS,
        KktStep,
        ShapingSettings,
        interval_length,
        kkt_step,
        sample_on_grid,
        sample_trajectory,
        trajectory_to_dict,
    )
    from ._wrist_poly import WRIST, WristCorrector, WristPolynomial


__all__ = [
    "DESIGNS",
    "SHAPERS",
    "TRIAL_FIELDS",
    "WRIST",
    "Correction",
    "KktStep",
    "Shaper",
    "ShapingDesign",
    "ShapingSettings",
    "WristCorrector",
    "WristPolynomial",
    "apply_correction",
    "basis_integrals",
    "bernstein_basis",
    "convolve_cast",
    "design_correction",
    "design_grid",
    "difference_matrix",
    "interval_T",
    "interval_length",
    "kernels",
    "kkt_step",
    "propagate_piecewise_linear",
    "residual_ratio",
    "residual_state",
    "robust_rows",
    "sample_on_grid",
    "sample_trajectory",
    "sensitivity_kernels",
    "shaper",
    "solve_kkt",
    "state_matrices",
    "trajectory_to_dict",
    "transition_sensitivity",
    "trapezoid_weights",
    "x0_sensitivity",
]

__getattr__, __dir__ = attach(__name__, __file__)
