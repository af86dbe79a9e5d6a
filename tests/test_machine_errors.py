"""A failure of the machine is not a property of the data (issue 12 item 4).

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
from test_cli_analyze import sim_like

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
    rc = main(["analyze", str(take), "--json", str(out)])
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
    rc = main(["analyze", str(take), "--json", str(tmp_path / "t.json")])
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
    rc = main(["analyze", str(path), "--json", str(tmp_path / "x.json")])
    err = capsys.readouterr().err
    assert rc == 1 and err.startswith("flycast analyze: error: ") and str(path) in err
    assert ": : " not in err  # a file name is never empty


def test_reject_refuses_a_machine_error_log(tmp_path, capsys):
    log = tmp_path / "a.log"
    out = tmp_path / "a.json"
    log.write_text(
        "flycast analyze: machine error (not a data problem): results/a.json: "
        "No space left on device\n"
    )
    rc = main(["reject", "--trial", "a", "--log", str(log), "--out", str(out)])
    assert rc == EXIT_MACHINE_ERROR and not out.exists()
    assert "not recorded" in capsys.readouterr().err
    log.write_text("flycast analyze: error: data/raw/a.csv: line 3: not a Motive export\n")
    assert main(["reject", "--trial", "a", "--log", str(log), "--out", str(out)]) == 0
    assert json.loads(out.read_text())["status"] == "rejected"


def test_is_machine_error():
    assert is_machine_error(OSError(errno.ENOSPC, "x"))
    assert is_machine_error(MemoryError())
    assert not is_machine_error(FileNotFoundError(errno.ENOENT, "x"))
    assert not is_machine_error(IsADirectoryError(errno.EISDIR, "x"))
    assert not is_machine_error(PermissionError(errno.EACCES, "x"))
