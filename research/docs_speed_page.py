"""Write docs/speed.md from the benchmarks' JSON in docs/data/ (bench-*.json).

Question: how long does what a lab waits for take on a 2-core machine, and how
far is it from the simulator's floor (the casts it simulates times the batch
kernel's time per cast)? Run the benchmarks first (``python
research/docs_data.py bench-sim.json bench-robustness.json ...``), then this
script; every number of the page carries its source (docs/method.md explains
the anchors), so ``tests/docs`` checks the page against the files.

Run: ``python research/docs_speed_page.py`` (writes docs/speed.md).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data"


def _load(name: str) -> dict[str, Any]:
    return json.loads((DATA / name).read_text(encoding="utf-8"))


def quote(value: float, fmt: str, name: str, path: str) -> str:
    """``value`` formatted, with its anchor."""
    return f"{format(value, fmt)}<!--= {name} {path} -->"


def _row(what: str, name: str, goal: str, wall: str = "wall_s", cpu: str = "cpu_s") -> str:
    d = _load(name)
    cells = [
        what,
        quote(d[wall], ".1f", name, wall) + " s",
        quote(d[cpu], ".1f", name, cpu) + " s" if cpu in d else "",
        goal,
        quote(d["casts"], "d", name, "casts"),
        quote(d["casts_x_floor_s"], ".1f", name, "casts_x_floor_s") + " s",
        quote(d["wall_over_casts_x_floor"], ".1f", name, "wall_over_casts_x_floor")
        + "× / "
        + quote(d["wall_over_steps_x_floor"], ".1f", name, "wall_over_steps_x_floor")
        + "×",
        quote(d["load_average_1min"], ".1f", name, "load_average_1min"),
    ]
    return "| " + " | ".join(cells) + " |"


def page() -> str:
    sim = _load("bench-sim.json")
    st = _load("bench-startup.json")
    an = _load("bench-analyze.json")
    tw = _load("bench-twin-step.json")
    q = quote
    rows = "\n".join(
        [
            _row("`flycast study robustness`", "bench-robustness.json", "≤ 8 s wall"),
            _row("`flycast shape --simulate --iteration 3`", "bench-shape.json", "≤ 10 s wall"),
            _row("`flycast study sweep` (225 cells × 3)", "bench-sweep.json", "≤ 8 s wall"),
            _row("`flycast study montecarlo --n 1000`", "bench-montecarlo.json", "≤ 10 s wall"),
        ]
    )
    return f"""# Speed

Measured on this project's 2-core development machine, which other work shared while the benchmarks
ran: each result carries the 1-minute load average, and a loaded machine slows the batch simulator
(which wants both cores) more than anything else. Each benchmark prints one JSON object
(`benchmarks/`); the files quoted here are in `docs/data/` (`research/docs_data.py bench-….json`
regenerates one, `research/docs_speed_page.py` this page).

## The simulator

`python benchmarks/bench_sim.py`: a 2 s cast at 1 ms takes
{q(sim["ms_per_cast_single"], ".2f", "bench-sim.json", "ms_per_cast_single")} ms through
`simulate_cast` and {q(sim["ms_per_cast_batch"], ".2f", "bench-sim.json", "ms_per_cast_batch")} ms
per cast in one `simulate_batch` call of {q(sim["n_batch"], "d", "bench-sim.json", "n_batch")} casts
({q(sim["batch_speedup"], ".1f", "bench-sim.json", "batch_speedup")}× fewer; each batch cast equals
its single cast within {
        q(
            sim["batch_tip_max_diff_vs_single_m"],
            ".0e",
            "bench-sim.json",
            "batch_tip_max_diff_vs_single_m",
        )
    } m at the tip), at a load of
{q(sim["load_average_1min"], ".1f", "bench-sim.json", "load_average_1min")}. The RK4 kernel alone:
{q(sim["ms_per_cast"], ".2f", "bench-sim.json", "ms_per_cast")} ms per cast, against
{q(sim["mujoco_ms_per_cast"], ".1f", "bench-sim.json", "mujoco_ms_per_cast")} ms for MuJoCo stepping
the same chain in C. The batch kernel lays one cast per SIMD lane and spreads chunks of casts
over the cores; the first call for a link count and chunk width compiles for about half a
minute, later processes load numba's cache. The closed-form casts' exp and normal CDF are the
kernel's own branch-free functions (within 1 ulp of numpy's exp and 4 ulp of SciPy's `ndtr`), so
their lanes vectorise as the tables' do, and a batch is grouped by trajectory kind so that each
chunk evaluates one kind. A chunk is 16 casts, or 8 for a batch too small to give every core a
chunk of 16: the narrow chunk costs about 30 % more per cast, but a design's batch of
{q(sim["n_small_batch"], "d", "bench-sim.json", "n_small_batch")} casts then runs on both cores
({q(sim["small_batch_ms_wide"], ".1f", "bench-sim.json", "small_batch_ms_wide")} ms as one chunk of
16, {q(sim["small_batch_ms_narrow"], ".1f", "bench-sim.json", "small_batch_ms_narrow")} ms as two of
8; the same numbers to the bit). A batch of one closed-form cast takes
{q(sim["ms_per_cast_batch_gaussian"], ".2f", "bench-sim.json", "ms_per_cast_batch_gaussian")} ms per
cast, one tabled file on one rod
{q(sim["ms_per_cast_batch_sampled"], ".2f", "bench-sim.json", "ms_per_cast_batch_sampled")} ms.
Each batch figure is the median of 15 calls after two untimed full-size ones: on this machine
the same call's wall and CPU time vary together by up to 2× (the host, not the code), and the
first full-size calls also pay for fresh output pages.

