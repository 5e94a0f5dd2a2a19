"""Shared test configuration: say what ``make test`` leaves to ``make test-all``.

``make test`` runs the suite without the tests marked ``slow`` (``-m "not slow"``); each of
those has a cheaper test of the same property in the default run (for the documented
snippets: every command parsed and every Python block resolved,
``test_every_documented_snippet_parses_without_running_it``). ``make test-all`` and CI run
everything.
"""

from __future__ import annotations

import pytest

_DESELECTED = {"n": 0}


def pytest_deselected(items):
    _DESELECTED["n"] += len(items)


def pytest_sessionfinish(session):
    out = getattr(session.config, "workeroutput", None)  # an xdist worker: tell the controller
    if out is not None:
        out["robocage_deselected"] = _DESELECTED["n"]


@pytest.hookimpl(optionalhook=True)  # an xdist hook
def pytest_testnodedown(node, error):
    n = getattr(node, "workeroutput", {}).get("robocage_deselected", 0)
    _DESELECTED["n"] = max(_DESELECTED["n"], n)  # every worker collects and deselects the same


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    expr = config.getoption("markexpr", "") or ""
    if "not slow" in expr and _DESELECTED["n"]:
        terminalreporter.write_line(
            f"robocage: {_DESELECTED['n']} slow test(s) not run (the documented snippets run as "
            "written, the wheel, the strict docs build, long episodes): `make test-all` runs "
            "them, as CI does")
