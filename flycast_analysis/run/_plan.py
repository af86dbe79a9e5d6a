"""The run plan: which takes this run analyses, which files it designs, what the workflow asks.

:class:`RunPlan` is built once per workflow run from the resolved
configuration, the raw folder and the trials sheet. It answers every question
the ``.smk`` files ask (so they stay thin input functions a unit test can
reach through this class):

* the takes: the lab's (``{raw_dir}/*.csv`` and ``*.c3d``), or, with a raw
  folder holding no entry at all (hidden ones aside), the synthetic ones the
  bundled simulator records by the plan, for ``workflow.synthetic_iterations``
  iterations of every synthetic cast;
* the source files' content digests (:func:`flycast_analysis.io.update_manifest`):
  with ``checksums``, each raw take, the trials sheet and each lab's commanded
  cast is given to Snakemake as its manifest under ``results/checksums/``, which
  changes only with the file's content, so that a rerun follows the content and
  never the file's date (a ``cp -p`` of older content reruns; a take dated in
  the future reruns nothing and fails no job);
* takes of equal content under two names (a link, a copy): the first name
  (sorted) is the take, the others are refused naming it;
* per cast, where its loop stands: the first iteration whose takes are not
  all recorded (``next_iteration``); files are designed for iterations 0 to
  that one, each from the takes of the iterations before it;
* takes the plan cannot place (of an iteration beyond ``next_iteration``, or of
  a cast that is not configured), refused with the reason;
* the analysis batches, the shape steps' inputs and the run's targets.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from ..config import config_hash, default_config, sections_hash
from ..errors import ConfigError, is_machine_error
from ..io import (
    RawScan,
    digest_source,
    read_manifest,
    read_trials_sheet,
    scan_raw_dir,
    update_manifest,
)
from ..iteration import UPDATES, iteration_takes, trajectory_path
from ._publish import REPORT_OUTPUTS
from ._takes import TakeMeta, take_metadata

#: Analysis jobs "auto" batching aims for (one job per take up to this many takes).
AUTO_BATCH_JOBS = 16
#: Where the synthetic takes are written.
SYNTHETIC_DIR = "results/synthetic"
#: Where the workflow keeps the source files' manifests (their SHA-256).
CHECKSUM_DIR = "results/checksums"
#: First parts of the project paths the workflow writes (never a source file).
OUTPUT_TOPS: tuple[str, ...] = ("results", "reports", "logs", ".snakemake")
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
    checksums : str or Path or None
        The folder of the source files' manifests (:data:`CHECKSUM_DIR`), read
        as a cache of the digests (the duplicate check needs every take's);
        None: every file is hashed.
    write_checksums : bool
        Bring the manifests up to date, and name them as the workflow's inputs
        instead of the files (the workflow's own plan). False: nothing is written.

    Raises
    ------
    ConfigError
        ``workflow.trials_sheet`` set to a file that does not exist (the
        default path may be missing: no sheet), or a bad sheet; a commanded
        cast (a sheet's ``trajectory`` of iteration 0) that is missing or a
        file the workflow writes; iteration-0 takes of one cast that name
        different commanded casts.
    """

    def __init__(
        self,
        cfg: Mapping[str, Any],
        raw: RawScan | None = None,
        sheet: Mapping[str, Mapping[str, str]] | None = None,
        checksums: str | Path | None = CHECKSUM_DIR,
        write_checksums: bool = False,
    ):
        self.cfg = cfg
        wf = cfg["workflow"]
        self.wf = wf
        self.sheet_file = str(wf["trials_sheet"])
        self.checksum_dir = None if checksums is None else Path(checksums)
        self.write_checksums = bool(write_checksums and checksums is not None)
        self.raw = raw if raw is not None else scan_raw_dir(wf["raw_dir"])
        if sheet is None:
            self._require_sheet()
        self.sheet = dict(sheet if sheet is not None else read_trials_sheet(self.sheet_file))
        #: SHA-256 [hex] of each raw take (and of the sheet and commanded casts) by file
        self.digests: dict[str, str] = {}
        self._manifests: dict[str, str] = {}
        loop = cfg["loop"]
        self.repeats = int(loop["repeats"])
        self.probes: tuple[str, ...] = UPDATES[loop["update"]].probes
        self.shaping = bool(wf["shaping"])
        syn = wf["synthetic"]
        # no entry at all (the scan skips hidden ones): a refused entry is something the
        # lab dropped in, and the run must show it rather than play a synthetic lab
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
        if Path(self.sheet_file).is_file():
            self._source(self.sheet_file, "trials_sheet")

    def _require_sheet(self) -> None:
        """A ``workflow.trials_sheet`` other than the default must exist (a typo is no sheet)."""
        p = Path(self.sheet_file)
        if p.is_file():
            return
        default = str(default_config()["workflow"]["trials_sheet"])
        # the default place (relative, or the same file named absolutely) may hold no sheet
        if os.path.abspath(self.sheet_file) == os.path.abspath(default) and not p.exists():
            return
        what = "is not a file" if p.exists() else "does not exist"
        raise ConfigError(
            f"workflow.trials_sheet: {self.sheet_file!r} {what} (from {os.getcwd()}); fix the "
            f"path, or leave the key out to run without a sheet (default {default}, optional)"
        )

    def _source(self, file: str, key: str) -> str:
        """A source file's digest, its manifest brought up to date; what the workflow names.

        ``key`` names the manifest (``takes/{trial}``, ``trials_sheet``, ``bases/{cast}``).
        """
        manifest = None if self.checksum_dir is None else self.checksum_dir / f"{key}.json"
        if manifest is not None and self.write_checksums:
            digest, _ = update_manifest(file, manifest)
            self._manifests[file] = manifest.as_posix()
        else:
            digest = digest_source(file, None if manifest is None else read_manifest(manifest))
        self.digests[file] = digest.sha256
        return self.source_input(file)

    def source_input(self, file: str) -> str:
        """What the workflow gives Snakemake for a source file: its manifest (or the file)."""
        return self._manifests.get(file, file)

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
        first_of: dict[str, str] = {}  # SHA-256 -> the first take (sorted) of that content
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
            file = self.take_file(trial)
            try:
                self._source(file, f"takes/{trial}")
            except OSError as exc:
                if is_machine_error(exc):
                    raise
                self.refused.append((trial, f"{file}: cannot be read ({exc.strerror or exc})"))
                continue
            sha = self.digests[file]
            if sha in first_of:
                first = first_of[sha]
                self.refused.append(
                    (trial, f"{file}: the same content as take {first} ({self.take_file(first)}, "
                     f"SHA-256 {sha[:12]}...): a take counts once, as {first}; remove the copy")
                )  # fmt: skip
                continue
            first_of[sha] = trial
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
        """One commanded cast per cast: the iteration-0 takes must agree on the sheet's base.

        The base is the lab's own file: one the workflow writes (``results/...``, the
        loop's own files among them) would make iteration 0 depend on itself.
        """
        for cast, loop in self.casts.items():
            bases = {metas[t].base for t in loop.takes.get(0, [])}
            if len(bases) > 1:
                listed = ", ".join(sorted(b or "(none: the cast preset)" for b in bases))
                raise ConfigError(
                    f"{self.sheet_file}: column 'trajectory': the iteration-0 takes of {cast!r} "
                    f"name different commanded casts: {listed}; give them one"
                )
            loop.base = next(iter(bases)) if bases else None
            if loop.base is None:
                continue
            take = min(t for t in loop.takes.get(0, []) if metas[t].base == loop.base)
            where = f"{self.sheet_file}: take {take!r}, column 'trajectory'"
            parts = PurePosixPath(loop.base.replace("\\", "/")).parts
            if parts and parts[0] in OUTPUT_TOPS:
                raise ConfigError(
                    f"{where}: iteration 0 plays the lab's own commanded cast, a file the "
                    f"workflow does not write; got {loop.base!r}, under {parts[0]}/ where the "
                    "workflow writes (the loop would design it from the takes that played it); "
                    "copy the file elsewhere (e.g. config/) and name that"
                )
            if not Path(loop.base).is_file():
                raise ConfigError(f"{where}: {loop.base!r} does not exist (from {os.getcwd()})")
            self._source(loop.base, f"bases/{cast}")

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
        """The take's file: in the raw folder (``.csv`` or ``.c3d``), or the synthetic one."""
        if self.synthetic:
            return f"{SYNTHETIC_DIR}/{trial}.csv"
        return f"{self.wf['raw_dir']}/{self.raw.file_name(trial)}"

    def take_inputs(self, trials: Sequence[str] | None = None) -> list[str]:
        """What the workflow gives Snakemake for the takes: their manifests, or the
        synthetic takes (which the workflow writes itself)."""
        chosen = self.trials if trials is None else trials
        return [self.source_input(self.take_file(t)) for t in chosen]

    def take_files(self, trials: Sequence[str] | None = None) -> list[str]:
        """The take files themselves (what the steps read)."""
        return [self.take_file(t) for t in (self.trials if trials is None else trials)]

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
        """What the file of iteration k is designed from: analyses, tracks, earlier files,
        and for k = 0 the lab's own commanded cast (its manifest), if the sheet names one."""
        loop = self.casts[cast]
        takes = loop.before(k)
        base = [self.source_input(loop.base)] if (k == 0 and loop.base) else []
        return {
            "analyses": [f"results/analysis/{t}.json" for t in takes],
            "tracks": [f"results/tracks/{t}.parquet" for t in takes],
            "history": [trajectory_path(cast, j) for j in range(k)],
            "base": base,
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
        """Takes per analysis job (``workflow.analyze_batch``; "auto": :meth:`analysis_batches`)."""
        setting = self.wf["analyze_batch"]
        if setting == "auto":
            biggest = max((len(g) for g in self.iteration_groups()), default=1)
            return max(min(biggest, AUTO_BATCH_JOBS), math.ceil(len(self.meta) / AUTO_BATCH_JOBS))
        return int(setting)

    def loop_files(self) -> list[str]:
        """Every robot file the run designs (each cast's iterations 0 ... next, their probes)."""
        return [f for c in self.shape_casts() for f in self.iteration_files(c)]

    # ------------------------------------------------- the workflow's arguments
    def step_hash(self, k: int) -> str:
        """A hash [hex] of what the step of iteration ``k`` reads from the config.

        Iteration 0 writes the commanded cast and its probes: it reads the arm,
        the casts, the limits, the controller step and which probes the update
        plays, nothing the takes' analysis or the designs read, so that their
        keys do not rerun it (and with it every take). Later steps read the
        whole config.
        """
        if k != 0:
            return sections_hash(self.cfg)
        loop = self.cfg["loop"]
        return config_hash(
            {
                "arm": self.cfg["arm"],
                "casts": self.cfg["casts"],
                "limits": self.cfg["limits"],
                "simulation": self.cfg["simulation"],
                "probes": [loop["update"], loop["twin"]["band_pct"]],
            }
        )

    def step_args(self, cast: str, k: int) -> list[str]:
        """``flycast shape``'s arguments for the file of iteration k of ``cast``."""
        ins = self.step_inputs(cast, k)
        args = [
            "--takes",
            *ins["analyses"],
            "--tracks",
            *ins["tracks"],
            "--history",
            *ins["history"],
        ]
        base = self.casts[cast].base
        if k == 0 and base:
            args += ["--trajectory", base]
        return args + self.sheet_args()

    def synthetic_take_args(self, takes: Sequence[str]) -> list[str]:
        """``--take NAME FILE SEED`` per synthetic take (seed from ``workflow.synthetic.seed``)."""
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

    def metadata_hash(self, trials: Sequence[str]) -> str:
        """A hash [hex] of what the plan knows of ``trials`` (cast, iteration, purpose,
        markers, file played): the analysis reads these from the sheet, so a job carries
        this hash instead of the whole sheet, and a new sheet row reruns only its take."""
        return config_hash({t: dataclasses.asdict(self.meta[t]) for t in trials})

    def sheet_inputs(self) -> list[str]:
        """The sheet as the workflow's input (its manifest), when it exists."""
        return [self.source_input(self.sheet_file)] if Path(self.sheet_file).is_file() else []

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
        """Everything the run makes: the tables, the loop's files, the studies, the report.

        The report is built in :data:`REPORT_BUILD` and published to ``reports/`` by its
        own job (:func:`flycast_analysis.run.publish_report`).
        """
        return [
            *TABLES,
            *self.loop_files(),
            *(f"results/studies/{s}.json" for s in self.studies),
            *REPORT_OUTPUTS,
        ]