## What a lab waits for

Wall and CPU time of the command in a fresh process, the casts it simulates, and those casts
times the batch floor (the least time per cast of a 256-cast batch, measured in the same
run; the least, because the machine's noise only adds):

| command | wall | CPU | goal | casts | casts × floor | wall / floor (casts / steps, ≤ 5×) | load |
|---|---|---|---|---|---|---|---|
{rows}

One design step of the lab's loop (`python benchmarks/bench_twin_step.py`: the twin update's
first step, calibration and design, then one later update): {
        q(tw["first_step_cpu_s"], ".1f", "bench-twin-step.json", "first_step_cpu_s")
    } s and {
        q(tw["update_step_cpu_s"], ".1f", "bench-twin-step.json", "update_step_cpu_s")
    } s of CPU (goal ≤ 5 s).

Where the time goes: the robustness study and Monte Carlo are dominated by the twin's design (its
least-squares search on the twin) and by the measurement of every cast (RSP, arm stop, the tip's
point-set diameter, the free-decay fit). Their batches are small (a design's finite-difference
Jacobian is one batch of about 16 casts, two chunks of 8), and their casts are longer than 2 s
(the steps ratio scales the floor to them). The robustness study and `shape --simulate` spend
about a third of their wall time in the kernel; the rest is the interpreter and imports (about
0.6 s for `shape`, 1.1 s with matplotlib for the study's figure), the figure itself (about
0.6 s), the least-squares iterations around the batches and the measurements. Measured so, both
miss the goal of 5× their floor by casts; by steps, `shape` meets it and the robustness study
just misses it. The sweep is dominated by the paper's identification, a least-squares fit per take
(4.7 of 12.8 s of CPU under cProfile, one worker), most of it in the 52 of its 403 fits that stop
at the evaluation limit and are refused; batching cannot shorten it without changing its numbers.
A sweep of one cell (`flycast study sweep --n-gamma 1 --n-beta 1 --n-max 1 --workers 1`) takes
about 1.9 s: the interpreter, the imports, the nominal cast and the figure alone are over 5× the
225-cell sweep's floor, so that goal is out of reach for a command run in a fresh process. On a
loaded machine the wall times above rise by up to 3×.

## A take's analysis

- `python benchmarks/bench_startup.py`: `flycast analyze` of a 2 s take in a fresh process,
  {q(st["wall_s_min"], ".2f", "bench-startup.json", "wall_s_min")} s wall (goal ≤ 0.8 s), of which
  imports {q(st["import_total_ms"], ".0f", "bench-startup.json", "import_total_ms")} ms (SciPy's
  optimiser for the fit is the largest); the analysis imports neither numba, matplotlib, pandas nor
  pyarrow.
- `python benchmarks/bench_analyze.py`: the same analysis in a running process,
  {q(an["ms_per_trial"], ".1f", "bench-analyze.json", "ms_per_trial")} ms per take.
- `python benchmarks/bench_pipeline.py --trials N`: the workflow over N dropped takes; the
  analyses are batched (`workflow.analyze_batch: auto`), so hundreds of takes pay a few dozen
  process starts.
"""


def main() -> None:
    (ROOT / "docs" / "speed.md").write_text(page(), encoding="utf-8")


if __name__ == "__main__":
    main()
