"""The run plan: which takes this run analyses, which files it designs, what the workflow asks.

:class:`RunPlan` is built once per workflow run from the resolved
configuration, the raw folder and the trials sheet. It answers every question
the ``.smk`` files ask (so they stay thin input functions a unit test can
reach through this class):

* the takes: the lab's (``{raw_dir}/*.csv``), or, with an empty raw folder, the
  synthetic ones the bundled simulator records by the plan, for
  ``workflow.synthetic_iterations`` iterations of every synthetic cast;
* per cast, where its loop stands: the first iteration whose takes are not
  all recorded (``next_iteration``); files are designed for iterations 0 to
  that one, each from the takes of the iterations before it;
* takes the plan cannot place (of an iteration beyond ``next_iteration``, or of
  a cast that is not configured), refused with the reason;
* the analysis batches, the shape steps' inputs and the run's targets.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..io import RawScan, read_trials_sheet, scan_raw_dir
from ..iteration import UPDATES, iteration_takes, trajectory_path
from ._takes import TakeMeta, take_metadata

#: Analysis jobs "auto" batching aims for (one job per take up to this many takes).
AUTO_BATCH_JOBS = 16
#: Where the synthetic takes are written.
SYNTHETIC_DIR = "results/synthetic"
#: The result tables of a run.
TABLES: tuple[str, ...] = (
    "results/tables/peak_to_peak.csv",
    "results/tables/peak_to_peak_summary.csv",
    "results/tables/rejected.csv",
    "results/tables/next_trials.csv",
)


@dataclass
class CastLoop:
    """Where one cast's loop stands.

    Attributes
    ----------
    cast : str
    next_iteration : int
        The first iteration whose takes are not all recorded: the run designs the
        files of iterations 0 ... next_iteration.
    takes : dict of int to list of str
        The cast's takes by iteration (repeats and probes).
    base : str or None
        The lab's own commanded cast (a sheet's ``trajectory`` for iteration 0).
    """

    cast: str
    next_iteration: int = 0
    takes: dict[int, list[str]] = field(default_factory=dict)
    base: str | None = None

    def before(self, k: int) -> list[str]:
        """The takes of iterations 0 ... k - 1 (what the file of iteration k is designed from)."""
        return sorted(t for j in range(k) for t in self.takes.get(j, []))


class RunPlan:
    """The plan of one workflow run (module docstring).

    Parameters
    ----------
    cfg : mapping
        The resolved run configuration (package sections and ``workflow``).
    raw : RawScan, optional
        The raw folder's scan (default: scan ``workflow.raw_dir``).
    sheet : mapping, optional
        The trials sheet (default: read ``workflow.trials_sheet``).
    """

    def __init__(
        self,
        cfg: Mapping[str, Any],
        raw: RawScan | None = None,
        sheet: Mapping[str, Mapping[str, str]] | None = None,
    ):
        self.cfg = cfg
        wf = cfg["workflow"]
        self.wf = wf
        self.sheet_file = str(wf["trials_sheet"])
        self.raw = raw if raw is not None else scan_raw_dir(wf["raw_dir"])
        self.sheet = dict(sheet if sheet is not None else read_trials_sheet(self.sheet_file))
        loop = cfg["loop"]
        self.repeats = int(loop["repeats"])
        self.probes: tuple[str, ...] = UPDATES[loop["update"]].probes
        self.shaping = bool(wf["shaping"])
        syn = wf["synthetic"]
        self.synthetic = bool(
            not self.raw.trials and not self.raw.refused and syn["enabled_when_no_raw"]
        )
        self.refused: list[tuple[str, str]] = list(self.raw.refused)
        self.meta: dict[str, TakeMeta] = {}
        self.casts: dict[str, CastLoop] = {}
        if self.synthetic:
            self._plan_synthetic(list(wf["casts"]), int(wf["synthetic_iterations"]))
        else:
            self._plan_raw()

    # ------------------------------------------------------------ planning
    def _plan_synthetic(self, casts: Sequence[str], iterations: int) -> None:
        for cast in casts:
            loop = self.casts.setdefault(cast, CastLoop(cast))
            last = iterations if self.shaping else 0
            for k in range(last + 1):
                rows = iteration_takes(cast, k, self.repeats, self.probes)
                for row in rows:
                    self.meta[row.take] = TakeMeta(
                        row.take, cast, k, row.purpose, trajectory=row.trajectory
                    )
                    loop.takes.setdefault(k, []).append(row.take)
            loop.next_iteration = last + 1 if self.shaping else 0

    def _plan_raw(self) -> None:
        known_casts = set(self.cfg["casts"])
        metas: dict[str, TakeMeta] = {}
        for trial in self.raw.trials:
            try:
                m = take_metadata(trial, self.sheet, self.sheet_file)
            except ConfigError as exc:
                self.refused.append((trial, str(exc)))
                continue
            if m.cast not in known_casts:
                self.refused.append(
                    (trial, f"{trial}: cast {m.cast!r} is not configured (casts: "
                     f"{', '.join(sorted(known_casts))}); fix the name or the sheet's cast")
                )  # fmt: skip
                continue
            metas[trial] = m
        # every cast the lab runs has a loop, with takes or not (its first plan asks
        # for iteration 0's takes); a configured cast with takes has one too
        for cast in self.wf["casts"]:
            self.casts.setdefault(cast, CastLoop(cast))
        for m in metas.values():
            loop = self.casts.setdefault(m.cast, CastLoop(m.cast))
            loop.takes.setdefault(m.iteration, []).append(m.trial)
        self._check_bases(metas)
        for loop in self.casts.values():
            k = 0
            while self.shaping and self._complete(loop, k):
                k += 1
            loop.next_iteration = k
            for j in sorted(loop.takes):
                if j > k:
                    for trial in loop.takes.pop(j):
                        self.refused.append(
                            (trial, f"{trial}: a take of {loop.cast}'s iteration {j}, but its "
                             f"loop is at iteration {k} (record the takes "
                             "results/tables/next_trials.csv lists, in order)")
                        )  # fmt: skip
                        del metas[trial]
        self.meta = dict(sorted(metas.items()))

    def _check_bases(self, metas: Mapping[str, TakeMeta]) -> None:
        """One commanded cast per cast: the iteration-0 takes must agree on the sheet's base."""
        for cast, loop in self.casts.items():
            bases = {metas[t].base for t in loop.takes.get(0, [])}
            if len(bases) > 1:
                listed = ", ".join(sorted(b or "(none: the cast preset)" for b in bases))
                raise ConfigError(
                    f"{self.sheet_file}: column 'trajectory': the iteration-0 takes of {cast!r} "
                    f"name different commanded casts: {listed}; give them one"
                )
            loop.base = next(iter(bases)) if bases else None

    def _complete(self, loop: CastLoop, k: int) -> bool:
        """All of iteration k's planned takes are present (by name; refusals show later)."""
        have = loop.takes.get(k, [])
        return bool(have) and not iteration_takes(
            loop.cast, k, self.repeats, self.probes, have=have
        )

    # ------------------------------------------------------------- queries
    @property
    def trials(self) -> list[str]:
        """Every take this run analyses, sorted."""
        return sorted(self.meta)

    def take_file(self, trial: str) -> str:
        """The take's file: in the raw folder, or the synthetic one."""
        if self.synthetic:
            return f"{SYNTHETIC_DIR}/{trial}.csv"
        return f"{self.wf['raw_dir']}/{trial}.csv"

    def take_trajectory(self, trial: str) -> str:
        """The robot file a (synthetic) take plays."""
        return self.meta[trial].trajectory

    def iteration_files(self, cast: str) -> list[str]:
        """The cast's robot files this run designs, iterations 0 ... next_iteration (probes too)."""
        loop = self.casts[cast]
        return [f for k in range(loop.next_iteration + 1) for f in self.files_of(cast, k)]

    def files_of(self, cast: str, k: int) -> list[str]:
        """Iteration k's robot files: the file itself and its probes."""
        return [trajectory_path(cast, k)] + [trajectory_path(cast, k, p) for p in self.probes]

    def shape_casts(self) -> list[str]:
        """Casts with a loop (configured and with takes, or synthetic)."""
        return sorted(self.casts) if self.shaping else []

    def step_inputs(self, cast: str, k: int) -> dict[str, list[str]]:
        """What the file of iteration k (>= 1) is designed from: analyses, tracks, earlier files."""
        loop = self.casts[cast]
        takes = loop.before(k)
        return {
            "analyses": [f"results/analysis/{t}.json" for t in takes],
            "tracks": [f"results/tracks/{t}.parquet" for t in takes],
            "history": [trajectory_path(cast, j) for j in range(k)],
        }

    def iteration_groups(self) -> list[list[str]]:
        """The takes grouped by cast and iteration, sorted.

        A take of iteration k may depend on the file of iteration k, which the
        analyses of iterations < k design (synthetic takes): so a job (a batch of
        analyses, a batch of synthetic takes) never mixes iterations.
        """
        groups: dict[tuple[str, int], list[str]] = {}
        for t, m in self.meta.items():
            groups.setdefault((m.cast, m.iteration), []).append(t)
        return [sorted(groups[key]) for key in sorted(groups)]

    def analysis_batches(self) -> list[list[str]]:
        """The takes in batches of ``workflow.analyze_batch`` within each cast and iteration.

        "auto": a whole iteration's takes per job (at most ``AUTO_BATCH_JOBS``), or,
        for a folder of many takes, about that many jobs.
        """
        size = self.batch_size
        return [g[i : i + size] for g in self.iteration_groups() for i in range(0, len(g), size)]

    @property
    def batch_size(self) -> int:
        """Takes per analysis job (``workflow.analyze_batch``; "auto": see :meth:`analysis_batches`)."""
        setting = self.wf["analyze_batch"]
        if setting == "auto":
            biggest = max((len(g) for g in self.iteration_groups()), default=1)
            return max(min(biggest, AUTO_BATCH_JOBS), math.ceil(len(self.meta) / AUTO_BATCH_JOBS))
        return int(setting)

    def loop_files(self) -> list[str]:
        """Every robot file the run designs (each cast's iterations 0 ... next, and their probes)."""
        return [f for c in self.shape_casts() for f in self.iteration_files(c)]

    # ------------------------------------------------- the workflow's arguments
    def step_args(self, cast: str, k: int) -> list[str]:
        """``flycast shape``'s arguments for the file of iteration k of ``cast``."""
        ins = self.step_inputs(cast, k)
        args = ["--takes", *ins["analyses"], "--tracks", *ins["tracks"], "--history", *ins["history"]]
        base = self.casts[cast].base
        if k == 0 and base:
            args += ["--trajectory", base]
        return args + self.sheet_args()

    def synthetic_take_args(self, takes: Sequence[str]) -> list[str]:
        """``--take NAME FILE SEED`` per synthetic take (its seed from ``workflow.synthetic.seed``)."""
        from ..iteration import trial_seed

        seed = int(self.wf["synthetic"]["seed"])
        return [
            w
            for t in takes
            for w in ("--take", t, self.take_trajectory(t), str(trial_seed(seed, t)))
        ]

    def sheet_args(self) -> list[str]:
        """``--sheet FILE`` when the sheet exists, else nothing."""
        return ["--sheet", self.sheet_file] if Path(self.sheet_file).is_file() else []

    def sheet_inputs(self) -> list[str]:
        return [self.sheet_file] if Path(self.sheet_file).is_file() else []

    def refused_args(self) -> list[str]:
        """``--refused ENTRY REASON`` per entry the plan refuses (the tables list them)."""
        return [a for e, r in self.refused for a in ("--refused", e, r)]

    def analysis_files(self, trials: Sequence[str] | None = None) -> list[str]:
        return [f"results/analysis/{t}.json" for t in (self.trials if trials is None else trials)]

    def track_files(self, trials: Sequence[str] | None = None) -> list[str]:
        return [f"results/tracks/{t}.parquet" for t in (self.trials if trials is None else trials)]

    def probe_outputs(self) -> list[str]:
        """The probe files (and sidecars) of an iteration, as the shape rule's output patterns."""
        stem = "results/trajectories/{cast}_iter{iteration}_"
        return [f"{stem}{p}.{ext}" for p in self.probes for ext in ("csv", "json")]

    @property
    def studies(self) -> list[str]:
        """The studies the run makes (``workflow.study_names`` when ``workflow.studies``)."""
        return list(self.wf["study_names"]) if self.wf["studies"] else []

    def targets(self) -> list[str]:
        """Everything the run makes: the tables, the loop's files, the studies, the report."""
        return [
            *TABLES,
            *self.loop_files(),
            *(f"results/studies/{s}.json" for s in self.studies),
            "reports/summary.html",
            "reports/summary.pdf",
        ]
