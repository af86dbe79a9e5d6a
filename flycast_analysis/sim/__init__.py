"""The bundled rod simulator: link-chain rod, 3-DOF arm, Gaussian cast profiles.

Rod parameters (``_params``), equations of motion (``_dynamics``, numba), the
RK4 integrator (``_integrate``), linear modes (``_modes``), arm kinematics
(``_arm``), cast trajectories (``_casts``), the front end that simulates a
cast and writes its Parquet file (``_simulate``), and the batch simulator
that runs many casts, each its own rod and trajectory, in one compiled call,
one cast per SIMD lane (``_batch``, kernels in ``_batch_kernel``), and the
count of casts simulated (``_counter``, for the benchmarks).

Simulation result convention (``SimResult.to_frame()``, and the Parquet file
``flycast simulate`` writes), one row per integration step, float64:

* ``t`` [s], from the cast start (t = 0).
* ``theta_1`` ... ``theta_n`` [rad]: absolute link angles (theta_1 = handle).
* ``omega_1`` ... ``omega_n`` [rad/s]: their rates.
* ``x_J0, y_J0`` ... ``x_Jn, y_Jn`` [m]: joint positions in the cast frame
  (x horizontal in the casting plane, y up; the shoulder is the origin).
  J0 is the wrist (the handle's butt end), Jn the rod tip.
* ``x_elbow, y_elbow`` [m]: the elbow (the shoulder is at 0, 0).
* ``handle_angle`` [rad]: = theta_1.
* ``arm_s, arm_e, arm_w`` [rad]: commanded arm angles in the configured
  reading (absolute link angles or relative joint angles);
  ``arm_s_rate`` ... [rad/s] and ``arm_s_acc`` ... [rad/s²] likewise.

The Parquet file carries JSON metadata under the key ``flycast``: the rod
parameters, arm parameters, cast name/trajectory, dt and package version.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import attach

if TYPE_CHECKING:
    from ._arm import ArmParams, from_link_angles, hand_kinematics, to_link_angles
    from ._batch import BatchResult, simulate_batch, single_thread_batches
    from ._casts import (
        TRAJECTORY_CSV_COLUMNS,
        GaussianCast,
        JointTrajectory,
        SampledTrajectory,
        cast_from_config,
        list_casts,
    )
    from ._counter import CastCount, count_casts, record_casts
    from ._dynamics import (
        chain_coefficients,
        free_accelerations,
        free_accelerations_kernel,
        full_system,
    )
    from ._integrate import (
        BaseMotion,
        RodTrajectory,
        check_initial,
        mechanical_energy,
        simulate_rod,
        simulate_rod_batch,
        simulate_rod_reference,
    )
    from ._modes import Mode, linear_modes, modal_system, static_equilibrium
    from ._params import RodParams
    from ._simulate import (
        SimResult,
        SimulationSettings,
        base_motion_from_trajectory,
        read_sim_parquet,
        simulate_cast,
        simulate_casts,
    )


__all__ = [
    "TRAJECTORY_CSV_COLUMNS",
    "ArmParams",
    "BaseMotion",
    "BatchResult",
    "CastCount",
    "GaussianCast",
    "JointTrajectory",
    "Mode",
    "RodParams",
    "RodTrajectory",
    "SampledTrajectory",
    "SimResult",
    "SimulationSettings",
    "base_motion_from_trajectory",
    "cast_from_config",
    "chain_coefficients",
    "check_initial",
    "count_casts",
    "free_accelerations",
    "free_accelerations_kernel",
    "from_link_angles",
    "full_system",
    "hand_kinematics",
    "linear_modes",
    "list_casts",
    "mechanical_energy",
    "modal_system",
    "read_sim_parquet",
    "record_casts",
    "simulate_batch",
    "simulate_cast",
    "simulate_casts",
    "simulate_rod",
    "simulate_rod_batch",
    "simulate_rod_reference",
    "single_thread_batches",
    "static_equilibrium",
    "to_link_angles",
]

__getattr__, __dir__ = attach(__name__, __file__)
