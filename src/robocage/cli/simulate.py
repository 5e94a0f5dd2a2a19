"""``robocage simulate``: one transport episode in MuJoCo with formation control.

Example::

    robocage simulate --shape paper:b --robots 3 --period 0.064 --noise 0.01 --seed 0 \\
        --controller leader --out out/sim_b --animate --json

With ``--out DIR``: ``trajectory.npz``, ``metrics.json``, ``scene.xml`` (opens in MuJoCo's
viewer), ``distances.png``, ``paths.png``; with ``--animate`` also ``topview.gif`` (or
``.mp4``) and, where offscreen OpenGL works (``MUJOCO_GL=egl``), ``render.gif``/``.mp4``.
``--object`` is a deprecated alias of ``--shape``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from .._deprecation import deprecated
from .._io import read_text
from ..config import EPISODE_DEFAULTS as D
from ..errors import InvalidInputError, InvalidParameterError, RobocageError, ShapeFileError
from ._types import int_in, limited
from .common import (
    SHAPE_HELP,
    check_mesh_options,
    check_output_dir,
    dumps,
    finite_positive,
    format_eps,
    parse_floats,
    parse_size,
    print_json,
    warn,
)
from .outputs import episode_document

__all__ = ["register", "run", "load_plan", "verify_plan_file"]

def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "simulate", help="simulate a caging transport over the ridge in MuJoCo",
        description="Plan the least-robot robust cage (or use --robots K), then transport the "
                    "frictionless object over a ridge (0.2 rad slopes) to the goal region with "
                    "per-robot sampled formation control. Outcome: delivered, escaped, jammed, "
                    "timeout or unstable.")
    p.add_argument("--shape", default=None, metavar="SHAPE", help=SHAPE_HELP)
    p.add_argument("--object", default=None, metavar="SHAPE", help=argparse.SUPPRESS)
    p.add_argument("--planar-mode", choices=("band", "projection"), default=D.planar_mode,
                   help="planar caging shape of a ball or a mesh: band = what robots of robot "
                        "height can touch (default), projection = whole ground projection; "
                        "prisms and cylinders always use their footprint")
    p.add_argument("--units", choices=("m", "cm", "mm"), default=None,
                   help="length units of a mesh file (default m)")
    p.add_argument("--up", choices=("z", "y"), default=None,
                   help="up axis of a mesh file (default z)")
    p.add_argument("--height", type=limited("height"), default=None, metavar="M",
                   help="object height in m (default: the shape's own)")
    mass = p.add_mutually_exclusive_group()
    mass.add_argument("--mass", type=limited("mass"), default=None, metavar="KG",
                      help="object mass in kg (default 5)")
    mass.add_argument("--density", type=limited("density"), default=None, metavar="KG/M3",
                      help="object density in kg/m^3 (mass from the volume)")
    p.add_argument("--robots", type=limited("robot_count"), default=None, metavar="K",
                   help="number of robots (default: the planner's least number)")
    p.add_argument("--controller", choices=("virtual", "leader"), default=None,
                   help="formation controller: virtual leader (default) or the paper's "
                        "leader robot with followers")
    p.add_argument("--period", type=limited("period"), default=D.period, metavar="S",
                   help=f"control period of every robot in s (default {D.period:g})")
    p.add_argument("--noise", type=limited("noise"), default=D.noise, metavar="M",
                   help=f"Gaussian position error sigma in m (default {D.noise:g})")
    p.add_argument("--speed-noise", type=limited("speed_noise"), default=D.speed_noise,
                   metavar="M/S", help=f"Gaussian speed noise sigma in m/s (default {D.speed_noise:g})")
    p.add_argument("--seed", type=limited("seed"), default=D.seed,
                   help=f"random seed (default {D.seed})")
    p.add_argument("--max-time", type=limited("max_time"), default=D.max_time, metavar="S",
                   help=f"simulated time limit in s (default {D.max_time:g})")
    p.add_argument("--robot-radius", type=limited("robot_radius"), default=D.robot_radius,
                   metavar="M", help=f"robot radius in m (default {D.robot_radius:g})")
    p.add_argument("--robot-height", type=limited("robot_height"),
                   default=D.robot_height, metavar="M",
                   help=f"robot height in m (default {D.robot_height:g})")
    p.add_argument("--plan", metavar="FILE", help="reuse a plan JSON written by 'robocage plan'")
    p.add_argument("--obstacle", action="append", default=[], metavar="X,Y,R",
                   help="a round post (m) that the potential-field path avoids (repeatable)")
    p.add_argument("--out", metavar="DIR", help="write trajectory, metrics, figures and scene here")
    p.add_argument("--animate", action="store_true",
                   help="also write animations (top view; MuJoCo render where EGL works)")
    p.add_argument("--video-format", choices=("gif", "mp4"), default="gif",
                   help="animation format (default gif; mp4 needs imageio-ffmpeg)")
    p.add_argument("--frames", type=int_in(1, 10_000), default=150, metavar="N",
                   help="frames per animation, evenly spaced in time (default 150)")
    p.add_argument("--speed", type=float, default=None, metavar="X",
                   help="animation playback speed (default 1 = real time)")
    p.add_argument("--size", default=None, metavar="WxH", help="animation size in pixels")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def load_plan(path: str) -> Any:
    """Read a plan JSON written by ``robocage plan --json`` / ``--out`` (or the API)."""
    from ..planner import Plan

    text = read_text(path, "plan file", ShapeFileError)
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        msg = getattr(exc, "msg", "nested too deeply")
        raise ShapeFileError(f"plan file {path} is not valid JSON: {msg}") from None
    if isinstance(data, dict) and "plan" in data and isinstance(data["plan"], dict):
        data = data["plan"]
    if not isinstance(data, dict):
        raise InvalidParameterError(f"plan file {path} is not a plan (not a JSON object)")
    if "type" in data and "robot_positions" not in data and "positions" not in data:
        raise InvalidParameterError(f"plan file {path} holds a shape (JSON of type "
                                    f"{str(data.get('type'))[:40]!r}), not a plan: give it as "
                                    "--shape, or write a plan with 'robocage plan --out'")
    try:
        return Plan.from_json(data)  # also reads the plan JSON of robocage 0.1
    except (InvalidInputError, KeyError, TypeError, ValueError) as exc:
        why = str(exc).removeprefix("not a robocage plan: ")
        raise InvalidParameterError(f"plan file {path} is not a robocage plan: {why}") from None


def verify_plan_file(plan: Any, path: str, spec: Any) -> None:
    """Re-certify a ``--plan`` file for the episode ``spec`` (shape, robots, verdict)."""
    from ..planner.verify import verify_plan

    verify_plan(plan, f"plan file {path}", shape=spec.shape(), robot_radius=spec.robot_radius,
                robot_count=spec.robot_count,
                hint="write the plan again with 'robocage plan --out'")


def _spec(args: argparse.Namespace) -> Any:
    from ..sim import EpisodeSpec

    return EpisodeSpec(shape_spec=args.shape, robot_count=args.robots, period=args.period,
                       noise=args.noise, seed=args.seed, robot_radius=args.robot_radius,
                       robot_height=args.robot_height, planar_mode=args.planar_mode,
                       speed_noise=args.speed_noise, max_time=args.max_time,
                       controller=args.controller or D.controller, height=args.height,
                       mass=args.mass, density=args.density, units=args.units, up=args.up)


def _episode_config(args: argparse.Namespace) -> Any:
    if not args.obstacle:
        return None
    from ..sim import EpisodeConfig, SceneConfig

    obs = tuple(parse_floats(o, 3, "--obstacle") for o in args.obstacle)
    return EpisodeConfig(scene=SceneConfig(obstacles=obs))


def _validate(args: argparse.Namespace) -> Path | None:
    if args.object is not None:
        deprecated("--object", "--shape")
        warn("--object is deprecated, use --shape")
        if args.shape is not None and args.shape != args.object:
            raise InvalidParameterError("give the shape once: --shape (--object is its "
                                        "deprecated alias)")
        args.shape = args.object
    if args.shape is None:
        raise InvalidParameterError("the following arguments are required: --shape")
    check_mesh_options(args.shape, args.units, args.up)
    if args.animate and not args.out:
        raise InvalidParameterError("--animate needs --out DIR")
    if not 1 <= args.frames <= 10_000:
        raise InvalidParameterError(f"--frames must be in 1..10000, got {args.frames}")
    if args.speed is not None:
        finite_positive("--speed", args.speed, 1000.0)
    if args.size is not None:
        parse_size(args.size)
    return check_output_dir(args.out)


def _write_outputs(result: Any, out: Path, args: argparse.Namespace, doc: dict,
                   notes: list[str]) -> dict[str, str]:
    """Write the episode's files to ``out`` (created here); return name -> path."""
    out.mkdir(parents=True, exist_ok=True)
    files = {k: str(v) for k, v in result.save(str(out)).items()}
    metrics = out / "metrics.json"
    metrics.write_text(dumps(doc) + "\n")  # the documented vocabulary, with schema_version
    files["metrics"] = str(metrics)
    if args.animate:
        ext = args.video_format
        size = None if args.size is None else parse_size(args.size)
        speed = 1.0 if args.speed is None else args.speed
        from ..viz.sim import animate_topview

        top_kw: dict[str, Any] = {} if size is None else {"size": size}
        from ._progress import FrameProgress

        files["topview"] = str(animate_topview(result, str(out / f"topview.{ext}"),
                                               max_frames=args.frames, speed=speed,
                                               progress=FrameProgress(f"topview.{ext}"),
                                               **top_kw))
        try:
            from ..sim.render import render_video

            render_kw: dict[str, Any] = ({} if size is None
                                         else {"width": size[0], "height": size[1]})
            files["render"] = str(render_video(result, str(out / f"render.{ext}"),
                                               max_frames=args.frames, speed=speed,
                                               progress=FrameProgress(f"render.{ext}"),
                                               **render_kw))
        except RobocageError as exc:
            notes.append(f"MuJoCo render skipped: {exc}")
    return files


