"""Settings that would run silently wrong stop the run before any job, in one clear line.

* ``workflow.trials_sheet`` set to a file that does not exist (a typo; the
  default path may be missing: no sheet);
* ``workflow.trials_sheet`` set to a file that is not a sheet (``/etc/shadow``):
  never opened, so no byte of it reaches the message;
* a sheet naming a file the workflow writes (``results/...``) as the lab's
  commanded cast of iteration 0: not a Snakemake CyclicGraphException.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest
from workflow_helpers import (
    SMALL,
    copy_repo,
    snakemake,
)

pytestmark = pytest.mark.workflow


def _stopped(proc: subprocess.CompletedProcess) -> str:
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out[-3000:]
    assert "Job stats" not in out and "Traceback" not in out, out[-3000:]
    return out


def test_a_typo_in_the_sheet_path_stops(tmp_path):
    ws = copy_repo(tmp_path / "ws", SMALL)
    proc = snakemake(
        ws, "-n", "--config", 'workflow={"trials_sheet": "config/trails.tsv"}', check=False
    )
    out = _stopped(proc)
    assert "workflow.trials_sheet: 'config/trails.tsv' does not exist" in out


def test_the_default_sheet_may_be_missing(tmp_path):
    ws = copy_repo(tmp_path / "ws", SMALL)
    (ws / "config" / "trials.tsv").unlink()
    snakemake(ws, "-n")


@pytest.mark.skipif(not os.access("/etc/shadow", os.R_OK), reason="/etc/shadow not readable")
def test_etc_shadow_is_not_printed(tmp_path):
    ws = copy_repo(tmp_path / "ws", SMALL)
    proc = snakemake(ws, "-n", "--config", 'workflow={"trials_sheet": "/etc/shadow"}', check=False)
    out = _stopped(proc)
    assert "/etc/shadow: not read: a trials sheet is a tab-separated file named *.tsv" in out
    for line in Path("/etc/shadow").read_text().splitlines():
        fields = line.split(":")
        assert line not in out
        for secret in fields[1:2]:  # the password hash (or its "*", "!" marker)
            if len(secret) > 2:
                assert secret not in out


def test_a_sheet_like_file_with_secret_content_is_not_printed(tmp_path):
    ws = copy_repo(tmp_path / "ws", SMALL)
    secret = tmp_path / "secret.tsv"
    secret.write_text("hunter2:$6$SALT$VERYSECRET\tother:$1$x\n")
    proc = snakemake(ws, "-n", "--config", f'workflow={{"trials_sheet": "{secret}"}}', check=False)
    out = _stopped(proc)
    assert "unknown column 1 (not a column name)" in out
    assert "VERYSECRET" not in out and "hunter2" not in out


@pytest.mark.parametrize(
    "base",
    ["results/trajectories/forward_iter0.csv", "results/trajectories/forward_iter1.csv"],
    ids=["iteration-0", "iteration-1"],
)
def test_a_loop_output_as_the_commanded_cast_is_a_clear_error(tmp_path, base):
    ws = copy_repo(tmp_path / "ws", SMALL)
    takes = ("forward_iter0_1", "forward_iter0_probe_slow", "forward_iter0_probe_fast")
    for t in takes:
        (ws / "data" / "raw" / f"{t}.csv").write_text(t)
    (ws / "config" / "trials.tsv").write_text(
        "trial\ttrajectory\n" + "".join(f"{t}\t{base}\n" for t in takes)
    )
    out = _stopped(snakemake(ws, "-n", check=False))
    assert "Cyclic" not in out
    assert re.search(
        r"config/trials\.tsv: take 'forward_iter0_1', column 'trajectory': iteration 0 plays "
        r"the lab's own commanded cast, a file the workflow does not write; got "
        + re.escape(repr(base)),
        out,
    ), out[-2000:]
