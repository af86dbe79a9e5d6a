"""The gamma_in x beta sweep of the paper's Fig. 8 (section 5.3.1), on worker processes.

Every case shapes the same nominal cast n_max times with one (gamma_in, beta)
pair and reports the peak-to-peak after the last shaping. The nominal
simulation (iteration 0) does not depend on gamma_in or beta, so it is run
once in the parent and handed to the workers.

The cells are shaped in groups of up to :data:`GROUP_CELLS`, each group's loops
in step (:meth:`StudySettings.run_many`: one batch of casts per iteration);
with ``workers`` > 1 the groups go to forked worker processes, each running
its batches on one thread.

:func:`sweep_cases` runs any subset of the grid's cells, which is how the
workflow splits the sweep into scheduler jobs
(``_sweep_chunks``).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..iteration import Iteration
from ..sim import record_casts
from ._study_settings import StudySettings, StudyVariant

#: A progress callback: (cases done, cases in all).
Progress = Callable[[int, int], None]

_WORKER: dict[str, Any] = {}


@dataclass(frozen=True)
class SweepResult:
    """Peak-to-peak over the gamma_in x beta grid (Fig. 8).

    Attributes
    ----------
    gamma_in, beta : list of float
        Grid axes [1].
    peak_to_peak_m : list of list of float or None
        [i][j] for gamma_in[i], beta[j], after n_max shapings, in the
        configured reading [m]; None where the iteration failed.
    peak_to_peak_other_m : list of list of float or None
        The same in the other reading [m].
    failures : list of list of str or None
        Why a case's iteration stopped before n_max (its peak-to-peak is then
        the last measured iteration's).
    nominal_m : float
        Peak-to-peak of the unshaped cast [m].
    n_max : int
    settings : StudySettings
    """

    gamma_in: list[float]
    beta: list[float]
    peak_to_peak_m: list[list[float | None]]
    peak_to_peak_other_m: list[list[float | None]]
    failures: list[list[str | None]]
    nominal_m: float
    n_max: int
    settings: StudySettings

    def best(self) -> dict[str, Any]:
        """The grid point with the least peak-to-peak (None values skipped)."""
        arr = np.array([[np.nan if v is None else v for v in row] for row in self.peak_to_peak_m])
        if not np.isfinite(arr).any():
            return {"gamma_in": None, "beta": None, "peak_to_peak_m": None}
        i, j = np.unravel_index(int(np.nanargmin(arr)), arr.shape)
        return {
            "gamma_in": self.gamma_in[i],
            "beta": self.beta[j],
            "peak_to_peak_m": float(arr[i, j]),
            "reduction": 1.0 - float(arr[i, j]) / self.nominal_m if self.nominal_m > 0 else None,
        }

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``flycast study sweep`` (rows: gamma_in, columns: beta)."""
        # failures[i][j] is the reason an iteration stopped early; a case fails
        # only if it has no number at all
        n_stop = sum(f is not None for row in self.failures for f in row)
        n_fail = sum(v is None for row in self.peak_to_peak_m for v in row)
        return {
            "best": self.best(),
            "gamma_in": self.gamma_in,
            "beta": self.beta,
            "peak_to_peak_m": self.peak_to_peak_m,
            "peak_to_peak_other_m": self.peak_to_peak_other_m,
            "layout": "peak_to_peak_m[i][j] is gamma_in[i], beta[j]",
            "nominal_peak_to_peak_m": self.nominal_m,
            "n_max": self.n_max,
            "cases": len(self.gamma_in) * len(self.beta),
            "failed_cases": n_fail,
            "stopped_early_cases": n_stop,
            "failures": self.failures,
            "settings": self.settings.to_dict(),
        }


def grid_axis(lo: float, hi: float, n: int, key: str) -> list[float]:
    """``n`` evenly spaced values from ``lo`` to ``hi`` (validated, naming ``key``)."""
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ConfigError(f"{key}: the number of grid values must be an integer >= 1, got {n!r}")
    if not (math.isfinite(lo) and math.isfinite(hi) and hi >= lo):
        raise ConfigError(f"{key}: range must be finite with lo <= hi, got [{lo!r}, {hi!r}]")
    return [float(v) for v in np.linspace(lo, hi, int(n))]


def _other(reading: str) -> str:
    return "rsp" if reading == "arm_stop" else "arm_stop"


#: Cells of one lockstep group: one batch of casts per iteration (the batch
#: kernel's 16 SIMD lanes; a smaller group leaves lanes empty).
GROUP_CELLS = 16


def _init_worker(settings: StudySettings, nominal: Iteration, n_max: int) -> None:
    _WORKER.update(settings=settings, nominal=nominal, n_max=n_max)


def _init_forked_worker(settings: StudySettings, nominal: Iteration, n_max: int) -> None:
    """A worker process runs its batches on one thread (the pool is the parallelism)."""
    from ..sim import single_thread_batches

    single_thread_batches()
    _init_worker(settings, nominal, n_max)


