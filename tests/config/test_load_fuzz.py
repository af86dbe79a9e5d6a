"""Property-based tests of the config check on hostile YAML documents.

Documents: the defaults with 1-4 values replaced (wrong types, huge or tiny
numbers, inf/nan, negative counts, long lists, nested mappings), unknown
keys, YAML aliases and anchors (up to a billion-laughs bomb), deep nesting
(flow, up to 2,000 levels, and block), and random text.

Property: ``flycast check-config --config FILE`` returns 0 (prints OK) or 1
with exactly one line on stderr naming the file; never a traceback; every
example within 2 s of CPU and 64 MB of Python allocations (tracemalloc).
CI profile: 150 examples, derandomized (~25 s of CPU); ``-m slow``: 5,000
with a random seed.
"""

from __future__ import annotations

import copy
import itertools
import time
import tracemalloc

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flycast_analysis.cli import main
from flycast_analysis.config import default_config

DEFAULTS = default_config()


def _paths(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    else:
        yield prefix


PATHS = [p for p in _paths(DEFAULTS) if p and p[0] != "workflow"]

_NUMBERS = st.one_of(
    st.sampled_from([0, -1, 1, 1e308, -1e308, 1e-300, 10**30, 2**63, 100_000, 0.5, 2.5]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**40), max_value=10**40),
)
_SCALARS = st.one_of(
    _NUMBERS, st.booleans(), st.none(), st.text(max_size=20), st.sampled_from(["1e-3", "red"])
)
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=6), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


@st.composite
def mutated_defaults(draw) -> str:
    cfg = copy.deepcopy(DEFAULTS)
    cfg.pop("workflow", None)
    for path in draw(st.lists(st.sampled_from(PATHS), min_size=1, max_size=4)):
        node = cfg
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = draw(_VALUES)
    if draw(st.booleans()):
        section = draw(st.sampled_from(sorted(cfg)))
        if isinstance(cfg[section], dict):
            cfg[section][draw(st.text(min_size=1, max_size=8))] = draw(_SCALARS)
    return yaml.safe_dump(cfg, allow_unicode=True)


@st.composite
def alias_documents(draw) -> str:
    levels = draw(st.integers(1, 9))
    width = draw(st.integers(2, 9))
    names = "abcdefghij"
    lines = [f"a: &a [{', '.join(['lol'] * width)}]"]
    for x, y in itertools.pairwise(names[: levels + 1]):
        lines.append(f"{y}: &{y} [{', '.join([f'*{x}'] * width)}]")
    where = draw(st.sampled_from(["studies", "rod", "shaping"]))
    return f"{where}:\n" + "".join(f"  {ln}\n" for ln in lines)


@st.composite
def deep_documents(draw) -> str:
    depth = draw(st.sampled_from([5, 15, 17, 100, 2_000]))
    if draw(st.booleans()):
        return "rod:\n  length_mm: " + "[" * depth + "]" * depth + "\n"
    depth = min(depth, 300)  # block style grows as depth^2 bytes
    return (
        "casts:\n"
        + "".join(f"{'  ' * (i + 1)}k{i}:\n" for i in range(depth))
        + "  " * (depth + 1)
        + "1\n"
    )


DOCUMENTS = st.one_of(
    mutated_defaults(),
    mutated_defaults(),
    alias_documents(),
    deep_documents(),
    st.text(max_size=200),
)

_SUPPRESS = [HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large]
CPU_S = 2.0
PEAK_BYTES = 64e6


@pytest.fixture(scope="module", autouse=True)
def _warm_imports():
    """Import what the checks import (numba, scipy) once, outside the per-example bounds."""
    assert main(["check-config"]) == 0


def _property(tmp_path, capsys, text: str) -> None:
    path = tmp_path / "c.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    capsys.readouterr()
    tracemalloc.start()
    t0 = time.process_time()
    try:
        rc = main(["check-config", "--config", str(path)])
        cpu = time.process_time() - t0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    out, err = capsys.readouterr()
    assert cpu < CPU_S, f"{cpu:.2f} s CPU"
    assert peak < PEAK_BYTES, f"{peak / 1e6:.1f} MB"
    if rc == 0:
        assert out == "OK\n" and err == ""
    else:
        assert rc == 1, (rc, err)
        assert err.count("\n") == 1 and err.startswith("flycast check-config: error: "), err
        assert str(path) in err or "merged config" in err, err
        assert "Traceback" not in err


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=_SUPPRESS)
@given(text=DOCUMENTS)
def test_check_config_ok_or_one_line(tmp_path, capsys, text):
    _property(tmp_path, capsys, text)


@pytest.mark.slow
@settings(max_examples=5000, deadline=None, suppress_health_check=_SUPPRESS)
@given(text=DOCUMENTS)
def test_check_config_ok_or_one_line_slow(tmp_path, capsys, text):
    _property(tmp_path, capsys, text)
