"""MuJoCo offscreen rendering of a recorded episode (in a subprocess with MUJOCO_GL=egl)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("mujoco")

pytestmark = pytest.mark.sim

_SCRIPT = r"""
import json, sys
import numpy as np
from robocage.envs._episode import make_spec
from robocage.sim import run_episode
from robocage.sim.render import render_frames, render_video
from robocage.errors import SimulationError
res = run_episode(make_spec("paper:b", 3, max_time=0.5))
try:
    frames = render_frames(res, width=160, height=120, max_frames=4)
except SimulationError as exc:
    print(json.dumps({"skip": str(exc)}))
    sys.exit(0)
path = render_video(res, sys.argv[1], max_frames=3, width=160, height=120)
top = res.animate(sys.argv[1].replace(".gif", "_top.gif"), max_frames=3)
from PIL import Image
speed = []
for p in (path, top):
    with Image.open(p) as im:
        speed.append([im.n_frames, im.info["duration"]])
f = np.asarray(frames)
print(json.dumps({"n": len(frames), "shape": list(f.shape[1:]), "std": float(f.std()),
                  "path": path, "speed": speed}))
"""


def test_offscreen_render_where_egl_works(tmp_path):
    env = dict(os.environ, MUJOCO_GL="egl")
    out = tmp_path / "render.gif"
    proc = subprocess.run([sys.executable, "-c", _SCRIPT, str(out)], capture_output=True,
                          text=True, env=env, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import json

    data = json.loads(proc.stdout.strip().splitlines()[-1])
    if "skip" in data:
        pytest.skip(f"no offscreen OpenGL here: {data['skip']}")
    assert data["n"] == 4 and data["shape"] == [120, 160, 3]
    assert data["std"] > 5  # not a blank image
    assert out.stat().st_size > 0
    # the MuJoCo render and the top view: same frames, same frame duration, and together
    # real time (0.5 s recorded in 3 frames: 2 intervals of 250 ms)
    (n1, d1), (n2, d2) = data["speed"]
    assert n1 == n2 == 3 and d1 == d2 == 250


@pytest.mark.parametrize("ext", ["gif", "mp4"])
def test_write_frames(tmp_path, ext):
    import numpy as np

    from robocage.viz.sim import write_frames

    frames = [np.full((31, 41, 3), 40 * i, dtype=np.uint8) for i in range(4)]
    if ext == "mp4":
        pytest.importorskip("imageio_ffmpeg")
    path = write_frames(frames, tmp_path / f"a.{ext}", fps=5)
    assert (tmp_path / f"a.{ext}").stat().st_size > 0
    if ext == "gif":
        from PIL import Image

        with Image.open(path) as im:
            assert im.n_frames == 4 and im.size == (41, 31)


def test_write_frames_rejects_bad_path(tmp_path):
    import numpy as np

    from robocage.errors import InvalidParameterError
    from robocage.viz.sim import write_frames

    with pytest.raises(InvalidParameterError):
        write_frames([np.zeros((4, 4, 3), dtype=np.uint8)], tmp_path / "a.avi")
    with pytest.raises(InvalidParameterError):
        write_frames([], tmp_path / "a.gif")


_CAMERA = r"""
import json, sys
import numpy as np
from robocage.errors import SimulationError
from robocage.envs.env import RidgeTransportEnv
from robocage.envs import FormationPolicy
from robocage.sim.render import FrameRenderer, Overlays
from gymnasium.utils.env_checker import check_env
try:
    check_env(RidgeTransportEnv("paper:b", robot_count=3, max_time=1.0, render_mode="rgb_array"))
except SimulationError as exc:
    print(json.dumps({"skip": str(exc)}))
    sys.exit(0)
out = {}
for obj, k in (("paper:b", 3), ("paper:a", 4), ("paper:d", 3)):
    env = RidgeTransportEnv(obj, robot_count=k, max_time=40.0, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    try:
        frame = env.render()
    except SimulationError as exc:
        print(json.dumps({"skip": str(exc)}))
        sys.exit(0)
    pol = FormationPolicy.from_env(env)
    seen = []
    for n in range(400):  # every 5 s of the transport, also on the slopes
        if n % 78 == 0:
            sim = env.sim
            with FrameRenderer(sim.model, 480, 270) as fr:
                ids = fr.render(sim.data, robots_xy=sim.state().robot_positions, segmentation=True)
            vis = [int((ids == int(g)).sum()) for g in sim.scene.robot_geoms]
            seen.append(vis)
        obs, r, term, trunc, info = env.step(pol(obs))
        if term or trunc:
            break
    sim = env.sim
    with FrameRenderer(sim.model, 320, 180) as fr:
        plain = fr.render(sim.data, robots_xy=sim.state().robot_positions).astype(float)
        ov = fr.render(sim.data, robots_xy=sim.state().robot_positions,
                       overlays=Overlays(slots=sim.slots(sim.t), eps_star=0.1)).astype(float)
    out[obj] = {"shape": list(frame.shape), "seen": seen, "overlay_diff": float(np.abs(ov - plain).mean())}
    env.close()
print(json.dumps(out))
"""


@pytest.mark.slow
def test_follow_camera_shows_every_robot_and_env_frames_are_wide():
    """Segmentation renders along whole transports: every robot has visible pixels; the
    environment's rgb_array frames are 960 px wide and pass gymnasium's render check."""
    pytest.importorskip("gymnasium")
    env = dict(os.environ, MUJOCO_GL="egl")
    proc = subprocess.run([sys.executable, "-c", _CAMERA], capture_output=True, text=True,
                          env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import json

    data = json.loads(proc.stdout.strip().splitlines()[-1])
    if "skip" in data:
        pytest.skip(f"no offscreen OpenGL here: {data['skip']}")
    for obj, d in data.items():
        assert d["shape"] == [540, 960, 3], obj  # the environment's frames are 960 px wide
        assert len(d["seen"]) >= 4, obj
        for vis in d["seen"]:  # every robot has visible pixels in every sampled frame
            assert min(vis) > 50, (obj, d["seen"])
        assert d["overlay_diff"] > 0.1, obj  # the slot and eps* markers are drawn


def test_topview_animation_is_wide_with_the_title_inside(tmp_path):
    from PIL import Image

    from robocage.envs._episode import make_spec
    from robocage.sim import run_episode

    res = run_episode(make_spec("polygon:0,0;1,0;1,0.5;0.5,0.8;0,0.5", 4, max_time=0.6))
    path = res.animate(tmp_path / "top.gif", fps=10)
    with Image.open(path) as im:
        assert im.size[0] >= 960
        n = im.n_frames
        im.seek(0)
        top_rows = np.asarray(im.convert("L"))[:4]
    # real time: 0.6 s at 10 frames/s -> 7 frames, 100 ms each
    assert n == 7
    assert top_rows.min() > 200  # the title does not run off the top edge
