"""Which entries of the raw folder are takes, and why the others are not.

The workflow's raw folder holds one file per take: a Motive CSV export
(``.csv``) or a C3D file (``.c3d``), :data:`~flycast_analysis.io.TAKE_SUFFIXES`
in any case. Every entry directly in it is either a take (a regular file, or
a link to one, whose stem is a trial name) or *refused* with a reason the
tables (``rejected.csv``) and the report show, so that nothing the lab drops
in is silently left out:

* a file of any other suffix (``.tsv``, ``.txt``, a Motive ``.tak`` project):
  not a take, only ``.csv`` and ``.c3d`` are read;
* a name with characters other than ASCII letters, digits, ``_`` and ``-``
  (a space, an accent): the trial name is a Snakemake wildcard and a table key;
* a second file of the same stem (``t1.csv`` and ``t1.c3d``): the first by
  name is the take;
* a symbolic link whose target is missing (a dangling link);
* a link to something that is not a take file (``/etc/passwd``, a device):
  never read, so no content of it can reach a table or the report;
* a directory, a FIFO, a socket or a device (whatever its name).

Hidden entries (a name starting with ``.``: ``.gitkeep``, ``.DS_Store``) are
neither takes nor refused: a folder holding only those is empty. Nothing is
read but the entries' metadata (``lstat``/``stat``).
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

from ._sheet import TRIAL_NAME_RE
from ._takes import TAKE_SUFFIXES


@dataclass(frozen=True)
class RawScan:
    """The raw folder's entries: takes and refused entries.

    Attributes
    ----------
    trials : list of str
        Trial names (file names without their suffix), sorted.
    refused : list of (str, str)
        ``(entry, reason)``: the entry's printable name and one line saying
        what is wrong, naming the file; sorted by entry.
    files : dict of str to str
        Each trial's file name in the folder (``t1.csv``, ``t2.C3D``); a trial
        missing here is ``{trial}.csv``.
    """

    trials: list[str] = field(default_factory=list)
    refused: list[tuple[str, str]] = field(default_factory=list)
    files: dict[str, str] = field(default_factory=dict)

    def file_name(self, trial: str) -> str:
        """The file name of ``trial`` in the raw folder."""
        return self.files.get(trial, f"{trial}.csv")


def printable_name(name: str) -> str:
    """A file name as text that is safe in a table, a shell word and a log line.

    Undecodable bytes (a non-UTF-8 name) become U+FFFD; a name with control
    characters (a newline) is shown as a Python literal.
    """
    text = name.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    return text if text.isprintable() else repr(text)


def take_suffix(name: str) -> str | None:
    """The take suffix of a file name (``.csv``, ``.C3D``, ...), or None if it has none."""
    suffix = os.path.splitext(name)[1]
    return suffix if suffix.lower() in TAKE_SUFFIXES else None


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


_READ = " and ".join(TAKE_SUFFIXES)


def classify_entry(path: Path) -> str | None:
    """Why ``path`` (an entry of the raw folder) is not a take; None if it is one."""
    shown = printable_name(path.name)
    where = f"{path.parent}/{shown}"
    try:
        lst = os.lstat(path)
    except FileNotFoundError:
        return f"{where}: vanished while the folder was read"
    suffix = take_suffix(path.name)
    if suffix is None:
        what = _kind(lst.st_mode) if stat.S_ISDIR(lst.st_mode) else "a file"
        return f"{where}: {what}, not a take: only {_READ} are read"
    if not TRIAL_NAME_RE.match(path.name[: -len(suffix)]):
        return (
            f"{where}: not a trial name (a trial name uses only ASCII letters, digits, _ and -; "
            "rename the file)"
        )
    if stat.S_ISLNK(lst.st_mode):
        target = printable_name(os.readlink(path))
        try:
            st = os.stat(path)
        except OSError as exc:
            return f"{where}: a symbolic link to {target}, which cannot be opened ({exc.strerror})"
        if not stat.S_ISREG(st.st_mode):
            return f"{where}: a symbolic link to {target}, which is {_kind(st.st_mode)}"
        if take_suffix(os.path.realpath(path)) is None:
            return (
                f"{where}: a symbolic link to {target}, which is not a take file "
                f"(not read: a take is one of {_READ})"
            )
        return None
    if not stat.S_ISREG(lst.st_mode):
        return f"{where}: {_kind(lst.st_mode)}, not a take file"
    return None


def scan_raw_dir(raw_dir: str | Path) -> RawScan:
    """Sort the entries directly in ``raw_dir`` into takes and refused entries.

    Hidden entries (``.gitkeep``) are skipped; a missing folder gives an empty scan.
    """
    root = Path(raw_dir)
    if not root.is_dir():
        return RawScan()
    files: dict[str, str] = {}
    refused: list[tuple[str, str]] = []
    for path in sorted(root.iterdir()):
        if path.name.startswith("."):
            continue
        reason = classify_entry(path)
        if reason is None:
            trial = path.name[: -len(path.suffix)]
            if trial in files:
                reason = (
                    f"{root}/{printable_name(path.name)}: a second file of take {trial} "
                    f"({files[trial]} is the take); rename or remove one"
                )
            else:
                files[trial] = path.name
                continue
        refused.append((printable_name(path.name), reason))
    return RawScan(sorted(files), sorted(refused), files)
