"""What the command benchmarks share: a timed fresh-process run, its casts, and the floor.

* :func:`run_command` runs ``flycast ARGS`` in a new Python process (the way a
  user or a workflow job runs it: interpreter start, imports, numba cache
  loads included) and returns its wall time [s], its CPU time (user +
  system, every thread and child process) [s] and the casts it simulated (the
  package's :func:`flycast_analysis.sim.count_casts` around the command;
  worker processes report theirs to it).
* :func:`batch_floor_ms` is the batch simulator's time per 2 s cast at 1 ms
  (256 Table 1 casts in one :func:`flycast_analysis.sim.simulate_batch`, the
  least of 9 calls after two untimed ones: the batch of one closed-form cast
  that ``benchmarks/bench_sim.py`` times as ``ms_per_cast_batch_gaussian``),
  measured in this process at this moment, so that it sees the same machine
  load as the command.
* :func:`cost_report` sets a command's wall time beside ``casts x floor`` and
  ``steps x floor / 2000`` (the floor scaled to the casts' own lengths): the
  share of the command its simulations alone would take at the floor.

The machine may be shared: every report carries the 1-minute load average
before and after, and the figures are the minimum over the repeats.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from typing import Any

#: Timed calls of the floor's batch (the least is the floor).
FLOOR_CALLS = 9
#: Integration steps of the floor's cast (2 s at 1 ms).
FLOOR_STEPS = 2000

_CHILD = """
import json, sys
from flycast_analysis.cli import main
try:
    from flycast_analysis.sim import count_casts
except ImportError:  # a package from before the count (a before/after comparison)
    code = main(sys.argv[1:])
else:
    with count_casts() as count:
        code = main(sys.argv[1:])
    sys.stderr.write("\\nFLYCAST_CASTS " + json.dumps(count.to_dict()) + "\\n")
sys.exit(code)
"""


def load_average() -> float:
    """The 1-minute load average (a shared 2-core machine)."""
    return round(os.getloadavg()[0], 2)


def run_command(args: list[str], cwd: str | None = None) -> dict[str, Any]:
    """``flycast ARGS`` in a fresh process: wall [s], cpu [s], casts (a CastCount dict)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, *args], capture_output=True, text=True, cwd=cwd
    )
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"flycast {' '.join(args)} failed:\n{proc.stderr[-2000:]}")
    casts: dict[str, Any] = {}
    for line in proc.stderr.splitlines():
        if line.startswith("FLYCAST_CASTS "):
            casts = json.loads(line.split(" ", 1)[1])
    cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
    return {"wall_s": wall, "cpu_s": cpu, "casts": casts, "stdout": proc.stdout}


def best_of(args: list[str], repeat: int, cwd: str | None = None) -> dict[str, Any]:
    """:func:`run_command` ``repeat`` times: the least wall and CPU time, and the last casts."""
    runs = [run_command(args, cwd) for _ in range(repeat)]
    return {
        "wall_s": round(min(r["wall_s"] for r in runs), 3),
        "wall_s_runs": [round(r["wall_s"], 3) for r in runs],
        "cpu_s": round(min(r["cpu_s"] for r in runs), 3),
        "casts": runs[-1]["casts"],
        "stdout": runs[-1]["stdout"],
    }


def batch_floor_ms() -> float:
    """The batch simulator's wall time per 2 s Table 1 cast [ms] (module docstring)."""
    from flycast_analysis.config import load_config
    from flycast_analysis.sim import ArmParams, RodParams, cast_from_config, simulate_batch

    cfg = load_config(None)
    rod, arm = RodParams.from_config(cfg["rod"]), ArmParams.from_config(cfg["arm"])
    cast = cast_from_config(cfg, "table1")
    # warm-up: the kernel's cache, then full-size calls (fresh output pages)
    for _ in range(2):
        simulate_batch([rod] * 256, arm, [cast] * 256, 1e-3, 2.0)
    times = []
    for _ in range(FLOOR_CALLS):
        t0 = time.perf_counter()
        simulate_batch([rod] * 256, arm, [cast] * 256, 1e-3, 2.0)
        times.append(time.perf_counter() - t0)
    # the least: a floor is the cost the casts cannot go below, and the
    # machine's noise only ever adds (a median let it inflate the floor)
    return 1e3 * min(times) / 256


def counted() -> Any:
    """``flycast_analysis.sim.count_casts()``, or an empty count for a package without it."""
    try:
        from flycast_analysis.sim import count_casts
    except ImportError:
        from contextlib import nullcontext
        from types import SimpleNamespace

        return nullcontext(SimpleNamespace(to_dict=dict))
    return count_casts()


def cost_report(wall_s: float, casts: dict[str, Any], floor_ms: float) -> dict[str, Any]:
    """Casts, their time at the floor, and the wall time's ratio to it (module docstring).

    Without a count (a package from before it) the casts are None.
    """
    if not casts:
        return {"casts": None, "floor_ms_per_cast": round(floor_ms, 4)}
    n = int(casts.get("casts", 0))
    steps = int(casts.get("steps", 0))
    floor_casts_s = n * floor_ms / 1e3
    floor_steps_s = steps / FLOOR_STEPS * floor_ms / 1e3
    return {
        "casts": n,
        "casts_single": int(casts.get("single", 0)),
        "casts_batched": int(casts.get("batched", 0)),
        "batch_calls": int(casts.get("batches", 0)),
        "steps": steps,
        "floor_ms_per_cast": round(floor_ms, 4),
        "casts_x_floor_s": round(floor_casts_s, 3),
        "steps_x_floor_s": round(floor_steps_s, 3),
        "wall_over_casts_x_floor": round(wall_s / floor_casts_s, 2) if floor_casts_s else None,
        "wall_over_steps_x_floor": round(wall_s / floor_steps_s, 2) if floor_steps_s else None,
    }


def timed_report(run: dict[str, Any], goal_s: float, floor_ms: float) -> dict[str, Any]:
    """The fields every command benchmark prints of its best run: times, goal, cost at the floor."""
    return {
        "wall_s": run["wall_s"],
        "wall_s_runs": run["wall_s_runs"],
        "cpu_s": run["cpu_s"],
        "goal_s": goal_s,
        "goal_met": run["wall_s"] <= goal_s,
        **cost_report(run["wall_s"], run["casts"], floor_ms),
    }


def load_fields(load_at_start: float) -> dict[str, float]:
    """The 1-minute load average at the start and at the end of a benchmark."""
    return {"load_average_1min": load_at_start, "load_average_1min_end": load_average()}
