"""Lazy access to MuJoCo with an actionable error when it is missing (private).

Offscreen rendering needs an OpenGL backend chosen before MuJoCo is imported. On a Linux
machine without a display (no ``DISPLAY`` or ``WAYLAND_DISPLAY``) and without ``MUJOCO_GL``
set, this module sets ``MUJOCO_GL=egl`` first (the headless GPU/CPU backend; the physics does
not need it), as ``robocage simulate`` and ``replay`` do. Set ``MUJOCO_GL`` yourself (for
example ``osmesa``) to choose otherwise.
"""

from __future__ import annotations

import os
import sys

from ..errors import MissingDependencyError

__all__ = ["mujoco", "headless_gl_default"]


def headless_gl_default() -> str | None:
    """``"egl"`` when MuJoCo would otherwise pick GLFW without a display, else ``None``."""
    if os.environ.get("MUJOCO_GL") or "mujoco" in sys.modules:
        return None
    if not sys.platform.startswith("linux"):
        return None
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return None
    return "egl"


_gl = headless_gl_default()
if _gl is not None:
    os.environ["MUJOCO_GL"] = _gl

try:
    import mujoco  # noqa: F401
except ImportError as exc:
    raise MissingDependencyError(
        "the simulation needs MuJoCo: pip install 'robocage[sim]'") from exc