def _cases(
    tasks: Sequence[tuple[int, int, float, float]],
) -> tuple[list[CaseResult], dict[str, int]]:
    """A group of cells shaped in step (one batch of casts per iteration), and the casts spent."""
    from ..sim import count_casts

    st: StudySettings = _WORKER["settings"]
    variants = [
        StudyVariant(
            shaping=replace(
                st.shaping, gamma_in=gamma, design=replace(st.shaping.design, beta=beta)
            ),
            nominal=_WORKER["nominal"],
        )
        for _, _, gamma, beta in tasks
    ]
    with count_casts() as count:
        # the case's number is the last iteration's peak-to-peak: no file is
        # designed from it, nor its model identified
        results = st.run_many(
            _WORKER["n_max"], variants, on_failure="stop", design_after_last=False
        )
    out: list[CaseResult] = []
    for (i, j, _, _), res in zip(tasks, results, strict=True):
        # A case whose iteration stops early (a negative re-identified zeta, the arm
        # never stopping, ...) still has a number: the peak-to-peak of the last
        # trajectory that was measured, the one a lab would keep; the reason is
        # returned with it ("a number with a reason, never a crash").
        m = res.records[-1].measurement
        out.append(
            (i, j, m.peak_to_peak_m(st.reading), m.peak_to_peak_m(_other(st.reading)), res.stopped)
        )
    return out, count.to_dict()


def _groups(tasks: list[tuple[int, int, float, float]], workers: int) -> list[list[Any]]:
    """The cells in groups, largest first: at most GROUP_CELLS each, shrinking towards the end
    (guided scheduling: the workers run out of work at about the same time)."""
    out, at = [], 0
    while at < len(tasks):
        left = len(tasks) - at
        n = GROUP_CELLS if workers <= 1 else max(1, min(GROUP_CELLS, -(-left // (2 * workers))))
        out.append(tasks[at : at + n])
        at += n
    return out


def sweep_study(
    settings: StudySettings,
    gammas: Sequence[float],
    betas: Sequence[float],
    *,
    n_max: int = 3,
    workers: int = 2,
    progress: Progress | None = None,
) -> SweepResult:
    """Shape the cast n_max times for every (gamma_in, beta) of the grid.

    Parameters
    ----------
    settings : StudySettings
    gammas, betas : sequence of float
        Grid axes [1] (gamma_in non-zero).
    n_max : int
        Shapings per case (the paper: 3).
    workers : int
        Worker processes (1: in this process).
    progress : callable, optional
        Called as ``progress(done, total)`` after each case.

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        An empty axis, gamma_in = 0, or workers < 1.
    """
    ng, nb = len(gammas), len(betas)
    p2p: list[list[float | None]] = [[None] * nb for _ in range(ng)]
    other: list[list[float | None]] = [[None] * nb for _ in range(ng)]
    fails: list[list[str | None]] = [[None] * nb for _ in range(ng)]
    nominal_m, cases = sweep_cases(
        settings, gammas, betas, range(ng * nb), n_max=n_max, workers=workers, progress=progress
    )
    for i, j, v, o, f in cases:
        p2p[i][j], other[i][j], fails[i][j] = v, o, f
    return SweepResult(
        [float(g) for g in gammas],
        [float(b) for b in betas],
        p2p,
        other,
        fails,
        nominal_m,
        int(n_max),
        settings,
    )


#: One case's result: (i, j, peak-to-peak [m], in the other reading [m], failure).
CaseResult = tuple[int, int, float | None, float | None, str | None]


def sweep_cases(
    settings: StudySettings,
    gammas: Sequence[float],
    betas: Sequence[float],
    cells: Iterable[int],
    *,
    n_max: int = 3,
    workers: int = 2,
    progress: Progress | None = None,
) -> tuple[float, list[CaseResult]]:
    """Run the cases ``cells`` (flat indices ``i * len(betas) + j``) of the grid.

    Returns the unshaped cast's peak-to-peak in the configured reading [m] and
    the cases' results in the order they finished. Parameters and errors as
    :func:`sweep_study`.
    """
    if not gammas or not betas:
        raise ConfigError("sweep: the gamma_in and beta axes must not be empty")
    if any(g == 0 or not math.isfinite(g) for g in gammas):
        raise ConfigError(
            f"sweep: gamma_in values must be finite and non-zero, got {list(gammas)!r}"
        )
    if any(not math.isfinite(b) for b in betas):
        raise ConfigError(f"sweep: beta values must be finite, got {list(betas)!r}")
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ConfigError(f"sweep: workers must be an integer >= 1, got {workers!r}")
    nominal = settings.nominal()
    nb = len(betas)
    tasks = [(k // nb, k % nb, float(gammas[k // nb]), float(betas[k % nb])) for k in cells]
    total = len(tasks)
    out: list[CaseResult] = []
    groups = _groups(tasks, int(workers))
    results: Iterable[tuple[list[CaseResult], dict[str, int]]]
    if workers == 1:
        _init_worker(settings, nominal, n_max)
        results = map(_cases, groups)
        pool = None
    else:
        # fork where available: the workers inherit the compiled simulator kernels
        ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        pool = ctx.Pool(
            int(workers), initializer=_init_forked_worker, initargs=(settings, nominal, n_max)
        )
        results = pool.imap_unordered(_cases, groups, chunksize=1)
    try:
        for cases, casts in results:
            out.extend(cases)
            if pool is not None:
                # the workers' casts reach this process's counts (the benchmarks read them)
                record_casts(
                    single=casts["single"], batched=casts["batched"], batches=casts["batches"],
                    steps=casts["steps"],
                )  # fmt: skip
            if progress is not None:
                progress(len(out), total)
    finally:
        if pool is not None:
            if sys.exc_info()[0] is not None:
                pool.terminate()
            else:
                pool.close()
            pool.join()
    return nominal.takes[0].measurement.peak_to_peak_m(settings.reading), out
