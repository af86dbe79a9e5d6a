"""The run: the whole configuration checked once, and the plan the workflow asks.

A room above the stages: it reads every stage's settings (to check them all
before any job) and plans which takes, iterations and files one workflow run
makes; no stage imports it.

* ``_check``: :func:`check_config`, every section's range checks on a merged config;
* ``_resolve``: :func:`resolve_run_config` (Snakemake's ``config`` over the
  package defaults, checked) and :func:`write_resolved_config`;
* ``_takes``: :class:`TakeMeta`, a take's cast, iteration and purpose
  (:func:`take_metadata`: the trials sheet, else the take's name);
* ``_plan``: :class:`RunPlan`, the takes, where each cast's loop stands, the
  files to design, the analysis batches and the targets; the source files'
  manifests (:data:`CHECKSUM_DIR`), so that reruns follow content, not dates;
* ``_publish``: :func:`publish_report`, the built report copied to ``reports/``
  so that the last complete one stays until a new one replaces it;
* ``_housekeeping``: the code's fingerprint, the run lock, stale temporaries.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import attach

if TYPE_CHECKING:
    from ._check import check_config
    from ._housekeeping import package_fingerprint, remove_stale_temporaries, start_run
    from ._plan import (
        AUTO_BATCH_JOBS,
        CHECKSUM_DIR,
        OUTPUT_TOPS,
        SYNTHETIC_DIR,
        TABLES,
        CastLoop,
        RunPlan,
    )
    from ._publish import (
        REPORT_BUILD,
        REPORT_FIGURES,
        REPORT_OUTPUTS,
        REPORT_PUBLISHED,
        publish_report,
    )
    from ._resolve import RESOLVED_CONFIG, resolve_run_config, resolved_text, write_resolved_config
    from ._takes import TakeMeta, take_metadata


__all__ = [
    "AUTO_BATCH_JOBS",
    "CHECKSUM_DIR",
    "OUTPUT_TOPS",
    "REPORT_BUILD",
    "REPORT_FIGURES",
    "REPORT_OUTPUTS",
    "REPORT_PUBLISHED",
    "RESOLVED_CONFIG",
    "SYNTHETIC_DIR",
    "TABLES",
    "CastLoop",
    "RunPlan",
    "TakeMeta",
    "check_config",
    "package_fingerprint",
    "publish_report",
    "remove_stale_temporaries",
    "resolve_run_config",
    "resolved_text",
    "start_run",
    "take_metadata",
    "write_resolved_config",
]

__getattr__, __dir__ = attach(__name__, __file__)
