"""Which entries of the raw folder are takes, and why the others are not.

The workflow's raw folder holds one Motive CSV export per trial. Every entry
named ``*.csv`` directly in it is either a trial (a regular file, or a link to
one, whose name is a trial name) or *refused* with a reason the tables
(``rejected.csv``) and the report show:

* a name with characters other than ASCII letters, digits, ``_`` and ``-``
  (a space, an accent): the trial name is a Snakemake wildcard and a table key;
* a symbolic link whose target is missing (a dangling link);
* a link to something that is not a ``.csv`` file (``/etc/passwd``, a
  device): never read, so no content of it can reach a table or the report;
* a directory, a FIFO, a socket or a device named ``*.csv``.

Nothing is read but the entries' metadata (``lstat``/``stat``).
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

from ._sheet import TRIAL_NAME_RE


@dataclass(frozen=True)
class RawScan:
    """The raw folder's ``*.csv`` entries: trials and refused entries.

    Attributes
    ----------
    trials : list of str
        Trial names (file names without ``.csv``), sorted.
    refused : list of (str, str)
        ``(entry, reason)``: the entry's printable name and one line saying
        what is wrong, naming the file; sorted by entry.
    """

    trials: list[str] = field(default_factory=list)
    refused: list[tuple[str, str]] = field(default_factory=list)


def printable_name(name: str) -> str:
    """A file name as text that is safe in a table, a shell word and a log line.

    Undecodable bytes (a non-UTF-8 name) become U+FFFD; a name with control
    characters (a newline) is shown as a Python literal.
    """
    text = name.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    return text if text.isprintable() else repr(text)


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


def classify_entry(path: Path) -> str | None:
    """Why ``path`` (an entry of the raw folder) is not a take; None if it is one."""
    shown = printable_name(path.name)
    where = f"{path.parent}/{shown}"
    if not TRIAL_NAME_RE.match(path.name[: -len(".csv")]):
        return (
            f"{where}: not a trial name (a trial name uses only ASCII letters, digits, _ and -; "
            "rename the file)"
        )
    try:
        lst = os.lstat(path)
    except FileNotFoundError:
        return f"{where}: vanished while the folder was read"
    if stat.S_ISLNK(lst.st_mode):
        target = printable_name(os.readlink(path))
        try:
            st = os.stat(path)
        except OSError as exc:
            return f"{where}: a symbolic link to {target}, which cannot be opened ({exc.strerror})"
        if not stat.S_ISREG(st.st_mode):
            return f"{where}: a symbolic link to {target}, which is {_kind(st.st_mode)}"
        if not os.path.realpath(path).endswith(".csv"):
            return (
                f"{where}: a symbolic link to {target}, which is not a .csv file "
                "(not read: a take is a Motive CSV export)"
            )
        return None
    if not stat.S_ISREG(lst.st_mode):
        return f"{where}: {_kind(lst.st_mode)}, not a Motive CSV take"
    return None


def scan_raw_dir(raw_dir: str | Path) -> RawScan:
    """Sort the ``*.csv`` entries directly in ``raw_dir`` into trials and refused entries.

    A missing folder gives an empty scan.
    """
    root = Path(raw_dir)
    if not root.is_dir():
        return RawScan()
    trials: list[str] = []
    refused: list[tuple[str, str]] = []
    for path in sorted(root.iterdir()):
        if not path.name.endswith(".csv"):
            continue
        reason = classify_entry(path)
        if reason is None:
            trials.append(path.name[: -len(".csv")])
        else:
            refused.append((printable_name(path.name), reason))
    return RawScan(sorted(trials), sorted(refused))
