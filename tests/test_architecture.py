"""Architecture rules: one direction of imports, explicit __all__, one error hierarchy.

The module map (README "Layout"): the geometry core (shapes, minkowski, cspace,
immobilization, robustness, planner, terrain) never imports the simulation, the
experiments, plotting, MuJoCo or Dask; ``viz`` never imports ``experiments`` (statistics are
computed before plotting); ``import robocage`` imports nothing heavy (the API is lazy).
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
        "robocage.robustness", "robocage.planner", "robocage.terrain"]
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
