"""The documentation lives in the repository and says what the code does.

Nothing points outside the repository, the README's links resolve, the design document
defines every name the outputs use, the release files agree on the version, and the API
reference builds strictly (slow).

**Every documented path works as written.** Each ```` ```python ```` block of the README and
of ``docs/*.md`` runs as it is, in a fresh process from a fresh empty folder; each shell
block (```` ```sh ````, ```` ```bash ````, ```` ```console ````) runs its ``robocage ...``
lines in order, through ``bash``, in a fresh folder of its own (other lines, such as
``make``, are not run). A ```` ```toml ```` block whose first line is ``# NAME.toml`` is
written to ``NAME.toml`` in that folder first. Every command must exit 0, except one that
asks for a viewer window, which must say in one line that there is no display. Blocks that
simulate, sweep, render, read a mesh or plan a task in a world are marked slow; the default
run (``make test``, without the slow tests) still parses every documented command with the CLI's
own parser and checks that every Python block compiles and names only what exists.
"""

from __future__ import annotations

import ast
import importlib
import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import robocage

ROOT = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = {".py", ".md", ".toml", ".yml", ".yaml", ".cff", ".txt", ".json", ".cfg"}
OUTSIDE = ("DESIGN" + ".md", "../" + "shared", "/work/" + "shared")


def _repo_files():
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                         cwd=ROOT, capture_output=True, text=True, check=False).stdout.split()
    files = [ROOT / f for f in out] if out else list(ROOT.rglob("*"))
    return [f for f in files if f.suffix in TEXT_SUFFIXES and f.is_file()
            and ".venv" not in f.parts and "out" not in f.parts]


def test_nothing_points_outside_the_repository():
    hits = []
    for f in _repo_files():
        text = f.read_text(encoding="utf-8", errors="replace")
        for needle in OUTSIDE:
            if needle in text:
                hits.append(f"{f.relative_to(ROOT)}: {needle}")
    assert hits == [], "\n".join(hits)


def test_readme_links_resolve():
    text = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#\s]+)\)", text)
    assert links, "the README links its docs"
    missing = [link for link in links if "://" not in link and not (ROOT / link).exists()]
    assert missing == []


def test_design_defines_every_name():
    text = (ROOT / "docs" / "design.md").read_text()
    for term in ("Object frame", "C-obstacle", "Caged", "Immobilization", "Difference body",
                 "e_t", "Feasible formation", "tau_max", "T_tau", "Scatter", "Fine tuning",
                 "Tolerance eps", "Verdicts", "planar mode", "virtual", "leader", "band",
                 "projection", "cap of the test"):
        assert term in text, term
    assert "## The certificates and their bounds" in text
    assert "## The simulation model" in text


def test_release_files_agree_on_the_version():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    version = meta["version"]
    assert robocage.__version__ == version
    assert f"## {version}" in (ROOT / "CHANGELOG.md").read_text()
    cff = (ROOT / "CITATION.cff").read_text()
    assert f'version: "{version}"' in cff and "Robust Caging" in cff
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert meta["license"] == "MIT"


def test_readme_bad_input_paragraph_names_the_limits():
    text = (ROOT / "README.md").read_text()
    para = text[text.index("**Bad input.**"):]
    para = para[:para.index("\n\n")]
    from robocage.cli.common import MAX_SAMPLES

    assert f"{MAX_SAMPLES:,}" in para
    for word in ("robot counts", "periods", "seeds", "2,000 vertices", "object sizes", "200,000"):
        assert word in para, word


@pytest.mark.slow
def test_api_reference_builds_strictly(tmp_path):
    pytest.importorskip("mkdocstrings")
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                          str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True,
                         timeout=600, env={"NO_MKDOCS_2_WARNING": "1",
                                           "PATH": "/usr/bin:/bin",
                                           "PYTHONPATH": str(ROOT / "src")})
    assert res.returncode == 0, res.stderr[-3000:]
    assert (tmp_path / "site" / "design" / "index.html").exists()
    assert "check_cage" in (tmp_path / "site" / "api" / "cspace" / "index.html").read_text()
    # numpy-style docstrings in Markdown: no Sphinx role is rendered literally
    api = "".join(p.read_text() for p in (tmp_path / "site" / "api").rglob("index.html"))
    for role in (":func:", ":mod:", ":class:", ":meth:", ":attr:", ":data:", ":exc:"):
        assert role not in api, role
    # the deprecated 0.1 aliases are not in the table of contents
    planner = (tmp_path / "site" / "api" / "planner" / "index.html").read_text()
    assert 'id="robocage.planner.Plan.world_positions"' in planner
    for alias in ("k", "positions", "contacts", "tolerance", "seconds"):
        assert f'id="robocage.planner.Plan.{alias}"' not in planner, alias
    home = (tmp_path / "site" / "index.html").read_text()
    assert "img/plan-paper-a.png" in home and "pip install" in home


# --------------------------------------------------------------------------- snippets

