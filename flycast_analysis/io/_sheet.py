"""The trials sheet: optional per-take metadata, a tab-separated file the lab keeps.

``config/trials.tsv``: a header line, ``#`` starts a comment line, an empty
cell means "not given here". Columns (:data:`SHEET_COLUMNS`; ``trial`` is
required): ``trial`` (the take's file name without its suffix), ``cast``,
``condition`` (``before`` or ``after``), ``iteration`` (of the robot file the
take played), ``purpose`` (``repeat``, ``probe_slow`` or ``probe_fast``),
``tip_marker``, ``handle_markers`` (two names, comma-separated), ``trajectory``
(a project-relative ``.csv`` robot file: the lab's own commanded cast for
iteration 0) and ``notes``. A take named as the plan names it needs no row.
"""

from __future__ import annotations

import re
from pathlib import Path, PurePosixPath

from ..errors import ConfigError

#: Columns of the trials sheet; ``trial`` is required, the others optional.
SHEET_COLUMNS: tuple[str, ...] = (
    "trial",
    "cast",
    "condition",
    "iteration",
    "purpose",
    "tip_marker",
    "handle_markers",
    "trajectory",
    "notes",
)
#: A trial name: what the workflow's wildcard accepts.
TRIAL_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")
#: Conditions a sheet may give.
CONDITIONS: tuple[str, ...] = ("before", "after")
#: Purposes a sheet may give (as the loop's takes).
SHEET_PURPOSES: tuple[str, ...] = ("repeat", "probe_slow", "probe_fast")


def read_trials_sheet(path: str | Path | None) -> dict[str, dict[str, str]]:
    """Read the trials sheet into ``{trial: {column: cell}}`` (only non-empty cells).

    Parameters
    ----------
    path : str or Path or None
        The TSV file (``*.tsv``); ``None`` or a missing file gives an empty sheet.

    Raises
    ------
    ConfigError
        A path not named ``*.tsv`` (not opened); unknown or missing columns, a
        bad trial name, condition or iteration, or a trial listed twice; the
        message names the file, line and column.
    """
    if path is None:
        return {}
    p = Path(path)
    if p.suffix.lower() != ".tsv":
        # checked before the file is opened: a path set by mistake (or on purpose) to
        # another file (/etc/shadow) is never read, so no error can quote its content
        raise ConfigError(f"{p}: not read: a trials sheet is a tab-separated file named *.tsv")
    if not p.is_file():
        return {}
    lines = [
        (no, line)
        for no, line in enumerate(_sheet_text(p).splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        return {}
    header_no, header_line = lines[0]
    header = [h.strip() for h in header_line.split("\t")]
    for i, h in enumerate(header, start=1):
        if h not in SHEET_COLUMNS:
            # a word is quoted (a typo: 'colour'); any other text is not, since a file
            # that is not a sheet at all must not have its first line printed
            shown = repr(h) if _COLUMN_WORD_RE.match(h) else f"{i} (not a column name)"
            raise ConfigError(
                f"{p}: line {header_no}: unknown column {shown} (known: {', '.join(SHEET_COLUMNS)})"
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
        if "purpose" in row and row["purpose"] not in SHEET_PURPOSES:
            raise ConfigError(
                f"{p}: line {no}, column 'purpose': must be one of {', '.join(SHEET_PURPOSES)}, "
                f"got {row['purpose']!r}"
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
        if "handle_markers" in row and len(split_markers(row["handle_markers"])) != 2:
            raise ConfigError(
                f"{p}: line {no}, column 'handle_markers': needs two names separated by a "
                f"comma, got {row['handle_markers']!r}"
            )
        out[trial] = row
    return out


#: What an unknown header cell must look like to be quoted in an error: a word.
_COLUMN_WORD_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_-]{0,31}$")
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


def split_markers(text: str) -> tuple[str, ...]:
    """Marker names of a comma-separated cell."""
    return tuple(s.strip() for s in text.split(",") if s.strip())
