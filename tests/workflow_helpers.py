"""Helpers of the workflow tests: a copy of the project and a snakemake run in it.

Shared by tests/test_workflow.py and tests/test_workflow_reliability.py.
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


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()
