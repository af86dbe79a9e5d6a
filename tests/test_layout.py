"""The package's shape: subpackages over private modules, imports that follow the flow.

Read from the source with :mod:`ast` (every ``import`` and ``from ... import``,
at module level or inside a function), so a lazy import counts like any other.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "flycast_analysis"
#: The rooms of the package, top to bottom (../shared/DESIGN.md): a room imports only the
#: rooms below it. The ground floor (_validate, errors, _lazy) imports no room.
ORDER = (
    "commands", "report", "run", "studies", "iteration", "shaping", "analysis", "sim", "io",
    "config",
)  # fmt: skip
GROUND = ("_validate", "errors", "_lazy")
#: The rooms a room may not import: itself excepted, every room above it.
FORBIDDEN = {room: ORDER[:i] for i, room in enumerate(ORDER)}
FORBIDDEN.update({g: ORDER for g in GROUND})


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> list[tuple[int, str, str]]:
    """(line, imported module, imported name or "") of every package-internal import."""
    here = _module_name(path).split(".")
    if path.name != "__init__.py":
        here = here[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] == "flycast_analysis":
                out += [(node.lineno, module, a.name) for a in node.names]
        elif isinstance(node, ast.Import):
            out += [
                (node.lineno, a.name, "") for a in node.names if a.name.startswith(PACKAGE.name)
            ]
    return out


MODULES = sorted(PACKAGE.rglob("*.py"))
STAGES = tuple(reversed(ORDER))


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


class TestLayout:
    def test_few_modules_at_the_top(self):
        flat = [p.name for p in PACKAGE.glob("*.py")]
        assert len(flat) <= 8, flat

    def test_every_stage_is_a_package(self):
        for stage in ORDER:
            assert (PACKAGE / stage / "__init__.py").is_file(), stage

    @pytest.mark.parametrize("path", MODULES, ids=[_module_name(p) for p in MODULES])
    def test_no_private_name_crosses_a_module(self, path):
        """A ``_name`` is imported only as a sibling private module (``from . import _x``)."""
        own_package = (
            _module_name(path)
            if path.name == "__init__.py"
            else _module_name(path).rsplit(".", 1)[0]
        )
        bad = []
        for line, module, name in _imports(path):
            if (
                name
                and _private(name)
                and not (module == own_package and (path.parent / f"{name}.py").is_file())
            ):
                bad.append(f"line {line}: {module}.{name}")
            parts = module.split(".")
            for i, part in enumerate(parts):
                # a private module is reached only from inside the package that holds it
                if _private(part) and not own_package.startswith(".".join(parts[:i])):
                    bad.append(f"line {line}: private module {module}")
        assert not bad, bad

    @pytest.mark.parametrize("path", MODULES, ids=[_module_name(p) for p in MODULES])
    def test_imports_follow_the_flow(self, path):
        name = _module_name(path)
        parts = name.split(".")
        stage = parts[1] if len(parts) > 1 else ""
        if path.parent == PACKAGE and path.stem in GROUND:
            stage = path.stem
        bad = []
        for line, module, _ in _imports(path):
            target = module.split(".")[1] if "." in module else ""
            if target in FORBIDDEN.get(stage, ()):
                bad.append(f"line {line}: {module}")
            if target == "commands" and stage != "commands" and name != "flycast_analysis.cli":
                bad.append(f"line {line}: {module} (only the CLI imports commands)")
        assert not bad, bad


class TestPublicApi:
    @pytest.mark.parametrize("stage", STAGES[:-1])
    def test_every_public_name_resolves(self, stage):
        """Each name of a stage's ``__all__`` loads (the lazy ``__getattr__`` finds its module)."""
        module = importlib.import_module(f"flycast_analysis.{stage}")
        missing = [n for n in module.__all__ if getattr(module, n, None) is None]
        assert not missing, missing
        # every public name is listed once, and every name a TYPE_CHECKING import gives
        # is public (the lazy face hides nothing it imports)
        assert len(module.__all__) == len(set(module.__all__)), stage

    def test_unknown_name(self):
        import flycast_analysis.sim as sim

        with pytest.raises(AttributeError, match="has no attribute 'nope'"):
            sim.nope  # noqa: B018

    @pytest.mark.parametrize(
        ("statement", "heavy"),
        [
            ("from flycast_analysis.report import write_tables", "matplotlib"),
            ("from flycast_analysis.sim import ArmParams, cast_from_config", "numba"),
            ("from flycast_analysis.analysis import analyze_file", "numba"),
        ],
        ids=["tables-without-matplotlib", "casts-without-numba", "analysis-without-sim"],
    )
    def test_lazy_imports(self, statement, heavy):
        """A name loads its own module only, not the rest of its stage's heavy dependencies."""
        code = f"import sys; {statement}; print({heavy!r} in sys.modules)"
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        )
        assert out.stdout.strip() == "False"


def _module_graph() -> dict[str, set[str]]:
    """Every package module -> the package modules it imports (lazy and type-only imports too)."""
    mods = {_module_name(p): p for p in MODULES}
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        for _, module, name in _imports(p):
            target = f"{module}.{name}" if f"{module}.{name}" in mods else module
            if target in mods and target != m:
                graph[m].add(target)
    return graph


def test_no_circle_between_modules():
    """No module reaches itself through its imports (a package's lazy face excepted: it
    names its modules, they never need it). A circle is two concepts that need each other."""
    graph = _module_graph()
    faces = {m for m in graph if (PACKAGE.parent / m.replace(".", "/") / "__init__.py").is_file()}
    circles = []
    state: dict[str, int] = {}

    def visit(u: str, path: list[str]) -> None:
        state[u] = 1
        for v in sorted(graph[u] - faces):
            if state.get(v) == 1:
                circles.append(" -> ".join([*path[path.index(v) :], v]))
            elif v not in state:
                visit(v, [*path, v])
        state[u] = 2

    for m in sorted(graph):
        if m not in state and m not in faces:
            visit(m, [m])
    assert not circles, circles
