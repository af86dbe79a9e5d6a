"""The configuration of one workflow run, resolved once and written for every step.

Snakemake merges the workflow's configuration itself: the ``configfile:``
file, then each ``--configfile`` in order, then the ``--config KEY=VALUE``
overrides; its ``config`` object holds the result. :func:`resolve_run_config`
merges that object over the package defaults, checks the whole of it once
(:func:`flycast_analysis.config.merge_config` for keys and types,
:func:`flycast_analysis.run.check_config` for ranges), so a bad value
stops the run before any job with one line naming the dotted key; the
workflow then writes it (:func:`write_resolved_config`) to
``results/config/resolved.yaml`` and every ``flycast`` step reads that file.

The file is rewritten only when its content changes (atomically), and each
rule carries a hash of the sections its step reads (:func:`sections_hash`) as
a parameter: a changed key reruns the steps that read it, and only those.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from ..config import check_document_size, default_config, merge_config
from ..io import write_text_atomic
from ._check import check_config

#: Where the workflow writes the resolved configuration (relative to the workdir).
RESOLVED_CONFIG = "results/config/resolved.yaml"


def resolve_run_config(config: Mapping[str, Any], source: str = "config") -> dict[str, Any]:
    """Merge Snakemake's ``config`` over the package defaults and check it.

    Parameters
    ----------
    config : mapping
        The merged workflow configuration (Snakemake's ``config``: config
        files in order, then ``--config`` overrides).
    source : str
        What to call it in an error message.

    Returns
    -------
    dict
        The complete configuration: every package section (defaults filled
        in) and the ``workflow`` section as given.

    Raises
    ------
    ConfigError
        A document too large or too deep, an unknown key, a wrong type or an
        out-of-range value; one line naming the dotted key and the value.
    """
    check_document_size(config, source)
    defaults = default_config()
    typed = {k: _typed(v, defaults.get(k)) for k, v in config.items()}
    cfg = merge_config(defaults, typed, source=source)
    check_config(cfg, source=source)
    return cfg


def _typed(value: Any, default: Any) -> Any:
    """Read a text scalar as YAML where the default is a number, a boolean or null.

    Snakemake parses a nested ``--config`` value with YAML's BaseLoader, so
    ``--config 'shaping={"beta": 0.4}'`` arrives as ``{"beta": "0.4"}``. Where
    the default says the key is a number (or a boolean, or optional), the text
    is read as a YAML scalar; anything else is left for the type checks
    (which then name the key and the text).
    """
    if isinstance(default, Mapping) and isinstance(value, Mapping):
        if default and all(isinstance(v, Mapping) for v in default.values()):
            # named entries (casts): each follows the first default entry's shape
            template = next(iter(default.values()))
            return {k: _typed(v, default.get(k, template)) for k, v in value.items()}
        return {k: _typed(v, default.get(k)) for k, v in value.items()}
    if isinstance(default, list) and isinstance(value, list):
        item = default[0] if default else None
        return [_typed(v, item) for v in value]
    if isinstance(value, str) and isinstance(default, str) and value.isascii() and value.isdigit():
        # an integer where the default is a word ("auto"): Snakemake's --config gives text
        return int(value)
    if isinstance(value, str) and (default is None or isinstance(default, int | float)):
        parsed = _scalar(value)
        numeric = isinstance(parsed, int | float) and not isinstance(parsed, bool)
        if isinstance(default, bool):
            return parsed if isinstance(parsed, bool) else value
        if default is None:
            return parsed if (parsed is None or numeric or isinstance(parsed, bool)) else value
        return parsed if numeric else value
    return value


def _scalar(text: str) -> Any:
    """A YAML scalar, also reading ``1e-3`` as a number (YAML 1.1 wants ``1.0e-3``)."""
    for parse in (int, float):
        try:
            return parse(text)
        except ValueError:
            pass
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def resolved_text(cfg: Mapping[str, Any]) -> str:
    """The configuration as YAML text: sorted keys, so equal configs give equal bytes."""
    header = (
        "# The configuration of this run, resolved by the workflow (package defaults,\n"
        "# config files in order, --config overrides) and read by every flycast step.\n"
        "# Written by the workflow; edits here are overwritten by the next run.\n"
    )
    return header + yaml.safe_dump(dict(cfg), sort_keys=True, default_flow_style=False)


def write_resolved_config(cfg: Mapping[str, Any], path: str | Path = RESOLVED_CONFIG) -> bool:
    """Write ``cfg`` to ``path`` atomically if its content differs; return True if written.

    An unchanged configuration leaves the file (and its mtime) alone.
    """
    text = resolved_text(cfg)
    p = Path(path)
    try:
        if p.read_text(encoding="utf-8") == text:
            return False
    except (FileNotFoundError, UnicodeDecodeError):
        pass
    write_text_atomic(p, text)
    return True
