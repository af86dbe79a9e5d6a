"""The sweep split into chunks of cells and gathered (flycast study sweep --chunk / --gather)."""

from __future__ import annotations

import json

import pytest

from flycast_analysis.cli import main
from flycast_analysis.studies import chunk_cells

GRID = ["--n-gamma", "3", "--n-beta", "2", "--gamma-range", "0.4", "0.8"]
GRID += ["--beta-range", "0.2", "0.4", "--n-max", "1", "--workers", "1"]


def test_chunk_cells_partition_the_grid():
    for n_cells in (1, 6, 225):
        for chunks in (1, 2, 7, 300):
            parts = [chunk_cells(n_cells, k, chunks) for k in range(chunks)]
            flat = sorted(c for p in parts for c in p)
            assert flat == list(range(n_cells))
            sizes = [len(p) for p in parts]
            assert max(sizes) - min(sizes) <= 1


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The 3 x 2 sweep in one job, and in 4 chunks (one of them empty) gathered."""
    d = tmp_path_factory.mktemp("chunks")
    assert main(["study", "sweep", *GRID, "-o", str(d / "one/sweep.json")]) == 0
    parts = []
    for k in range(4):
        parts.append(str(d / f"parts/{k}.json"))
        assert main(["study", "sweep", *GRID, "--chunk", str(k), "--chunks", "4",
                     "-o", parts[-1]]) == 0  # fmt: skip
    assert main(["study", "sweep", *GRID, "--gather", *parts, "-o",
                 str(d / "two/sweep.json")]) == 0  # fmt: skip
    return d, parts


def test_gathered_sweep_is_byte_identical(runs):
    d, _ = runs
    for name in ("sweep.json", "sweep.csv"):
        assert (d / "one" / name).read_bytes() == (d / "two" / name).read_bytes(), name
    assert (d / "two" / "sweep_fig8.png").exists()


def test_chunks_hold_interleaved_cells(runs):
    _, parts = runs
    cases = [json.loads(open(p).read())["cases"] for p in parts]
    assert [[i * 2 + j for i, j, *_ in c] for c in cases] == [[0, 4], [1, 5], [2], [3]]


def test_gather_refuses_missing_duplicate_failed_and_foreign_chunks(runs, tmp_path, capsys):
    _, parts = runs

    def gather(*files: str) -> str:
        assert main(["study", "sweep", *GRID, "--gather", *files, "-o",
                     str(tmp_path / "x.json")]) == 1  # fmt: skip
        return capsys.readouterr().err

    assert "chunk(s) [3] of 4 missing" in gather(*parts[:3])
    assert "given twice" in gather(*parts, parts[0])
    failed = tmp_path / "failed.json"
    failed.write_text(json.dumps({"study": "sweep", "status": "failed", "error": "boom"}))
    assert f"{failed}: this sweep chunk failed: boom" in gather(*parts[:3], str(failed))
    other = tmp_path / "other.json"
    d3 = json.loads(open(parts[3]).read())
    d3["n_max"] = 2
    other.write_text(json.dumps(d3))
    assert f"{other}: chunk of another sweep" in gather(*parts[:3], str(other))
    assert not (tmp_path / "x.json").exists()


def test_chunk_flags_go_together(tmp_path, capsys):
    assert main(["study", "sweep", *GRID, "--chunk", "0", "-o", str(tmp_path / "c.json")]) == 1
    assert "--chunk K and --chunks N go together" in capsys.readouterr().err
    assert main(["study", "sweep", *GRID, "--chunk", "4", "--chunks", "4",
                 "-o", str(tmp_path / "c.json")]) == 1  # fmt: skip
    assert "--chunk must be in [0, 3]" in capsys.readouterr().err
