"""Fuzz: garbage on every subcommand's parser and on the shape parser never crashes.

Hypothesis generates argument lists for every subcommand (known flags with garbage values,
unknown flags, stray tokens) and shape specifications. They run in ONE child process with a
memory bound (``resource.setrlimit``) and a per-case time bound (``signal.alarm``), so a
runaway input cannot take the machine down. Each case must exit 0 or 2, print no traceback
and at most one ``robocage: error:`` line; the shape parser must return a shape or raise a
:class:`robocage.errors.RobocageError`. Every generated argument list holds at least one
value that is invalid for its flag, so no case starts a long computation.

Then every case of the "trust nothing stored" review, grouped by **input path** (the command
line, sweep configurations, stored plans, results files, output paths, cluster addresses,
the Python API and the environment): each must give its one clean line (or the right
result). A test derives the file inputs of every subcommand from the parser and fails when
one has no case here, so a new input path cannot skip validation unnoticed.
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
                elif case["kind"] == "py":  # the Python API: a typed error, one line
                    try:
                        exec(case["code"], {{}})
                        result["code"] = 0
                    except RobocageError as exc:
                        print(f"robocage: error: {{exc}}", file=sys.stderr)
                        result["code"] = 2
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
        env = {**os.environ, "MUJOCO_GL": "egl", "ROBOCAGE_DEBUG": "0", "TOY_SLEEP": "0",
               "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), str(ROOT / "tests" / "fixtures")])}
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
    "path": ["/sys/x/y.png", "/dev/null/x.json", "/proc/x/y.png"],  # refused up front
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


# --------------------------------------------------------------------------- by input path

#: (input path, case) -> (argv or Python code, expected exit code, regex on stderr)
TOY = ('episode = "toy_episodes:toy_episode"\nplanner = "toy_episodes:toy_plan"\n'
       'objects = ["paper:b"]\nrobots = [3]\nnoises = [0.0]\nseeds = 1\nperiods = [0.064]\n')
SWEEP_HEAD = 'objects = ["paper:b"]\nrobots = [3]\nnoises = [0.0]\nseeds = 1\n'


def _files(d: Path) -> None:
    """Write every input file of the cases below into the child's scratch folder ``d``."""
    from robocage._json import dumps
    from robocage.experiments.config import SweepConfig
    from robocage.experiments.registry import BUILTIN_PLANNERS
    from robocage.experiments.tasks import _Planner
    from robocage.planner import plan
    from robocage.versions import versions

    w = lambda name, text: (d / name).write_text(text)  # noqa: E731
    w("p11.toml", SWEEP_HEAD + "periods = [11.0]\n")
    w("maxtime.toml", SWEEP_HEAD + "periods = [0.064]\n[defaults]\nmax_time = 1e9\n")
    w("r1000.toml", 'objects = ["paper:b"]\nrobots = [1000]\nnoises = [0.0]\nseeds = 1\n'
      "periods = [0.064]\n")
    w("big.toml", 'objects = ["paper:b"]\nrobots = [3]\nseeds = 1\nperiods = ['
      + ",".join(f"{0.01 + i * 1e-4:.4f}" for i in range(1000)) + "]\nnoises = ["
      + ",".join(f"{i * 1e-4:.4f}" for i in range(500)) + "]\n")
    w("nest.toml", SWEEP_HEAD + "periods = " + "[" * 5000 + "0.1" + "]" * 5000 + "\n")
    w("radius.toml", SWEEP_HEAD + 'periods = [0.064]\n[defaults]\nrobot_radius = "0.15"\n')
    pl = plan("paper:b", 0.15)
    doc = pl.to_json()
    w("plan.json", dumps(doc))
    spread = [[1.6 * x, 1.6 * y] for x, y in doc["robot_positions"]]
    w("tampered.json", dumps({**doc, "robot_positions": spread}))
    w("zero.json", dumps({**doc, "robot_positions": [[0.0, 0.0]] * 3}))
    w("shape.json", '{"type": "polygon", "vertices": [[0, 0], [1, 0], [0, 1]]}')
    w("garbage.json", '{"garbage": 1}')
    # a results file whose plan row (under the key the sweep would use) was moved to (0, 0)
    real = SweepConfig.from_dict({"objects": ["paper:b"], "robots": [3], "periods": [0.064],
                                  "noises": [0.0], "seeds": 1,
                                  "defaults": {"max_time": 0.2}})
    key = _Planner(real, BUILTIN_PLANNERS["plan"], {}, lambda _: None).key("paper:b", 3, {
        "max_time": 0.2})
    row = {"type": "plan", "key": key, "status": "ok", "shape_spec": "paper:b", "request": 3,
           "robot_count": 3, "plan": {**doc, "robot_positions": [[0.0, 0.0]] * 3},
           "error": None, "planar_mode": "band", "plan_seconds": 0.1, "versions": versions()}
    w("real.toml", 'objects = ["paper:b"]\nrobots = [3]\nnoises = [0.0]\nseeds = 1\n'
      'periods = [0.064]\nresults = "moved.jsonl"\n[defaults]\nmax_time = 0.2\n')
    w("moved.jsonl", dumps(row) + "\n")
    w("garbage.jsonl", dumps({**row, "plan": {"garbage": 1}}) + "\n")
    episode = {"type": "episode", "key": "e0", "status": "ok", "plan_key": key,
               "spec": {"shape_spec": "paper:b", "robot_count": 3, "max_time": 0.2},
               "result": {"outcome": "delivered"}, "versions": versions()}
    w("replay.jsonl", dumps(episode) + "\n" + dumps(row) + "\n")
    with open(d / "huge.jsonl", "wb") as fh:  # 300 MiB (sparse), no newline after row 1
        fh.write(dumps({"type": "meta", "config": {}}).encode() + b"\n")
        fh.truncate(300 * 2**20)
    w("toy.toml", TOY + 'results = "toy.jsonl"\n')
    os.symlink("/dev/full", d / "full.png")
    # mesh files whose parsers fail inside (PLY: an index error, OBJ: a broadcast error,
    # OFF: int('X')): the message must be the user's terms, not the parser's
    w("bad.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n")
    w("bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3 4\nv\n")
    w("bad.off", "OFF\nX 1 0\n")


