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
import os
import stat
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from .._validate import is_number
from ..errors import ConfigError, is_machine_error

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
        text = _read_config_text(p)
        _check_yaml_events(text, str(p))
        user = yaml.safe_load(text)
    except OSError as exc:
        if is_machine_error(exc):
            raise  # the machine's failure, not the config's
        raise ConfigError(f"{p}: cannot read config: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not UTF-8 text (byte {exc.start + 1})") from None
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


#: Bounds on a config document, checked before it is built (a config has ~200 nodes).
MAX_CONFIG_BYTES = 1 << 20  # 1 MiB
MAX_CONFIG_NODES = 20_000
MAX_CONFIG_DEPTH = 16


def _read_config_text(p: Path) -> str:
    """The text of a config file, refusing a non-regular or too large file before reading it."""
    st = os.stat(p)
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{p}: not a regular file")
    with open(p, "rb") as fh:
        raw = fh.read(MAX_CONFIG_BYTES + 1)
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{p}: config file larger than {MAX_CONFIG_BYTES} bytes")
    return raw.decode("utf-8")


def _check_yaml_events(text: str, where: str) -> None:
    """Refuse aliases, anchors, tags, deep nesting or too many nodes, before building anything.

    The YAML event stream is read without constructing the document, so an
    alias bomb ("billion laughs") or a 10^5-deep nesting costs no memory; a
    config never needs anchors (every key is written out).
    """
    depth = nodes = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        mark = event.start_mark
        at = f"{where}: line {mark.line + 1}, column {mark.column + 1}:" if mark else f"{where}:"
        if isinstance(event, yaml.AliasEvent):
            raise ConfigError(f"{at} YAML aliases (*{event.anchor}) are not allowed in a config")
        if isinstance(event, yaml.NodeEvent) and event.anchor is not None:
            raise ConfigError(f"{at} YAML anchors (&{event.anchor}) are not allowed in a config")
        if isinstance(event, yaml.CollectionStartEvent | yaml.ScalarEvent):
            nodes += 1
            if nodes > MAX_CONFIG_NODES:
                raise ConfigError(f"{at} more than {MAX_CONFIG_NODES} values in a config")
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_CONFIG_DEPTH:
                raise ConfigError(f"{at} nested deeper than {MAX_CONFIG_DEPTH} levels")
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def check_document_size(doc: Any, where: str = "config") -> None:
    """Refuse a built config with more than the node or depth bound (shared nodes count each time).

    For a document another loader built (Snakemake's ``config``): PyYAML
    shares the object of an aliased node, so an alias bomb is small in memory
    but explodes in any walk over it (a hash, a deep copy, a schema check).
    The walk stops at the bound.
    """
    stack: list[tuple[Any, int]] = [(doc, 0)]
    nodes = 0
    while stack:
        node, depth = stack.pop()
        nodes += 1
        if nodes > MAX_CONFIG_NODES:
            raise ConfigError(f"{where}: more than {MAX_CONFIG_NODES} values in the config")
        if depth > MAX_CONFIG_DEPTH:
            raise ConfigError(f"{where}: nested deeper than {MAX_CONFIG_DEPTH} levels")
        if isinstance(node, Mapping):
            stack.extend((v, depth + 1) for v in node.values())
        elif isinstance(node, list | tuple):
            stack.extend((v, depth + 1) for v in node)


def merge_config(base: Mapping[str, Any], user: Mapping[str, Any], source: str = "config") -> dict:
    """Merge ``user`` over ``base``, refusing keys ``base`` does not have."""
    out = copy.deepcopy(dict(base))
    for key, value in user.items():
        if key in _PASSTHROUGH_SECTIONS:
            # merged over its defaults without type checks: the workflow's own
            # JSON schema checks this section (the values may be "auto" or a count)
            out[key] = _merge_untyped(out.get(key), value)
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


def _merge_untyped(base: Any, user: Any) -> Any:
    """``user`` over ``base``, mappings merged key by key, anything else replaced."""
    if isinstance(base, Mapping) and isinstance(user, Mapping):
        out = copy.deepcopy(dict(base))
        for k, v in user.items():
            out[k] = _merge_untyped(out.get(k), v)
        return out
    return copy.deepcopy(user)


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
        if base and all(is_number(b) for b in base):
            for i, v in enumerate(user):
                if not is_number(v):
                    raise ConfigError(f"{where}[{i}] must be a number, got {v!r:.60}")
        return list(user)
    if isinstance(base, bool):
        if not isinstance(user, bool):
            raise ConfigError(f"{where} must be true or false, got {user!r:.60}")
        return user
    if is_number(base):
        if not is_number(user):
            raise ConfigError(f"{where} must be a number, got {user!r:.60}")
        return user
    if isinstance(base, str):
        if not isinstance(user, str):
            raise ConfigError(f"{where} must be a string, got {user!r:.60}")
        return user
    # base is None: an optional value, anything YAML gives is accepted here and
    # checked by the consumer.
    return user


def config_hash(cfg: Mapping[str, Any]) -> str:
    """A short, stable hash of a configuration [hex], for provenance."""
    blob = json.dumps(cfg, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:16]


def sections_hash(cfg: Mapping[str, Any], sections: Iterable[str] | None = None) -> str:
    """A short hash [hex] of the named sections of ``cfg`` (all but ``workflow`` if None)."""
    names = sorted(sections) if sections is not None else sorted(k for k in cfg if k != "workflow")
    return config_hash({k: cfg.get(k) for k in names})
