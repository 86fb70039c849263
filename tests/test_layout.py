"""The package's layout, read from its source with ``ast`` (issue #17: data flows one way).

- No module outside the simulator's users reaches :mod:`solero.sim` through its imports: the
  estimators (odometry, traction, vision, fusion, the references), the evaluation, the data types
  and the readers work on a real rover's logs without MuJoCo.
- The imports between solero's modules form no cycle.
- No function imports a solero module (a local import is how a cycle hides); the one exception is
  the command line's ``sweep``, which loads MuJoCo and matplotlib and is kept out of
  ``solero --version`` and ``solero fuse``.

Every import counts, at the top, under ``if TYPE_CHECKING:`` or inside a function.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "python" / "solero"

#: Modules that may import the simulator: itself, the experiments that drive it, and the report,
#: the sweep and the command line that run the experiments.
SIM_USERS = ("solero.sim", "solero.experiments", "solero.report", "solero.sweep", "solero.cli")

#: The modules the issue names; each must exist (so that a rename cannot empty the check) and stay
#: free of the simulator.
ESTIMATORS = (
    "solero.odometry",
    "solero.traction",
    "solero.vision",
    "solero.fusion",
    "solero.reference.filterpy_ekf",
    "solero.reference.opencv_vme",
    "solero.evaluate",
    "solero.trajectory",
    "solero.log",
    "solero.io",
    "solero.io.rosbag",
    "solero.io.geodetic",
    "solero.control",
)

#: Function-local imports of solero modules that are allowed, with the reason.
LAZY_ALLOWED = {
    ("solero.cli", "solero.sweep"): "the sweep loads MuJoCo and matplotlib (3 s); `solero fuse` needs neither",
}


@dataclass(frozen=True)
class Import:
    source: str
    target: str
    line: int
    local: bool  # inside a function


def _modules() -> dict[str, Path]:
    mods = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = path
    return mods


MODULES = _modules()
#: Importable names: the Python modules and the Rust extension (``solero._core``, its stub).
KNOWN = set(MODULES) | {".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts) for p in PACKAGE.rglob("*.pyi")}


def _targets(base: str, names: list[str]) -> list[str]:
    """The solero modules ``from base import names`` loads: a name that is a module itself, else
    ``base``."""
    out = []
    for n in names:
        sub = f"{base}.{n}" if base else n
        out.append(sub if sub in KNOWN else base)
    return out


def _imports(module: str, path: Path) -> list[Import]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[Import] = []

    def visit(node: ast.AST, local: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = local or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            targets: list[str] = []
            if isinstance(child, ast.Import):
                for alias in child.names:
                    # ``import a.b.c`` loads a, a.b and a.b.c: the deepest solero module named
                    parts = alias.name.split(".")
                    names = [".".join(parts[:k]) for k in range(len(parts), 0, -1)]
                    targets += [next(n for n in names if n in KNOWN)] if any(n in KNOWN for n in names) else []
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")
                    base = base[: len(base) - (child.level - 1)]
                    base_name = ".".join(base + ([child.module] if child.module else []))
                else:
                    base_name = child.module or ""
                if base_name == "solero" or base_name.startswith("solero."):
                    targets += _targets(base_name, [a.name for a in child.names])
            for t in dict.fromkeys(targets):
                if t in KNOWN:
                    found.append(Import(module, t, child.lineno, inner))
            visit(child, inner)

    visit(tree, False)
    return found


IMPORTS = [imp for m, p in MODULES.items() for imp in _imports(m, p)]


def _graph() -> dict[str, set[str]]:
    g: dict[str, set[str]] = {m: set() for m in KNOWN}
    for imp in IMPORTS:
        if imp.target != imp.source:
            g[imp.source].add(imp.target)
    return g


def _path(graph: dict[str, set[str]], start: str, goal) -> list[str] | None:
    """A shortest import chain from ``start`` to a module for which ``goal`` holds."""
    prev: dict[str, str | None] = {start: None}
    queue = [start]
    while queue:
        m = queue.pop(0)
        if goal(m) and m != start:
            chain = [m]
            while prev[chain[-1]] is not None:
                chain.append(prev[chain[-1]])  # type: ignore[arg-type]
            return chain[::-1]
        for n in sorted(graph[m]):
            if n not in prev:
                prev[n] = m
                queue.append(n)
    return None


def _in(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle (``a -> b -> ... -> a``), or None."""
    colour: dict[str, int] = {}
    stack: list[str] = []

    def dfs(m: str) -> list[str] | None:
        colour[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if colour.get(n) == 1:
                return stack[stack.index(n) :] + [n]
            if n not in colour:
                found = dfs(n)
                if found:
                    return found
        stack.pop()
        colour[m] = 2
        return None

    for m in sorted(graph):
        if m not in colour:
            found = dfs(m)
            if found:
                return found
    return None


def test_the_parser_sees_the_package():
    # the checks below mean nothing if the walk finds no modules or no imports
    assert {"solero", "solero.sim", "solero.sim.rover", "solero._core"} <= KNOWN
    assert any(i.source == "solero.sim.rover" and i.target == "solero.sim.terrain" and not i.local for i in IMPORTS)
    assert any(i.source == "solero.odometry" and i.target == "solero._core" for i in IMPORTS)


def test_layout_helpers_find_what_they_should():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycle(g) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
    assert _path(g, "d", lambda m: m == "c") == ["d", "a", "b", "c"]


@pytest.mark.parametrize("module", ESTIMATORS)
def test_the_estimators_exist(module):
    assert module in MODULES, f"{module} is gone: update ESTIMATORS in this test"


def test_no_estimator_reaches_the_simulator():
    graph = _graph()
    bad = {}
    for m in sorted(MODULES):
        if _in(m, SIM_USERS):
            continue
        chain = _path(graph, m, lambda n: _in(n, ("solero.sim",)))
        if chain:
            bad[m] = " -> ".join(chain)
    assert not bad, "modules that reach the simulator:\n" + "\n".join(f"  {m}: {c}" for m, c in bad.items())
    assert all(m in MODULES for m in ESTIMATORS)


def test_no_direct_import_of_the_simulator_outside_its_users():
    direct = [
        f"{i.source}:{i.line} imports {i.target}{' (in a function)' if i.local else ''}"
        for i in IMPORTS
        if _in(i.target, ("solero.sim",)) and not _in(i.source, SIM_USERS)
    ]
    assert not direct, "\n".join(direct)


def test_no_import_cycle():
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_no_function_local_import_of_a_solero_module():
    local = [
        f"{i.source}:{i.line} imports {i.target} in a function"
        for i in IMPORTS
        if i.local and (i.source, i.target) not in LAZY_ALLOWED
    ]
    assert not local, f"{len(local)} function-local imports:\n" + "\n".join(local)


def test_the_allowed_lazy_imports_are_still_there():
    # an exception that no longer applies is removed, not kept as a blank permission
    for source, target in LAZY_ALLOWED:
        assert any(i.source == source and i.target == target and i.local for i in IMPORTS), (source, target)


def test_no_file_of_the_core_is_over_700_lines():
    """Issue #17: files split by role; none of ``rust/core/src`` over 700 lines (tests included)."""
    core = Path(__file__).resolve().parent.parent / "rust" / "core" / "src"
    long = {
        str(p.relative_to(core)): n
        for p in core.rglob("*.rs")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > 700
    }
    assert not long, long