def run(args: argparse.Namespace) -> int:
    out = _validate(args)
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported
    from ..sim import run_episode

    spec = _spec(args)
    config = _episode_config(args)
    plan = load_plan(args.plan) if args.plan else None
    if plan is not None:
        verify_plan_file(plan, args.plan, spec)
    result = run_episode(spec, plan, config=config)
    doc = episode_document(result)
    files: dict[str, str] = {}
    notes: list[str] = []
    if out is not None:
        try:
            files = _write_outputs(result, out, args, doc, notes)
        except OSError as exc:
            fallback = Path(tempfile.mkdtemp(prefix="robocage-simulate-"))
            warn(f"could not write the episode to {out} ({exc.strerror or exc}); "
                 f"writing it to {fallback} instead")
            files = _write_outputs(result, fallback, args, doc, notes)
    if args.json:
        print_json({**doc, "files": files, "notes": notes})
        return 0
    print("\n".join(format_episode(result, doc, files, notes)))
    return 0


def format_episode(result: Any, doc: dict, files: dict[str, str], notes: list[str]) -> list[str]:
    """Text lines of an episode (every length in metres)."""
    spec = result.spec
    eps = format_eps(doc.get("eps_star"), bool(doc.get("eps_star_capped")))
    ttg = "-" if doc.get("time_to_goal") is None else f"{doc['time_to_goal']:.2f} s"
    lines = [
        f"outcome:          {result.outcome} ({result.reason})",
        f"shape:            {doc.get('shape_spec')} (planar mode {doc['planar_mode']}, units "
        f"{doc.get('units') or 'm'}), controller {doc['controller']}",
        f"robots:           {doc['robot_count']}, period {spec.period * 1000:g} ms, noise "
        f"{spec.noise:g} m, seed {spec.seed}",
        f"formation error:  max {result.max_formation_error:.4f} m (rigid fit) vs plan "
        f"eps* {eps}; tracking max {result.max_tracking_error:.4f} m",
        f"time to goal:     {ttg}",
        f"simulated:        {result.sim_seconds:.2f} s in {result.wall_seconds:.2f} s wall "
        f"(real-time factor {result.realtime_factor:.0f}x; one-time set-up "
        f"{result.setup_seconds:.2f} s and planning {result.plan_seconds:.2f} s not counted)",
        f"certified test:   {result.cage_verdict or 'not run'} ({result.cage_checks} "
        f"check{'' if result.cage_checks == 1 else 's'})",
    ]
    for name, path in files.items():
        lines.append(f"{name + ':':<18}{path}")
    lines.extend(notes)
    return lines
