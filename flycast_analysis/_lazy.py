"""Lazy public names for the subpackages (the pattern of scientific-python's lazy_loader).

A subpackage ``__init__`` lists its public API as imports under ``if TYPE_CHECKING:``
(what type checkers and readers see) and in ``__all__``, then calls
:func:`attach`, which reads those imports back from the file and loads each
private module on the first access of one of its names. So
``from flycast_analysis.sim import ArmParams`` costs what importing the arm
module costs, not numba's compilation cache of the whole simulator, and
``from flycast_analysis.report import read_trials_sheet`` does not import
matplotlib.
"""

from __future__ import annotations

import ast
import importlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any


def _type_checking_imports(path: Path) -> dict[str, str]:
    """{public name: private module} of the ``from ._x import ...`` under ``if TYPE_CHECKING:``."""
    where: dict[str, str] = {}
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for imp in node.body:
                if isinstance(imp, ast.ImportFrom) and imp.level == 1 and imp.module:
                    for alias in imp.names:
                        where[alias.asname or alias.name] = imp.module
    return where


def attach(package: str, init_file: str) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Module ``__getattr__`` and ``__dir__`` that load the public names of ``package`` lazily.

    Parameters
    ----------
    package : str
        The subpackage's ``__name__``.
    init_file : str
        Its ``__file__`` (the ``__init__.py`` holding the ``TYPE_CHECKING`` imports).

    Returns
    -------
    __getattr__, __dir__ : callable
        To assign at module level.
    """
    where = _type_checking_imports(Path(init_file))

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        setattr(sys.modules[package], name, value)  # later lookups skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted(where)

    return __getattr__, __dir__
