"""Shared test configuration: say what ``make test`` leaves to ``make test-slow``.

``make test`` runs the suite without the tests marked ``slow`` (``-m "not slow"``). The
documented snippets have a cheaper stand-in there (every command parsed and every Python
block resolved, ``test_every_documented_snippet_parses_without_running_it``); the other
slow tests (the wheel in a clean venv, long episodes and sweeps) run only in
``make test-slow``. CI runs ``make test`` and then ``make test-slow``; ``make test-all``
runs everything at once.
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
            "written, the wheel, the strict docs build, long episodes): `make test-slow` runs "
            "them, as CI does after make test")
