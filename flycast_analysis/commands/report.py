"""``flycast tables`` (the result tables) and ``flycast report`` (HTML + PDF summary)."""

from __future__ import annotations

import argparse
from typing import Any

from ..config import load_config


def register(sub: Any) -> None:
    """Add ``tables`` and ``report``."""
    t = sub.add_parser(
        "tables",
        help="the result tables and the plan of the next takes",
        description="Build results/tables/*.csv from the takes' analyses and the loop's files: "
        "one row per take, one per cast and iteration, the rejections, and the takes to "
        "record next. The takes' cast and iteration come from their names or the sheet.",
    )
    t.add_argument("--config", help="the run's resolved config (results/config/resolved.yaml)")
    t.add_argument("--analyses", nargs="*", default=[], metavar="JSON")
    t.add_argument("--loop-files", nargs="*", default=[], metavar="CSV", help="the loop's files")
    t.add_argument("--sheet", help="trials sheet (TSV); optional (the config names it)")
    t.add_argument("--peak-to-peak", required=True, metavar="CSV")
    t.add_argument("--summary", required=True, metavar="CSV")
    t.add_argument("--rejected", required=True, metavar="CSV")
    t.add_argument("--plan", required=True, metavar="CSV", help="the takes to record next")
    t.add_argument(
        "--refused",
        nargs=2,
        action="append",
        default=[],
        metavar=("ENTRY", "REASON"),
        help="an input that is not a take (listed in the rejected table); repeatable",
    )
    t.set_defaults(func=_tables)

    r = sub.add_parser(
        "report",
        help="the summary report: one self-contained HTML file and a PDF",
        description="Render the summary report: a first page beside the paper's Table 3, the "
        "trials (Figs. 12-13 analogs, omega_n and zeta), the shaped trajectories, the studies "
        "(Table 2, Figs. 6-10, robustness), and a methods/provenance appendix.",
    )
    r.add_argument("--config", help="YAML config over the package defaults")
    r.add_argument("--sheet", help="trials sheet (TSV); optional")
    r.add_argument("--analyses", nargs="*", default=[], metavar="JSON")
    r.add_argument("--tracks", nargs="*", default=[], metavar="PARQUET")
    r.add_argument("--trajectories", nargs="*", default=[], metavar="CSV")
    r.add_argument("--studies-dir", help="folder of {study}.json and {study}/*.png")
    r.add_argument("--studies", nargs="*", default=[], metavar="NAME")
    r.add_argument("--inputs", nargs="*", default=[], metavar="CSV", help="input takes (checksums)")
    r.add_argument("--peak-to-peak", required=True, metavar="CSV")
    r.add_argument("--summary", required=True, metavar="CSV")
    r.add_argument("--rejected", required=True, metavar="CSV")
    r.add_argument("--plan", metavar="CSV", help="next_trials.csv: the takes to record next")
    r.add_argument("--snakemake-version", help="for provenance")
    r.add_argument("--html", required=True)
    r.add_argument("--pdf", required=True)
    r.add_argument(
        "--figures-dir", metavar="DIR", help="also write every figure as DIR/NN-NAME.png"
    )
    r.set_defaults(func=_report)


def _tables(args: argparse.Namespace) -> int:
    from ..report import write_tables

    n_ok, n_rej, n_next = write_tables(
        args.analyses,
        cfg=load_config(args.config),
        loop_files=args.loop_files,
        peak_to_peak=args.peak_to_peak,
        summary=args.summary,
        rejected=args.rejected,
        plan_out=args.plan,
        refused=[tuple(r) for r in args.refused],
    )
    print(f"flycast tables: {n_ok} accepted, {n_rej} rejected, {n_next} takes to record next")
    return 0


def _report(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from ..report import write_report

    cfg = load_config(args.config)
    write_report(
        html=args.html,
        pdf=args.pdf,
        cfg=cfg,
        config_file=args.config,
        analyses=args.analyses,
        tracks=args.tracks,
        trajectories=args.trajectories,
        studies_dir=args.studies_dir,
        studies=args.studies,
        inputs=args.inputs,
        peak_to_peak=args.peak_to_peak,
        summary=args.summary,
        rejected=args.rejected,
        plan=args.plan,
        sheet=args.sheet,
        snakemake_version=args.snakemake_version,
        figures_dir=args.figures_dir,
    )
    print(f"flycast report: wrote {args.html} and {args.pdf}")
    return 0
