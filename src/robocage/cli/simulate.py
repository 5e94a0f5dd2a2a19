"""``robocage simulate``: one transport episode in MuJoCo with formation control.

Example::

    robocage simulate --object paper:b --robots 3 --period 0.064 --noise 0.01 --seed 0 \\
        --out out/sim_b --animate --json

With ``--out DIR``: ``trajectory.npz``, ``metrics.json``, ``scene.xml`` (opens in MuJoCo's
viewer), ``distances.png``, ``paths.png``; with ``--animate`` also ``topview.gif`` (or
``.mp4``) and, where offscreen OpenGL works (``MUJOCO_GL=egl``), ``render.gif``/``.mp4``.
"""

from __future__ import annotations

import argparse
import json
import os

from .._io import read_text
from ..config import PAPER
from ..errors import InvalidParameterError, RobocageError, ShapeFileError
from .common import SHAPE_HELP, parse_floats, print_json

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate", help="simulate a caging transport over the ridge in MuJoCo",
        description="Plan the least-robot robust cage (or use --robots K), then transport the "
                    "frictionless object over a ridge (0.2 rad slopes) to the goal region with "
                    "per-robot sampled formation control. Outcome: delivered, escaped, jammed, "
                    "timeout or unstable.")
    p.add_argument("--object", required=True, metavar="SHAPE", help=SHAPE_HELP)
    p.add_argument("--planar-mode", choices=("band", "projection"), default="band",
                   help="planar shape of the ball paper:c (default band)")
    p.add_argument("--robots", type=int, default=None, metavar="K",
                   help="number of robots (default: the planner's least number)")
    p.add_argument("--period", type=float, default=0.064, metavar="S",
                   help="control period of every robot in s (default 0.064)")
    p.add_argument("--noise", type=float, default=PAPER.control_noise, metavar="M",
                   help=f"Gaussian position error sigma in m (default {PAPER.control_noise})")
    p.add_argument("--speed-noise", type=float, default=0.0, metavar="M/S",
                   help="Gaussian speed noise sigma in m/s (default 0)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--max-time", type=float, default=120.0, metavar="S",
                   help="simulated time limit in s (default 120)")
    p.add_argument("--robot-radius", type=float, default=PAPER.robot_radius, metavar="M",
                   help=f"robot radius in m (default {PAPER.robot_radius})")
    p.add_argument("--robot-height", type=float, default=PAPER.robot_height, metavar="M",
                   help=f"robot height in m (default {PAPER.robot_height})")
    p.add_argument("--plan", metavar="FILE", help="reuse a plan JSON written by 'robocage plan'")
    p.add_argument("--obstacle", action="append", default=[], metavar="X,Y,R",
                   help="a round post (m) that the potential-field path avoids (repeatable)")
    p.add_argument("--out", metavar="DIR", help="write trajectory, metrics, figures and scene here")
    p.add_argument("--animate", action="store_true",
                   help="also write animations (top view; MuJoCo render where EGL works)")
    p.add_argument("--video-format", choices=("gif", "mp4"), default="gif",
                   help="animation format (default gif; mp4 needs imageio-ffmpeg)")
    p.add_argument("--frames", type=int, default=150, metavar="N",
                   help="frames per animation, evenly spaced in time (default 150)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _load_plan(path: str):
    from ..planner import Plan

    text = read_text(path, "plan file", ShapeFileError)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ShapeFileError(f"plan file {path} is not valid JSON: {exc.msg}") from None
    if isinstance(data, dict) and "plan" in data and isinstance(data["plan"], dict):
        data = data["plan"]
    try:
        return Plan.from_json(data)
    except RobocageError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidParameterError(f"plan file {path} is not a plan: {exc}") from None


def run(args: argparse.Namespace) -> int:
    if args.animate and not args.out:
        raise InvalidParameterError("--animate needs --out DIR")
    if args.frames < 1:
        raise InvalidParameterError(f"--frames must be >= 1, got {args.frames}")
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported
    from ..sim import EpisodeSpec, run_episode

    spec = EpisodeSpec(object=args.object, robots=args.robots, period=args.period,
                       noise=args.noise, seed=args.seed, robot_radius=args.robot_radius,
                       robot_height=args.robot_height, planar_mode=args.planar_mode,
                       speed_noise=args.speed_noise, max_time=args.max_time)
    plan = _load_plan(args.plan) if args.plan else None
    config = None
    if args.obstacle:
        from ..sim import EpisodeConfig, SceneConfig

        obs = tuple(parse_floats(o, 3, "--obstacle") for o in args.obstacle)
        config = EpisodeConfig(scene=SceneConfig(obstacles=obs))
    result = run_episode(spec, plan, config=config)
    files: dict[str, str] = {}
    notes: list[str] = []
    if args.out:
        files.update(result.save(args.out))
        if args.animate:
            ext = args.video_format
            files["topview"] = result.animate(os.path.join(args.out, f"topview.{ext}"),
                                              max_frames=args.frames)
            try:
                from ..sim.render import render_video

                files["render"] = render_video(result, os.path.join(args.out, f"render.{ext}"),
                                               max_frames=args.frames)
            except RobocageError as exc:
                notes.append(f"MuJoCo render skipped: {exc}")
    if args.json:
        out = result.to_json()
        out["files"] = files
        out["notes"] = notes
        print_json(out)
        return 0
    tol = "none" if result.tolerance is None else f"{result.tolerance * 100:.2f} cm"
    ttg = "-" if result.time_to_goal is None else f"{result.time_to_goal:.2f} s"
    lines = [
        f"outcome:          {result.outcome} ({result.reason})",
        f"robots:           {result.robots}, period {spec.period * 1000:g} ms, noise "
        f"{spec.noise * 100:g} cm, seed {spec.seed}",
        f"formation error:  max {result.max_formation_error * 100:.2f} cm (rigid fit) vs plan "
        f"tolerance eps* {tol}; tracking max {result.max_tracking_error * 100:.2f} cm",
        f"time to goal:     {ttg}",
        f"simulated:        {result.sim_seconds:.2f} s in {result.wall_seconds:.2f} s wall "
        f"(real-time factor {result.realtime_factor:.0f}x; planning {result.plan_seconds:.2f} s)",
        f"certified test:   {result.cage_verdict or 'not run'} ({result.cage_checks} calls)",
    ]
    for name, path in files.items():
        lines.append(f"{name + ':':<18}{path}")
    lines.extend(notes)
    print("\n".join(lines))
    return 0
