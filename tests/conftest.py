"""Fixtures shared by the test modules.

The tests live in ``tests/<area>/test_<module>.py`` (the area is the package's
stage: io, sim, analysis, shaping, iteration, run, studies, report, commands,
workflow). Helpers that tests call directly are plain modules beside this file
(put on ``sys.path`` here): ``paths`` (the repository, the data, the shared
folder), ``synthetic_takes`` (synthetic Motive takes of a
3-link rod), ``closed_form_cast`` (a smooth closed-form handle motion),
``mujoco_chain`` (the MuJoCo oracle of the rod dynamics) and ``fuzz_inputs``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

# The helper modules live beside this file; the tests live in subfolders by area
# (tests/<area>/test_<module>.py), so put this folder on the path for all of them.
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
import pytest
from closed_form_cast import cast_base

from flycast_analysis.config import load_config
from flycast_analysis.sim import BaseMotion, RodParams, static_equilibrium


@pytest.fixture(scope="session")
def rod() -> RodParams:
    """The Table 1 rod of the package defaults (five links)."""
    return RodParams.from_config(load_config()["rod"])


@pytest.fixture(scope="session")
def cast(rod: RodParams) -> tuple[BaseMotion, np.ndarray, np.ndarray]:
    """The closed-form 2 s cast at 1 ms, from rest at the static equilibrium.

    Returns (base motion, theta0 [rad], omega0 [rad/s]); omega0 is zero except
    the handle, which moves with the base.
    """
    base = cast_base(2.0, 1e-3)
    th0 = static_equilibrium(rod, 0.0)
    om0 = np.zeros(rod.n_links)
    om0[0] = base.omega[0]
    return base, th0, om0


#: Test files whose tests run Snakemake for a minute or more, longest first.
_LONG_FILES = (
    "tests/workflow/test_slurm.py",
    "tests/workflow/test_reliability.py",
    "tests/workflow/test_raw_takes.py",
    "tests/workflow/test_workflow.py",
    "tests/workflow/test_reproducible.py",
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Run the long Snakemake files first, longest first, then the rest in file order.

    With ``-n 2 --dist loadfile`` (the README's test command) each worker takes
    the next file when it is free: long files first leave the short ones to
    fill in at the end, instead of one worker running the last long file alone
    (measured on 2 cores: 593 s in file order, 577 s long files first). The
    SLURM file, one test that mostly waits on the scheduler, then runs beside
    the others instead of alone at the end.
    """

    def rank(item: pytest.Item) -> int:
        path = item.nodeid.split("::", 1)[0]
        return _LONG_FILES.index(path) if path in _LONG_FILES else len(_LONG_FILES)

    items.sort(key=rank)


def pytest_configure(config: pytest.Config) -> None:
    """Keep the order above under xdist: its default sends the files with most tests first."""
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


#: Compiles the simulator's numba kernels (threaded batches, or the one-thread
#: batches of a worker pool's processes) into numba's cache beside the package.
_WARM_KERNELS = """
import sys
from flycast_analysis.config import load_config
from flycast_analysis.sim import (
    ArmParams, RodParams, cast_from_config, simulate_batch, simulate_cast, single_thread_batches,
)
cfg = load_config(None)
rod, arm = RodParams.from_config(cfg["rod"]), ArmParams.from_config(cfg["arm"])
cast = cast_from_config(cfg, "forward")
if sys.argv[1] == "one-thread":
    single_thread_batches()
else:
    simulate_cast(rod, arm, cast, 1e-3, 0.05)
simulate_batch([rod] * 2, arm, [cast] * 2, 1e-3, 0.05)  # narrow chunks (threaded only)
simulate_batch([rod] * 20, arm, [cast] * 20, 1e-3, 0.05)  # wide chunks
"""


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session: pytest.Session) -> None:
    """Before xdist starts its workers, fill numba's cache once (two processes, ~25 s).

    On a fresh clone every process that simulates compiles the kernels until one
    has written the cache: both workers and the Snakemake jobs they start did so
    side by side (measured: 5 CPU-minutes more than a run with a warm cache).
    Only a speed-up: a failure here is left for the tests themselves to show.
    """
    if hasattr(session.config, "workerinput") or not session.config.getoption("numprocesses", 0):
        return
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _WARM_KERNELS, mode],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for mode in ("threaded", "one-thread")
    ]
    for proc in procs:
        try:
            proc.wait(timeout=600)
        except subprocess.TimeoutExpired:
            proc.kill()
