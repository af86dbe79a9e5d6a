"""The numbers the docs quote come from the JSON of the command that gives them.

A quoted number carries an HTML comment naming its source, right after it:
``98.3<!--= default-run.json tables.forward.3.reduction_pct -->`` (invisible
when the page is rendered). The file is under ``docs/data/``, the path is
dotted (list items by index); ``*100`` after the path quotes the value times
100 (a fraction as a percentage). The number must equal the stored value rounded
to the digits shown. ``docs/data/commands.yaml`` names the command that writes
each data file (``research/docs_data.py`` runs it); where it is quick, the test
runs it again and the quoted values must not have drifted from what the command
gives today (the long research scripts, the default workflow run among them:
``pytest -m slow``; a wall time an entry lists under ``timing`` is not compared).
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
DATA = DOCS / "data"

#: A number (optionally signed, with thousands separators), then its anchor.
QUOTE = re.compile(
    r"(?P<number>[-−]?\d[\d,]*(?:\.\d+)?(?:e[-−]?\d+)?)\s*<!--=\s*(?P<file>[\w.-]+)\s+(?P<path>[^\s>]+)(?:\s+\*(?P<scale>[\d.e+-]+))?\s*-->"
)


def _pages() -> list[Path]:
    pages = sorted(DOCS.rglob("*.md"))
    return [*pages, ROOT / "README.md"]


def quotes() -> list[tuple[str, str, str, str, float]]:
    """(page, number text, data file, dotted path, scale) for every anchored number."""
    found = []
    for page in _pages():
        for match in QUOTE.finditer(page.read_text(encoding="utf-8")):
            found.append(
                (
                    str(page.relative_to(ROOT)),
                    match["number"],
                    match["file"],
                    match["path"],
                    float(match["scale"] or 1.0),
                )
            )
    return found


def lookup(document: Any, path: str) -> Any:
    """The value at a dotted path (``a.b.0.c``) of a JSON document.

    A key that itself holds dots (``k_x0.81``) is matched whole: at each level
    the longest run of the remaining parts that names a key wins.
    """
    value, parts = document, path.split(".")
    while parts:
        if isinstance(value, list):
            value, parts = value[int(parts[0])], parts[1:]
            continue
        for n in range(len(parts), 0, -1):
            key = ".".join(parts[:n])
            if key in value:
                value, parts = value[key], parts[n:]
                break
        else:
            raise KeyError(f"{path}: no key {parts[0]!r}")
    return value


def agrees(text: str, value: float) -> bool:
    """Whether ``text`` is ``value`` rounded to the digits ``text`` shows."""
    clean = text.replace(",", "").replace("−", "-")
    shown = float(clean)
    if "e" in clean:
        mantissa = clean.split("e")[0]
        decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
        exponent = math.floor(math.log10(abs(value))) if value else 0
        half_unit = 0.5 * 10.0 ** (exponent - decimals)
    else:
        decimals = len(clean.split(".")[1]) if "." in clean else 0
        half_unit = 0.5 * 10.0**-decimals
    return abs(shown - value) <= half_unit * (1 + 1e-9) + 1e-12


def _load(name: str) -> Any:
    return json.loads((DATA / name).read_text(encoding="utf-8"))


def test_the_docs_quote_numbers_with_their_source() -> None:
    # The mechanism must be in use, or this module checks nothing.
    assert len(quotes()) >= 20


@pytest.mark.parametrize(("page", "number", "name", "path", "scale"), quotes())
def test_quoted_number_matches_its_json(
    page: str, number: str, name: str, path: str, scale: float
) -> None:
    assert (DATA / name).is_file(), f"{page}: {number} quotes {name}, which is not in docs/data/"
    value = lookup(_load(name), path)
    assert isinstance(value, int | float) and not isinstance(value, bool), (page, path, value)
    assert agrees(number, scale * float(value)), f"{page}: {number} quotes {name} {path} = {value}"


def _commands() -> dict[str, dict[str, Any]]:
    return yaml.safe_load((DATA / "commands.yaml").read_text(encoding="utf-8")) or {}


def test_every_data_file_names_its_command() -> None:
    names = {p.name for p in DATA.glob("*.json")}
    assert names == set(_commands()), "docs/data/commands.yaml lists each data file once"


def _kind(kind: str) -> list[str]:
    return sorted(name for name, entry in _commands().items() if entry.get("rerun") == kind)


def _drift(name: str, tmp_path: Path) -> None:
    out = tmp_path / name
    subprocess.run(
        [sys.executable, "research/docs_data.py", name, "--out-dir", str(tmp_path)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=900,
    )
    fresh = json.loads(out.read_text(encoding="utf-8"))
    stored = _load(name)
    checked = 0
    timing = set(_commands()[name].get("timing", []))
    for page, number, quoted, path, scale in quotes():
        if quoted != name or path in timing:
            continue
        now = lookup(fresh, path)
        checked += 1
        assert agrees(number, scale * float(now)), (
            f"{page}: {number} ({name} {path}) drifted: the command gives {now}, "
            f"the stored file {lookup(stored, path)}"
        )
    assert checked, f"no page quotes {name}"


@pytest.mark.parametrize("name", _kind("test"))
def test_quoted_numbers_have_not_drifted(name: str, tmp_path: Path) -> None:
    _drift(name, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", _kind("research"))
def test_research_numbers_have_not_drifted(name: str, tmp_path: Path) -> None:
    _drift(name, tmp_path)


def test_agrees_reads_the_digits_shown() -> None:
    assert agrees("98.3", 98.26)
    assert not agrees("98.3", 98.2)
    assert agrees("1,234", 1234.4)
    assert agrees("4.9e-2", 0.0491)
    assert not agrees("4.9e-2", 0.0496)
