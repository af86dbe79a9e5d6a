"""Start-up cost of the ``flycast`` command: which modules each path imports (not timed).

Each check runs in a fresh interpreter (a subprocess), because this test
session has long imported everything; the start-up times themselves are
measured by hand (README, "Start-up"), never asserted.
"""

from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys

import pytest

from flycast_analysis.cli import build_parser
from flycast_analysis.commands import COMMAND_MODULES, COMMANDS, PIPELINE

HEAVY = ("scipy", "pandas", "matplotlib", "numba", "pyarrow")


def _imported_after(code: str, names: tuple[str, ...]) -> list[str]:
    """Which of ``names`` (packages or dotted modules) a fresh interpreter holds after ``code``."""
    probe = (
        f"{code}\nimport json, sys\n"
        f"print(json.dumps(sorted(n for n in {list(names)!r} if n in sys.modules)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout
    return list(json.loads(out.strip().splitlines()[-1]))


def test_importing_cli_imports_no_heavy_module():
    assert _imported_after("import flycast_analysis.cli", HEAVY) == []


def test_top_level_help_imports_no_heavy_module():
    code = (
        "import contextlib, io\nfrom flycast_analysis.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n        main(['--help'])\n    except SystemExit:\n        pass"
    )
    assert _imported_after(code, HEAVY) == []


def test_analysis_path_needs_no_numba_matplotlib_or_scipy_signal():
    """``flycast analyze`` imports the analysis only: no simulator, plots or scipy.signal."""
    # the modules behind the names `flycast analyze` uses (the subpackages load lazily)
    code = (
        "import flycast_analysis.commands.analyze\n"
        "from flycast_analysis.analysis import AnalysisSettings, analyze_file, "
        "write_track_parquet, fit_second_order, fit_free_decay, extract_track, "
        "detect_arm_stop, residual_peak_to_peak\n"
        "from flycast_analysis.io import read_motive_csv, write_text_atomic"
    )
    assert _imported_after(code, ("numba", "matplotlib", "scipy.signal", "scipy.stats")) == []


def test_analyze_parser_imports_only_its_module():
    code = "from flycast_analysis.cli import build_parser\nbuild_parser(['analyze', 'x.csv'])"
    others = tuple(m for m in COMMAND_MODULES if not m.endswith(".analyze"))
    assert _imported_after(code, (*others, "numba", "matplotlib")) == []


def _registered_help(module: str) -> dict[str, str | None]:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    importlib.import_module(module).register(sub)
    return {a.dest: a.help for a in sub._choices_actions}


def test_command_table_matches_the_modules():
    """The name/help tables the parsers list (user commands, pipeline steps) agree with what
    each module registers."""
    tables: dict[str, dict] = {"user": {}, "pipeline": {}}
    for module, group in COMMAND_MODULES.items():
        for name, help_text in _registered_help(module).items():
            tables[group][name] = (module, help_text)
    assert tables["user"] == COMMANDS
    assert tables["pipeline"] == PIPELINE


def test_every_command_has_a_plain_description():
    """Each subcommand has a one-line help and a description without reStructuredText."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        text = p.format_help()
        assert "``" not in text and ":func:" not in text and ":class:" not in text, name
        assert p.description, name


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_lazy_parser_parses_like_the_full_one(command):
    """``--help`` of a subcommand is the same whether or not the other modules were imported."""
    full = build_parser()
    lazy = build_parser([command, "--help"])

    def sub_help(parser: argparse.ArgumentParser) -> str:
        action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        return action.choices[command].format_help()

    assert sub_help(lazy) == sub_help(full)


def test_analyze_of_a_take_imports_no_pandas(tmp_path):
    """``flycast analyze`` (default method, JSON and track) reads and tracks on numpy: no
    pandas, numba or matplotlib (each costs more than the analysis); the fit's
    scipy.optimize is the one heavy import left."""
    from flycast_analysis.config import load_config
    from flycast_analysis.iteration import make_trial

    take = tmp_path / "forward_before_1.csv"
    make_trial(load_config(None), take="forward_iter0_1", seed=1, out_path=take)
    code = (
        "from flycast_analysis.cli import main\n"
        f"assert main(['analyze', {str(take)!r}, '-o', {str(tmp_path / 'a.json')!r}, "
        f"'--track-out', {str(tmp_path / 'a.parquet')!r}]) == 0"
    )
    heavy = ("pandas", "numba", "matplotlib")
    assert _imported_after(code, heavy) == []
    from flycast_analysis.analysis import read_track_parquet

    track, info = read_track_parquet(tmp_path / "a.parquet")
    assert info["tip_marker"] == "Rod:Tip" and len(track) == 241
