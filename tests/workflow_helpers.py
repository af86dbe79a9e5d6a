"""Helpers of the workflow tests: a copy of the project and a snakemake run in it.

Shared by the tests that run ``snakemake`` (tests/workflow/, and the few elsewhere,
each marked ``@pytest.mark.workflow``).
"""

from __future__ import annotations

import csv
import hashlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
ENV = {**os.environ, "PATH": f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
SNAKEMAKE = shutil.which("snakemake", path=ENV["PATH"])
FLYCAST = shutil.which("flycast", path=ENV["PATH"])


def copy_repo(dest: Path, config: Path) -> Path:
    """The files a user's clone needs: Snakefile, workflow/, config/, profiles/, empty data/raw."""
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(REPO / "Snakefile", dest / "Snakefile")
    for d in ("workflow", "config", "profiles"):
        shutil.copytree(REPO / d, dest / d, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(config, dest / "config" / "config.yaml")
    (dest / "data" / "raw").mkdir(parents=True)
    (dest / "data" / "raw" / ".gitkeep").touch()
    return dest


def snakemake(
    workdir: Path, *args: str, check: bool = True, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Run snakemake in ``workdir`` with --cores 2 (``env``: else ENV); return the process."""
    assert SNAKEMAKE is not None
    proc = subprocess.run(
        [SNAKEMAKE, "--cores", "2", *args],
        cwd=workdir,
        capture_output=True,
        text=True,
        env=ENV if env is None else env,
        timeout=900,
    )
    if check and proc.returncode != 0:
        logs = "\n".join(
            f"--- {p}\n{p.read_text()[-2000:]}" for p in sorted((workdir / "logs").rglob("*.log"))
        )
        pytest.fail(
            f"snakemake {args} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}\n{logs}"
        )
    return proc


def job_counts(text: str) -> dict[str, int]:
    """The 'Job stats' table of a snakemake run or dry run, as {rule: count}."""
    m = re.search(r"Job stats:\n.*?\n-+\s+-+\n(.*?)\n\s*total\s+\d+", text, re.S)
    if m is None:
        return {}
    return {r: int(n) for r, n in re.findall(r"^(\S+)\s+(\d+)$", m.group(1), re.M)}


def grouped_job_counts(text: str) -> dict[str, int]:
    """:func:`job_counts`, the per-group rules (make_takes_N, analyze_N) summed by name."""
    out: dict[str, int] = {}
    for rule, n in job_counts(text).items():
        name = re.sub(r"_\d+$", "", rule)
        out[name] = out.get(name, 0) + n
    return out


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


#: The target of a run without the report: the tables, and so the analyses and the loop's files.
#: The small config of the workflow tests: one cast, one iteration of the simulated lab.
SMALL = REPO / ".test" / "config" / "config.yaml"
#: The takes the small config's simulated lab records: iterations 0 and 1, one
#: repeat and the twin's two probes each.
SMALL_TAKES = [f"forward_iter{k}_{p}" for k in (0, 1) for p in ("1", "probe_slow", "probe_fast")]
TABLES_TARGET = "results/tables/next_trials.csv"


def clone(src: Path, dest: Path) -> Path:
    """A copy of a run project (results, metadata, dates kept), to change on its own."""
    shutil.copytree(src, dest, symlinks=True)
    return dest


def same_size_variant(src: Path, dest: Path) -> Path:
    """A copy of the take ``src`` with other content of the same size (still a valid take).

    The last digit of every marker coordinate (column 3 on) of every data row is
    moved by one (9 becomes 0), a change of 1e-6 mm: the file's size, frames and
    times are those of ``src``; only its content (and so its SHA-256) differs.
    """
    out = []
    for line in src.read_bytes().split(b"\n"):
        body, cr = (line[:-1], b"\r") if line.endswith(b"\r") else (line, b"")
        cells = body.split(b",")
        if len(cells) > 2 and cells[0].isdigit():
            cells[2:] = [
                c[:-1] + str((int(c[-1:]) + 1) % 10).encode() if c[-1:].isdigit() else c
                for c in cells[2:]
            ]
        out.append(b",".join(cells) + cr)
    dest.write_bytes(b"\n".join(out))
    assert dest.stat().st_size == src.stat().st_size
    return dest
