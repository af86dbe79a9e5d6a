"""What a workflow run does around its jobs: the code's fingerprint, the lock, stale temporaries.

* :func:`package_fingerprint`: a hash of the package's source, a parameter of
  every rule, so that a change of the code reruns the steps (Snakemake's own
  code trigger covers only the rule's shell text).
* :func:`start_run`: the ``onstart`` handler: take the run lock (one live run
  per folder, released by the kernel however the run ends), delete the
  temporary files a killed step left, write the resolved configuration.
"""

from __future__ import annotations

import hashlib
import shutil
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from .. import __version__
from ..io import acquire_run_lock
from ._resolve import RESOLVED_CONFIG, write_resolved_config


def package_fingerprint() -> str:
    """A hash [hex, 16 digits] of the package's version and source (Python, YAML, templates)."""
    root = Path(str(resources.files("flycast_analysis")))
    h = hashlib.sha256(__version__.encode())
    for path in sorted(root.rglob("*")):
        if path.suffix in (".py", ".yaml", ".j2") and "__pycache__" not in path.parts:
            h.update(path.relative_to(root).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def remove_stale_temporaries(tops: Iterable[str] = ("results", "reports")) -> int:
    """Delete the ``.NAME.*.tmp`` files and folders a killed step left; return how many.

    Every output is written to such a file and renamed (:func:`flycast_analysis.io.atomic_path`;
    a published figures folder is copied to such a folder first,
    :func:`flycast_analysis.run.publish_report`), so a SIGKILL can leave one
    behind; no step reads them, and the rerun writes the outputs anew. Safe
    because the run lock makes the run the folders' owner.
    """
    stale = sorted(
        {p for top in tops if Path(top).is_dir() for p in Path(top).rglob(".*.tmp")},
        key=lambda p: len(p.parts),
    )
    n = 0
    for p in stale:
        if p.is_symlink() or p.is_file():
            p.unlink(missing_ok=True)
        elif p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        else:
            continue
        n += 1
    return n


def start_run(cfg: Mapping[str, Any], log: Any = None) -> None:
    """The workflow's ``onstart``: lock, clean, write the resolved configuration."""
    acquire_run_lock()
    n = remove_stale_temporaries()
    if n and log is not None:
        log.info(f"removed {n} temporary file(s) left by an interrupted run")
    if write_resolved_config(cfg, RESOLVED_CONFIG) and log is not None:
        log.info(f"wrote the resolved configuration to {RESOLVED_CONFIG}")
