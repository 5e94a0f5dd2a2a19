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
