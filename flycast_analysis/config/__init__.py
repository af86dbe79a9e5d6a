"""Configuration: the package defaults, loading and merging, and the one range check.

``defaults.yaml`` (in this folder) holds every key with its unit and source.
:func:`load_config` merges a user file over it and refuses unknown keys and
wrong types; :func:`check_config` builds every section's settings once, so an
out-of-range value is reported before any job runs.
``_run``: the workflow's run config, resolved once from Snakemake's merged
``config``, checked once and written to ``results/config/resolved.yaml``.
"""

from __future__ import annotations

from ._check import check_config
from ._load import (
    check_document_size,
    config_hash,
    default_config,
    load_config,
    merge_config,
)
from ._run import (
    RESOLVED_CONFIG,
    resolve_run_config,
    resolved_text,
    sections_hash,
    write_resolved_config,
)

__all__ = [
    "RESOLVED_CONFIG",
    "check_config",
    "check_document_size",
    "config_hash",
    "default_config",
    "load_config",
    "merge_config",
    "resolve_run_config",
    "resolved_text",
    "sections_hash",
    "write_resolved_config",
]
