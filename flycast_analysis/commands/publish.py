"""``flycast pipeline publish-report``: put a built report where the user reads it.

The workflow's report job builds the report in ``results/report/`` (its
outputs, which Snakemake deletes when the job starts) and then runs this
step, which replaces ``reports/summary.html``, ``summary.pdf`` and
``figures/`` only with a complete new report
(:func:`flycast_analysis.run.publish_report`).
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    """Add ``publish-report``."""
    p = sub.add_parser(
        "publish-report",
        help="copy a built report to reports/, each part replaced whole",
        description="Copy the built report (HTML, PDF, figures folder) into the folder the user "
        "reads; each part is copied under a temporary name and renamed onto the old one (the "
        "HTML last), so that a killed run leaves the last complete report.",
    )
    p.add_argument("--html", required=True, metavar="HTML", help="the built summary.html")
    p.add_argument("--pdf", required=True, metavar="PDF", help="the built summary.pdf")
    p.add_argument("--figures-dir", metavar="DIR", help="the built figures folder")
    p.add_argument(
        "--to", default="reports", metavar="DIR", help="the folder to publish to (reports)"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``flycast pipeline publish-report``; returns the exit code."""
    from ..run import publish_report

    done = publish_report(args.html, args.pdf, args.figures_dir, dest=args.to)
    print(f"flycast publish-report: published {', '.join(map(str, done))}")
    return 0
