"""``robocage replay``: play a recorded episode in MuJoCo's viewer or render it to a video.

Examples::

    robocage simulate --shape paper:b --robots 3 --out out/sim_b
    robocage replay out/sim_b --video out/sim_b/replay.mp4 --size 1280x720 --speed 2
    robocage replay out/sim_b --viewer
    robocage replay results.jsonl --row 0 --video ep0.gif --from 5 --to 15

``SOURCE`` is a run directory written by ``simulate --out`` or a sweep results file
(JSON Lines); an episode row is simulated again from its spec, seed and plan (sweeps keep
no MuJoCo states). Offscreen rendering uses EGL, falling back to OSMesa.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
from dataclasses import replace
from typing import Any

from .._json import SCHEMA_VERSION
from ..errors import InvalidParameterError, ResultsFileError, SimulationError
from .common import print_json

__all__ = ["register", "run", "run_from_results"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "replay", help="replay a recorded episode (viewer or video)",
        description="Play a run directory written by 'simulate --out' (or an episode row of a "
                    "sweep results file, simulated again from its spec and seed) in MuJoCo's "
                    "viewer, or render it offscreen to MP4/GIF with the planned slots, the "
                    "certified eps* disk around each slot and the goal region overlaid.")
    p.add_argument("source", metavar="SOURCE", help="run directory, or a sweep results .jsonl file")
    sel = p.add_mutually_exclusive_group()
    sel.add_argument("--key", help="episode key in a results file")
    sel.add_argument("--row", type=int, metavar="N", help="episode row (0-based) in a results file")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--viewer", action="store_true",
                     help="play in MuJoCo's passive viewer (space pauses, +/- change speed)")
    out.add_argument("--video", metavar="OUT", help="render offscreen to OUT.mp4 or OUT.gif")
    p.add_argument("--size", default="960x540", metavar="WxH", help="video size (default 960x540)")
    p.add_argument("--camera", default="follow", metavar="CAM",
                   help="top (fixed, whole run), follow (framed on the formation; default) or "
                        "a camera of the scene (overview)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1 = real time)")
    p.add_argument("--fps", type=float, default=20.0, help="video frame rate (default 20)")
    p.add_argument("--from", dest="t_from", type=float, default=None, metavar="S",
                   help="start time in s")
    p.add_argument("--to", dest="t_to", type=float, default=None, metavar="S", help="end time in s")
    p.add_argument("--no-overlays", action="store_true", help="no slot, eps* or goal markers")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _probe(backend: str) -> bool:
    code = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"
    try:
        proc = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, MUJOCO_GL=backend),
                              capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return proc.returncode == 0


def choose_gl() -> None:
    """Pick the offscreen GL backend before mujoco is imported: EGL, else OSMesa."""
    if os.environ.get("MUJOCO_GL") or os.environ.get("DISPLAY") or "mujoco" in sys.modules:
        return
    for backend in ("egl", "osmesa"):
        if _probe(backend):
            os.environ["MUJOCO_GL"] = backend
            return
    raise SimulationError("no offscreen OpenGL: neither EGL nor OSMesa works here (install "
                          "libegl1 or libosmesa6, or run with a display)")


def run(args: argparse.Namespace) -> int:
    if args.video:
        choose_gl()  # before anything imports mujoco
    from ..sim.replay import parse_size

    size = parse_size(args.size)
    for name in ("speed", "fps"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise InvalidParameterError(f"--{name} must be a finite number > 0, got {v}")
    if args.video:
        from .._video import check_video_path

        check_video_path(args.video)
    from ..sim.replay import Clip, load_run, render_run, view_run

    src = args.source
    if os.path.isdir(src) or not os.path.exists(src):
        if args.key is not None or args.row is not None:
            raise InvalidParameterError("--key/--row select a row of a results file, not a run directory")
        run_ = load_run(src)
    else:
        run_ = run_from_results(src, key=args.key, index=args.row)
    out = {"schema_version": SCHEMA_VERSION, "source": src, "label": run_.label,
           "sim_seconds": float(run_.t[-1]), "samples": len(run_.t),
           "robot_count": len(run_.robot_positions), "eps_star": run_.eps_star,
           "notes": list(run_.notes)}
    if args.viewer:
        view_run(run_, speed=args.speed, t_from=args.t_from, t_to=args.t_to)
        out["viewer"] = True
    elif args.video:
        clip = Clip(fps=args.fps, speed=args.speed, t_from=args.t_from, t_to=args.t_to)
        from ._progress import FrameProgress

        info = render_run(run_, args.video, width=size[0], height=size[1], camera=args.camera,
                          clip=clip, overlays=not args.no_overlays,
                          progress=FrameProgress(os.path.basename(str(args.video))))
        out.update({"video": info["path"], "frames": info["frames"], "width": info["width"],
                    "height": info["height"], "fps": info["fps"], "speed": args.speed,
                    "camera": args.camera})
    if args.json:
        print_json(out)
        return 0
    lines = [f"run:      {run_.label}",
             f"recorded: {out['sim_seconds']:.2f} s in {out['samples']} samples, "
             f"{out['robot_count']} robots, eps* "
             f"{'none' if run_.eps_star is None else f'{run_.eps_star:.4f} m'}"]
    if "video" in out:
        lines.append(f"video:    {out['video']} ({out['frames']} frames, {out['width']}x"
                     f"{out['height']}, {out['fps']:.3g} frames/s, speed {args.speed:g}x, "
                     f"camera {args.camera})")
    elif not args.viewer:
        lines.append("(give --video OUT.mp4 to render it, or --viewer to play it)")
    lines.extend(f"note:     {n}" for n in run_.notes)
    print("\n".join(lines))
    return 0


def run_from_results(path: Any, key: str | None = None, index: int | None = None) -> Any:
    """Re-run one episode row of a sweep results file and return its run.

    The episode is simulated again from the row's spec (seeded, so deterministic) with the
    plan the sweep stored, because results files keep no MuJoCo states.

    Parameters
    ----------
    path : path
        JSON Lines results file of ``robocage sweep``.
    key : str, optional
        Episode key; or ``index``: position among the episode rows (0-based).
    """
    from ..experiments import load_results
    from ..sim import EpisodeSpec, run_episode
    from ..sim.replay import Run

    p = os.fspath(path)
    if not os.path.isfile(p):
        raise ResultsFileError(f"results file {p} does not exist")
    rs = load_results(p)
    eps = [r for r in rs.episodes if r.get("status") == "ok" and isinstance(r.get("spec"), dict)]
    if not eps:
        raise ResultsFileError(f"results file {p} has no finished episode rows")
    if key is not None:
        match = [r for r in eps if r.get("key") == key]
        if not match:
            raise InvalidParameterError(f"no episode row with key {key!r} in {p}")
        row = match[0]
    else:
        i = 0 if index is None else int(index)
        if not 0 <= i < len(eps):
            raise InvalidParameterError(f"episode row {i} out of range: {p} has {len(eps)}")
        row = eps[i]
    try:
        spec = EpisodeSpec.from_json(dict(row["spec"]))
    except (TypeError, ValueError) as exc:
        why = " ".join(str(exc).split())[:200]
        raise ResultsFileError(f"episode row {row.get('key')!r} has a bad spec: {why}") from None
    plan = None
    prow = rs.plan_by_key.get(row.get("plan_key") or "")
    if prow and isinstance(prow.get("plan"), dict):
        from ..errors import InvalidInputError, StoredPlanError
        from ..planner import Plan
        from ..planner.verify import verify_plan

        line = getattr(prow, "line", None)
        where = f"results file {p}{f' line {line}' if line else ''} (plan row {prow['key']!r})"
        try:
            plan = Plan.from_json(dict(prow["plan"]))
        except InvalidInputError as exc:
            raise StoredPlanError(f"{where}: {exc}") from None
        verify_plan(plan, where, shape=spec.shape(), robot_radius=spec.robot_radius,
                    robot_count=spec.robot_count, hint="")
    res = run_episode(spec, plan)
    run = Run.from_result(res)
    stored = (row.get("result") or {}).get("outcome")
    note = f"episode {row.get('key')} simulated again from its spec and seed"
    if stored is not None and str(stored) != str(res.outcome):
        note += (f"; its outcome now is {res.outcome} but the results file says {stored} "
                 "(written by another version?)")
    return replace(run, notes=(note,))
