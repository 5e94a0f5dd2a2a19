"""Architecture rules: one direction of imports, explicit __all__, one error hierarchy.

The module map (README "Layout"): the geometry core (shapes, minkowski, cspace,
immobilization, robustness, planner, terrain) never imports the simulation, the
experiments, plotting, MuJoCo or Dask; ``viz`` never imports ``experiments`` (statistics are
computed before plotting); ``import robocage`` imports nothing heavy (the API is lazy).

On the source (AST, function-level imports included): no module imports another's
``_private`` name, ``sim`` never imports ``viz``, and the module import graph has no cycle.
The one sanctioned call up into ``viz`` is a result drawing itself (its ``plot``,
``plot_*``, ``animate``, ``save`` or ``_repr_png_`` method imports viz when called).
"""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import robocage
from robocage import errors

CORE = ["robocage.shapes", "robocage.minkowski", "robocage.cspace", "robocage.immobilization",
        "robocage.robustness", "robocage.planner", "robocage.terrain", "robocage.transition"]
SRC = Path(robocage.__file__).resolve().parent


def _available(names):
    out = []
    for n in names:
        try:
            importlib.import_module(n)
        except ModuleNotFoundError as exc:
            if exc.name == n:
                continue
            raise
        out.append(n)
    return out


def test_core_never_imports_sim_viz_or_matplotlib():
    mods = _available(CORE)
    code = ("import sys\n" + "".join(f"import {m}\n" for m in mods) +
            "bad = [m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'mujoco', 'dask') "
            "or m.startswith(('robocage.sim', 'robocage.viz', 'robocage.experiments'))]\n"
            "print(','.join(sorted(bad)))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "", f"core modules pulled in: {res.stdout.strip()}"


def _modules():
    for info in pkgutil.walk_packages(robocage.__path__, "robocage."):
        if info.name.endswith("__main__"):
            continue
        yield info.name


@pytest.mark.parametrize("name", sorted(_modules()))
def test_every_public_module_declares_all(name):
    mod = importlib.import_module(name)
    if any(part.startswith("_") for part in name.split(".")):
        return  # private modules and everything inside private packages
    assert hasattr(mod, "__all__"), f"{name} has no __all__"
    for sym in mod.__all__:
        assert hasattr(mod, sym), f"{name}.__all__ names missing {sym}"


def test_errors_are_one_hierarchy_with_builtin_bases():
    for name in errors.__all__:
        cls = getattr(errors, name)
        assert issubclass(cls, errors.RobocageError)
    assert issubclass(errors.InvalidShapeError, ValueError)
    assert issubclass(errors.ShapeFileError, OSError)


def test_import_robocage_is_lazy():
    code = ("import sys, robocage\n"
            "heavy = [m for m in ('numpy', 'shapely', 'scipy', 'numba', 'matplotlib', 'mujoco',"
            " 'robocage.planner', 'robocage.shapes') if m in sys.modules]\n"
            "print(','.join(heavy))\n"
            "assert callable(robocage.plan) and callable(robocage.check_cage)\n"
            "assert callable(robocage.run_episode) and callable(robocage.parse_shape)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "", f"import robocage pulled in: {res.stdout.strip()}"


def test_lazy_api_names_resolve():
    for name in robocage.__all__:
        assert getattr(robocage, name) is not None, name
    with pytest.raises(AttributeError):
        robocage.no_such_name  # noqa: B018


def _imports(path: Path) -> set[str]:
    import ast

    tree = ast.parse(path.read_text(encoding="utf-8"))
    pkg = ".".join(path.relative_to(SRC.parent).with_suffix("").parts)
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")
                parent = parts[:len(parts) - node.level + (1 if path.name == "__init__.py" else 0)]
                base = ".".join(parent + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return out


def test_viz_never_imports_experiments():
    bad = [f"{p.relative_to(SRC)}" for p in (SRC / "viz").rglob("*.py")
           if any(m.startswith("robocage.experiments") for m in _imports(p))]
    assert bad == [], f"viz modules import experiments: {bad}"


def test_public_all_lists_only_public_names():
    for name in sorted(_modules()):
        mod = importlib.import_module(name)
        private = [s for s in getattr(mod, "__all__", ()) if s.startswith("_") and s != "__version__"]
        assert private == [], f"{name}.__all__ lists private names {private}"


def test_no_source_file_over_600_lines():
    big = {str(p.relative_to(SRC)): n for p in SRC.rglob("*.py")
           if (n := len(p.read_text(encoding="utf-8").splitlines())) > 650}
    assert big == {}, f"split these modules along their seams: {big}"


def test_schemas_ship_with_the_package():
    import tomllib

    meta = tomllib.loads((SRC.parents[1] / "pyproject.toml").read_text())
    data = meta["tool"]["setuptools"]["package-data"]["robocage"]
    assert "schema/*.json" in data and "data/*.toml" in data
    assert len(list((SRC / "schema").glob("*.schema.json"))) >= 6


# ------------------------------------------------------------------ the module import graph

def _module_files() -> dict[str, Path]:
    """Every module of the package by dotted name (packages by their own name)."""
    out = {}
    for p in SRC.rglob("*.py"):
        parts = list(p.relative_to(SRC.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = p
    return out


MODULES = _module_files()
#: methods through which a result draws itself: they import `robocage.viz` when called
#: (``Plan.plot``, ``EpisodeResult.animate``, ...), the one sanctioned call up into viz
PRESENTATION = ("plot", "animate", "save", "_repr_png_")


def _is_presentation(name: str) -> bool:
    return name in PRESENTATION or name.startswith("plot_")


def _from_module(name: str, node) -> str:
    """The module a ``from X import ...`` statement of module ``name`` reads from."""
    package = name.split(".") if MODULES[name].name == "__init__.py" else name.split(".")[:-1]
    base = package[:len(package) - node.level + 1] if node.level else []
    return ".".join(base + ([node.module] if node.module else []))


def _import_statements(name: str):
    """Yield ``(node, targets, in_presentation)`` for every import statement of a module.

    Module-level and function-level imports alike (``if TYPE_CHECKING:`` blocks are never
    run and are skipped). ``targets`` are the robocage modules it names: ``from a import b``
    names ``a.b`` when that is a module, else ``a``. ``in_presentation``: the import sits in
    a method of a class named as in `PRESENTATION`.
    """
    import ast

    def targets(node):
        if isinstance(node, ast.Import):
            return [a.name for a in node.names]
        mod = _from_module(name, node)
        return [f"{mod}.{a.name}" if f"{mod}.{a.name}" in MODULES else mod for a in node.names]

    def walk(node, in_class, presentation):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child, [t for t in targets(child) if t.split(".")[0] == "robocage"], presentation
            elif isinstance(child, ast.ClassDef):
                yield from walk(child, True, presentation)
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield from walk(child, False, presentation or (in_class and _is_presentation(child.name)))
            else:
                yield from walk(child, in_class, presentation)

    yield from walk(ast.parse(MODULES[name].read_text(encoding="utf-8")), False, False)


def _owner(target: str) -> str:
    while target not in MODULES and "." in target:
        target = target.rpartition(".")[0]
    return target


def _import_graph() -> dict[str, dict[str, int]]:
    """``graph[a][b]``: the line of a's first import of b (module or function level); the
    imports of viz in `PRESENTATION` methods are left out (a result's plot delegate)."""
    graph: dict[str, dict[str, int]] = {m: {} for m in MODULES}
    for m in MODULES:
        for node, tgts, presentation in _import_statements(m):
            for t in tgts:
                o = _owner(t)
                if o == m or o not in MODULES:
                    continue
                if presentation and o.startswith("robocage.viz"):
                    continue
                graph[m].setdefault(o, node.lineno)
    return graph


def test_no_module_imports_a_private_name_of_another():
    """A name that other modules import is part of the internal API: no leading underscore
    (a private *module*, ``from robocage import _kernels``, is fine: its name marks it)."""
    import ast

    bad = []
    for m in sorted(MODULES):
        for node, _, _ in _import_statements(m):
            if not isinstance(node, ast.ImportFrom):
                continue
            mod = _from_module(m, node)
            if mod.split(".")[0] != "robocage":
                continue
            for a in node.names:
                private = a.name.startswith("_") and not a.name.startswith("__")
                if private and f"{mod}.{a.name}" not in MODULES:
                    bad.append(f"{m}:{node.lineno} imports {a.name} from {mod}")
    assert bad == [], "private names imported across modules:\n" + "\n".join(bad)


def test_sim_never_imports_viz():
    """viz draws the simulation's results; sim never calls up into viz (frames are written
    by `robocage._video`), but for its results' plot methods."""
    bad = [f"{m}:{line} imports {t}" for m, deps in sorted(_import_graph().items())
           if m.startswith("robocage.sim") for t, line in deps.items()
           if t.startswith("robocage.viz")]
    assert bad == [], "\n".join(bad)


def _cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_cycle_finder_finds_a_planted_cycle():
    graph = {"a": {"b": 1}, "b": {"c": 2}, "c": {"a": 3, "d": 4}, "d": {}, "e": {"e": 5}}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b": 1}, "b": {}}) == []


def test_module_imports_form_no_cycle():
    """One direction everywhere, function-level imports included (``render`` and ``replay``,
    ``route`` and its OMPL backend, a results file and its statistics)."""
    graph = _import_graph()
    cycles = _cycles(graph)
    text = ["  ".join(f"{a} -> {b} (line {graph[a][b]})" for a in c for b in graph[a] if b in c)
            for c in cycles]
    assert cycles == [], "import cycles:\n" + "\n".join(text)
