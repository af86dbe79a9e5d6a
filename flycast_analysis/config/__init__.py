"""Configuration: the package defaults, loading, merging and hashing.

``defaults.yaml`` (in this folder) holds every key with its unit and source;
it is the one source of every default. :func:`load_config` merges a user file
over it and refuses unknown keys and wrong types; :func:`config_hash` and
:func:`sections_hash` give the short hashes provenance and reruns use. The
range checks of a whole configuration and the workflow's resolved run config
are a room above the stages (:mod:`flycast_analysis.run`).
"""

from __future__ import annotations

from ._load import (
    check_document_size,
    config_hash,
    default_config,
    load_config,
    merge_config,
    sections_hash,
)

__all__ = [
    "check_document_size",
    "config_hash",
    "default_config",
    "load_config",
    "merge_config",
    "sections_hash",
]
