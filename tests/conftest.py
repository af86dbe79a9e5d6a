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
    (measured on 2 cores: 593 s in file order, 577 s long files first).
    """

    def rank(item: pytest.Item) -> int:
        path = item.nodeid.split("::", 1)[0]
        return _LONG_FILES.index(path) if path in _LONG_FILES else len(_LONG_FILES)

    items.sort(key=rank)
