"""The gamma_in x beta sweep split into chunks of cells (scheduler jobs), and gathered.

The workflow runs ``flycast study sweep --chunk K --chunks N`` as N jobs (so a
scheduler such as SLURM spreads them over nodes) and one small gathering job
``flycast study sweep --gather PART ...``. Chunk K holds the cells whose flat
index ``i * len(beta) + j`` is K modulo N (interleaved, so every chunk gets a
share of each gamma_in row and the chunks take about the same time).

Every case is computed exactly as in :func:`~flycast_analysis.studies_sweep.sweep_study`
(same settings, the same deterministic nominal simulation, recomputed in each
chunk), and the JSON carries floats at full precision (``repr``), so the
gathered result equals the one-job sweep's number for number.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ._study_settings import StudySettings
from ._sweep import CaseResult, Progress, SweepResult, sweep_cases

#: ``kind`` of a chunk JSON (checked when gathering).
CHUNK_KIND = "flycast sweep chunk"


@dataclass(frozen=True)
class SweepChunk:
    """The cases of one chunk of the sweep grid.

    Attributes
    ----------
    chunk, chunks : int
        This chunk's number (0-based) and the number of chunks.
    gamma_in, beta : list of float
        The whole grid's axes [1].
    n_max : int
        Shapings per case.
    nominal_m : float or None
        Peak-to-peak of the unshaped cast [m] (None for a chunk with no cells).
    cases : list of CaseResult
        ``(i, j, peak_to_peak_m, peak_to_peak_other_m, failure)``, sorted by (i, j).
    """

    chunk: int
    chunks: int
    gamma_in: list[float]
    beta: list[float]
    n_max: int
    nominal_m: float | None
    cases: list[CaseResult]

    def to_dict(self) -> dict[str, Any]:
        """The chunk's JSON (NaN as None)."""

        def num(v: float | None) -> float | None:
            return None if v is None or not math.isfinite(v) else float(v)

        return {
            "kind": CHUNK_KIND,
            "chunk": self.chunk,
            "chunks": self.chunks,
            "gamma_in": self.gamma_in,
            "beta": self.beta,
            "n_max": self.n_max,
            "nominal_peak_to_peak_m": num(self.nominal_m),
            "cases": [[i, j, num(v), num(o), f] for i, j, v, o, f in self.cases],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], source: str) -> SweepChunk:
        """Read a chunk JSON; a failed chunk (``flycast reject``) or a foreign file is an error."""
        if d.get("status") == "failed":
            raise ConfigError(f"{source}: this sweep chunk failed: {d.get('error', '?')}")
        if d.get("kind") != CHUNK_KIND:
            raise ConfigError(f"{source}: not a sweep chunk (kind {d.get('kind')!r})")
        try:
            cases = [
                (int(i), int(j), _opt_float(v), _opt_float(o), None if f is None else str(f))
                for i, j, v, o, f in d["cases"]
            ]
            return cls(
                chunk=int(d["chunk"]),
                chunks=int(d["chunks"]),
                gamma_in=[float(g) for g in d["gamma_in"]],
                beta=[float(b) for b in d["beta"]],
                n_max=int(d["n_max"]),
                nominal_m=_opt_float(d["nominal_peak_to_peak_m"]),
                cases=cases,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{source}: malformed sweep chunk ({exc!r})") from None


def _opt_float(v: Any) -> float | None:
    return None if v is None else float(v)


def chunk_cells(n_cells: int, chunk: int, chunks: int) -> list[int]:
    """The flat cell indices of chunk ``chunk`` of ``chunks`` (interleaved)."""
    if isinstance(chunks, bool) or chunks < 1:
        raise ConfigError(f"sweep: --chunks must be an integer >= 1, got {chunks!r}")
    if not 0 <= chunk < chunks:
        raise ConfigError(f"sweep: --chunk must be in [0, {chunks - 1}], got {chunk!r}")
    return list(range(chunk, n_cells, chunks))


def sweep_chunk(
    settings: StudySettings,
    gammas: Sequence[float],
    betas: Sequence[float],
    chunk: int,
    chunks: int,
    *,
    n_max: int = 3,
    workers: int = 1,
    progress: Progress | None = None,
) -> SweepChunk:
    """Run chunk ``chunk`` of ``chunks`` of the sweep grid (see the module notes)."""
    cells = chunk_cells(len(gammas) * len(betas), chunk, chunks)
    nominal_m: float | None = None
    cases: list[CaseResult] = []
    if cells:
        nominal_m, cases = sweep_cases(
            settings, gammas, betas, cells, n_max=n_max, workers=workers, progress=progress
        )
    return SweepChunk(
        chunk=int(chunk),
        chunks=int(chunks),
        gamma_in=[float(g) for g in gammas],
        beta=[float(b) for b in betas],
        n_max=int(n_max),
        nominal_m=nominal_m,
        cases=sorted(cases),
    )


def gather_sweep(
    parts: Sequence[tuple[str, SweepChunk]],
    settings: StudySettings,
    gammas: Sequence[float],
    betas: Sequence[float],
    n_max: int,
) -> SweepResult:
    """The whole sweep from its chunks ``(source, chunk)``: every cell exactly once.

    Raises
    ------
    ConfigError
        A chunk of another grid, n_max or chunk count; a chunk missing or given
        twice; chunks that disagree on the nominal peak-to-peak. The message
        names the file.
    """
    if not parts:
        raise ConfigError("sweep --gather: no chunk files given")
    g = [float(v) for v in gammas]
    b = [float(v) for v in betas]
    chunks = parts[0][1].chunks
    seen: dict[int, str] = {}
    nominal: float | None = None
    ng, nb = len(g), len(b)
    p2p: list[list[float | None]] = [[None] * nb for _ in range(ng)]
    other: list[list[float | None]] = [[None] * nb for _ in range(ng)]
    fails: list[list[str | None]] = [[None] * nb for _ in range(ng)]
    for source, part in parts:
        if part.gamma_in != g or part.beta != b or part.n_max != n_max:
            raise ConfigError(
                f"{source}: chunk of another sweep (grid {len(part.gamma_in)} x {len(part.beta)}, "
                f"n_max {part.n_max}; this config: {ng} x {nb}, n_max {n_max})"
            )
        if part.chunks != chunks:
            raise ConfigError(f"{source}: one of {part.chunks} chunks, the others of {chunks}")
        if part.chunk in seen:
            raise ConfigError(f"{source}: chunk {part.chunk} given twice (also {seen[part.chunk]})")
        seen[part.chunk] = source
        if part.nominal_m is not None:
            if nominal is not None and part.nominal_m != nominal:
                raise ConfigError(
                    f"{source}: nominal peak-to-peak {part.nominal_m!r} m differs from the "
                    f"other chunks' {nominal!r} m"
                )
            nominal = part.nominal_m
        want = set(chunk_cells(ng * nb, part.chunk, chunks))
        got = {i * nb + j for i, j, *_ in part.cases}
        if got != want or len(part.cases) != len(want):
            raise ConfigError(f"{source}: chunk {part.chunk} does not hold its cells")
        for i, j, v, o, f in part.cases:
            p2p[i][j], other[i][j], fails[i][j] = v, o, f
    missing = sorted(set(range(chunks)) - set(seen))
    if missing:
        raise ConfigError(f"sweep --gather: chunk(s) {missing} of {chunks} missing")
    if nominal is None:  # pragma: no cover - chunk 0 always holds cell 0
        raise ConfigError("sweep --gather: no chunk holds a case")
    return SweepResult(g, b, p2p, other, fails, nominal, int(n_max), settings)
