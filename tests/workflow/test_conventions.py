"""The workflow keeps Snakemake's conventions (`snakemake --lint` is clean); the repo, its licence.

The linter asks for a software environment and a log on every rule, no
mixing of rules and functions, no absolute paths; the environment file
installs this package from the repository (as the snakemake-workflows
catalog does, ``pip: [-e ../..]``), and ``common.smk`` stays a thin wrapper
over :class:`flycast_analysis.run.RunPlan`.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml
from workflow_helpers import (
    ENV,
    REPO,
    SMALL,
    copy_repo,
    snakemake,
)


@pytest.mark.workflow
@pytest.mark.parametrize("raw", [False, True], ids=["synthetic-lab", "raw-takes"])
def test_lint_is_clean(tmp_path, raw):
    """Both plans: the synthetic lab's rules, and the rules of a folder of takes."""
    ws = copy_repo(tmp_path / "ws", SMALL)
    if raw:
        for name in ("forward_iter0_1", "forward_iter0_probe_slow", "forward_iter0_probe_fast"):
            (ws / "data" / "raw" / f"{name}.csv").write_text(name)
    proc = snakemake(ws, "--lint", check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    assert "Lints for" not in out and "Congratulations" in out


def _rules(text: str) -> list[str]:
    """The body of each rule of a .smk text (from its ``rule`` line to the next one)."""
    starts = [m.start() for m in re.finditer(r"^\s*rule\b.*:\s*$", text, re.M)]
    return [text[a:b] for a, b in zip(starts, [*starts[1:], len(text)], strict=False)]


def test_every_rule_names_its_environment_and_its_log():
    for smk in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        for body in _rules(smk.read_text()):
            if "shell:" not in body:
                continue
            assert re.search(r'conda:\s*\n\s*"\.\./envs/flycast\.yaml"', body), (smk, body[:80])
            assert "log:" in body and "{log" in body, (smk, body[:80])


def test_the_environment_installs_the_package_from_the_repository():
    env_file = REPO / "workflow" / "envs" / "flycast.yaml"
    env = yaml.safe_load(env_file.read_text())
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict) and "pip" in d)
    (local,) = [p for p in pip if p.startswith("-e ")]
    # relative to the file, and to the copy Snakemake makes in .snakemake/conda/
    for where in (env_file.parent, REPO / ".snakemake" / "conda"):
        assert (where / local.split(None, 1)[1] / "pyproject.toml").resolve() == (
            REPO / "pyproject.toml"
        )
    assert any(str(d).startswith("python") for d in env["dependencies"])
    assert "pip" in env["dependencies"]


def test_common_smk_stays_thin():
    lines = (REPO / "workflow" / "rules" / "common.smk").read_text().splitlines()
    assert len(lines) <= 120


def test_licence():
    text = (REPO / "LICENSE").read_text()
    assert text.startswith("MIT License")
    assert "Copyright (c) 2026 the flycast-analysis authors" in text
    assert 'license = { text = "MIT" }' in (REPO / "pyproject.toml").read_text()


SNAKEFMT = shutil.which("snakefmt", path=ENV["PATH"])


@pytest.mark.skipif(SNAKEFMT is None, reason="snakefmt not installed")
def test_snakefmt_is_clean():
    assert SNAKEFMT is not None
    proc = subprocess.run(
        [SNAKEFMT, "--check", "Snakefile", "workflow"], cwd=REPO, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_no_rule_mixes_a_function():
    """Functions live in common.smk only (the linter's 'mixed rules and functions')."""
    for smk in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        text = smk.read_text()
        has_def = re.search(r"^def ", text, re.M) is not None
        has_rule = re.search(r"^\s*rule\b", text, re.M) is not None
        assert not (has_def and has_rule), smk
    assert Path(REPO / "Snakefile").read_text().count("\ndef ") == 0
