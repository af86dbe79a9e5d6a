"""What the run knows about a take besides its file: cast, iteration, purpose, markers.

A take's metadata come from, in order: its row of the optional trials sheet
(:func:`flycast_analysis.io.read_trials_sheet`), its name as the plan names
takes (:func:`flycast_analysis.iteration.parse_take_name`: ``{cast}_iter{k}_{n}``,
``{cast}_iter{k}_probe_slow``, ``{cast}_before_{name}`` ...), and the package
defaults (the markers). A take with neither a plan name nor a sheet row giving
its cast is refused with that reason: its iteration, and so the file it
played, would be a guess.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ..io import split_markers
from ..iteration import parse_take_name, trajectory_path


@dataclass(frozen=True)
class TakeMeta:
    """One take's metadata.

    Attributes
    ----------
    trial : str
        The take's name (its file name without the suffix).
    cast : str
        The cast it belongs to.
    iteration : int
        The iteration whose robot file it played (0: the commanded cast).
    purpose : str
        ``repeat``, ``probe_slow`` or ``probe_fast``.
    tip_marker : str or None
        Tip marker name; None: the package default.
    handle_markers : tuple of str or None
        Two marker names on the handle axis; None: the package default.
    trajectory : str
        The project-relative robot file it played (the loop's own file).
    base : str or None
        For iteration 0: the lab's own commanded cast the sheet names (the loop's
        iteration-0 file is written from it); None: the cast preset.
    source : str
        Where cast and iteration came from: ``sheet`` or ``name``.
    """

    trial: str
    cast: str
    iteration: int
    purpose: str
    tip_marker: str | None = None
    handle_markers: tuple[str, ...] | None = None
    trajectory: str = ""
    base: str | None = None
    source: str = "name"

    @property
    def condition(self) -> str:
        """The report's word for it: ``before`` (iteration 0) or ``after`` (a shaped file)."""
        return "before" if self.iteration == 0 else "after"

    def to_dict(self) -> dict[str, Any]:
        return {
            "trial": self.trial,
            "cast": self.cast,
            "iteration": self.iteration,
            "purpose": self.purpose,
            "condition": self.condition,
            "tip_marker": self.tip_marker,
            "handle_markers": list(self.handle_markers) if self.handle_markers else None,
            "trajectory": self.trajectory,
            "base": self.base,
            "source": self.source,
        }


def take_metadata(
    trial: str, sheet: Mapping[str, Mapping[str, str]], sheet_file: str = ""
) -> TakeMeta:
    """The metadata of take ``trial`` (module docstring).

    Raises
    ------
    ConfigError
        Neither a plan name nor a sheet row giving the cast; or a sheet row whose
        ``trajectory`` for an iteration >= 1 is not that iteration's file (the
        loop's files are the package's own: a take of iteration k played
        ``results/trajectories/{cast}_iter{k}.csv``).
    """
    row = sheet.get(trial, {})
    parsed = parse_take_name(trial)
    if parsed is None and "cast" not in row:
        raise ConfigError(
            f"{trial}: not named as the plan names takes ({{cast}}_iter{{k}}_{{n}}, "
            f"{{cast}}_iter{{k}}_probe_slow, {{cast}}_before_{{name}}; see "
            "results/tables/next_trials.csv) and no row in the trials sheet gives its cast"
        )
    cast = row.get("cast", parsed.cast if parsed else "")
    if "iteration" in row:
        iteration = int(row["iteration"])
    elif "condition" in row:
        iteration = 0 if row["condition"] == "before" else 1
    else:
        iteration = parsed.iteration if parsed else 0
    purpose = row.get("purpose", parsed.purpose if parsed else "repeat")
    planned = trajectory_path(cast, iteration, purpose)
    given = row.get("trajectory")
    if given and iteration >= 1 and given.replace("\\", "/") != planned:
        raise ConfigError(
            f"{sheet_file or 'trials sheet'}: take {trial!r}, column 'trajectory': a take of "
            f"iteration {iteration} plays {planned}, the loop's own file, got {given!r}"
        )
    handle = split_markers(row["handle_markers"]) if "handle_markers" in row else None
    return TakeMeta(
        trial=trial,
        cast=cast,
        iteration=iteration,
        purpose=purpose,
        tip_marker=row.get("tip_marker"),
        handle_markers=handle,
        trajectory=planned,
        base=given if (given and iteration == 0) else None,
        source="sheet" if ("cast" in row or "iteration" in row or "condition" in row) else "name",
    )
