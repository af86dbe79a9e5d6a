"""One workflow run per folder: an advisory lock held for the life of the run.

The default profile turns Snakemake's own directory lock off (``nolock``),
because a killed run leaves that lock behind and the next plain ``snakemake``
would stop until ``snakemake --unlock``. This lock replaces it: the workflow's
``onstart`` handler takes an exclusive ``flock`` on
``.snakemake/flycast-run.lock`` and keeps the file open until the Snakemake
process exits. The kernel drops the lock when the process ends, however it
ends (SIGKILL, power cut of the process), so a killed run never blocks the
next one, while a second run started while the first is alive is refused
before any job with a message naming the holder's pid.

``flock`` locks are per open file and are not inherited by the jobs
Snakemake starts (Python opens files non-inheritable and ``subprocess``
closes other descriptors), so only the Snakemake process holds it.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import os
import socket
from pathlib import Path
from typing import IO

from ..errors import FlycastError

#: The lock file, relative to the workflow's working directory.
RUN_LOCK = ".snakemake/flycast-run.lock"

_held: dict[str, IO[str]] = {}


class RunLockedError(FlycastError, RuntimeError):
    """Another live workflow run holds the folder's run lock."""


def acquire_run_lock(path: str | Path = RUN_LOCK) -> None:
    """Take the run lock of this folder for the rest of the process; no-op if already held.

    Raises
    ------
    RunLockedError
        Another live process holds it; the message names its pid, host and
        start time (what the holder wrote in the file).
    """
    p = Path(path)
    key = str(p.resolve())
    if key in _held:
        return
    p.parent.mkdir(parents=True, exist_ok=True)
    fh = open(p, "a+", encoding="utf-8")  # held open for the whole run
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        holder = fh.read().strip() or "a process that has not written its pid yet"
        fh.close()
        raise RunLockedError(
            f"another workflow run is running in {Path.cwd()} ({holder}); this run started "
            f"no job. Wait for it to finish (the lock {p} is released when it exits)"
        ) from None
    fh.seek(0)
    fh.truncate()
    started = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    fh.write(f"pid {os.getpid()} on {socket.gethostname()}, started {started}\n")
    fh.flush()
    _held[key] = fh


def release_run_lock(path: str | Path = RUN_LOCK) -> None:
    """Release the lock taken by :func:`acquire_run_lock` (the process exit also does)."""
    fh = _held.pop(str(Path(path).resolve()), None)
    if fh is not None:
        fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
        fh.close()
