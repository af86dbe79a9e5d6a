"""The report the user reads, replaced only by a complete new one.

Snakemake deletes a job's outputs when the job starts, so a report rule whose
outputs were ``reports/summary.html`` would leave the user with no report at
all while it runs, and for good if the run is killed then (SIGKILL, a power
cut, a full disk). The workflow therefore builds the report in
:data:`REPORT_BUILD` (the rule's outputs, :data:`REPORT_OUTPUTS`), and the
same job then publishes it to :data:`REPORT_PUBLISHED` with
:func:`publish_report`: each file is copied beside its target under a
temporary name and renamed onto it, the figures folder is swapped whole
(``renameat2(RENAME_EXCHANGE)`` where the kernel has it), and the HTML file
goes last. Until then ``reports/`` keeps the last complete report; a run
killed while publishing leaves only temporaries (``.NAME.*.tmp``, removed by
the next run's start) and the rerun of the report job publishes again.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import shutil
import tempfile
from pathlib import Path

from ..io import atomic_path

#: Where the report job builds the report (its Snakemake outputs).
REPORT_BUILD = "results/report"
#: Where the user reads it.
REPORT_PUBLISHED = "reports"
#: The report job's outputs: the HTML file, the PDF, the figures folder.
REPORT_OUTPUTS: tuple[str, ...] = (
    f"{REPORT_BUILD}/summary.html",
    f"{REPORT_BUILD}/summary.pdf",
)
REPORT_FIGURES = f"{REPORT_BUILD}/figures"


def publish_report(
    html: str | Path,
    pdf: str | Path,
    figures: str | Path | None = None,
    dest: str | Path = REPORT_PUBLISHED,
) -> list[Path]:
    """Copy a complete report into ``dest`` so that each published part is replaced whole.

    Parameters
    ----------
    html, pdf : str or Path
        The built report (``summary.html``, ``summary.pdf``).
    figures : str or Path, optional
        The built figures folder (published as ``dest/figures``).
    dest : str or Path
        The folder the user reads (``reports``).

    Returns
    -------
    list of Path
        The published paths, in the order they were replaced (the HTML last).

    Raises
    ------
    FileNotFoundError
        A part of the built report is missing (nothing is published then).
    OSError
        A copy or rename failed; the parts not yet replaced keep their old content.
    """
    html, pdf, out = Path(html), Path(pdf), Path(dest)
    parts = [pdf, html] + ([Path(figures)] if figures is not None else [])
    for part in parts:
        if not part.exists():
            raise FileNotFoundError(errno.ENOENT, "the report to publish is incomplete", str(part))
    out.mkdir(parents=True, exist_ok=True)
    done: list[Path] = []
    if figures is not None:
        done.append(_publish_folder(Path(figures), out / "figures"))
    for src in (pdf, html):  # the HTML last: what the user opens is the commit point
        target = out / src.name
        with atomic_path(target) as tmp:
            shutil.copyfile(src, tmp)
        done.append(target)
    return done


def _publish_folder(src: Path, target: Path) -> Path:
    """Replace folder ``target`` by a copy of ``src``, the swap itself one rename."""
    new = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        shutil.copytree(src, new, dirs_exist_ok=True)
        os.chmod(new, 0o777 & ~_umask())
        if not target.exists():
            os.replace(new, target)
        elif _exchange(new, target):
            shutil.rmtree(new)  # now holds the old figures
        else:
            # no atomic swap here: the old folder is moved aside first, so that a
            # kill between the two renames leaves it as a temporary, never half a folder
            old = new.with_name(new.name.replace(".tmp", ".old.tmp"))
            os.replace(target, old)
            os.replace(new, target)
            shutil.rmtree(old)
    except BaseException:
        with contextlib.suppress(OSError):
            shutil.rmtree(new)
        raise
    return target


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False  # a file system or kernel without it
    raise OSError(err, os.strerror(err), str(b))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
