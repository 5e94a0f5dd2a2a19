"""Architecture rules: one direction of imports, explicit __all__, one error hierarchy."""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys

import pytest

import robocage
from robocage import errors

CORE = ["robocage.shapes", "robocage.minkowski", "robocage.cspace", "robocage.immobilization",
        "robocage.robustness", "robocage.planner"]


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
    if name.rsplit(".", 1)[-1].startswith("_"):
        return
    assert hasattr(mod, "__all__"), f"{name} has no __all__"
    for sym in mod.__all__:
        assert hasattr(mod, sym), f"{name}.__all__ names missing {sym}"


def test_errors_are_one_hierarchy_with_builtin_bases():
    for name in errors.__all__:
        cls = getattr(errors, name)
        assert issubclass(cls, errors.RobocageError)
    assert issubclass(errors.InvalidShapeError, ValueError)
    assert issubclass(errors.ShapeFileError, OSError)
