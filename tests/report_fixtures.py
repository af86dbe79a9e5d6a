"""Fabricated workflow results for the report tests: a loop of two casts, every study.

The layout is the workflow's (``data/raw``, ``results/{analysis,tracks,
trajectories,tables}``) under a temp folder, and the tables are made by the
package's own ``write_tables`` over a :class:`~flycast_analysis.run.RunPlan`
of the raw folder, so they have the workflow's formats:

* ``forward``: iterations 0, 1, 2 measured (two repeats and the two probes
  each), the best is iteration 2, and iteration 3's file is designed: the
  takes to record next are its four;
* ``back``: iterations 0 and 1 measured, but iteration 1's fast probe was
  rejected by the analysis, so the twin's step to iteration 2 was refused
  (its sidecar says why) and the take to record next replaces that probe.

Iteration 0's files are written by ``flycast shape --iteration 0``; the
designed ones by the package's trajectory writer (a smooth wrist bump after
the RSP, so the files pass the checks), with twin sidecars of the loop's
shape. The study JSONs follow the schemas ``flycast study NAME`` writes (only
the keys the report's views read). Figures are small matplotlib PNGs, so the
whole set builds in a few seconds.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.io import JointLimits, write_trajectory_csv
from flycast_analysis.iteration import (
    PROBES,
    probe_scale,
    read_iteration_file,
    time_scaled,
    write_refused,
)
from flycast_analysis.report import write_tables

MARKERS = ("Rod:J0", "Rod:J1", "Rod:J2", "Rod:J3", "Rod:J4", "Rod:Tip")
#: Peak-to-peak of each fabricated take [m] (repeats, then the probes).
VALUES: dict[str, float] = {
    "forward_iter0_1": 2.61,
    "forward_iter0_2": 2.64,
    "forward_iter0_probe_slow": 2.45,
    "forward_iter0_probe_fast": 2.74,
    "forward_iter1_1": 0.150,
    "forward_iter1_2": 0.146,
    "forward_iter1_probe_slow": 0.21,
    "forward_iter1_probe_fast": 0.33,
    "forward_iter2_1": 0.0521,
    "forward_iter2_2": 0.0493,
    "forward_iter2_probe_slow": 0.12,
    "forward_iter2_probe_fast": 0.19,
    "back_iter0_1": 2.52,
    "back_iter0_2": 2.55,
    "back_iter0_probe_slow": 2.40,
    "back_iter0_probe_fast": 2.66,
    "back_iter1_1": 0.10,
    "back_iter1_2": 0.08,
    "back_iter1_probe_slow": 0.15,
}
#: The take the analysis rejected (its error has markup, to test the escaping).
REJECTED_TAKE = "back_iter1_probe_fast"
REJECTED_ERROR = f"flycast analyze: error: {REJECTED_TAKE}.csv: line 1: not a Motive CSV <export>"
#: The take whose model was not identified (its zeta is empty in the table).
UNIDENTIFIED_TAKE = "forward_iter2_1"
#: Why the back cast's step to iteration 2 was refused (its sidecar's reason).
REFUSED_REASON = (
    "iteration 1 has no accepted probe_fast take: the twin update needs one "
    "(next_trials.csv lists it)"
)
#: The correction interval of the fabricated designed files: from t_s, for T [s].
TWIN_T_S, TWIN_T = 0.6, 0.2
#: The twin's calibration block of the fabricated sidecars.
CALIBRATION: dict[str, Any] = {
    "stiffness_scale": [1.0144, 1.0110, 1.0122, 1.0002],
    "damping_scale": 1.0283,
    "rms_m": 0.0429,
    "rms_start_m": 0.0690,
    "n_tracks": 4,
    "evaluations": 57,
}
ROBUSTNESS: dict[str, Any] = {
    "omega_error_pct": [-20.0, -10.0, 0.0, 10.0, 20.0],
    "methods": {
        "twin_n": {
            "peak_to_peak_m": [1.2, 0.61, 0.44, 0.58, 1.1],
            "reduction": [0.65, 0.82, 0.87, 0.83, 0.68],
        },
        "zv": {
            "peak_to_peak_m": [1.5, 0.9, 0.52, 0.8, 1.4],
            "reduction": [0.56, 0.74, 0.85, 0.77, 0.59],
        },
    },
    "cast_cost": {
        "twin_n": {
            "tip_speed_at_rsp_m_s": 21.3,
            "rsp_time_s": 0.589,
            "added_duration_s": 0.55,
            "peak_wrist_rate_rad_s": 7.9,
            "peak_wrist_acc_rad_s2": 140.0,
        },
        "zv": {
            "tip_speed_at_rsp_m_s": 20.1,
            "rsp_time_s": 0.601,
            "added_duration_s": 0.27,
            "peak_wrist_rate_rad_s": 7.2,
            "peak_wrist_acc_rad_s2": 95.0,
        },
    },
    "settings": {"n": 3},
}


#: The arm stop of the commanded cast's takes and of the shaped ones [s]: a shaped
#: file's correction ends later (the twin's T after the RSP).
ARM_STOP_S = {0: 0.8, 1: 1.72}


def fake_track(amplitude_m: float, t_stop_s: float = 0.8) -> pd.DataFrame:
    """A straight rod swung up about the wrist, then a damped tip oscillation.

    A shaped take (``t_stop_s`` past 0.8 s) also swings by 0.3 m while its
    correction works, before its window (the report shades the window).
    """
    t = np.arange(0, 3.0, 1 / 120)
    angle = np.radians(95 + 35 * np.clip(t / 0.8, 0, 1))
    cols = {"t": t}
    s = np.linspace(0, 2.658, len(MARKERS))
    osc = amplitude_m * np.exp(-0.2 * (t - 0.5)) * np.sin(2 * np.pi * 1.8 * t) * (t > 0.5)
    if t_stop_s > 0.8:
        during = (t > 0.6) & (t < t_stop_s)
        osc = osc + 0.3 * np.sin(np.pi * (t - 0.6) / (t_stop_s - 0.6)) * during
    for name, si in zip(MARKERS, s, strict=True):
        frac = si / s[-1]
        cols[f"m_{name}_x"] = 0.3 + si * np.cos(angle) + frac**2 * osc * np.sin(angle)
        cols[f"m_{name}_y"] = 1.0 + si * np.sin(angle) - frac**2 * osc * np.cos(angle)
    cols["m_Arm:Elbow_x"] = np.full_like(t, 0.1)
    cols["m_Arm:Elbow_y"] = np.full_like(t, 0.8)
    cols["tip_x"], cols["tip_y"] = cols["m_Rod:Tip_x"], cols["m_Rod:Tip_y"]
    return pd.DataFrame(cols)


def analysis(trial: str, p2p: float, wn: float = 11.3, zeta: float = 0.0105) -> dict[str, Any]:
    """An analysis JSON with the keys the report reads (the pipeline's field names)."""
    k = int(trial.split("_iter")[1].split("_")[0]) if "_iter" in trial else 0
    rec: dict[str, Any] = {
        "trial": trial,
        "peak_to_peak_m": p2p,
        "f_d_hz": wn / (2 * math.pi),
        "f_n_hz": wn / (2 * math.pi),
        "omega_n_rad_s": wn,
        "zeta": 0.036 if k else zeta,
        "rsp_time_s": 0.6,
        "L2_m": 2.54,
        "arm_stop_time_s": ARM_STOP_S[min(k, 1)],
        "window_s": 1.2,
        "stderr": {"omega_n_rad_s": 0.012, "zeta": 0.0008},
        "peak_to_peak_from_rsp_m": p2p,
        "tip_marker": "Rod:Tip",
        "handle": "Rod:J0-Rod:J1",
        "identification_error": None,
        "warnings": ["tip occluded for 3 frames"] if trial == "back_iter0_2" else [],
    }
    if trial == UNIDENTIFIED_TAKE:
        rec.update(f_d_hz=None, f_n_hz=None, omega_n_rad_s=None, zeta=None, stderr={})
        rec["identification_error"] = "the swing after the arm stop is 0.4 cycles: too short to fit"
    return rec


def _png(title: str) -> bytes:
    fig = Figure(figsize=(4, 3))
    ax = fig.add_subplot()
    ax.plot([0, 1, 2], [2, 0.5, 1])
    ax.set_title(title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=60)
    return buf.getvalue()


def _study(root: Path, name: str, obj: dict[str, Any], figure: str) -> None:
    (root / name).mkdir(parents=True)
    settings = {"dt_s": 0.001, **obj.get("settings", {})}
    (root / f"{name}.json").write_text(json.dumps({**obj, "settings": settings}))
    (root / name / f"{name}_{figure}.png").write_bytes(_png(f"{name} {figure}"))


def write_studies(root: Path) -> list[str]:
    """Every study of the default workflow plus robustness, in study JSON form."""
    _study(
        root,
        "fig6",
        {
            "fit": {"f_d_hz": 1.882, "zeta": 0.0498, "L2_m": 2.193},
            "lag_sim_m": [0.0, 1.8, -1.9, 1.2],
            "rmse_free_m": 0.499,
            "rmse_full_m": 0.463,
        },
        "fig6",
    )
    _study(
        root,
        "iterations",
        {
            "n_max": [0, 1, 2, 3, 4, 5],
            "peak_to_peak_m": [3.434, 1.659, 0.862, 0.443, 0.471, 0.483],
            "paper_peak_to_peak_m": [2.804, 1.289, 0.785, 0.47, 0.542, 0.629],
            "f_d_hz": [1.88, 1.75, 1.97, 1.97, 1.95, 1.95],
            "zeta": [0.050, 0.155, 0.156, 0.212, 0.213, 0.201],
            "best_n_max": 3,
            "reduction_at_best": 1 - 0.443 / 3.434,
            "peak_to_peak_reading": "arm_stop",
        },
        "fig7_tip_paths",
    )
    _study(
        root,
        "sweep",
        {
            "best": {"gamma_in": 0.7, "beta": 0.486, "peak_to_peak_m": 0.442, "reduction": 0.871},
            "gamma_in": [0.2, 0.7, 1.2],
            "beta": [0.1, 0.486, 1.0],
            "cases": 9,
            "failed_cases": 2,
            "n_max": 3,
            "nominal_peak_to_peak_m": 3.434,
        },
        "fig8",
    )
    _study(
        root,
        "terminal-angle",
        {
            "theta_w_scale_deg": [60.0, 70.0, 80.0],
            "theta_w_end_deg": [60.0, 70.0, 80.0],
            "theta_w_new_deg": [54.9, None, 72.9],
            "slope": 1.0797,
            "paper_slope": 1.261,
            "n_max": 3,
            "failures": [None, "iteration 2: damping ratio out of [0, 1)", None],
        },
        "fig9",
    )
    _study(
        root,
        "rebound",
        {
            "n_max": 3,
            "rebound": True,
            "rebound_nominal": False,
            "rsp_time_s": 0.589,
            "shaped": {
                "rebound": True,
                "omega_min_rad_s": 2.571,
                "t_min_s": 0.624,
                "rise_rad_s": 0.632,
                "threshold_rad_s": 0.25,
            },
            "peak_to_peak": {"nominal_m": 3.434, "shaped_m": 0.443},
        },
        "fig10",
    )
    _study(root, "robustness", ROBUSTNESS, "sensitivity")
    return ["fig6", "iterations", "sweep", "terminal-angle", "rebound", "robustness"]


def loop_record(cast: str, k: int, verdicts: list[dict[str, Any]]) -> dict[str, Any]:
    """The ``loop`` block of iteration k's sidecar (k >= 1), as the twin update writes it."""
    return {
        "update": "twin",
        "iteration": k,
        "kind": "design",
        "base_iteration": k - 1,
        "step_fraction": 1.0,
        "why": f"designed from iteration {k - 1} (the best so far)",
        "verdicts": verdicts,
        "peak_correction_deg": 70.2 + 10 * (k - 1),
        "peak_correction_rate_deg_s": 357.2,
        "coefficients_rad": [0.1 * k] * 9,
        "twin": {
            "calibration": CALIBRATION,
            "t_s": TWIN_T_S,
            "T_s": TWIN_T,
            "degree": 8,
            "handle_angle_rad": 2.2689,
            "twin_first_mode_hz": 1.7908,
            "model_first_mode_hz": 1.7796,
        },
        "design": {
            "cost_m": 0.0172,
            "evaluations": 310 if k == 1 else 110,
            "cut_to": 1.0,
            "binding_bound": None,
            "binding_at_s": None,
            "offsets": {}
            if k == 1
            else {
                purpose: {
                    "takes": [f"{cast}_iter{k - 1}_{purpose}"],
                    "measured_rms_m": 0.0204 + 0.01 * i,
                    "twin_rms_m": 0.0206 + 0.01 * i,
                }
                for i, purpose in enumerate(("repeat", *PROBES))
            },
        },
        "takes_used": {},
        "takes_excluded": {},
    }


def _verdicts(cast: str, upto: int) -> list[dict[str, Any]]:
    """The verdicts of iterations 0 ... upto - 1 as a sidecar stores them."""
    out = []
    p0 = math.nan
    for j in range(upto):
        vals = [VALUES[f"{cast}_iter{j}_{i}"] for i in (1, 2)]
        mean = sum(vals) / 2
        p0 = mean if j == 0 else p0
        out.append(
            {
                "iteration": j,
                "status": "nominal" if j == 0 else "accepted",
                "mean_m": mean,
                "sd_m": abs(vals[0] - vals[1]) / math.sqrt(2),
                "n": 2,
                "reduction_pct": 100 * (1 - mean / p0),
                "points_above_best": 0.0,
                "why": "",
            }
        )
    return out


def write_loop_files(root: Path, cast: str, designed: int, refused_at: int | None) -> list[Path]:
    """Iteration 0 by ``flycast shape``, then iterations 1 ... designed, probes included.

    A designed file is iteration 0's with a smooth wrist bump of 0.02 k rad over
    [t_s, t_s + T] (zero rate and acceleration at both ends, so it passes the
    trajectory checks); ``refused_at``: that iteration's step is refused (its
    outputs are the refusal's).
    """
    folder = root / "results" / "trajectories"
    main0 = folder / f"{cast}_iter0.csv"
    assert main(["shape", "--cast", cast, "--iteration", "0", "-o", str(main0)]) == 0
    traj0, _ = read_iteration_file(main0)
    files = [main0, *(folder / f"{cast}_iter0_{p}.csv" for p in PROBES)]
    t_s, T = TWIN_T_S, TWIN_T
    dt = float(traj0.t[1] - traj0.t[0])
    t, q, qd, qdd = traj0.t, traj0.q, traj0.qd, traj0.qdd
    limits = JointLimits.from_config(load_config()["limits"])
    tau = np.clip((t - t_s) / T, 0, 1)
    bump = 64 * tau**3 * (1 - tau) ** 3
    bump_d = 64 * (3 * tau**2 * (1 - tau) ** 3 - 3 * tau**3 * (1 - tau) ** 2) / T
    bump_dd = (
        64
        * (6 * tau * (1 - tau) ** 3 - 18 * tau**2 * (1 - tau) ** 2 + 6 * tau**3 * (1 - tau))
        / T**2
    )
    for k in range(1, designed + 1):
        path = folder / f"{cast}_iter{k}.csv"
        prov = {
            "kind": "flycast.robot_trajectory",
            "cast": cast,
            "iteration": k,
            "update": "twin",
            "package_version": "0.1.0",
            "config_hash": "fe147f1c9cf6e642",
            "angle_reading": "absolute",
        }
        files += [path, *(folder / f"{cast}_iter{k}_{p}.csv" for p in PROBES)]
        if k == refused_at:
            write_refused(path, REFUSED_REASON, probes=PROBES, provenance=prov)
            break
        a = 0.02 * k
        qk, qdk, qddk = q.copy(), qd.copy(), qdd.copy()
        qk[:, 2] += a * bump
        qdk[:, 2] += a * bump_d
        qddk[:, 2] += a * bump_dd
        side = {**prov, "purpose": "repeat", "status": "ok"}
        side["loop"] = loop_record(cast, k, _verdicts(cast, k))
        write_trajectory_csv(path, t, qk, qdk, qddk, side, limits)
        main_k, _ = read_iteration_file(path)
        for purpose in PROBES:
            c = probe_scale(purpose, 0.1)
            pr = time_scaled(main_k, c, dt)
            write_trajectory_csv(
                folder / f"{cast}_iter{k}_{purpose}.csv",
                pr.t, pr.q, pr.qd, pr.qdd,
                {**prov, "purpose": purpose, "status": "ok", "probe_of": path.name,
                 "time_scale": c},
                limits,
            )  # fmt: skip
    return files


def make_results(tmp_path: Path, *, flag_columns: bool = False) -> dict[str, Any]:
    """Write the fabricated results under ``tmp_path``; return the kwargs of build_content."""
    raw = tmp_path / "data" / "raw"
    ana, trk = tmp_path / "results" / "analysis", tmp_path / "results" / "tracks"
    for d in (raw, ana, trk, tmp_path / "results" / "trajectories"):
        d.mkdir(parents=True)
    for trial, p2p in [*VALUES.items(), (REJECTED_TAKE, 0.0)]:
        # each its own content: two names of one content count as one take
        (raw / f"{trial}.csv").write_bytes(f"Format Version,1.25,Take Name,{trial}\n".encode())
        k = int(trial.split("_iter")[1].split("_")[0])
        if trial == REJECTED_TAKE:
            rec: dict[str, Any] = {"trial": trial, "status": "rejected", "error": REJECTED_ERROR}
            (ana / f"{trial}.json").write_text(json.dumps(rec))
            pd.DataFrame({"t": []}).to_parquet(trk / f"{trial}.parquet")
            continue
        (ana / f"{trial}.json").write_text(json.dumps(analysis(trial, p2p)))
        fake_track(p2p / 100 if k else p2p / 10, ARM_STOP_S[min(k, 1)]).to_parquet(
            trk / f"{trial}.parquet"
        )
    cfg = load_config()
    cfg["workflow"] = {
        **cfg["workflow"],
        "raw_dir": str(raw),
        "trials_sheet": str(tmp_path / "config" / "trials.tsv"),
    }
    with contextlib.chdir(tmp_path):  # the loop's files are project-relative
        trajs = write_loop_files(tmp_path, "forward", 3, None)
        trajs += write_loop_files(tmp_path, "back", 2, 2)
        tables = {
            k: tmp_path / "results" / "tables" / f"{k}.csv"
            for k in ("peak_to_peak", "peak_to_peak_summary", "rejected", "next_trials")
        }
        tables["peak_to_peak"].parent.mkdir(parents=True)
        write_tables(
            sorted(ana.glob("*.json")),
            cfg=cfg,
            loop_files=[p.relative_to(tmp_path) for p in trajs],
            peak_to_peak=tables["peak_to_peak"],
            summary=tables["peak_to_peak_summary"],
            rejected=tables["rejected"],
            plan_out=tables["next_trials"],
        )
    if flag_columns:
        # The tables with a `warning`/`flag` column, as a later tables step may write them.
        rej = tables["rejected"].read_text().splitlines()
        tables["rejected"].write_text(
            rej[0] + ",warning\n" + "".join(f"{line},tip marker guessed\n" for line in rej[1:])
        )
        peak = pd.read_csv(tables["peak_to_peak"], keep_default_na=False)
        peak["flag"] = ["tip = farthest marker" if t == "back_iter1_2" else "" for t in peak.trial]
        peak.to_csv(tables["peak_to_peak"], index=False)
    studies = tmp_path / "results" / "studies"
    names = write_studies(studies)
    return dict(
        cfg=cfg,
        config_file=None,
        analyses=sorted(ana.glob("*.json")),
        tracks=sorted(trk.glob("*.parquet")),
        trajectories=trajs,
        studies_dir=studies,
        studies=names,
        inputs=sorted(raw.glob("*.csv")),
        peak_to_peak=tables["peak_to_peak"],
        summary=tables["peak_to_peak_summary"],
        rejected=tables["rejected"],
        plan=tables["next_trials"],
        snakemake_version="9.27.1",
    )


def reject_study(studies: Path, name: str, tmp_path: Path) -> None:
    """A failed study, as the workflow records it (``flycast study NAME --record-failure``).

    The study fails on a config the check refuses (``shaping.beta: 5``).
    """
    bad = tmp_path / "bad.yaml"
    bad.write_text("shaping: {beta: 5}\n")
    args = ["study", name, "--record-failure", "--quiet", "--config", str(bad)]
    assert main([*args, "-o", str(studies / f"{name}.json")]) == 0


def assert_rows_equal_summary(rows: Any, summ: Any) -> None:
    """Every number of the first page's per-iteration rows equals the summary table's.

    ``rows``: (cast, iteration, n, mean ± sd, reduction, verdict, file) cells of
    a measured iteration; ``summ``: {(cast, iteration): row of
    peak_to_peak_summary.csv}. The mean is rounded to the sd's first one or two
    significant digits, so it agrees to half a unit of its last place.
    """
    import pytest

    for row in rows:
        ref = summ[(row[0], row[1])]
        assert int(row[2]) == int(ref["n"])
        mean_text, _, sd_text = row[3].partition(" ± ")
        last = 10.0 ** -(len(mean_text.split(".")[1]) if "." in mean_text else 0)
        assert float(mean_text) == pytest.approx(float(ref["mean_m"]), abs=0.5 * last + 1e-12)
        if sd_text:
            assert float(sd_text) == pytest.approx(float(ref["sd_m"]), abs=0.5 * last + 1e-12)
        if ref["reduction_pct"]:
            red = float(row[4].removesuffix(" %"))
            assert red == pytest.approx(float(ref["reduction_pct"]), abs=0.05)
        assert row[6] == Path(ref["trajectory"]).name
