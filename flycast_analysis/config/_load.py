"""Configuration: built-in defaults, user overrides, validation of keys.

A configuration is a nested mapping read from YAML. :func:`load_config` merges
a user file over the package defaults (``flycast_analysis/config/defaults.yaml``)
and refuses unknown keys and values of the wrong shape, naming the dotted key
and the bad value. Range checks that need physics (a non-positive mass, a
negative sigma) live with the dataclass that consumes the section
(e.g. :meth:`flycast_analysis.sim.RodParams.from_config`), and raise
:class:`~flycast_analysis.errors.ConfigError` with the dotted key too.

There is no global configuration object: functions take explicit keyword
arguments, and the CLI builds them from the validated mapping.
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from ..errors import ConfigError

#: Sections whose entries are user-named (each entry follows the shape of the
#: first default entry), rather than a fixed set of keys.
_NAMED_ENTRY_SECTIONS = {"casts"}
#: Top-level sections the package passes through without checking (the
#: workflow validates them with its own JSON schema).
_PASSTHROUGH_SECTIONS = {"workflow"}


def default_config() -> dict[str, Any]:
    """Return a fresh copy of the built-in default configuration."""
    text = resources.files("flycast_analysis").joinpath("config/defaults.yaml").read_text("utf-8")
    return yaml.safe_load(text)


def load_config(path: str | Path | None = None) -> dict[str, Any]:
    """Load a YAML config over the defaults and validate its keys.

    Parameters
    ----------
    path : str or Path, optional
        A YAML file with any subset of the default sections. ``None`` gives
        the defaults.

    Returns
    -------
    dict
        The merged configuration (units as in the key names).

    Raises
    ------
    ConfigError
        The file cannot be read or parsed, or a key is unknown or has the
        wrong shape; the message names the file and the dotted key.
    """
    cfg = default_config()
    if path is None:
        return cfg
    p = Path(path)
    try:
        user = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read config: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        # The context mark is where the open construct started (the line a
        # user needs to look at); the problem mark is where parsing gave up.
        mark = getattr(exc, "context_mark", None) or getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}:" if mark else ""
        raise ConfigError(f"{p}:{where} not valid YAML") from None
    if user is None:
        return cfg
    if not isinstance(user, Mapping):
        raise ConfigError(f"{p}: the top level must be a mapping of sections, got {user!r:.60}")
    return merge_config(cfg, user, source=str(p))


def merge_config(base: Mapping[str, Any], user: Mapping[str, Any], source: str = "config") -> dict:
    """Merge ``user`` over ``base``, refusing keys ``base`` does not have."""
    out = copy.deepcopy(dict(base))
    for key, value in user.items():
        if key in _PASSTHROUGH_SECTIONS:
            out[key] = copy.deepcopy(value)
            continue
        if key not in out:
            raise ConfigError(
                f"{source}: unknown config key {key!r} (known: {', '.join(sorted(out))})"
            )
        if key in _NAMED_ENTRY_SECTIONS:
            out[key] = _merge_named(out[key], value, f"{source}: {key}")
        else:
            out[key] = _merge_value(out[key], value, f"{source}: {key}")
    return out


def _merge_named(base: Any, user: Any, where: str) -> dict:
    if not isinstance(user, Mapping):
        raise ConfigError(f"{where} must be a mapping of named entries, got {user!r:.60}")
    template = next(iter(base.values()))
    merged = copy.deepcopy(dict(base))
    for name, entry in user.items():
        start = merged.get(name, template)
        merged[name] = _merge_value(start, entry, f"{where}.{name}")
    return merged


def _merge_value(base: Any, user: Any, where: str) -> Any:
    key = where.split(": ", 1)[-1]
    if isinstance(base, Mapping):
        if not isinstance(user, Mapping):
            raise ConfigError(f"{where} must be a mapping, got {user!r:.60}")
        out = copy.deepcopy(dict(base))
        for k, v in user.items():
            if k not in base:
                raise ConfigError(
                    f"{where}: unknown key {key}.{k} (known: {', '.join(sorted(base))})"
                )
            out[k] = _merge_value(base[k], v, f"{where}.{k}")
        return out
    if isinstance(base, list):
        if not isinstance(user, list):
            raise ConfigError(f"{where} must be a list, got {user!r:.60}")
        if base and all(_is_number(b) for b in base):
            for i, v in enumerate(user):
                if not _is_number(v):
                    raise ConfigError(f"{where}[{i}] must be a number, got {v!r:.60}")
        return list(user)
    if isinstance(base, bool):
        if not isinstance(user, bool):
            raise ConfigError(f"{where} must be true or false, got {user!r:.60}")
        return user
    if _is_number(base):
        if not _is_number(user):
            raise ConfigError(f"{where} must be a number, got {user!r:.60}")
        return user
    if isinstance(base, str):
        if not isinstance(user, str):
            raise ConfigError(f"{where} must be a string, got {user!r:.60}")
        return user
    # base is None: an optional value, anything YAML gives is accepted here and
    # checked by the consumer.
    return user


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def config_hash(cfg: Mapping[str, Any]) -> str:
    """A short, stable hash of a configuration [hex], for provenance."""
    blob = json.dumps(cfg, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:16]


def require_choice(value: Any, key: str, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise naming ``key``."""
    if value not in choices:
        raise ConfigError(f"{key} must be one of {', '.join(choices)}, got {value!r}")
    return str(value)


def require_positive(value: Any, key: str, *, allow_zero: bool = False) -> float:
    """Return ``float(value)`` if it is > 0 (or >= 0), else raise naming ``key``."""
    if not _is_number(value) or value != value:
        raise ConfigError(f"{key} must be a number, got {value!r}")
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
