"""Trial metadata (the trials sheet and the file-name convention) and the result tables.

A trial is one Motive CSV take. Its metadata come from, in order:

1. a row of the optional trials sheet (``config/trials.tsv``; tab-separated,
   a header line, ``#`` starts a comment line, an empty cell means "not
   given here");
2. the file-name pattern ``{cast}_{condition}_{name}`` (``cast`` one of
   :data:`NAME_CASTS`, ``condition`` ``before`` or ``after``);
3. the defaults: cast ``unknown``, condition ``before``, iteration 0 for a
   "before" trial and 1 for an "after" trial, no trajectory, and the marker
   names of the package config (``None`` here).

:func:`build_tables` turns the per-trial analysis JSONs (written by
``flycast analyze``, or by ``flycast reject`` for a trial that failed) into
three deterministic tables: one row per accepted trial, one row per cast and
condition, and one row per rejected trial. Rows are sorted and floats are
written with a fixed format (:func:`format_value`), so the same analyses
give byte-identical CSV files.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from ..errors import ConfigError
from ..io import write_text_atomic

#: Casts recognised in a file name ``{cast}_{condition}_{name}.csv``.
NAME_CASTS: tuple[str, ...] = ("forward", "back")
#: Conditions, in their table order.
CONDITIONS: tuple[str, ...] = ("before", "after")
#: Columns of the trials sheet; ``trial`` is required, the others optional.
SHEET_COLUMNS: tuple[str, ...] = (
    "trial",
    "cast",
    "condition",
    "iteration",
    "tip_marker",
    "handle_markers",
    "trajectory",
    "notes",
)
#: A trial name: what the workflow's wildcard accepts.
TRIAL_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")
_NAME_RE = re.compile(r"^(?P<cast>[A-Za-z0-9-]+)_(?P<condition>before|after)_(?P<rest>.+)$")

PEAK_TO_PEAK_COLUMNS: tuple[str, ...] = (
    "trial",
    "cast",
    "condition",
    "iteration",
    "peak_to_peak_m",
    "f_d_hz",
    "zeta",
    "rsp_time_s",
    "tip_marker",
    "warnings",
)
SUMMARY_COLUMNS: tuple[str, ...] = (
    "cast",
    "condition",
    "n",
    "mean_m",
    "sd_m",
    "reduction_pct",
    "warning",
)
REJECTED_COLUMNS: tuple[str, ...] = ("trial", "error")


@dataclass(frozen=True)
class TrialMeta:
    """What the workflow knows about a trial besides its take.

    Attributes
    ----------
    trial : str
        The trial name (the CSV file name without ``.csv``).
    cast : str
        Cast name (``forward``, ``back``, or ``unknown``).
    condition : str
        ``before`` (the nominal trajectory) or ``after`` (a shaped one).
    iteration : int
        Shaping iteration of the commanded trajectory (0 = nominal).
    tip_marker : str or None
        Motive marker name of the rod tip; ``None``: the package default.
    handle_markers : tuple of str or None
        Two marker names on the handle axis; ``None``: the package default.
    trajectory : str or None
        Path of the commanded trajectory CSV; ``None``: the nominal cast.
    source : str
        Where cast/condition came from: ``sheet``, ``name`` or ``default``.
    """

    trial: str
    cast: str
    condition: str
    iteration: int
    tip_marker: str | None = None
    handle_markers: tuple[str, ...] | None = None
    trajectory: str | None = None
    source: str = "default"

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        return {
            "trial": self.trial,
            "cast": self.cast,
            "condition": self.condition,
            "iteration": self.iteration,
            "tip_marker": self.tip_marker,
            "handle_markers": list(self.handle_markers) if self.handle_markers else None,
            "trajectory": self.trajectory,
            "source": self.source,
        }


def parse_trial_name(trial: str, casts: Sequence[str] = NAME_CASTS) -> tuple[str, str, str] | None:
    """Split ``{cast}_{condition}_{name}``; ``None`` if ``trial`` does not follow it."""
    m = _NAME_RE.match(trial)
    if m is None or m["cast"] not in casts:
        return None
    return m["cast"], m["condition"], m["rest"]


def read_trials_sheet(path: str | Path | None) -> dict[str, dict[str, str]]:
    """Read the trials sheet into ``{trial: {column: cell}}`` (only non-empty cells).

    Parameters
    ----------
    path : str or Path or None
        The TSV file; ``None`` or a missing file gives an empty sheet.

    Raises
    ------
    ConfigError
        Unknown or missing columns, a bad trial name, condition or
        iteration, or a trial listed twice; the message names the file, line
        and column.
    """
    if path is None or not Path(path).is_file():
        return {}
    p = Path(path)
    lines = [
        (no, line)
        for no, line in enumerate(_sheet_text(p).splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        return {}
    header_no, header_line = lines[0]
    header = [h.strip() for h in header_line.split("\t")]
    for h in header:
        if h not in SHEET_COLUMNS:
            raise ConfigError(
                f"{p}: line {header_no}: unknown column {h!r} (known: {', '.join(SHEET_COLUMNS)})"
            )
    if "trial" not in header:
        raise ConfigError(f"{p}: line {header_no}: the header needs a 'trial' column")
    out: dict[str, dict[str, str]] = {}
    for no, line in lines[1:]:
        cells = [c.strip() for c in line.split("\t")]
        if len(cells) > len(header):
            raise ConfigError(
                f"{p}: line {no}: {len(cells)} cells but the header has {len(header)} columns"
            )
        row = {h: c for h, c in zip(header, cells, strict=False) if c}
        trial = row.get("trial", "")
        if not TRIAL_NAME_RE.match(trial):
            raise ConfigError(f"{p}: line {no}, column 'trial': bad trial name {trial!r}")
        if trial in out:
            raise ConfigError(f"{p}: line {no}, column 'trial': {trial!r} is listed twice")
        if "condition" in row and row["condition"] not in CONDITIONS:
            raise ConfigError(
                f"{p}: line {no}, column 'condition': must be before or after, "
                f"got {row['condition']!r}"
            )
        if "cast" in row and not TRIAL_NAME_RE.match(row["cast"]):
            raise ConfigError(f"{p}: line {no}, column 'cast': bad cast name {row['cast']!r}")
        if "iteration" in row and not (
            _ITERATION_RE.match(row["iteration"]) and int(row["iteration"]) <= MAX_ITERATION
        ):
            # ASCII digits only ("²".isdigit() is True) and a bound (a 20-digit
            # number breaks Snakemake's wildcard matching)
            raise ConfigError(
                f"{p}: line {no}, column 'iteration': must be an integer 0 to {MAX_ITERATION}, "
                f"got {row['iteration']!r}"
            )
        if "trajectory" in row and not _inside_project(row["trajectory"]):
            raise ConfigError(
                f"{p}: line {no}, column 'trajectory': must be a relative path inside the "
                f"project ending in .csv (no '..'), got {row['trajectory']!r}"
            )
        if "handle_markers" in row and len(_split_markers(row["handle_markers"])) != 2:
            raise ConfigError(
                f"{p}: line {no}, column 'handle_markers': needs two names separated by a "
                f"comma, got {row['handle_markers']!r}"
            )
        out[trial] = row
    return out


#: Largest shaping iteration a sheet may give.
MAX_ITERATION = 1000
_ITERATION_RE = re.compile(r"^[0-9]{1,4}$")
#: Largest trials sheet read [bytes].
MAX_SHEET_BYTES = 1 << 20


def _sheet_text(p: Path) -> str:
    """The sheet as UTF-8 text (a BOM dropped), at most MAX_SHEET_BYTES; else one clear error."""
    with open(p, "rb") as fh:
        raw = fh.read(MAX_SHEET_BYTES + 1)
    if len(raw) > MAX_SHEET_BYTES:
        raise ConfigError(f"{p}: larger than {MAX_SHEET_BYTES} bytes: not a trials sheet")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        start = exc.start + (3 if raw.startswith(b"\xef\xbb\xbf") else 0)
        line = raw.count(b"\n", 0, start) + 1
        col = start - (raw.rfind(b"\n", 0, start) + 1) + 1
        raise ConfigError(
            f"{p}: line {line}, column {col}: not UTF-8 text (byte 0x{raw[start]:02x}); "
            "save the sheet as UTF-8"
        ) from None


def _inside_project(path: str) -> bool:
    """A relative ``*.csv`` path with no ``..`` part (the workflow reads it as an input)."""
    pp = PurePosixPath(path.replace("\\", "/"))
    return (
        not pp.is_absolute()
        and not re.match(r"^[A-Za-z]:", path)
        and ".." not in pp.parts
        and pp.suffix == ".csv"
    )


def check_trajectories(metas: Mapping[str, TrialMeta], sheet: str | Path | None) -> None:
    """Refuse "before" trials of one cast and iteration that name different trajectories.

    A shaping step starts from the one trajectory its trials commanded; two
    (or one and the nominal cast) would be silently resolved by picking one.

    Raises
    ------
    ConfigError
        Naming the sheet, the cast, the iteration and each trajectory with its trials.
    """
    groups: dict[tuple[str, int], dict[str, list[str]]] = {}
    for m in metas.values():
        if m.condition == "before":
            given = m.trajectory or "(none: the nominal cast)"
            groups.setdefault((m.cast, m.iteration), {}).setdefault(given, []).append(m.trial)
    for (cast, iteration), by_traj in sorted(groups.items()):
        if len(by_traj) > 1:
            listed = "; ".join(f"{t} ({', '.join(sorted(v))})" for t, v in sorted(by_traj.items()))
            raise ConfigError(
                f"{sheet}: column 'trajectory': the 'before' trials of cast {cast!r}, iteration "
                f"{iteration} name different trajectories: {listed}; give them one"
            )


def _split_markers(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def trial_metadata(
    trial: str, sheet: Mapping[str, Mapping[str, str]], casts: Sequence[str] = NAME_CASTS
) -> TrialMeta:
    """Metadata of one trial: the sheet row, else the file-name pattern, else the defaults."""
    row = sheet.get(trial, {})
    parsed = parse_trial_name(trial, casts)
    cast, condition, source = "unknown", "before", "default"
    if parsed is not None:
        cast, condition, source = parsed[0], parsed[1], "name"
    if "cast" in row or "condition" in row:
        source = "sheet"
    cast = row.get("cast", cast)
    condition = row.get("condition", condition)
    iteration = int(row["iteration"]) if "iteration" in row else (1 if condition == "after" else 0)
    handle = _split_markers(row["handle_markers"]) if "handle_markers" in row else None
    return TrialMeta(
        trial=trial,
        cast=cast,
        condition=condition,
        iteration=iteration,
        tip_marker=row.get("tip_marker"),
        handle_markers=handle,
        trajectory=row.get("trajectory"),
        source=source,
    )


def load_analyses(paths: Iterable[str | Path]) -> list[dict[str, Any]]:
    """Read per-trial analysis JSONs; the trial name defaults to the file stem.

    Raises
    ------
    ConfigError
        A file is not a JSON object (the message names the file).
    """
    out = []
    for path in paths:
        p = Path(path)
        try:
            rec = json.loads(p.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{p}: line {exc.lineno}: not valid JSON") from None
        if not isinstance(rec, dict):
            raise ConfigError(f"{p}: an analysis must be a JSON object")
        rec.setdefault("trial", p.stem)
        out.append(rec)
    return out


def is_rejected(record: Mapping[str, Any]) -> bool:
    """True if an analysis record is a rejection (``status: rejected``)."""
    return record.get("status") == "rejected"


def _num(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return math.nan
    return float(value)


def _sort_key(meta: TrialMeta) -> tuple[str, int, int, str]:
    cond = CONDITIONS.index(meta.condition) if meta.condition in CONDITIONS else len(CONDITIONS)
    return (meta.cast, cond, meta.iteration, meta.trial)


def build_tables(
    records: Sequence[Mapping[str, Any]], metas: Mapping[str, TrialMeta]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[dict[str, Any]]]:
    """The peak-to-peak, summary and rejected tables as lists of row dicts.

    Parameters
    ----------
    records : sequence of mapping
        Analysis records (``trial``, ``peak_to_peak_m`` [m], ``f_d_hz`` [Hz],
        ``zeta`` [-], ``rsp_time_s`` [s]; or ``status: rejected`` and
        ``error``).
    metas : mapping
        Trial name to :class:`TrialMeta`; a trial missing here gets the
        file-name convention and defaults.

    Returns
    -------
    peak, summary, rejected : list of dict
        Rows with the columns of :data:`PEAK_TO_PEAK_COLUMNS`,
        :data:`SUMMARY_COLUMNS` and :data:`REJECTED_COLUMNS`.

    Notes
    -----
    Summary rows are per cast and condition: n, the mean and the sample
    standard deviation (ddof = 1; empty for n < 2) of the peak-to-peak
    amplitude [m]. ``reduction_pct`` is given on the "after" row of a cast
    that also has "before" trials: 100 (1 - mean_after / mean_before),
    computed from the unrounded per-trial values.
    """
    accepted: list[tuple[TrialMeta, Mapping[str, Any]]] = []
    rejected: list[dict[str, Any]] = []
    for rec in records:
        trial = str(rec["trial"])
        meta = metas.get(trial) or trial_metadata(trial, {})
        if is_rejected(rec):
            rejected.append({"trial": trial, "error": str(rec.get("error", "")).strip()})
        else:
            accepted.append((meta, rec))
    accepted.sort(key=lambda mr: _sort_key(mr[0]))
    rejected.sort(key=lambda r: r["trial"])
    peak: list[dict[str, Any]] = [
        {
            "trial": m.trial,
            "cast": m.cast,
            "condition": m.condition,
            "iteration": m.iteration,
            "peak_to_peak_m": _num(r.get("peak_to_peak_m")),
            "f_d_hz": _num(r.get("f_d_hz")),
            "zeta": _num(r.get("zeta")),
            "rsp_time_s": _num(r.get("rsp_time_s")),
            "tip_marker": str(r.get("tip_marker") or ""),
            "warnings": "; ".join(str(w) for w in (r.get("warnings") or [])),
        }
        for m, r in accepted
    ]
    cast_warning = _marker_warnings(accepted)
    groups: dict[tuple[str, str], list[float]] = {}
    for m, r in accepted:
        groups.setdefault((m.cast, m.condition), []).append(_num(r.get("peak_to_peak_m")))
    summary: list[dict[str, Any]] = []
    means: dict[tuple[str, str], float] = {}
    for cast, condition in sorted(groups, key=lambda k: (k[0], _cond_index(k[1]))):
        values = [v for v in groups[(cast, condition)] if math.isfinite(v)]
        n = len(values)
        mean = sum(values) / n if n else math.nan
        sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) if n >= 2 else math.nan
        means[(cast, condition)] = mean
        summary.append(
            {
                "cast": cast,
                "condition": condition,
                "n": n,
                "mean_m": mean,
                "sd_m": sd,
                "reduction_pct": math.nan,
                "warning": cast_warning.get(cast, ""),
            }
        )
    for row in summary:
        before = means.get((str(row["cast"]), "before"), math.nan)
        if row["condition"] == "after" and math.isfinite(before) and before > 0:
            row["reduction_pct"] = 100.0 * (1.0 - float(row["mean_m"]) / before)
    return peak, summary, rejected


def _marker_warnings(accepted: Sequence[tuple[TrialMeta, Mapping[str, Any]]]) -> dict[str, str]:
    """Per cast, a warning when its trials disagree on the markers or one used a heuristic tip.

    Trials of one cast measured with different tip (or handle) markers do not
    measure the same thing, so their mean is flagged rather than trusted.
    """
    by_cast: dict[str, dict[tuple[str, str], list[str]]] = {}
    heuristic: dict[str, list[str]] = {}
    for m, r in accepted:
        key = (str(r.get("tip_marker") or "?"), str(r.get("handle") or "?"))
        by_cast.setdefault(m.cast, {}).setdefault(key, []).append(m.trial)
        if any("chosen by heuristic" in str(w) for w in (r.get("warnings") or [])):
            heuristic.setdefault(m.cast, []).append(m.trial)
    out: dict[str, str] = {}
    for cast, sets in by_cast.items():
        parts = []
        if len(sets) > 1:
            parts.append(
                "trials disagree on the markers: "
                + "; ".join(
                    f"tip {tip}, handle {handle} ({', '.join(sorted(trials))})"
                    for (tip, handle), trials in sorted(sets.items())
                )
            )
        if cast in heuristic:
            parts.append(f"tip chosen by heuristic in {', '.join(sorted(heuristic[cast]))}")
        if parts:
            out[cast] = " | ".join(parts)
    return out


def _cond_index(condition: str) -> int:
    return CONDITIONS.index(condition) if condition in CONDITIONS else len(CONDITIONS)


def format_value(value: Any) -> str:
    """One cell: '' for None/NaN, ``%.9g`` for floats, ``str`` otherwise."""
    if value is None:
        return ""
    if isinstance(value, float):
        if not math.isfinite(value):
            return "" if math.isnan(value) else ("inf" if value > 0 else "-inf")
        return f"{value:.9g}"
    return str(value)


def to_csv_text(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> str:
    """Rows as CSV text with a header, ``\\n`` line ends and :func:`format_value` cells."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([format_value(row.get(c)) for c in columns])
    return buf.getvalue()


def write_tables(
    analyses: Iterable[str | Path],
    *,
    sheet: str | Path | None,
    peak_to_peak: str | Path,
    summary: str | Path,
    rejected: str | Path,
    refused: Sequence[tuple[str, str]] = (),
) -> tuple[int, int]:
    """Build and write the three tables atomically; return (accepted, rejected) counts.

    ``refused`` lists inputs that are not takes (``(entry, reason)``, e.g. a
    dangling link in the raw folder): rows of the rejected table too.
    """
    records = load_analyses(sorted(Path(a) for a in analyses))
    rows = read_trials_sheet(sheet)
    metas = {str(r["trial"]): trial_metadata(str(r["trial"]), rows) for r in records}
    peak, summ, rej = build_tables(records, metas)
    rej = sorted(rej + [{"trial": e, "error": r} for e, r in refused], key=lambda r: r["trial"])
    write_text_atomic(peak_to_peak, to_csv_text(peak, PEAK_TO_PEAK_COLUMNS))
    write_text_atomic(summary, to_csv_text(summ, SUMMARY_COLUMNS))
    write_text_atomic(rejected, to_csv_text(rej, REJECTED_COLUMNS))
    return len(peak), len(rej)
