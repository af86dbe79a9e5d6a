"""Fabricated workflow results for the report tests (two casts, every study, one bad trial).

The study JSONs follow the schemas ``flycast study NAME`` writes (only the
keys the report's views read); the robustness JSON follows the schema of
issue 9 (``omega_error_pct``, ``methods``, ``cast_cost``). Figures are small
matplotlib PNGs, so the whole set builds in a few seconds.
"""

from __future__ import annotations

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
from flycast_analysis.report import write_tables

MARKERS = ("Rod:J0", "Rod:J1", "Rod:J2", "Rod:J3", "Rod:J4", "Rod:Tip")
#: Peak-to-peak of each fabricated trial [m].
VALUES: dict[str, float] = {
    "forward_before_1": 2.61,
    "forward_before_2": 2.64,
    "forward_before_3": 2.63,
    "forward_after_1": 0.150,
    "forward_after_2": 0.146,
    "forward_after_3": 0.149,
    "back_before_1": 2.52,
    "back_before_2": 2.55,
    "back_after_1": 0.10,
    "back_after_2": 0.08,
}
ROBUSTNESS: dict[str, Any] = {
    "omega_error_pct": [-20.0, -10.0, 0.0, 10.0, 20.0],
    "methods": {
        "kkt": {
            "peak_to_peak_m": [1.2, 0.61, 0.44, 0.58, 1.1],
            "reduction": [0.65, 0.82, 0.87, 0.83, 0.68],
        },
        "zv": {
            "peak_to_peak_m": [1.5, 0.9, 0.52, 0.8, 1.4],
            "reduction": [0.56, 0.74, 0.85, 0.77, 0.59],
        },
    },
    "cast_cost": {
        "kkt": {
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
}


def fake_track(amplitude_m: float) -> pd.DataFrame:
    """A straight rod swung up about the wrist, then a damped tip oscillation."""
    t = np.arange(0, 2.0, 1 / 120)
    angle = np.radians(95 + 35 * np.clip(t / 0.8, 0, 1))
    cols = {"t": t}
    s = np.linspace(0, 2.658, len(MARKERS))
    osc = amplitude_m * np.exp(-1.5 * t) * np.sin(2 * np.pi * 3 * t) * (t > 0.5)
    for name, si in zip(MARKERS, s, strict=True):
        frac = si / s[-1]
        cols[f"m_{name}_x"] = 0.3 + si * np.cos(angle) + frac**2 * osc * np.sin(angle)
        cols[f"m_{name}_y"] = 1.0 + si * np.sin(angle) - frac**2 * osc * np.cos(angle)
    cols["m_Arm:Elbow_x"] = np.full_like(t, 0.1)
    cols["m_Arm:Elbow_y"] = np.full_like(t, 0.8)
    cols["tip_x"], cols["tip_y"] = cols["m_Rod:Tip_x"], cols["m_Rod:Tip_y"]
    return pd.DataFrame(cols)


def analysis(trial: str, p2p: float, wn: float = 11.3, zeta: float = 0.0105) -> dict[str, Any]:
    """An analysis JSON with the keys the report reads."""
    after = "_after_" in trial
    return {
        "trial": trial,
        "peak_to_peak_m": p2p,
        "f_d_hz": wn / (2 * math.pi),
        "f_n_hz": wn / (2 * math.pi),
        "omega_n_rad_s": wn,
        "zeta": 0.36 if after else zeta,
        "rsp_time_s": 0.6,
        "L2_m": 2.54,
        "arm_stop_time_s": 0.8,
        "stderr": {"omega_n_rad_s": 0.012, "zeta": 0.0008},
        "peak_to_peak_m_from_rsp": p2p,
        "warnings": ["tip occluded for 3 frames"] if trial == "back_before_2" else [],
    }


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
    (root / f"{name}.json").write_text(json.dumps({**obj, "settings": {"dt_s": 0.001}}))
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


def sidecar(cast: str, playback: bool) -> dict[str, Any]:
    """A trajectory sidecar with the keys the report reads."""
    out: dict[str, Any] = {
        "iteration": 1,
        "config_hash": "fe147f1c9cf6e642",
        "identified": {
            "omega_n_rad_s": 11.31,
            "zeta": 0.0105,
            "L2_m": 2.54,
            "delta0": 0.0378,
            "delta_dot0": -6.16,
        },
        "shaping": {"gamma_in": 0.7, "beta": 0.486, "m": 8, "terminal": "velocity"},
        "source": {"n_trials": 3, "combined_by": "mean of each parameter across trials"},
        "step": {
            "T_s": 0.5556,
            "t_s": 0.598,
            "correction": {"u_corr_peak_rad_s2": 38.6, "kkt_condition": 2.1e5, "cost": 328.0},
        },
        "trajectory": {
            "checks": "passed",
            "file": f"{cast}_iter1.csv",
            "n_rows": 81,
            "controller_rate_hz": 100.0,
            "t_end_s": 0.8,
            "csv_sha256": "ab" * 32,
        },
    }
    if playback:
        out["simulated"] = {
            "nominal_peak_to_peak_m": 2.63,
            "file_peak_to_peak_m": 0.151,
            "file_terminal": "velocity",
            "file_window_clipped": False,
        }
    return out


def make_results(tmp_path: Path, *, flag_columns: bool = False) -> dict[str, Any]:
    """Write the fabricated results under ``tmp_path``; return the kwargs of build_content."""
    ana, trk = tmp_path / "analysis", tmp_path / "tracks"
    ana.mkdir()
    trk.mkdir()
    for trial, p2p in VALUES.items():
        (ana / f"{trial}.json").write_text(json.dumps(analysis(trial, p2p)))
        fake_track(p2p / 100).to_parquet(trk / f"{trial}.parquet")
    (ana / "junk.json").write_text(
        json.dumps(
            {
                "trial": "junk",
                "status": "rejected",
                "error": "flycast analyze: error: junk.csv: line 1: not a Motive CSV <export>",
            }
        )
    )
    trajs = []
    for cast in ("forward", "back"):
        traj = tmp_path / "trajectories" / f"{cast}_iter1.csv"
        traj.parent.mkdir(exist_ok=True)
        t = np.arange(0, 0.8001, 0.01)
        sign = 1 if cast == "forward" else -1
        pd.DataFrame(
            {
                "t_s": t,
                "theta_s_rad": 0.2,
                "theta_e_rad": 1.0,
                "theta_w_rad": np.radians(95 + sign * 35 * t / 0.8),
                "omega_s_rad_s": 0.0,
                "omega_e_rad_s": 0.0,
                "omega_w_rad_s": sign * np.radians(35 / 0.8),
                "alpha_s_rad_s2": 0.0,
                "alpha_e_rad_s2": 0.0,
                "alpha_w_rad_s2": 0.0,
            }
        ).to_csv(traj, index=False)
        traj.with_suffix(".json").write_text(json.dumps(sidecar(cast, cast == "forward")))
        trajs.append(traj)
    studies = tmp_path / "studies"
    names = write_studies(studies)
    raw = tmp_path / "raw.csv"
    raw.write_bytes(b"Format Version,1.25\n")
    tables = {k: tmp_path / f"{k}.csv" for k in ("peak", "summary", "rejected")}
    write_tables(
        sorted(ana.glob("*.json")),
        sheet=None,
        peak_to_peak=tables["peak"],
        summary=tables["summary"],
        rejected=tables["rejected"],
    )
    if flag_columns:
        # The tables with a `warning`/`flag` column, as a later tables step may write them.
        rej = tables["rejected"].read_text().splitlines()
        tables["rejected"].write_text(
            rej[0] + ",warning\n" + "".join(f"{line},tip marker guessed\n" for line in rej[1:])
        )
        peak = pd.read_csv(tables["peak"])
        peak["flag"] = ["tip = farthest marker" if t == "back_after_2" else "" for t in peak.trial]
        peak.to_csv(tables["peak"], index=False)
    return dict(
        cfg=load_config(),
        config_file=None,
        analyses=sorted(ana.glob("*.json")),
        tracks=sorted(trk.glob("*.parquet")),
        trajectories=trajs,
        studies_dir=studies,
        studies=names,
        inputs=[raw],
        peak_to_peak=tables["peak"],
        summary=tables["summary"],
        rejected=tables["rejected"],
        snakemake_version="9.27.1",
    )


def reject_study(studies: Path, name: str, tmp_path: Path) -> None:
    """A failed study, as the workflow records it (``flycast reject --study``)."""
    assert (
        main(
            [
                "reject",
                "--study",
                name,
                "--log",
                str(tmp_path / "nolog"),
                "--out",
                str(studies / f"{name}.json"),
                "--out-dir",
                str(studies / name),
            ]
        )
        == 0
    )


def assert_rows_equal_summary(rows: Any, summ: Any) -> None:
    """Every number of the first page's own rows equals results/tables' summary row.

    ``rows``: (cast, source, before, after, reduction) cells; ``summ``:
    {(cast, condition): row of peak_to_peak_summary.csv}. Cells are rounded
    to 3 decimals [m] and 0.1 %, hence the tolerances.
    """
    import pytest

    from flycast_analysis.report._first_page import parse_mean_sd_cell

    for row in rows:
        for cond, cell in zip(("before", "after"), row[2:4], strict=True):
            mean, sd, n = parse_mean_sd_cell(cell)
            ref = summ[(row[0], cond)]
            assert n == int(ref["n"])
            assert mean == pytest.approx(float(ref["mean_m"]), abs=5e-4)
            assert sd == pytest.approx(float(ref["sd_m"]), abs=5e-4)
        red = float(row[4].removesuffix(" %"))
        assert red == pytest.approx(float(summ[(row[0], "after")]["reduction_pct"]), abs=0.05)
