"""The checks every stage shares: argument and config-value validation, and number helpers.

The ground floor of the package (as scipy's ``_lib/_util.py``): every stage
imports these, and this module imports nothing of the package but
:mod:`flycast_analysis.errors`. Each check raises a
:class:`~flycast_analysis.errors.ConfigError` naming the dotted key (or the
argument) and the bad value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from .errors import ConfigError

__all__ = [
    "finite_or_none",
    "is_number",
    "nan_to_none",
    "require_choice",
    "require_keys",
    "require_positive",
]


def is_number(value: Any) -> bool:
    """True for an int or float that is not a bool (YAML's ``true`` is no number)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def finite_or_none(value: Any) -> float | None:
    """``float(value)`` if it is a finite number, else None (JSON has no NaN)."""
    if value is None or not is_number(value) or not math.isfinite(value):
        return None
    return float(value)


def nan_to_none(obj: Any) -> Any:
    """``obj`` with every non-finite float (NaN, +-inf) replaced by None, recursively.

    Dicts, lists and tuples are walked (tuples become lists); everything else
    is returned as it is. Used before writing JSON, which has no NaN.
    """
    if getattr(obj, "shape", None) == () and hasattr(obj, "item"):
        obj = obj.item()  # a numpy scalar (np.float32, np.int64, ...) as a Python number
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {k: nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [nan_to_none(v) for v in obj]
    return obj


def setting(section: Mapping[str, Any], name: str, key: str) -> Any:
    """``section[name]``, or a ConfigError naming the dotted ``key`` when it is missing.

    The package defaults define every key, and a config is always merged over
    them, so a missing key is a caller's error, never a place for a fallback.
    """
    try:
        return section[name]
    except KeyError:
        raise ConfigError(f"missing config key {key}") from None


def require_choice(value: Any, key: str, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise naming ``key``."""
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f"{key} must be one of {', '.join(choices)}, got {value!r}")
    return str(value)


def require_positive(value: Any, key: str, *, allow_zero: bool = False) -> float:
    """Return ``float(value)`` if it is a finite number > 0 (or >= 0), else raise naming ``key``."""
    if not is_number(value) or value != value:
        raise ConfigError(f"{key} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{key} must be finite, got {value!r}")
    if value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{key} must be {bound}, got {value!r}")
    return float(value)


def require_keys(section: Mapping[str, Any], known: tuple[str, ...], key: str) -> None:
    """Refuse a config section with a key outside ``known`` or without one of them.

    The message names the dotted key (``key`` is the section's dotted name).
    """
    unknown = sorted(set(section) - set(known))
    if unknown:
        raise ConfigError(f"unknown config key {key}.{unknown[0]} (known: {', '.join(known)})")
    missing = [k for k in known if k not in section]
    if missing:
        raise ConfigError(f"missing config key {key}.{missing[0]}")
