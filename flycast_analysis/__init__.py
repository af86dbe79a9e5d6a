"""flycast_analysis: fly-casting rod-tip analysis and trajectory shaping.

Reproduces Hakamata, Endo & Sugahara, "Trajectory Shaping to Reproduce Rod Tip
Vibration Suppression in the Rebound Phenomenon of Fly-Casting", Robotics 2026,
15, 42: Motive CSV -> rod-tip track -> rod straight position (RSP) ->
second-order model (omega_n, zeta) -> shaped wrist trajectory -> before/after
peak-to-peak report.

Conventions (one set, used everywhere)
--------------------------------------
* Units are SI inside the package: m, s, rad, kg, N·m. Degrees and millimetres
  appear only at the edges (config files, CSV exports, figures) and are
  converted once, where they are read or written.
* The casting plane is the x-y plane of the *cast frame*: x horizontal in the
  plane, y up (against gravity). Angles are measured from +x, counter-clockwise
  positive [rad].
* A time series is a ``pandas.DataFrame`` with a float64 column ``t`` [s],
  strictly increasing, plus float64 value columns; NaN marks an occluded or
  missing sample. Column names carry their meaning (``tip_x`` [m],
  ``handle_angle`` [rad]); the unit of every column is stated by the function
  that writes it. The per-take analysis keeps the same columns as a dict of
  numpy arrays (``read_motive_take``, ``track_columns``, ``TrialAnalysis.track``):
  importing pandas costs more than the analysis of a take.
* Results are frozen dataclasses with stable field names; they serialise to
  JSON (``to_dict``) and Parquet.
* Errors subclass the builtins (see :mod:`flycast_analysis.errors`) and name the
  file, line/column or config key and the bad value.
"""

from __future__ import annotations

__version__ = "0.1.0"
__all__ = ["__version__"]
