"""A failure of the machine is not a property of the data.

A disk full (ENOSPC), a quota (EDQUOT), an I/O error (EIO), a read-only file
system (EROFS) while ``flycast analyze`` writes or reads must fail the step
(exit 74, one line, nothing written) and ``flycast reject`` must refuse to
record it as a rejection; a data problem (a missing file, a directory) stays a
rejection (exit 1). The OSError is injected (monkeypatch), not provoked.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os

import pytest
from synthetic_takes import sim_like

from flycast_analysis.cli import build_parser, main
from flycast_analysis.errors import EXIT_MACHINE_ERROR, is_machine_error
from flycast_analysis.io import _atomic as atomic  # patched: where write_text_atomic looks
from flycast_analysis.io import export_motive_csv

MACHINE = ["ENOSPC", "EDQUOT", "EIO", "EROFS"]


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    p = tmp_path_factory.mktemp("take") / "trial01.csv"
    export_motive_csv(sim_like(), p, arm_markers=False, yaw_deg=30.0)
    return p


def _failing_writes(monkeypatch, code: int) -> None:
    """Every atomic write fails as a full disk (or another machine error) would.

    The modules that bind ``atomic_path`` by name are imported first, so that
    none keeps the fake after the test (the CLI imports its commands lazily).
    """

    build_parser()

    @contextlib.contextmanager
    def fail(target):
        raise OSError(code, os.strerror(code), str(target))
        yield  # pragma: no cover

    monkeypatch.setattr(atomic, "atomic_path", fail)


@pytest.mark.parametrize("name", MACHINE)
def test_analyze_write_failure_is_a_machine_error(take, tmp_path, monkeypatch, capsys, name):
    code = getattr(errno, name)
    _failing_writes(monkeypatch, code)
    out = tmp_path / "t.json"
    rc = main(["analyze", str(take), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == EXIT_MACHINE_ERROR
    assert err.count("\n") == 1
    assert f"machine error (not a data problem): {out}: {os.strerror(code)}" in err
    assert not out.exists()


def test_analyze_read_failure_is_a_machine_error(take, tmp_path, monkeypatch, capsys):
    from flycast_analysis.io import _motive as motive

    def eio(path):
        raise OSError(errno.EIO, os.strerror(errno.EIO), str(path))

    monkeypatch.setattr(motive, "_read_take_bytes", eio)
    rc = main(["analyze", str(take), "-o", str(tmp_path / "t.json")])
    assert rc == EXIT_MACHINE_ERROR
    assert f"{take}: Input/output error" in capsys.readouterr().err


@pytest.mark.parametrize(
    "make",
    [lambda p: None, lambda p: p.mkdir()],
    ids=["missing", "directory"],
)
def test_data_problem_stays_a_rejection(tmp_path, capsys, make):
    path = tmp_path / "x.csv"
    make(path)
    rc = main(["analyze", str(path), "-o", str(tmp_path / "x.json")])
    err = capsys.readouterr().err
    assert rc == 1 and err.startswith("flycast analyze: error: ") and str(path) in err
    assert ": : " not in err  # a file name is never empty


def test_a_batch_fails_on_a_machine_error_and_records_nothing(take, tmp_path, monkeypatch):
    from flycast_analysis.io import _motive as motive

    def eio(path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(motive, "_read_take_bytes", eio)
    out = tmp_path / "a"
    rc = main(
        ["pipeline", "analyze-batch", str(take), "--out-dir", str(out), "--track-dir", str(out)]
    )
    assert rc == EXIT_MACHINE_ERROR
    assert not list(tmp_path.glob("a/*.json"))


def test_record_failure_records_no_machine_error(tmp_path, monkeypatch, capsys):
    import flycast_analysis.studies as studies

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "results/studies/x.png")

    monkeypatch.setattr(studies, "model_comparison", full)
    out = tmp_path / "fig6.json"
    rc = main(["study", "fig6", "--record-failure", "-o", str(out)])
    assert rc == EXIT_MACHINE_ERROR and not out.exists()
    assert "machine error" in capsys.readouterr().err


def test_record_failure_records_a_study_error(tmp_path, capsys):
    out = tmp_path / "fig6.json"
    rc = main(["study", "fig6", "--record-failure", "--cast", "nosuchcast", "-o", str(out)])
    assert rc == 0
    rec = json.loads(out.read_text())
    assert rec["status"] == "failed" and "nosuchcast" in rec["error"]


def test_is_machine_error():
    assert is_machine_error(OSError(errno.ENOSPC, "x"))
    assert is_machine_error(MemoryError())
    assert not is_machine_error(FileNotFoundError(errno.ENOENT, "x"))
    assert not is_machine_error(IsADirectoryError(errno.EISDIR, "x"))
    assert not is_machine_error(PermissionError(errno.EACCES, "x"))
