"""Configuration: the package defaults, loading and merging, and the one range check.

``defaults.yaml`` (in this folder) holds every key with its unit and source.
:func:`load_config` merges a user file over it and refuses unknown keys and
wrong types; :func:`check_config` builds every section's settings once, so an
out-of-range value is reported before any job runs. The ``require_*`` helpers
are the shared argument checks of the sections' ``from_config`` builders.
"""

from __future__ import annotations

from ._check import check_config
from ._load import (
    config_hash,
    default_config,
    load_config,
    merge_config,
    require_choice,
    require_keys,
    require_positive,
)

__all__ = [
    "check_config",
    "config_hash",
    "default_config",
    "load_config",
    "merge_config",
    "require_choice",
    "require_keys",
    "require_positive",
]
