"""The update rules by name: a registry, as Klipper keeps its input shapers.

Each entry builds an update for one loop (:class:`~._history.LoopContext`);
what an update must provide is :class:`~._engine.Update`: its name, the
probes every iteration's takes include, ``design(history, base)`` and
``blend(history, base, last, fraction)`` (the step back after a refused
iteration).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..errors import ConfigError
from ._engine import Update
from ._history import LoopContext
from ._probes import PROBES


@dataclass(frozen=True)
class UpdateSpec:
    """One update rule: its name, what it needs, and how to build it."""

    name: str
    build: Callable[[LoopContext], Update]
    summary: str
    #: The probes every iteration's takes include (besides ``loop.repeats`` repeats).
    probes: tuple[str, ...] = ()


def _paper(ctx: LoopContext) -> Update:
    from ._paper import PaperUpdate

    return PaperUpdate(ctx)


def _twin(ctx: LoopContext) -> Update:
    from ._twin import TwinUpdate

    return TwinUpdate(ctx)


def _ilc(ctx: LoopContext) -> Update:
    from ._ilc import IlcUpdate

    return IlcUpdate(ctx)


UPDATES: dict[str, UpdateSpec] = {
    "paper": UpdateSpec(
        "paper",
        _paper,
        "the paper's KKT correction from the identified model (section 4.6); repeats only",
    ),
    "ilc": UpdateSpec(
        "ilc",
        _ilc,
        "the robust KKT design, then increments from the measured residual of the first mode",
    ),
    "twin": UpdateSpec(
        "twin",
        _twin,
        "a wrist correction designed on a nonlinear twin calibrated to the takes, corrected "
        "from the measured deviations; repeats and two probes per iteration",
        PROBES,
    ),
}


def make_update(name: str, ctx: LoopContext) -> Update:
    """The update ``name`` for the loop ``ctx`` (a ConfigError names ``loop.update``)."""
    try:
        spec = UPDATES[name]
    except KeyError:
        raise ConfigError(
            f"loop.update must be one of {', '.join(UPDATES)}, got {name!r}"
        ) from None
    return spec.build(ctx)
