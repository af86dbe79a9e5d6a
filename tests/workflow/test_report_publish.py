"""The last good report survives a run killed while it builds the next one.

Snakemake deletes a job's outputs when the job starts; the report job's
outputs are in ``results/report/``, and ``reports/`` (what the user reads) is
replaced by the job only once the new report is complete. The report's own
content is not under test here (tests/report/ test it): a stand-in
for ``flycast pipeline report`` writes a small report tagged by
``$FAKE_REPORT_TAG``, after ``$FAKE_REPORT_SLEEP`` seconds; every other step,
the publishing one included, is the real ``flycast``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from workflow_helpers import (
    ENV,
    FLYCAST,
    SMALL,
    SNAKEMAKE,
    copy_repo,
    snakemake,
)

pytestmark = pytest.mark.workflow


_FAKE_REPORT = """#!{python}
# flycast, except that `flycast pipeline report` writes a small tagged report
import os, sys, time
args = sys.argv[1:]
if args[:2] == ["pipeline", "report"]:
    def value(flag):
        return args[args.index(flag) + 1]
    tag = os.environ.get("FAKE_REPORT_TAG", "fake")
    print("building the report", tag, flush=True)
    time.sleep(float(os.environ.get("FAKE_REPORT_SLEEP", "0")))
    os.makedirs(value("--figures-dir"), exist_ok=True)
    for name in ("01-cast.png", "02-model.png"):
        with open(os.path.join(value("--figures-dir"), name), "w") as fh:
            fh.write(tag + " " + name)
    with open(value("--pdf"), "w") as fh:
        fh.write("%PDF " + tag)
    with open(value("--html"), "w") as fh:
        fh.write("<html>" + tag + "</html>")
    sys.exit(0)
os.execv({flycast!r}, [{flycast!r}, *args])
"""


def _published(ws: Path) -> dict[str, str]:
    root = ws / "reports"
    return {
        p.relative_to(root).as_posix(): p.read_text()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != ".snakemake_timestamp"  # Snakemake's mark of a folder output
    }


@pytest.fixture
def env(tmp_path) -> dict[str, str]:
    shim = tmp_path / "bin" / "flycast"
    shim.parent.mkdir()
    shim.write_text(_FAKE_REPORT.format(python=sys.executable, flycast=FLYCAST))
    shim.chmod(0o755)
    return {**ENV, "PATH": f"{shim.parent}{os.pathsep}{ENV['PATH']}"}


def test_a_killed_report_run_leaves_the_last_report(tmp_path, env):
    ws = copy_repo(tmp_path / "ws", SMALL)
    snakemake(ws, env={**env, "FAKE_REPORT_TAG": "one"})
    first = _published(ws)
    assert first == {
        "figures/01-cast.png": "one 01-cast.png",
        "figures/02-model.png": "one 02-model.png",
        "summary.html": "<html>one</html>",
        "summary.pdf": "%PDF one",
    }
    # the next report: killed (the whole process group, SIGKILL) while it is built
    run = subprocess.Popen(
        [SNAKEMAKE, "--cores", "2", "--forcerun", "report"],
        cwd=ws,
        env={**env, "FAKE_REPORT_TAG": "two", "FAKE_REPORT_SLEEP": "120"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    log = ws / "logs" / "report.log"
    try:
        deadline = time.monotonic() + 300
        while "building the report two" not in (log.read_text() if log.exists() else ""):
            assert run.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
        # Snakemake deleted the job's outputs when it started; the published ones stay
        assert not (ws / "results/report/summary.html").exists()
        assert _published(ws) == first
    finally:
        os.killpg(run.pid, signal.SIGKILL)
        run.wait()
    assert _published(ws) == first
    # a plain rerun completes the report and publishes it whole
    snakemake(ws, env={**env, "FAKE_REPORT_TAG": "three"})
    assert _published(ws) == {k: v.replace("one", "three") for k, v in first.items()}
    assert sorted(p.name for p in (ws / "reports").iterdir()) == [
        "figures",
        "summary.html",
        "summary.pdf",
    ]  # no temporary left
    assert (ws / "results/report/summary.html").read_text() == "<html>three</html>"
