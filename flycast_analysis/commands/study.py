"""``flycast study``: the simulation studies of section 5, each writing JSON, CSV and figures.

* ``iterations``: Table 2 (peak-to-peak after n_max = 0 ... N shapings) and Fig. 7;
* ``fig6``: Fig. 6, the full model against the identified second-order model;
* ``sweep``: Fig. 8, the peak-to-peak over a gamma_in x beta grid;
* ``terminal-angle``: Fig. 9, theta_w,new against theta_w(t_end);
* ``rebound``: Fig. 10, the link angular velocities and the rebound test;
* ``robustness``: every method's reduction on rods whose first mode or damping is off;
* ``montecarlo``: the robot's design, ZVD and EI on N rods drawn from ``studies.montecarlo``;
* ``budget``: the reduction against a bound on the wrist correction.

Every study writes ``--json OUT`` last (after its CSV and figures, which go to
``--out-dir``, default the JSON's folder), so a JSON that exists means a
complete study.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..config import load_config
from ..errors import ConfigError
from ..io import atomic_open, write_text_atomic
from ._progress import progress_bar

if TYPE_CHECKING:
    from ..studies import SweepResult

#: (flag, dest, type, choices, help) of the overrides every study takes.
_SHAPING_FLAGS: tuple[tuple[str, str, type, tuple[str, ...] | None, str], ...] = (
    ("--gamma-in", "gamma_in", float, None, "input gain gamma_in [1]"),
    ("--beta", "beta", float, None, "correction gain beta [1]"),
    (
        "--interval-reading",
        "interval_reading",
        str,
        ("fixed_end", "period_multiple"),
        "how T is chosen",
    ),
    ("--period-multiple", "period_multiple", float, None, "T in damped periods (period_multiple)"),
    (
        "--terminal",
        "terminal",
        str,
        ("paper", "velocity", "velocity+acceleration"),
        "terminal rows",
    ),
)
_STUDY_FLAGS: tuple[tuple[str, str, type, tuple[str, ...] | None, str], ...] = (
    ("--sysid-method", "sysid_method", str, ("nls", "pencil", "paper", "free"), "identification"),
    ("--x0-source", "x0_source", str, ("fit", "measured"), "model state at the RSP"),
    ("--fit-start", "fit_start", str, ("rsp", "arm_stop"), "start of the identified record"),
    ("--fit-window", "fit_window_s", float, None, "identified record length [s]"),
    ("--reading", "reading", str, ("rsp", "arm_stop"), "peak-to-peak reading reported"),
)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE", help="YAML config over the defaults")
    p.add_argument("--cast", metavar="NAME", help="cast preset (default studies.cast)")
    p.add_argument(
        "-o", "--output", dest="out", required=True, metavar="OUT.json",
        help="the study's JSON result (written last)",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="also print the JSON on standard output")
    p.add_argument("--out-dir", metavar="DIR", help="CSV and figures (default: the JSON's folder)")
    p.add_argument("--quiet", action="store_true", help="no progress on standard error")
    p.add_argument(
        "--record-failure",
        action="store_true",
        help="when the study cannot run (a data or config error), write its JSON as "
        '{"status": "failed", "error": ...} and exit 0 (the workflow shows it in the report)',
    )
    for flag, dest, typ, choices, hlp in _SHAPING_FLAGS + _STUDY_FLAGS:
        p.add_argument(flag, dest=dest, type=typ, choices=choices, help=f"override: {hlp}")


def register(sub: Any) -> None:
    """Add ``study`` with its subcommands."""
    p = sub.add_parser(
        "study",
        help="simulation studies (Table 2, Figs. 6-10, robustness, budget)",
        description="The paper's simulation studies and the studies beyond it, on the bundled "
        "simulator: each writes its JSON (-o), a CSV and figures (--out-dir).",
    )
    ss = p.add_subparsers(dest="study", metavar="STUDY", required=True)

    it = ss.add_parser("iterations", help="Table 2 and Fig. 7: peak-to-peak per shaping iteration")
    _common(it)
    it.add_argument("--n-max", type=int, help="largest n_max (default studies.n_max)")
    it.set_defaults(func=_run_study, study_func=run_iterations)

    f6 = ss.add_parser("fig6", help="Fig. 6: full model vs identified second-order model")
    _common(f6)
    f6.add_argument("--iteration", type=int, default=0, help="iteration to compare (default 0)")
    f6.set_defaults(func=_run_study, study_func=run_fig6)

    sw = ss.add_parser("sweep", help="Fig. 8: peak-to-peak over a gamma_in x beta grid")
    _common(sw)
    sw.add_argument("--n-gamma", type=int, help="grid size along gamma_in")
    sw.add_argument("--n-beta", type=int, help="grid size along beta")
    sw.add_argument("--gamma-range", type=float, nargs=2, metavar=("LO", "HI"))
    sw.add_argument("--beta-range", type=float, nargs=2, metavar=("LO", "HI"))
    sw.add_argument("--n-max", type=int, help="shapings per case (default studies.sweep_n_max)")
    sw.add_argument("--workers", type=int, help="worker processes (default studies.workers)")
    split = sw.add_mutually_exclusive_group()
    split.add_argument(
        "--chunk",
        type=int,
        metavar="K",
        help="run only chunk K (0-based) of --chunks: its cases to --json, no figures",
    )
    split.add_argument(
        "--gather",
        nargs="+",
        metavar="PART.json",
        help="assemble the sweep from the --chunk JSONs (same config) instead of running it",
    )
    sw.add_argument("--chunks", type=int, metavar="N", help="number of chunks (with --chunk)")
    sw.set_defaults(func=_run_study, study_func=run_sweep)

    ta = ss.add_parser("terminal-angle", help="Fig. 9: terminal wrist angle after shaping")
    _common(ta)
    ta.add_argument("--scales-deg", type=float, nargs="+", help="theta_w,scale values [deg]")
    ta.add_argument("--n-max", type=int, help="shapings (default studies.terminal_angle_n_max)")
    ta.set_defaults(func=_run_study, study_func=run_terminal_angle)

    ro = ss.add_parser(
        "robustness", help="reduction against the rod's model error, per shaping method"
    )
    _common(ro)
    ro.add_argument("--n", type=int, default=3, help="iterations of paper_n / robust_n (3)")
    ro.set_defaults(func=_run_study, study_func=run_robustness)

    mc = ss.add_parser(
        "montecarlo",
        help="the robot's design, ZVD and EI on N rods drawn from studies.montecarlo",
    )
    _common(mc)
    mc.add_argument("--n", type=int, help="rods drawn (default studies.montecarlo.n)")
    mc.set_defaults(func=_run_study, study_func=run_montecarlo)

    bu = ss.add_parser(
        "budget", help="reduction against a bound on the wrist correction (the twin's design)"
    )
    _common(bu)
    bu.add_argument(
        "--bounds-deg",
        type=float,
        nargs="+",
        help="bounds on the correction's angle [deg] (default: none, 90, 60, 45, 30, 20, 10)",
    )
    bu.set_defaults(func=_run_study, study_func=run_budget)

    rb = ss.add_parser("rebound", help="Fig. 10: link angular velocities and the rebound")
    _common(rb)
    rb.add_argument("--n-max", type=int, help="shapings (default studies.rebound_n_max)")
    rb.set_defaults(func=_run_study, study_func=run_rebound)


# ------------------------------------------------------------- helpers
def _setup(args: argparse.Namespace) -> tuple[dict[str, Any], Any, Path, Path]:
    from ..studies import study_settings

    cfg = load_config(args.config)
    over = {dest: getattr(args, dest) for _, dest, _, _, _ in _SHAPING_FLAGS + _STUDY_FLAGS}
    st = study_settings(cfg, cast=args.cast, **over)
    out_json = Path(args.out)
    out_dir = Path(args.out_dir) if args.out_dir else out_json.parent
    return cfg, st, out_json, out_dir


def _studies_cfg(cfg: Mapping[str, Any], key: str, value: Any) -> Any:
    if value is not None:
        return value
    st = cfg.get("studies", {}) or {}
    if key not in st:
        raise ConfigError(f"studies.{key} is missing")
    return st[key]


def _clean(obj: Any) -> Any:
    """NaN/inf -> None, numpy scalars -> Python, recursively (for strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, str | bytes):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, obj: Any) -> None:
    """Strict JSON (NaN as null), atomically."""
    write_text_atomic(
        path, json.dumps(_clean(obj), indent=1, sort_keys=True, allow_nan=False) + "\n"
    )
    _LAST_JSON[0] = path


