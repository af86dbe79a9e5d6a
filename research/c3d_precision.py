"""Diagnostic: how far the analysis of a C3D take is from that of its Motive CSV twin.

Question: a float C3D stores float32 coordinates (a Motive CSV 6 decimals of
mm); how much does that move RSP, f_d, zeta and the peak-to-peak of one
simulated cast? Simulates the default forward cast once, writes it with
``export_motive_csv`` and ``export_c3d`` (same options) for each case, runs
``analyze_file`` on both and prints one JSON object: per case, the relative
difference (C3D - CSV) / CSV of each result, and the largest coordinate
difference [m] next to half a float32 step at the largest coordinate [m].

Result (2026-12-18, c3d 0.6.0, seed 7): float storage, Y- or Z-up, ":" or "_" labels,
120 or 107.527 Hz: < 7e-8 relative in RSP, f_d and peak-to-peak; zeta (~0.01)
8e-8 with 0.1 mm noise, 1.2e-6 exact at 120 Hz, 2.0e-6 exact at 107.527 Hz;
every coordinate within half a float32 step (2.4e-7 m at 4.4 m). Integer
storage (0.14 mm steps): 1e-5 in RSP, f_d and peak-to-peak, 1e-3 in zeta.

Usage: ``python research/c3d_precision.py``
"""

from __future__ import annotations

import json
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from flycast_analysis.analysis import AnalysisSettings, analyze_file
from flycast_analysis.config import load_config
from flycast_analysis.io import export_c3d, export_motive_csv, read_take
from flycast_analysis.sim import ArmParams, RodParams, cast_from_config, simulate_cast

CASES: dict[str, tuple[float, float, dict[str, Any]]] = {
    "exact": (0.0, 120.0, {}),
    "noise_0.1mm": (0.1, 120.0, {}),
    "z_up": (0.1, 120.0, {"up_axis": "Z"}),
    "underscore_labels": (0.1, 120.0, {"label_separator": "_"}),
    "rate_107.527": (0.0, 107.527, {}),
    "integer_storage": (0.1, 120.0, {"storage": "integer"}),
}


def results(res: Any) -> dict[str, float]:
    return {
        "rsp_time_s": res.rsp.t_s,
        "f_d_hz": res.fit.f_d_hz,
        "zeta": res.fit.zeta,
        "peak_to_peak_m": res.peak_to_peak.value_m,
    }


def main() -> None:
    cfg = load_config(None)
    sim = simulate_cast(
        RodParams.from_config(cfg["rod"]),
        ArmParams.from_config(cfg["arm"]),
        cast_from_config(cfg, "forward"),
        cfg["simulation"]["dt_s"],
        cfg["simulation"]["duration_s"],
    )
    frame = sim.to_frame()
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the Z-up case notes that the file's up axis is used
        for name, (noise_mm, rate_hz, options) in CASES.items():
            kw = {"noise_mm": noise_mm, "seed": 7, "rate_hz": rate_hz, "meta": sim.metadata}
            csv, c3d = Path(tmp) / f"{name}.csv", Path(tmp) / f"{name}.c3d"
            export_motive_csv(frame, csv, **kw)
            export_c3d(frame, c3d, **kw, **options)
            a = results(analyze_file(csv))
            b = results(analyze_file(c3d, settings=AnalysisSettings(up_axis="Y")))
            ta, _ = read_take(csv)
            tb, _ = read_take(c3d)
            xyz = tb.values.reshape(tb.shape[0], -1, 3)
            if (
                options.get("up_axis") == "Z"
            ):  # back to Motive's Y-up world: (x, -z, y) -> (x, y, z)
                xyz = np.stack([xyz[..., 0], xyz[..., 2], -xyz[..., 1]], axis=-1)
            top = float(np.nanmax(np.abs(ta.values)))
            out[name] = {
                "relative_difference": {k: (b[k] - a[k]) / abs(a[k]) for k in a},
                "max_coordinate_difference_m": float(
                    np.nanmax(np.abs(ta.values - xyz.reshape(ta.shape)))
                ),
                "half_float32_step_m": float(np.spacing(np.float32(top * 1000.0))) / 2000.0,
            }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