DOCS = ["README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md"))]
_FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```", re.S | re.M)
_SLOW = re.compile(r"simulate|run_episode|gym\.make|experiment |sweep |replay |report |--terrain"
                   r"|sample:|sample_mesh|from_mesh|robocage task |plan_task|World")
SNIPPET_SECONDS = 900


def _blocks(name: str) -> list[tuple[str, str]]:
    return [(m.group(1), m.group(2)) for m in _FENCE.finditer((ROOT / name).read_text())]


def _commands(body: str) -> list[str]:
    """The ``robocage`` lines of a shell block, continuation lines joined, prompts removed."""
    out, cur = [], ""
    for raw in body.splitlines():
        line = raw[2:] if raw.startswith("$ ") else raw
        cur = f"{cur} {line.strip()}" if cur else line.strip()
        if cur.endswith("\\"):
            cur = cur[:-1].rstrip()
            continue
        if cur.startswith("robocage "):
            out.append(cur)
        cur = ""
    return out


def _toml_files(name: str) -> dict[str, str]:
    files = {}
    for lang, body in _blocks(name):
        first = body.splitlines()[0] if body.strip() else ""
        m = re.fullmatch(r"#\s*([\w.-]+\.toml)\s*", first)
        if lang == "toml" and m:
            files[m.group(1)] = body
    return files


def _cases():
    for name in DOCS:
        n = 0
        for lang, body in _blocks(name):
            if lang == "python" or (lang in ("sh", "bash", "console") and _commands(body)):
                n += 1
                kind = "python" if lang == "python" else "shell"
                marks = [pytest.mark.slow] if _SLOW.search(body) else []
                yield pytest.param(name, kind, body, id=f"{name}:{kind}{n}", marks=marks)


def _env(bin_dir: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY",
                                                            "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(ROOT / "src")
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.fixture(scope="module")
def robocage_bin(tmp_path_factory) -> Path:
    """A ``robocage`` on PATH that runs this checkout with this interpreter."""
    d = tmp_path_factory.mktemp("bin")
    exe = d / "robocage"
    exe.write_text(f"#!/bin/sh\nexec {sys.executable} -m robocage \"$@\"\n")
    exe.chmod(0o755)
    return d


def test_the_docs_have_snippets_to_run():
    kinds = {(p.values[0], p.values[1]) for p in _cases()}
    assert ("README.md", "python") in kinds and ("README.md", "shell") in kinds
    assert ("docs/index.md", "python") in kinds and ("docs/envs.md", "shell") in kinds


def _resolve(module: str, names: list[str]) -> list[str]:
    """The ``names`` that ``module`` lacks (as attributes or submodules)."""
    mod = importlib.import_module(module)
    missing = []
    for n in names:
        if not hasattr(mod, n):
            try:
                importlib.import_module(f"{module}.{n}")
            except ModuleNotFoundError:
                missing.append(f"{module}.{n}")
    return missing


def test_every_documented_snippet_parses_without_running_it():
    """What the slow runs check first, in the default run: nothing documented has gone stale.

    Each documented ``robocage ...`` line (comments removed, quoted as a POSIX shell does)
    is accepted by the command line's parser (no unknown subcommand, option or choice); each
    Python block compiles, its imports resolve, and every ``robocage.NAME`` it uses exists.
    """
    from robocage.cli import build_parser

    parser = build_parser()
    bad: list[str] = []
    n_cmd = n_py = 0
    for p in _cases():
        name, kind, body = p.values
        if kind == "shell":
            for cmd in _commands(body):
                argv = shlex.split(cmd, comments=True)
                assert argv[0] == "robocage", cmd
                try:
                    parser.parse_args(argv[1:])
                except SystemExit as exc:
                    bad.append(f"{name}: {cmd} (exit {exc.code})")
                n_cmd += 1
            continue
        n_py += 1
        tree = ast.parse(body, filename=name)
        compile(tree, name, "exec")
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                bad += [f"{name}: {m}" for m in _resolve(node.module, [a.name for a in node.names])]
            elif isinstance(node, ast.Import):
                for a in node.names:
                    importlib.import_module(a.name)
            elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                  and node.value.id == "robocage"):
                bad += [f"{name}: {m}" for m in _resolve("robocage", [node.attr])]
    assert bad == [], "\n".join(bad)
    assert n_cmd >= 10 and n_py >= 3, (n_cmd, n_py)
    # the checks have teeth: a stale option and a stale name are caught
    with pytest.raises(SystemExit):
        parser.parse_args(["plan", "--shape", "paper:a", "--robot-radiuss", "0.15"])
    assert _resolve("robocage", ["plan", "no_such_function"]) == ["robocage.no_such_function"]


@pytest.mark.parametrize("name, kind, body", list(_cases()))
def test_documented_snippet_runs_as_written(name, kind, body, tmp_path, robocage_bin):
    env = _env(robocage_bin)
    if kind == "python":
        res = subprocess.run([sys.executable, "-c", body], cwd=tmp_path, capture_output=True,
                             text=True, timeout=SNIPPET_SECONDS, env=env)
        assert res.returncode == 0, f"{name}: python block failed\n{res.stderr[-3000:]}"
        return
    for fname, text in _toml_files(name).items():
        (tmp_path / fname).write_text(text)
    for cmd in _commands(body):
        res = subprocess.run(["bash", "-c", cmd], cwd=tmp_path, capture_output=True, text=True,
                             timeout=SNIPPET_SECONDS, env=env)
        if "--viewer" in cmd:  # documented as needing a display
            assert res.returncode == 2 and "display" in res.stderr, (cmd, res.stderr[-500:])
            assert res.stderr.count("\n") == 1
            continue
        assert res.returncode == 0, f"{name}: {cmd}\nexit {res.returncode}\n{res.stderr[-3000:]}"
        assert "Traceback" not in res.stderr