#: The JSON a study wrote last (``--json`` prints it).
_LAST_JSON: list[Path | None] = [None]


def _run_study(args: argparse.Namespace) -> int:
    """Run the chosen study; ``--record-failure`` turns its own error into a failed record."""
    from ..errors import FlycastError

    try:
        code = int(args.study_func(args))
    except FlycastError as exc:
        if not args.record_failure:
            raise
        out = Path(args.out)
        if args.out_dir:
            Path(args.out_dir).mkdir(parents=True, exist_ok=True)
        err = f"flycast study {args.study}: error: {exc}"
        write_json(out, {"study": args.study, "status": "failed", "error": err})
        print(err, file=sys.stderr)
        return 0
    if args.json and _LAST_JSON[0] is not None:
        sys.stdout.write(Path(_LAST_JSON[0]).read_text(encoding="utf-8"))
    return code


def write_csv(path: Path, columns: Mapping[str, Sequence[Any]]) -> None:
    """Columns of equal length as a CSV with a header, atomically (None/NaN as empty)."""
    names = list(columns)
    n = len(next(iter(columns.values()))) if columns else 0
    with atomic_open(path, "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(names)
        for i in range(n):
            row = []
            for c in names:
                v = columns[c][i]
                if v is None or (isinstance(v, float) and not math.isfinite(v)):
                    row.append("")
                elif isinstance(v, float):
                    row.append(f"{v:.9g}")
                else:
                    row.append(str(v))
            w.writerow(row)


def _figure(build: Callable[[], Any], base: Path) -> list[str]:
    from ..report import save_figure

    return [str(p) for p in save_figure(build(), base)]


def _read_json(path: str) -> Any:
    """A JSON file's content; a file that is not JSON is a one-line error naming it."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not JSON ({exc})") from None


def _done(out_json: Path, files: list[str]) -> int:
    print(f"{out_json}: written (with {', '.join(Path(f).name for f in files)})")
    return 0


# ------------------------------------------------------------- studies
def run_iterations(args: argparse.Namespace) -> int:
    """``flycast study iterations``: Table 2 + Fig. 7."""
    from ..report import fig7_tip_paths
    from ..studies import iterations_study

    cfg, st, out_json, out_dir = _setup(args)
    n_max = int(_studies_cfg(cfg, "n_max", args.n_max))
    study = iterations_study(st, n_max)
    d = study.to_dict()
    tb = study.table()
    stem = out_json.stem
    files = _figure(lambda: fig7_tip_paths(study), out_dir / f"{stem}_fig7_tip_paths")
    write_csv(out_dir / f"{stem}.csv", tb)
    files.append(str(out_dir / f"{stem}.csv"))
    write_json(out_json, d)
    return _done(out_json, files)


def run_fig6(args: argparse.Namespace) -> int:
    """``flycast study fig6``: the full model vs the identified second-order model."""
    from ..report import fig6_model_comparison
    from ..studies import model_comparison

    _, st, out_json, out_dir = _setup(args)
    if args.iteration < 0:
        raise ConfigError(f"--iteration must be >= 0, got {args.iteration}")
    res = st.run(args.iteration)
    cmp = model_comparison(res.records[-1], st.shaping.gamma_in)
    stem = out_json.stem
    files = _figure(lambda: fig6_model_comparison(cmp), out_dir / f"{stem}_fig6")
    write_csv(
        out_dir / f"{stem}.csv",
        {
            "t_rel_s": cmp.t_rel.tolist(),
            "lag_sim_m": cmp.lag_sim_m.tolist(),
            "model_free_m": cmp.model_free_m.tolist(),
            "model_full_m": cmp.model_full_m.tolist(),
        },
    )
    files.append(str(out_dir / f"{stem}.csv"))
    d = cmp.to_dict()
    d.update(iteration=args.iteration, settings=st.to_dict())
    write_json(out_json, d)
    return _done(out_json, files)


def run_sweep(args: argparse.Namespace) -> int:
    """``flycast study sweep``: Fig. 8, with progress on stderr."""
    cfg, st, out_json, out_dir = _setup(args)
    gammas, betas = _sweep_axes(cfg, args)
    n_max = int(_studies_cfg(cfg, "sweep_n_max", args.n_max))
    workers = int(_studies_cfg(cfg, "workers", args.workers))
    if (args.chunk is None) != (args.chunks is None):
        raise ConfigError("--chunk K and --chunks N go together")
    with progress_bar("sweep", quiet=args.quiet, unit="case") as progress:
        return _sweep(args, st, cfg, gammas, betas, n_max, workers, out_json, out_dir, progress)


def _sweep(
    args: argparse.Namespace, st: Any, cfg: Any, gammas: list[float], betas: list[float],
    n_max: int, workers: int, out_json: Path, out_dir: Path, progress: Any,
) -> int:  # fmt: skip
    from ..report import fig8_sweep
    from ..studies import sweep_study

    if args.chunk is not None:
        from ..studies import sweep_chunk

        part = sweep_chunk(
            st,
            gammas,
            betas,
            args.chunk,
            args.chunks,
            n_max=n_max,
            workers=workers,
            progress=progress,
        )
        write_json(out_json, part.to_dict())
        print(f"{out_json}: written (chunk {args.chunk} of {args.chunks}, {len(part.cases)} cases)")
        return 0
    if args.gather:
        from ..studies import SweepChunk, gather_sweep

        parts = [(p, SweepChunk.from_dict(_read_json(p), p)) for p in args.gather]
        res = gather_sweep(parts, st, gammas, betas, n_max)
    else:
        res = sweep_study(st, gammas, betas, n_max=n_max, workers=workers, progress=progress)
    stem = out_json.stem
    files = _figure(lambda: fig8_sweep(res), out_dir / f"{stem}_fig8")
    write_csv(out_dir / f"{stem}.csv", _sweep_rows(res))
    files.append(str(out_dir / f"{stem}.csv"))
    write_json(out_json, res.to_dict())
    return _done(out_json, files)


def _sweep_axes(cfg: dict[str, Any], args: argparse.Namespace) -> tuple[list[float], list[float]]:
    """The gamma_in and beta grid axes [1] from the config, the options overriding."""
    from ..studies import grid_axis

    g_lo, g_hi = _studies_cfg(cfg, "sweep_gamma_range", args.gamma_range)
    b_lo, b_hi = _studies_cfg(cfg, "sweep_beta_range", args.beta_range)
    gammas = grid_axis(
        float(g_lo),
        float(g_hi),
        _studies_cfg(cfg, "sweep_n_gamma", args.n_gamma),
        "studies.sweep_n_gamma / --gamma-range",
    )
    betas = grid_axis(
        float(b_lo),
        float(b_hi),
        _studies_cfg(cfg, "sweep_n_beta", args.n_beta),
        "studies.sweep_n_beta / --beta-range",
    )
    return gammas, betas


def _sweep_rows(res: SweepResult) -> dict[str, list[Any]]:
    """The sweep's CSV columns, one row per (gamma_in, beta) cell, failures as text."""
    rows: dict[str, list[Any]] = {
        "gamma_in": [],
        "beta": [],
        "peak_to_peak_m": [],
        "peak_to_peak_other_m": [],
        "failure": [],
    }
    for i, g in enumerate(res.gamma_in):
        for j, b in enumerate(res.beta):
            rows["gamma_in"].append(g)
            rows["beta"].append(b)
            rows["peak_to_peak_m"].append(res.peak_to_peak_m[i][j])
            rows["peak_to_peak_other_m"].append(res.peak_to_peak_other_m[i][j])
            rows["failure"].append(res.failures[i][j] or "")
    return rows


def run_terminal_angle(args: argparse.Namespace) -> int:
    """``flycast study terminal-angle``: Fig. 9."""
    from ..report import fig9_terminal_angle
    from ..studies import terminal_angle_study

    cfg, st, out_json, out_dir = _setup(args)
    scales = _studies_cfg(cfg, "terminal_angle_scales_deg", args.scales_deg)
    n_max = int(_studies_cfg(cfg, "terminal_angle_n_max", args.n_max))
    study = terminal_angle_study(st, [float(s) for s in scales], n_max)
    stem = out_json.stem
    files = _figure(lambda: fig9_terminal_angle(study), out_dir / f"{stem}_fig9")
    write_csv(
        out_dir / f"{stem}.csv",
        {
            "theta_w_scale_deg": study.theta_w_scale_deg,
            "theta_w_end_deg": study.theta_w_end_deg,
            "theta_w_new_deg": study.theta_w_new_deg,
            "failure": [f or "" for f in study.failures],
        },
    )
    files.append(str(out_dir / f"{stem}.csv"))
    write_json(out_json, study.to_dict())
    return _done(out_json, files)


def run_rebound(args: argparse.Namespace) -> int:
    """``flycast study rebound``: Fig. 10 and the rebound test."""
    from ..report import fig10_rebound
    from ..studies import rebound_study

    cfg, st, out_json, out_dir = _setup(args)
    n_max = int(_studies_cfg(cfg, "rebound_n_max", args.n_max))
    thr = float(_studies_cfg(cfg, "rebound_threshold_rad_s", None))
    study = rebound_study(st, n_max, thr)
    stem = out_json.stem
    files = _figure(lambda: fig10_rebound(study), out_dir / f"{stem}_fig10")
    write_csv(out_dir / f"{stem}.csv", {k: v.tolist() for k, v in study.columns().items()})
    files.append(str(out_dir / f"{stem}.csv"))
    write_json(out_json, study.to_dict())
    return _done(out_json, files)


def _method_settings(cfg: dict[str, Any], args: argparse.Namespace, st: Any) -> tuple[Any, ...]:
    """The study settings of the paper's iteration, the robust design's ILC and its twin."""
    from dataclasses import replace

    from ..studies import study_settings

    paper = replace(
        st, shaping=replace(st.shaping, design=replace(st.shaping.design, design="paper"))
    )
    robust_sh = study_settings(
        cfg, cast=args.cast, sysid_method="free", x0_source="measured"
    ).shaping
    robust_sh = replace(robust_sh, design=replace(robust_sh.design, design="robust"))
    # a robust update's takes record the window and a free decay past each file's end
    robust = replace(
        st, shaping=robust_sh, sysid_method="free", x0_source="measured", robust_iteration="ilc"
    )
    twin = replace(robust, robust_iteration="twin")
    return paper, robust, twin


def run_robustness(args: argparse.Namespace) -> int:
    """``flycast study robustness``: the reductions per method and rod, JSON and a figure."""
    from ..report import robustness_sensitivity
    from ..studies import robustness_study, robustness_table

    cfg, st, out_json, out_dir = _setup(args)
    paper, robust, twin = _method_settings(cfg, args, st)
    with progress_bar("robustness", quiet=args.quiet) as progress:
        study = robustness_study(paper, robust, twin, n=int(args.n), progress=progress)
    stem = out_json.stem
    out_dir.mkdir(parents=True, exist_ok=True)
    files = _figure(lambda: robustness_sensitivity(study), out_dir / f"{stem}_sensitivity")
    write_json(out_json, study.to_dict())
    print(robustness_table(study))
    return _done(out_json, files)


def run_montecarlo(args: argparse.Namespace) -> int:
    """``flycast study montecarlo``: the reductions on N drawn rods, JSON, a per-rod CSV, a CDF."""
    from ..report import montecarlo_figure
    from ..studies import GROUPS, MonteCarloSettings, montecarlo_study

    cfg, st, out_json, out_dir = _setup(args)
    if args.n is not None and args.n < 1:
        raise ConfigError(f"--n must be an integer >= 1, got {args.n}")
    mc = MonteCarloSettings.from_config(cfg["studies"]["montecarlo"], n=args.n)
    _, robust, twin = _method_settings(cfg, args, st)
    # the robot's design: the robust design iterated as studies.robust_iteration says
    robot = twin if st.robust_iteration == "twin" else robust
    workers = int(_studies_cfg(cfg, "workers", None))
    with progress_bar("montecarlo", quiet=args.quiet, unit="rod") as progress:
        study = montecarlo_study(robot, mc, workers=workers, progress=progress)
    d = study.to_dict()
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list[Any]] = {"rod": list(range(mc.n))}
    for g in GROUPS:
        rows[f"{g}_scale"] = d["per_rod"]["scales"][g]
    rows["baseline_peak_to_peak_m"] = d["per_rod"]["baseline_peak_to_peak_m"]
    for m, v in d["per_rod"]["reduction_pct"].items():
        rows[f"{m}_reduction_pct"] = v
    csv_path = out_dir / f"{out_json.stem}.csv"
    write_csv(csv_path, rows)
    files = _figure(lambda: montecarlo_figure(d), out_dir / f"{out_json.stem}_cdf")
    write_json(out_json, d)
    if not args.json:
        for m, summ in d["methods"].items():
            pct = summ.get("percentiles_pct", {})
            print(
                f"{m}: median {pct.get('p50', math.nan):.1f} %, 5th percentile "
                f"{pct.get('p5', math.nan):.1f} %, above 85 %: "
                f"{100 * summ.get('fraction_above_85_pct', math.nan):.1f} % of {summ['rods']} rods"
            )
    return _done(out_json, [str(csv_path), *files])


def run_budget(args: argparse.Namespace) -> int:
    """``flycast study budget``: reduction against the correction's bound, JSON and a figure."""
    from ..report import budget_figure
    from ..studies import BOUNDS_DEG, budget_study

    _, st, out_json, out_dir = _setup(args)
    bounds = tuple(args.bounds_deg) if args.bounds_deg else BOUNDS_DEG
    with progress_bar("budget", quiet=args.quiet, unit="bound") as progress:
        study = budget_study(st, bounds, progress=progress)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = _figure(lambda: budget_figure(study.to_dict()), out_dir / f"{out_json.stem}_budget")
    write_json(out_json, study.to_dict())
    return _done(out_json, files)
