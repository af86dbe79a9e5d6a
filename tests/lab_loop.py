"""The lab's loop run as a lab runs it: record what next_trials.csv lists, run the workflow, repeat.

:func:`run_lab_loop` drives a copy of the project with an independent lab
(:class:`lab_rig.LabRig`) in place of the rig: it runs ``snakemake --cores 2``
on an empty raw folder (the first plan asks for iteration 0's takes), plays
every file the plan lists on the lab's rod and saves each take under the name
the plan gives, and runs again, until the takes of iteration ``last`` are
recorded. It returns what the lab measured on its own tip, per iteration, and
what the report said.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from lab_rig import LabRig

REPO = Path(__file__).resolve().parents[1]
#: What a copy of the project needs to run the workflow.
PROJECT_FILES = ("Snakefile", "workflow", "config", "profiles")


def copy_project(dest: Path, config: dict[str, Any] | None = None) -> Path:
    """A copy of the project's workflow in ``dest`` (empty raw folder), ``config`` merged in."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in PROJECT_FILES:
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, dest / name, dirs_exist_ok=True)
        else:
            shutil.copy2(src, dest / name)
    (dest / "data" / "raw").mkdir(parents=True, exist_ok=True)
    cfg_path = dest / "config" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text()) or {}
    for section, values in (config or {}).items():
        if isinstance(values, dict):
            cfg.setdefault(section, {}).update(values)
        else:
            cfg[section] = values
    cfg_path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    tsv = dest / "config" / "trials.tsv"
    if tsv.exists():
        tsv.unlink()
    return dest


def snakemake(
    project: Path, *args: str, timeout: float = 900.0
) -> subprocess.CompletedProcess[str]:
    """``snakemake --cores 2`` in ``project`` with this interpreter's environment."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "--cores", "2", *args],
        cwd=project, env=env, capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@dataclass
class LabLoop:
    """What a lab loop run measured.

    Attributes
    ----------
    true_p2p : dict
        Per (cast, iteration): the lab's own tip peak-to-peak of each repeat [m].
    takes : list of str
        Every take recorded, in order.
    runs : int
        Workflow runs.
    summary : list of dict
        The last run's ``peak_to_peak_summary.csv`` rows.
    sims : dict
        Per take name, the lab's simulation of it.
    """

    true_p2p: dict[tuple[str, int], list[float]] = field(default_factory=dict)
    takes: list[str] = field(default_factory=list)
    runs: int = 0
    summary: list[dict[str, str]] = field(default_factory=list)
    sims: dict[str, Any] = field(default_factory=dict)
    purposes: dict[str, tuple[str, int, str, str]] = field(default_factory=dict)

    def reduction_pct(self, cast: str, k: int) -> float:
        """100 (1 - mean p2p of iteration k / mean p2p of iteration 0), from the lab's tip [%]."""
        p0 = self.true_p2p[(cast, 0)]
        pk = self.true_p2p[(cast, k)]
        return 100.0 * (1.0 - (sum(pk) / len(pk)) / (sum(p0) / len(p0)))

    def report_reduction_pct(self, cast: str, k: int) -> float:
        for row in self.summary:
            if row["cast"] == cast and int(row["iteration"]) == k and row["reduction_pct"]:
                return float(row["reduction_pct"])
        return float("nan")


def run_lab_loop(
    project: Path,
    rig: LabRig,
    *,
    last: int = 3,
    max_runs: int = 12,
    extra_args: tuple[str, ...] = (),
) -> LabLoop:
    """Run the loop in ``project`` (:func:`copy_project`) until iteration ``last``'s takes exist."""
    out = LabLoop()
    raw = project / "data" / "raw"
    for _ in range(max_runs):
        res = snakemake(project, *extra_args)
        out.runs += 1
        if res.returncode != 0:
            raise RuntimeError(f"snakemake failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
        plan = read_csv(project / "results" / "tables" / "next_trials.csv")
        out.summary = read_csv(project / "results" / "tables" / "peak_to_peak_summary.csv")
        todo = [r for r in plan if int(r["iteration"]) <= last]
        if not todo:
            break
        for row in todo:
            name = row["take"]
            sim = rig.record(project / row["trajectory"], raw / f"{name}.csv", name)
            out.takes.append(name)
            out.sims[name] = sim
            out.purposes[name] = (
                row["cast"],
                int(row["iteration"]),
                row["purpose"],
                row["trajectory"],
            )
            if row["purpose"] == "repeat":
                key = (row["cast"], int(row["iteration"]))
                out.true_p2p.setdefault(key, []).append(rig.peak_to_peak(sim))
    return out


def loop_json(loop: LabLoop) -> dict[str, Any]:
    """A JSON-able summary of a lab loop run."""
    casts = sorted({c for c, _ in loop.true_p2p})
    return {
        "takes": len(loop.takes),
        "runs": loop.runs,
        "reduction_pct": {
            c: {
                str(k): loop.reduction_pct(c, k)
                for (cc, k) in sorted(loop.true_p2p)
                if cc == c and k > 0
            }
            for c in casts
        },
        "report_reduction_pct": {
            c: {
                str(k): loop.report_reduction_pct(c, k)
                for (cc, k) in sorted(loop.true_p2p)
                if cc == c and k > 0
            }
            for c in casts
        },
        "true_p2p_m": {f"{c}/{k}": v for (c, k), v in sorted(loop.true_p2p.items())},
    }


if __name__ == "__main__":  # a quick run by hand: python tests/lab_loop.py KIND CAST DIR
    from lab_rig import hidden_rod

    kind, cast, where = sys.argv[1], sys.argv[2], Path(sys.argv[3])
    proj = copy_project(
        where,
        {
            "workflow": {
                "casts": [cast],
                "studies": False,
                "synthetic": {"enabled_when_no_raw": False},
            }
        },
    )
    targets = tuple(sys.argv[4:])  # e.g. results/tables/next_trials.csv (no report)
    result = run_lab_loop(proj, LabRig(hidden_rod(kind), seed=1), extra_args=targets)
    print(json.dumps(loop_json(result), indent=1))
