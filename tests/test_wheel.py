"""The wheel installs into a clean virtual environment and runs ``robocage plan``.

The wheel is built from this checkout with ``python -m build`` and installed (without its
dependencies) into a fresh venv. Only its **core** dependencies are then made visible: the
distributions its ``Requires-Dist`` (without extras) names, and theirs, are linked from the
running interpreter's site-packages into one folder that a ``.pth`` file adds. So the test
needs no network beyond the build backend, robocage itself comes from the wheel with its data
files and schemas, and MuJoCo, trimesh, Dask and gymnasium are absent, as after
``pip install robocage``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CLEAN_ENV = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}

pytestmark = pytest.mark.slow


def _run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    pytest.importorskip("build")
    out = tmp_path_factory.mktemp("dist")
    # build from a copy, so the build's scratch files never land in the checkout
    src = tmp_path_factory.mktemp("src") / "robocage"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "out", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache"))
    res = _run([sys.executable, "-m", "build", "--wheel", "--outdir", str(out), str(src)],
               env=CLEAN_ENV)
    offline = ("Could not find a version", "No matching distribution", "NewConnectionError",
               "Failed to establish a new connection", "Temporary failure in name resolution")
    if res.returncode != 0 and any(m in res.stdout + res.stderr for m in offline):
        pytest.skip("the build backend cannot be fetched (no package index)")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    wheels = list(out.glob("robocage-*.whl"))
    assert len(wheels) == 1
    return wheels[0]


def _core_closure(wheel: Path) -> list:
    """The installed distributions the wheel's core requirements need, recursively."""
    import zipfile
    from email.parser import Parser
    from importlib.metadata import PackageNotFoundError, distribution

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    with zipfile.ZipFile(wheel) as zf:
        meta = next(n for n in zf.namelist() if n.endswith(".dist-info/METADATA"))
        reqs = Parser().parsestr(zf.read(meta).decode()).get_all("Requires-Dist") or []
    seen: dict = {}
    stack = list(reqs)
    while stack:
        req = Requirement(stack.pop())
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue  # an extra's requirement, or not for this platform
        name = canonicalize_name(req.name)
        if name in seen:
            continue
        try:
            dist = distribution(req.name)
        except PackageNotFoundError:
            pytest.fail(f"core dependency {req.name} is not installed here")
        seen[name] = dist
        stack += dist.requires or []
    return list(seen.values())


def _link_core(wheel: Path, target: Path) -> list[str]:
    """Link the top-level files of every core distribution into ``target``; return names."""
    target.mkdir()
    names = []
    for dist in _core_closure(wheel):
        names.append(dist.metadata["Name"].lower())
        base = Path(dist.locate_file(""))
        for top in {Path(f).parts[0] for f in dist.files or []}:
            src = base / top
            if top in ("..", "__pycache__") or not src.exists() or (target / top).exists():
                continue
            (target / top).symlink_to(src)
    return names


def test_wheel_installs_and_plans_in_a_clean_venv(wheel, tmp_path):
    venv = tmp_path / "venv"
    assert _run([sys.executable, "-m", "venv", "--without-pip", str(venv)]).returncode == 0
    py = venv / "bin" / "python"
    res = _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps",
                "--no-index", "--quiet", str(wheel)], env=CLEAN_ENV)
    assert res.returncode == 0, res.stderr[-2000:]
    site = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
                .stdout.strip())
    core = _link_core(wheel, tmp_path / "core-deps")
    for heavy in ("mujoco", "trimesh", "dask", "gymnasium", "coacd", "manifold3d"):
        assert heavy not in core, f"{heavy} is a core dependency"
    assert {"numpy", "scipy", "shapely", "numba", "jsonschema"} <= set(core)
    (site / "zz_deps.pth").write_text(str(tmp_path / "core-deps") + "\n")
    env = CLEAN_ENV
    where = _run([str(py), "-c", "import robocage, robocage.schema as s; "
                  "print(robocage.__file__); print(robocage.__version__); "
                  "print(len(s.load('plan')))"], cwd=tmp_path, env=env)
    lines = where.stdout.split()
    assert where.returncode == 0, where.stderr[-2000:]
    assert lines[0].startswith(str(venv)), f"robocage imported from {lines[0]}"
    res = _run([str(venv / "bin" / "robocage"), "plan", "--shape", "paper:b", "--json"],
               cwd=tmp_path, env=env)
    assert res.returncode == 0, res.stderr[-2000:]
    data = json.loads(res.stdout)
    assert data["robot_count"] == 3 and data["verdict"] == "caged"
    assert data["schema_version"]
    # the extras are absent, and asking for them says which one to install, in one line
    for argv, extra in ((["simulate", "--shape", "paper:b", "--max-time", "1"], "sim"),
                        (["plan", "--shape", "sample:bracket"], "mesh")):
        res = _run([str(venv / "bin" / "robocage"), *argv], cwd=tmp_path, env=env)
        assert res.returncode == 2, res.stderr[-2000:]
        assert res.stderr.count("\n") == 1 and f"pip install 'robocage[{extra}]'" in res.stderr
    res = _run([str(py), "-c", "import robocage, sys; from robocage.schema import validate, load;"
                " import json; validate({'x': 1}, 'plan')"], cwd=tmp_path, env=env)
    assert "does not match its schema" in res.stderr  # jsonschema is core
