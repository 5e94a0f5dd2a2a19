"""The wheel installs into a clean virtual environment and runs ``robocage plan``.

The wheel is built from this checkout with ``python -m build`` and installed (without its
dependencies) into a fresh venv. The dependencies are borrowed read-only from the running
interpreter's site-packages through a ``.pth`` file, so the test needs no network beyond the
build backend; robocage itself must come from the wheel, with its data files and schemas.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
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


def test_wheel_installs_and_plans_in_a_clean_venv(wheel, tmp_path):
    venv = tmp_path / "venv"
    assert _run([sys.executable, "-m", "venv", "--without-pip", str(venv)]).returncode == 0
    py = venv / "bin" / "python"
    res = _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps",
                "--no-index", "--quiet", str(wheel)], env=CLEAN_ENV)
    assert res.returncode == 0, res.stderr[-2000:]
    site = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
                .stdout.strip())
    (site / "zz_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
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
