"""Benchmark: one twin design step of the lab's loop, CPU time (goal <= 5 s of CPU).

What ``flycast shape --iteration 1`` computes from iteration 0's takes with
``loop.update: twin`` (the package defaults): the twin's calibration to the
takes and the first design, and then what ``--iteration 2`` computes (an
update from the takes of iteration 1). The takes are played by the simulator
as the synthetic lab plays them (``loop.repeats`` repeats and the two probes
per iteration, each take's rod jittered by +-2 %), on the configured rod; the
twin starts from the model off by ``studies.twin_model_error_pct`` (a lab's
model is never exact, so the calibration has work to do). Reading the takes'
files is left out: this is the design step itself.

Each step is timed ``--repeat`` times after one warm-up (the kernels' caches);
prints one JSON object: first_step_cpu_s (calibration and design, the least
CPU time over the repeats, every thread [s]), first_step_wall_s,
update_step_cpu_s / _wall_s (iteration 2), the casts each step simulated and
their time at the batch simulator's floor (``benchmarks/_bench.py``), goal and
load average.

Usage: ``python benchmarks/bench_twin_step.py [--repeat 3] [--cast forward]``
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from typing import Any

from _bench import batch_floor_ms, cost_report, counted, load_average

from flycast_analysis.config import load_config
from flycast_analysis.errors import DataQualityWarning
from flycast_analysis.io import JointLimits
from flycast_analysis.iteration import (
    LoopContext,
    LoopSettings,
    SimulatorPlant,
    loop_step,
    make_update,
    perturbed_model,
    play_iteration,
)
from flycast_analysis.shaping import ShapingSettings, sample_trajectory
from flycast_analysis.sim import ArmParams, RodParams, cast_from_config

GOAL_CPU_S = 5.0


def lab_context(cfg: dict[str, Any], cast: str) -> LoopContext:
    """The loop's context as ``flycast shape`` builds it (the twin from a model off by
    studies.twin_model_error_pct)."""
    limits = JointLimits.from_config(cfg["limits"])
    shaping = ShapingSettings.from_config(
        cfg["shaping"],
        terminal_key="robot_terminal",
        grid_dt_s=1.0 / limits.controller_rate_hz,
        design=cfg["shaping"]["robot_design"],
    )
    rod = RodParams.from_config(cfg["rod"])
    return LoopContext(
        model=perturbed_model(rod, cfg["studies"]["twin_model_error_pct"]),
        arm=ArmParams.from_config(cfg["arm"]),
        limits=limits,
        settings=LoopSettings.from_config(cfg["loop"]),
        shaping=shaping,
        window_s=float(cfg["analysis"]["window_s"]),
        dt_s=1.0 / limits.controller_rate_hz,
        cast=cast,
    )


def timed(fn: Any) -> tuple[Any, float, float, dict[str, int]]:
    with counted() as count:
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    return out, cpu, wall, count.to_dict()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cast", default="forward")
    args = ap.parse_args()
    load0 = load_average()
    floor = batch_floor_ms()
    cfg = load_config(None)
    ctx = lab_context(cfg, args.cast)
    rod = RodParams.from_config(cfg["rod"])
    plant = SimulatorPlant(
        rod, ctx.arm, dt_s=ctx.dt_s, window_s=ctx.window_s, after_end_s=2.5,
        sysid_method="free", x0_source="measured", jitter_frac=0.02, seed=2026,
    )  # fmt: skip
    update = make_update("twin", ctx)
    start = sample_trajectory(cast_from_config(cfg, args.cast), ctx.dt_s, name=f"{args.cast}_iter0")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        it0 = play_iteration(plant, 0, start, update, ctx)
        first = [timed(lambda: loop_step([it0], update, ctx)) for _ in range(args.repeat + 1)][1:]
        design1 = first[-1][0]
        it1 = play_iteration(plant, 1, design1.trajectory, update, ctx, design1)
        later = [timed(lambda: loop_step([it0, it1], update, ctx)) for _ in range(args.repeat)]
    f_cpu = min(r[1] for r in first)
    u_cpu = min(r[1] for r in later)
    report = {
        "what": "loop_step of the twin update: iteration 1 (calibration + design) and 2 (update)",
        "cast": args.cast,
        "first_step_cpu_s": round(f_cpu, 3),
        "first_step_wall_s": round(min(r[2] for r in first), 3),
        "update_step_cpu_s": round(u_cpu, 3),
        "update_step_wall_s": round(min(r[2] for r in later), 3),
        "goal_cpu_s": GOAL_CPU_S,
        "goal_met": f_cpu <= GOAL_CPU_S,
        "first_step": cost_report(min(r[2] for r in first), first[-1][3], floor),
        "update_step": cost_report(min(r[2] for r in later), later[-1][3], floor),
        "calibration_evaluations": design1.record["twin"]["calibration"]["evaluations"],
        "design_evaluations": design1.record["design"]["evaluations"],
        "load_average_1min": load0,
        "load_average_1min_end": load_average(),
    }
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
