"""Odd entries of the raw folder and unbounded inputs.

:func:`scan_raw_dir` sorts every entry (hidden ones aside) into takes (``.csv``
and ``.c3d``) and refused entries with a reason naming the file, so that no
file the lab drops in is silently left out; the reader refuses a device or a FIFO
before reading (no hang, no unbounded read) and quotes no content of a file
that is not a Motive take; ``flycast analyze`` creates no folder.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from flycast_analysis.cli import main
from flycast_analysis.errors import MotiveFormatError
from flycast_analysis.io import printable_name, read_motive_csv, scan_raw_dir

HEADER = "Format Version,1.23,Take Name,x\n"


@pytest.fixture
def raw(tmp_path):
    d = tmp_path / "raw"
    d.mkdir()
    (d / "good_1.csv").write_text(HEADER)
    (d / "notes.txt").write_text("not a csv")
    os.symlink(d / "gone.csv", d / "dangling.csv")
    (d / "folder.csv").mkdir()
    os.symlink("/etc/passwd", d / "passwd.csv")
    os.symlink(d / "good_1.csv", d / "linked_1.csv")
    (d / "with space.csv").write_text(HEADER)
    (d / "café.csv").write_text(HEADER)
    os.mkfifo(d / "pipe.csv")
    return d


def test_scan_sorts_trials_and_refused(raw):
    scan = scan_raw_dir(raw)
    assert scan.trials == ["good_1", "linked_1"]
    reasons = dict(scan.refused)
    assert set(reasons) == {
        "notes.txt",
        "dangling.csv",
        "folder.csv",
        "passwd.csv",
        "with space.csv",
        "café.csv",
        "pipe.csv",
    }
    for entry, reason in reasons.items():
        assert reason.startswith(f"{raw}/{entry}: ") and "\n" not in reason
    assert (
        "symbolic link to" in reasons["dangling.csv"]
        and "cannot be opened" in reasons["dangling.csv"]
    )
    assert "a directory" in reasons["folder.csv"]
    assert "/etc/passwd, which is not a take file" in reasons["passwd.csv"]
    assert "not a take: only .csv and .c3d are read" in reasons["notes.txt"]
    assert "not a trial name" in reasons["with space.csv"]
    assert "not a trial name" in reasons["café.csv"]
    assert "a FIFO" in reasons["pipe.csv"]
    assert "root:" not in " ".join(reasons.values())


class TestTakeFiles:
    """Which files are takes: .csv and .c3d (any case); anything else is a refused row."""

    @pytest.mark.parametrize(
        "name",
        ["notes.tsv", "readme.txt", "take.tak", "t1.csv.bak", "t1", "data.json"],
        ids=["tsv", "txt", "motive-project", "backup", "no-suffix", "json"],
    )
    def test_any_other_file_is_refused(self, tmp_path, name):
        (tmp_path / name).write_text("x")
        scan = scan_raw_dir(tmp_path)
        assert scan.trials == []
        ((entry, reason),) = scan.refused
        assert entry == name
        assert reason == f"{tmp_path}/{name}: a file, not a take: only .csv and .c3d are read"

    def test_c3d_takes_are_takes(self, tmp_path):
        (tmp_path / "t1.c3d").write_bytes(b"x")
        (tmp_path / "t2.C3D").write_bytes(b"x")
        (tmp_path / "t3.CSV").write_text("x")
        os.symlink(tmp_path / "t1.c3d", tmp_path / "t4.c3d")
        scan = scan_raw_dir(tmp_path)
        assert scan.trials == ["t1", "t2", "t3", "t4"] and scan.refused == []
        assert [scan.file_name(t) for t in scan.trials] == ["t1.c3d", "t2.C3D", "t3.CSV", "t4.c3d"]

    def test_two_files_of_one_take(self, tmp_path):
        (tmp_path / "t1.c3d").write_bytes(b"x")
        (tmp_path / "t1.csv").write_text("x")
        scan = scan_raw_dir(tmp_path)
        assert scan.trials == ["t1"] and scan.file_name("t1") == "t1.c3d"
        ((entry, reason),) = scan.refused
        assert entry == "t1.csv" and "a second file of take t1 (t1.c3d is the take)" in reason

    def test_hidden_entries_are_neither(self, tmp_path):
        (tmp_path / ".gitkeep").touch()
        (tmp_path / ".DS_Store").write_bytes(b"\0")
        (tmp_path / ".hidden").mkdir()
        scan = scan_raw_dir(tmp_path)
        assert scan.trials == [] and scan.refused == []

    def test_a_subfolder_is_refused(self, tmp_path):
        (tmp_path / "session1").mkdir()
        ((entry, reason),) = scan_raw_dir(tmp_path).refused
        assert entry == "session1" and "a directory, not a take" in reason


def test_scan_of_missing_folder_is_empty(tmp_path):
    scan = scan_raw_dir(tmp_path / "nope")
    assert scan.trials == [] and scan.refused == []


def test_printable_name():
    assert printable_name("café.csv") == "café.csv"
    assert printable_name("a\nb.csv") == "'a\\nb.csv'"
    assert printable_name(os.fsdecode(b"x\xff.csv")) == "x\ufffd.csv"


def test_refused_entries_reach_rejected_table(raw, tmp_path):
    from flycast_analysis.config import load_config
    from flycast_analysis.report import write_tables

    scan = scan_raw_dir(raw)
    cfg = load_config(None)
    (tmp_path / "empty.tsv").write_text("")
    cfg["workflow"] = {
        **cfg["workflow"],
        "raw_dir": str(raw),
        "trials_sheet": str(tmp_path / "empty.tsv"),
    }
    outs = [tmp_path / n for n in ("p.csv", "s.csv", "r.csv", "n.csv")]
    n_ok, n_rej, _ = write_tables(
        [], cfg=cfg, loop_files=[], peak_to_peak=outs[0], summary=outs[1], rejected=outs[2],
        plan_out=outs[3], refused=scan.refused,
    )  # fmt: skip
    assert (n_ok, n_rej) == (0, 7)
    text = outs[2].read_text()
    assert "dangling.csv" in text and "a directory" in text and "root:" not in text


def test_reader_refuses_a_device_without_reading():
    t0 = time.perf_counter()
    with pytest.raises(MotiveFormatError, match=r"/dev/zero: not a regular file"):
        read_motive_csv("/dev/zero")
    assert time.perf_counter() - t0 < 1.0


def test_reader_refuses_a_fifo_without_blocking(tmp_path):
    fifo = tmp_path / "p.csv"
    os.mkfifo(fifo)
    with pytest.raises(MotiveFormatError, match="not a regular file"):
        read_motive_csv(fifo)


def test_inspect_dev_zero_one_line(capsys):
    assert main(["inspect", "/dev/zero"]) == 1
    assert capsys.readouterr().err.count("\n") == 1


def test_no_content_of_a_non_take_is_quoted(tmp_path, capsys):
    path = tmp_path / "secret.csv"
    path.write_text("root:x:0:0:root:/root:/bin/bash\nsecond line\n")
    assert main(["analyze", str(path), "-o", str(tmp_path / "o.json")]) == 1
    err = capsys.readouterr().err
    assert "not a Motive CSV export" in err and "root" not in err.replace(str(tmp_path), "")


def test_analyze_creates_no_folder(tmp_path, capsys):
    take = tmp_path / "t.csv"
    take.write_text(HEADER)
    out = tmp_path / "no" / "such" / "dir" / "o.json"
    assert main(["analyze", str(take), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"the folder {out.parent} does not exist" in err
    assert not (tmp_path / "no").exists()
    assert main(["analyze", str(take), "-o", str(tmp_path / "o.json"),
                 "--track-out", str(tmp_path / "nope" / "t.parquet")]) == 1  # fmt: skip
    assert not (tmp_path / "nope").exists()


def test_directory_take_is_refused_by_the_reader(tmp_path):
    d = tmp_path / "x.csv"
    d.mkdir()
    with pytest.raises(MotiveFormatError, match="not a regular file \\(a directory\\)"):
        read_motive_csv(d)
    assert Path(d).is_dir()
