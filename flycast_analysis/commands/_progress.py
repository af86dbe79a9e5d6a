"""Progress on standard error for work longer than a couple of seconds.

A bar with counts and an ETA (tqdm) when standard error is a terminal and
``--quiet`` is not given; nothing otherwise, so the workflow's logs stay free of
progress lines. The numerics only ever see a callable ``progress(done, total)``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

Progress = Callable[[int, int], None]


def _quiet(_done: int, _total: int) -> None:
    return None


@contextmanager
def progress_bar(what: str, *, quiet: bool = False, unit: str = "step") -> Iterator[Progress]:
    """A ``progress(done, total)`` callable drawing a bar labelled ``what`` (or a no-op)."""
    if quiet or not sys.stderr.isatty():
        yield _quiet
        return
    from tqdm import tqdm

    bar: Any = None

    def update(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, desc=what, unit=unit, file=sys.stderr, leave=False)
        bar.total = total
        bar.n = done
        bar.refresh()

    try:
        yield update
    finally:
        if bar is not None:
            bar.close()
