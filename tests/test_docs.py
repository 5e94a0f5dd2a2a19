"""The documentation lives in the repository and says what the code does.

Nothing points outside the repository, the README's links resolve, the design document
defines every name the outputs use, the release files agree on the version, and the API
reference builds strictly (slow).
"""

from __future__ import annotations

import re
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