CASES: dict[str, dict[str, tuple]] = {
    "command line": {
        "simulate --robots 1": (["simulate", "--shape", "paper:b", "--robots", "1"], 2,
                                r"--robots: must be in 3\.\.64, got '1'"),
        "simulate --robots 2": (["simulate", "--shape", "paper:b", "--robots", "2"], 2,
                                r"--robots: must be in 3\.\.64, got '2'"),
        "plan --robots 2": (["plan", "--shape", "paper:b", "--robots", "2"], 2,
                            r"--robots: must be in 3\.\.64, got '2'"),
        "simulate --period 11": (["simulate", "--shape", "paper:b", "--period", "11"], 2,
                                 r"--period: must be in \[0\.002, 10\] s"),
        "--robot-radius 1e308": (["plan", "--shape", "paper:b", "--robot-radius", "1e308"], 2,
                                 r"--robot-radius: must be in \(0, 10\] m, got '1e308'"),
        "rect 1,001,000 m": (["plan", "--shape", "rect:1001000,1"], 2,
                             r"rectangle width 1001000 m exceeds the limit of 1000000 m"),
    },
    "mesh file": {
        "truncated PLY": (["plan", "--shape", "bad.ply"], 2,
                          r"bad\.ply is not a readable PLY mesh: its 68 bytes do not parse"),
        "truncated OBJ": (["plan", "--shape", "bad.obj"], 2, r"not a readable OBJ mesh|holds no"),
        "OFF with a letter": (["plan", "--shape", "bad.off"], 2,
                              r"bad\.off is not a readable OFF mesh"),
    },
    "sweep configuration": {
        "periods = [11.0]": (["sweep", "p11.toml"], 2,
                             r"periods\[0\]: period 11 s is above the limit of 10 s"),
        "max_time = 1e9": (["sweep", "maxtime.toml"], 2, r"\[defaults\] max_time: max_time "
                           r"1000000000 s is above the limit of 3600 s"),
        "robots = [1000]": (["sweep", "r1000.toml"], 2, r"robot_count 1000 is above the "
                            r"limit of 64 \(the limit of --robots\)"),
        "1000 x 500 grid": (["sweep", "big.toml"], 2, r"grid 'main' has 500000 episodes \(.*"
                            r"1000 periods x 500 noises x 1 seed\), more than the limit"),
        "nested 5000 deep": (["sweep", "nest.toml"], 2, r"nest more than 32 deep"),
        "robot_radius = '0.15'": (["sweep", "radius.toml"], 2,
                                  r"robot_radius must be a number, got '0\.15'"),
        "experiment --config": (["experiment", "paper", "--config", "p11.toml", "--out", "e"],
                                2, r"period 11 s is above the limit of 10 s"),
    },
    "stored plan": {
        "--plan tampered": (["simulate", "--shape", "paper:b", "--plan", "tampered.json"], 2,
                            r"plan file tampered\.json: stored plan does not re-certify: the "
                            r"stored verdict is caged, the certified test now gives escapes"),
        "--plan robots at (0, 0)": (["simulate", "--shape", "paper:b", "--plan", "zero.json"],
                                    2, r"robots 0 and 1 are 0 m apart"),
        "--plan of another shape": (["simulate", "--shape", "paper:a", "--plan", "plan.json"],
                                    2, r"it is for shape 'paper:b'"),
        "--plan is a shape": (["simulate", "--shape", "paper:b", "--plan", "shape.json"], 2,
                              r"holds a shape .*not a plan"),
        "--plan garbage": (["simulate", "--shape", "paper:b", "--plan", "garbage.json"], 2,
                           r"is not a robocage plan: it lacks the field 'robot_count'"),
        "resume: plan row moved": (["sweep", "real.toml"], 2, r"results file .*moved\.jsonl "
                                   r"line 1 \(plan row 'plan\|paper:b\|3\|.*\): stored plan "
                                   r"does not re-certify: robots 0 and 1 are 0 m apart"),
        "resume: garbage plan row": (["sweep", "real.toml", "--results", "garbage.jsonl"], 2,
                                     r"garbage\.jsonl line 1 \(plan row .*\): not a robocage "
                                     r"plan: it lacks the field 'robot_count'"),
        "replay: plan row moved": (["replay", "replay.jsonl", "--row", "0"], 2,
                                   r"replay\.jsonl line 2 \(plan row .*robots 0 and 1 are 0 m"),
    },
    "results file": {
        "300 MiB": (["sweep", "toy.toml", "--allow-code", "--results", "huge.jsonl",
                     "--workers", "1"], 2, r"huge\.jsonl is 300 MiB, larger than the limit "
                                           r"of 256 MiB"),
        "replay 300 MiB": (["replay", "huge.jsonl"], 2, r"300 MiB, larger than the limit"),
    },
    "output path": {
        "demo --out /proc/x": (["demo", "--out", "/proc/x", "--no-experiment"], 2,
                               r"/proc is a special file system"),
        "--plot /proc/x.png": (["plan", "--shape", "paper:b", "--plot", "/proc/x.png"], 2,
                               r"/proc is a special file system"),
        "plan --out /proc/p.json": (["plan", "--shape", "paper:b", "--out", "/proc/p.json"], 2,
                                    r"/proc is a special file system"),
        "--plot /sys/x.png": (["plan", "--shape", "paper:b", "--plot", "/sys/x.png"], 2,
                              r"/sys is a special file system"),
        "--plot link to /dev/full": (["plan", "--shape", "paper:b", "--plot", "full.png"], 2,
                                     r"it leads to /dev/full: /dev is a special file system"),
        "simulate --out /sys/run": (["simulate", "--shape", "paper:b", "--out", "/sys/run"], 2,
                                    r"/sys is a special file system"),
        "replay --video /proc": (["replay", "replay.jsonl", "--video", "/proc/v.mp4"], 2,
                                 r"video /proc/v.mp4: /proc is a special file system"),
        "report --out /proc": (["report", "replay.jsonl", "--out", "/proc/r"], 2,
                               r"/proc is a special file system"),
        "sweep --results /sys": (["sweep", "toy.toml", "--results", "/sys/r.jsonl"], 2,
                                 r"/sys is a special file system"),
        "experiment --out /proc": (["experiment", "paper", "--out", "/proc/p"], 2,
                                   r"/proc is a special file system"),
        "task --out /proc": (["task", "--world", "doorway", "--shape", "paper:a", "--out",
                              "/proc/t"], 2, r"/proc is a special file system"),
        "task --video /proc": (["task", "--world", "doorway", "--shape", "paper:a", "--video",
                                "/proc/v.gif"], 2, r"video /proc/v.gif: /proc is a special"),
        "check --plot /proc": (["check", "--shape", "paper:a", "--robots",
                                "[[0.68,0],[-0.68,0],[0,0.48],[0,-0.48]]", "--plot",
                                "/proc/c.png"], 2, r"/proc is a special file system"),
    },
    "cluster address": {
        "port 99999": (["sweep", "toy.toml", "--allow-code", "--scheduler",
                        "tcp://127.0.0.1:99999"], 2, r"port 99999 is not a TCP port"),
        "experiment port 99999": (["experiment", "paper", "--out", "e", "--scheduler",
                                   "tcp://127.0.0.1:99999"], 2, r"port 99999 is not a TCP port"),
    },
    "Python API": {
        "plan(robot_radius='0.15')": (
            "import robocage; robocage.plan('paper:b', robot_radius='0.15')", 2,
            r"robot radius must be a number, got '0\.15'"),
        "plan(robot_radius=1e308)": (
            "import robocage; robocage.plan('paper:b', robot_radius=1e308)", 2,
            r"robot radius 1e\+308 m is above the limit of 10 m"),
        "EpisodeSpec(robot_count=2)": (
            "from robocage.sim import EpisodeSpec; EpisodeSpec('paper:b', robot_count=2)", 2,
            r"robot_count must be at least 3, got 2"),
        "EpisodeSpec(max_time=1e9)": (
            "from robocage.sim import EpisodeSpec; EpisodeSpec('paper:b', max_time=1e9)", 2,
            r"max_time 1000000000 s is above the limit of 3600 s"),
        "Plan.from_json(garbage)": (
            "from robocage.planner import Plan; Plan.from_json({'robot_count': 3})", 2,
            r"not a robocage plan: it lacks the field 'shape'"),
    },
    "environment": {
        "step((5, 7)) with 3 robots": (
            "import numpy as np; from robocage.envs import RidgeTransportEnv as E\n"
            "env = E('paper:b', robot_count=3, max_time=1.0); env.reset(seed=0)\n"
            "env.step(np.zeros((5, 7)))", 2,
            r"action must have shape \(3, 2\) \(m/s, one \[vx, vy\] per robot\), got shape "
            r"\(5, 7\)"),
    },
}

