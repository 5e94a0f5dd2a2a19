"""MuJoCo offscreen rendering of a recorded episode (in a subprocess with MUJOCO_GL=egl)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytest.importorskip("mujoco")

pytestmark = pytest.mark.sim

_SCRIPT = r"""
import json, sys
import numpy as np
from robocage.sim import EpisodeSpec, run_episode
from robocage.sim.render import render_frames, render_video
from robocage.errors import SimulationError
res = run_episode(EpisodeSpec(object="paper:b", robots=3, max_time=0.5))
try:
    frames = render_frames(res, width=160, height=120, max_frames=4)
except SimulationError as exc:
    print(json.dumps({"skip": str(exc)}))
    sys.exit(0)
path = render_video(res, sys.argv[1], max_frames=3, width=160, height=120)
f = np.asarray(frames)
print(json.dumps({"n": len(frames), "shape": list(f.shape[1:]), "std": float(f.std()),
                  "path": path}))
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
