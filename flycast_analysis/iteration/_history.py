"""The loop's history: each iteration's file, its takes, and the record of how it was made.

:class:`Iteration` is what one iteration of the loop leaves: the robot file
that was played (k = 0: the commanded cast), the takes measured with it
(repeats and probes) and the record of the step that designed the file (the
update, its base, its coefficients; the sidecar's ``loop`` block).
:class:`Design` is what a step hands back: the next file and its record.
:class:`LoopContext` is what every update may read besides the history.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..io import JointLimits
from ..shaping import ShapingSettings
from ..sim import ArmParams, JointTrajectory, RodParams, SampledTrajectory
from ._settings import LoopSettings
from ._take import Take, mean_peak_to_peak


@dataclass(frozen=True)
class Iteration:
    """One iteration: the file played, its takes, and how the file was made.

    Attributes
    ----------
    k : int
        Iteration number (0: the commanded cast).
    trajectory : SampledTrajectory
        The robot file the repeats played (the probes play its time-scaled copies).
    takes : tuple of Take
        Every take of this iteration's files.
    record : mapping
        The step record that designed the file (empty for iteration 0).
    details : object, optional
        What the step that designed the file made besides its record (the paper's
        and the ILC's :class:`~flycast_analysis.shaping.KktStep`), in process only.
    """

    k: int
    trajectory: JointTrajectory
    takes: tuple[Take, ...] = ()
    record: Mapping[str, Any] = field(default_factory=dict)
    details: Any = None

    def of(self, purpose: str) -> tuple[Take, ...]:
        """The takes with ``purpose``."""
        return tuple(tk for tk in self.takes if tk.purpose == purpose)

    @property
    def repeats(self) -> tuple[Take, ...]:
        return self.of("repeat")

    def peak_to_peak(self) -> tuple[float, float, int]:
        """(mean [m], sd [m], n) over the repeats (the probes are kept apart)."""
        return mean_peak_to_peak(self.repeats)

    @property
    def rsp_time_s(self) -> float:
        """Mean RSP of the repeats on the file's clock [s] (NaN without repeats)."""
        v = [tk.rsp_time_s for tk in self.repeats]
        return float(np.mean(v)) if v else math.nan


@dataclass(frozen=True)
class Design:
    """A step's output: the next robot file, the record that explains it, and in-process details."""

    trajectory: SampledTrajectory
    record: dict[str, Any]
    details: Any = None


@dataclass(frozen=True)
class LoopContext:
    """What an update may read besides the history.

    Attributes
    ----------
    model : RodParams
        The lab's model of its rod (the ``rod`` section): where the twin starts.
    arm : ArmParams
    limits : JointLimits
        The joint limits every file must respect (also constraints of the designs).
    settings : LoopSettings
    shaping : ShapingSettings
        The KKT design of the paper's and the ILC's updates (robot terminal).
    window_s : float
        Peak-to-peak window W from the arm stop [s].
    dt_s : float
        Simulator step and the files' sample interval [s].
    cast : str
        The cast's name (for file and trajectory names).
    """

    model: RodParams
    arm: ArmParams
    limits: JointLimits
    settings: LoopSettings
    shaping: ShapingSettings
    window_s: float
    dt_s: float
    cast: str = "cast"
