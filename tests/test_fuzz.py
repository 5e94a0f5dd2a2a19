"""Fuzz: garbage on every subcommand's parser and on the shape parser never crashes.

Hypothesis generates argument lists for every subcommand (known flags with garbage values,
unknown flags, stray tokens) and shape specifications. They run in ONE child process with a
memory bound (``resource.setrlimit``) and a per-case time bound (``signal.alarm``), so a
runaway input cannot take the machine down. Each case must exit 0 or 2, print no traceback
and at most one ``robocage: error:`` line; the shape parser must return a shape or raise a
:class:`robocage.errors.RobocageError`. Every generated argument list holds at least one
value that is invalid for its flag, so no case starts a long computation.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
MEMORY_BYTES = 4_000_000_000
CASE_SECONDS = 20

CHILD = textwrap.dedent(r"""
    import contextlib, io, json, resource, signal, sys
    resource.setrlimit(resource.RLIMIT_AS, ({mem}, {mem}))

    class CaseTimeout(BaseException):
        pass

    def on_alarm(signum, frame):
        raise CaseTimeout()

    signal.signal(signal.SIGALRM, on_alarm)
    from robocage.cli import main
    from robocage.errors import RobocageError
    from robocage.shapes import parse_shape

    for line in sys.stdin:
        case = json.loads(line)
        out, err = io.StringIO(), io.StringIO()
        result = {{"code": None, "timeout": False, "other": None}}
        signal.alarm({secs})
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                if case["kind"] == "argv":
                    result["code"] = main(case["argv"])
                else:
                    try:
                        parse_shape(case["spec"])
                    except RobocageError:
                        pass
                    result["code"] = 0
        except CaseTimeout:
            result["timeout"] = True
        except BaseException as exc:  # what escaped: a failure of the test
            result["other"] = type(exc).__name__ + ": " + str(exc)[:200]
        finally:
            signal.alarm(0)
        result["stderr"] = err.getvalue()[:4000]
        print(json.dumps(result), flush=True)
""").format(mem=MEMORY_BYTES, secs=CASE_SECONDS)


class Child:
    """One long-lived bounded child process that runs cases sent as JSON lines."""

    def __init__(self, cwd):
        env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MUJOCO_GL": "egl",
               "ROBOCAGE_DEBUG": "0"}
        self.proc = subprocess.Popen([sys.executable, "-c", CHILD], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, env=env,
                                     cwd=str(cwd))  # garbage paths land in a scratch dir

    def run(self, case: dict) -> dict:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(case) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        assert line, f"child died on {case!r} (memory bound or crash)"
        return json.loads(line)

    def close(self):
        if self.proc.stdin:
            self.proc.stdin.close()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture(scope="module")
def child(tmp_path_factory):
    c = Child(tmp_path_factory.mktemp("fuzz"))
    yield c
    c.close()


GARBAGE = st.one_of(
    st.sampled_from(["", " ", "nan", "inf", "-inf", "-1", "0", "1e309", "-1e300", "1e300",
                     "abc", "[", "[[", "{}", "[]", "[[nan,1]]", "[[1,2],[1,2]]", "'", "\\",
                     "::", "rect:", "rect:1e300,1", "polygon:0,0;1,0", "paper:z", "circle:-1",
                     "/dev/null", "/nonexistent/x.png", "x.xyz", "\x00", "☃", "-", "--",
                     "1,2", "0,0,nan", "999999999999999999999", "regular:3.5,1",
                     "polygon:" + ";".join(f"{i},{i % 7}" for i in range(40)), "[" * 5000]),
    st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=30),
)

# a value that is wrong for each kind of flag, whatever else the case holds
BAD = {
    "int": ["x", "-5", "1.5", "", "1e9", "99999999999999"],
    "float": ["nan", "inf", "x", "", "-1e400", "1e999"],
    "shape": ["blob:1", "rect:nan,1", "polygon:0,0;1,1;1,0;0,1", "", "paper:q", "circle:0",
              "/nonexistent/shape.json", "x.stl"],
    "path": ["/nonexistent/dir/x.png", "/dev/null/x.json", "/proc/x/y.png"],
}


def _parser_flags():
    from robocage.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    flags = {}
    for name, p in sub.choices.items():
        opts = []
        for a in p._actions:
            if not a.option_strings or a.option_strings[0] in ("-h", "--help"):
                continue
            kind = ("shape" if a.dest in ("shape", "object") else
                    "path" if a.dest in ("plot", "out", "results") else
                    "int" if getattr(a.type, "__name__", "") in ("int", "integer") else
                    "float" if getattr(a.type, "__name__", "") in ("float", "number") else
                    None)
            opts.append((a.option_strings[0], a.nargs != 0, kind))
        positional = [a.dest for a in p._actions if not a.option_strings and a.dest != "help"]
        flags[name] = (opts, positional)
    return flags


FLAGS = _parser_flags()


@st.composite
def argv_cases(draw):
    command = draw(st.sampled_from(sorted(FLAGS)))
    opts, positional = FLAGS[command]
    argv = [command]
    argv += [draw(GARBAGE) for _ in positional]
    bad_opts = [o for o in opts if o[2] is not None]
    flag, _, kind = draw(st.sampled_from(bad_opts)) if bad_opts else (None, True, None)
    chosen = draw(st.lists(st.sampled_from(opts), max_size=4)) if opts else []
    for f, takes_value, _ in chosen:
        argv.append(f)
        if takes_value:
            argv.append(draw(GARBAGE))
    if flag is not None:
        argv += [flag, draw(st.sampled_from(BAD[kind]))]
    else:
        argv.append("--no-such-flag")
    if draw(st.booleans()):
        argv.insert(draw(st.integers(0, len(argv))), draw(GARBAGE))
    return argv


def _check(res: dict, case) -> None:
    assert res["other"] is None, f"{case!r} raised {res['other']}"
    assert not res["timeout"], f"{case!r} ran over {CASE_SECONDS} s"
    assert "Traceback" not in res["stderr"], f"{case!r} printed a traceback"
    errors = [ln for ln in res["stderr"].splitlines() if ln.startswith("robocage: error")]
    assert len(errors) <= 1, f"{case!r}: {res['stderr']!r}"
    assert "internal error" not in res["stderr"], f"{case!r}: {res['stderr']!r}"
    stray = [ln for ln in res["stderr"].splitlines() if ln and not ln.startswith("robocage: ")]
    assert stray == [], f"{case!r} printed {stray!r}"


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(argv=argv_cases())
def test_every_subcommand_survives_garbage(child, argv):
    res = child.run({"kind": "argv", "argv": argv})
    _check(res, argv)
    assert res["code"] in (0, 2), f"{argv!r} exited {res['code']}: {res['stderr']!r}"


SHAPE_HEADS = st.sampled_from(["rect:", "triangle:", "regular:", "circle:", "polygon:",
                               "paper:", "RECT:", "", "mesh:", "json:"])
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.integers(-10**30, 10**30).map(str), GARBAGE)


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(head=SHAPE_HEADS, parts=st.lists(NUMBERS, max_size=12),
       seps=st.lists(st.sampled_from([",", ";", " ", ":"]), min_size=12, max_size=12))
def test_shape_parser_survives_garbage(child, head, parts, seps):
    spec = head + "".join(p + s for p, s in zip(parts, seps[:len(parts)], strict=True))
    res = child.run({"kind": "shape", "spec": spec})
    _check(res, spec)
