"""Resource bombs in a config: bounds on size-like keys, YAML aliases.

Each bad value must give one :class:`ConfigError` line naming the dotted key
and the bound, before any work; an alias bomb or a deep nesting is refused
before the document is built (bounded time and memory).
"""

from __future__ import annotations

import itertools
import math
import re
import time
import tracemalloc

import pytest

from flycast_analysis.cli import main
from flycast_analysis.config import check_document_size, default_config, load_config
from flycast_analysis.errors import ConfigError
from flycast_analysis.run import check_config


def _with(dotted: str, value):
    cfg = default_config()
    *path, last = dotted.split(".")
    node = cfg
    for part in path:
        node = node[part]
    node[last] = value
    return cfg


@pytest.mark.parametrize(
    ("key", "value", "bound"),
    [
        ("studies.sweep_n_gamma", 100_000, "101"),
        ("studies.sweep_n_beta", 100_000, "101"),
        ("shaping.n_max", 1_000_000, "50"),
        ("studies.n_max", 1_000_000, "50"),
        ("studies.sweep_n_max", 1000, "20"),
        ("studies.workers", 10_000, "64"),
        ("simulation.duration_s", math.inf, "finite"),
        ("simulation.duration_s", 1e9, "60"),
        ("simulation.dt_s", 1e-300, "1e-06"),
        ("analysis.window_s", 1e9, "60"),
        ("analysis.fit_window_s", math.inf, "finite"),
        ("tracks.max_gap_s", 1e6, "60"),
        ("export.rate_hz", 1e9, "10000"),
        ("limits.controller_rate_hz", 1e12, "100000"),
        ("limits.controller_rate_hz", 1, ">= 20 [Hz]"),
        ("limits.controller_rate_hz", 19.9, ">= 20 [Hz]"),
        ("robot.rate_hz", 1e9, "100000"),
        ("robot.move_to_start_s", 1e6, "60"),
        ("shaping.grid_dt_s", 1e-12, "1e-06"),
        ("casts.forward.t_end_s", 1e5, "60"),
    ],
)
def test_size_like_keys_have_bounds(key, value, bound):
    with pytest.raises(ConfigError) as err:
        check_config(_with(key, value))
    msg = str(err.value)
    assert key in msg and bound in msg and "\n" not in msg


def test_least_controller_rate_is_what_flycast_shape_needs():
    """The bound is the shaping design grid's: step 1 / rate, at most 0.05 s."""
    from flycast_analysis.run._check import MIN_CONTROLLER_RATE_HZ
    from flycast_analysis.shaping import ShapingSettings

    sec = default_config()["shaping"]
    for rate, ok in ((MIN_CONTROLLER_RATE_HZ, True), (MIN_CONTROLLER_RATE_HZ * 0.999, False)):
        try:
            ShapingSettings.from_config(sec, terminal_key="robot_terminal", grid_dt_s=1.0 / rate)
        except ValueError:
            assert not ok, rate
        else:
            assert ok, rate
        cfg = _with("limits.controller_rate_hz", rate)
        if ok:
            check_config(cfg)
        else:
            with pytest.raises(ConfigError, match=r"flycast shape designs .* step 1 / controller"):
                check_config(cfg)


def test_products_are_bounded():
    cfg = _with("studies.sweep_n_gamma", 100)
    cfg["studies"]["sweep_n_beta"] = 100
    with pytest.raises(ConfigError, match=r"sweep_n_gamma \* studies.sweep_n_beta must be <= 2601"):
        check_config(cfg)
    cfg = _with("simulation.dt_s", 1e-6)
    cfg["simulation"]["duration_s"] = 50.0
    with pytest.raises(ConfigError, match=r"dt_s must be <= 1000000 steps, got 5e\+07"):
        check_config(cfg)


def test_defaults_pass():
    check_config(default_config())


def _bomb(levels: int = 9) -> str:
    lines = ["a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for x, y in itertools.pairwise("abcdefghijklmnop"[: levels + 1]):
        lines.append(f"{y}: &{y} [{', '.join([f'*{x}'] * 9)}]")
    return "studies:\n" + "".join(f"  {ln}\n" for ln in lines)


def test_billion_laughs_refused_fast_and_small(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(_bomb())
    tracemalloc.start()
    t0 = time.process_time()
    with pytest.raises(ConfigError, match=r"bomb\.yaml: line 2, column 6: YAML anchors \(&a\)"):
        load_config(path)
    cpu = time.process_time() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert cpu < 2.0 and peak < 20e6


def test_alias_refused(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("shaping:\n  beta: 0.4\nstudies:\n  sweep_beta_range: [0.1, 1.0]\n")
    load_config(path)
    path.write_text("x: &b 0.4\n")
    with pytest.raises(ConfigError, match="anchors"):
        load_config(path)


def test_deep_nesting_refused(tmp_path):
    path = tmp_path / "deep.yaml"
    path.write_text("rod: " + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(ConfigError, match=r"deep\.yaml: line 1, column \d+: nested deeper than 16"):
        load_config(path)


def test_built_document_with_shared_nodes_is_bounded():
    """Snakemake's loader shares an aliased node: the walk counts each visit and stops."""
    node: list = ["lol"] * 9
    for _ in range(9):
        node = [node] * 9
    t0 = time.process_time()
    with pytest.raises(ConfigError, match="more than 20000 values"):
        check_document_size({"studies": {"x": node}}, "config")
    assert time.process_time() - t0 < 2.0
    deep: list = []
    for _ in range(50):
        deep = [deep]
    with pytest.raises(ConfigError, match="nested deeper than 16"):
        check_document_size({"rod": deep})


@pytest.mark.parametrize(
    "text",
    [
        "simulation:\n  dt_s: 1.0e-300\n",
        "studies:\n  sweep_n_gamma: 100000\n  sweep_n_beta: 100000\n",
        "simulation:\n  duration_s: .inf\n",
        _bomb(),
    ],
    ids=["dt", "sweep", "inf", "bomb"],
)
def test_check_config_cli_one_line(tmp_path, capsys, text):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    assert main(["check-config", "--config", str(path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err
    assert re.search(r"<= |>= |anchors|finite", err)