#: file inputs of each subcommand, found in the parser (see test_every_input_path_has_cases)
FILE_DESTS = {"shape", "object", "plan", "config", "results", "source", "out", "plot",
              "video", "scheduler"}


@pytest.fixture(scope="module")
def path_child(tmp_path_factory):
    d = tmp_path_factory.mktemp("paths")
    _files(d)
    c = Child(d)
    yield c, d
    c.close()


@pytest.mark.parametrize("group, name", [(g, n) for g, cases in CASES.items() for n in cases])
def test_each_case_by_input_path_gives_its_one_line(path_child, group, name):
    import re

    child, d = path_child
    spec, code, pattern = CASES[group][name]
    case = ({"kind": "py", "code": spec} if isinstance(spec, str)
            else {"kind": "argv", "argv": spec})
    res = child.run(case)
    _check(res, f"{group}: {name}")
    assert res["code"] == code, f"{group}: {name}: exit {res['code']}: {res['stderr']!r}"
    lines = [ln for ln in res["stderr"].splitlines() if ln.startswith("robocage: error")]
    assert len(lines) == 1 and re.search(pattern, lines[0]), f"{group}: {name}: {lines!r}"
    assert not any(p.name.endswith(".corrupt") for p in d.iterdir())  # nothing was cut
    assert (d / "huge.jsonl").stat().st_size == 300 * 2**20  # refused before any repair


def test_every_input_path_has_cases():
    """A subcommand's file or address input without a case above fails here."""
    from robocage.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    covered = {(spec[0], tok) for cases in CASES.values() for spec, *_ in cases.values()
               if isinstance(spec, list) for tok in spec[1:] if tok.startswith("--")}
    positional_covered = {spec[0] for cases in CASES.values() for spec, *_ in cases.values()
                          if isinstance(spec, list)}
    missing = []
    for name, p in sub.choices.items():
        for a in p._actions:
            if a.dest not in FILE_DESTS:
                continue
            if not a.option_strings:
                if name not in positional_covered:
                    missing.append(f"{name} {a.dest}")
            elif a.dest not in ("shape", "object") and not any(
                    (name, o) in covered for o in a.option_strings):
                missing.append(f"{name} {a.option_strings[0]}")
    # --shape is the shape parser's input: fuzzed by test_shape_parser_survives_garbage
    assert missing == [], f"input paths without a case in CASES: {sorted(missing)}"
