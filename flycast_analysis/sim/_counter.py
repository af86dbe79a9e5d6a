"""How many casts the simulator ran: a count to set a run's cost beside the simulator's floor.

:func:`count_casts` opens a count; every :func:`~flycast_analysis.sim.simulate_cast`
and :func:`~flycast_analysis.sim.simulate_batch` made while it is open adds its
casts and integration steps to it (and to every enclosing count). Work done in
other processes (a sweep's workers) reaches the count through
:func:`record_casts`, called with the workers' own counts. A benchmark divides
its wall time by ``steps`` x the batch kernel's time per step to see how far a
command is from what its simulations alone cost.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass


@dataclass
class CastCount:
    """Casts simulated while a :func:`count_casts` was open.

    Attributes
    ----------
    single : int
        Casts run one at a time (``simulate_cast``).
    batched : int
        Casts run in batches (``simulate_batch``).
    batches : int
        ``simulate_batch`` calls.
    steps : int
        Integration steps of all those casts [count] (a 2 s cast at 1 ms: 2000).
    """

    single: int = 0
    batched: int = 0
    batches: int = 0
    steps: int = 0

    @property
    def casts(self) -> int:
        """All casts simulated, single and batched."""
        return self.single + self.batched

    def to_dict(self) -> dict[str, int]:
        return {
            "casts": self.casts,
            "single": self.single,
            "batched": self.batched,
            "batches": self.batches,
            "steps": self.steps,
        }


#: The counts open in this process, innermost last.
_OPEN: list[CastCount] = []


@contextmanager
def count_casts() -> Iterator[CastCount]:
    """Count the casts simulated inside the ``with`` block (module docstring)."""
    count = CastCount()
    _OPEN.append(count)
    try:
        yield count
    finally:
        _OPEN.remove(count)


def record_casts(*, single: int = 0, batched: int = 0, batches: int = 0, steps: int = 0) -> None:
    """Add casts to every open count (the simulators call it; so does a pool for its workers)."""
    for count in _OPEN:
        count.single += int(single)
        count.batched += int(batched)
        count.batches += int(batches)
        count.steps += int(steps)


def open_counts() -> bool:
    """Whether any count is open (a pool's workers only count when the parent does)."""
    return bool(_OPEN)
