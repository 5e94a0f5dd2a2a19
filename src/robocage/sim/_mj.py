"""Lazy access to MuJoCo with an actionable error when it is missing (private)."""

from __future__ import annotations

from ..errors import MissingDependencyError

__all__ = ["mujoco"]

try:
    import mujoco  # noqa: F401
except ImportError as exc:  # pragma: no cover - mujoco is a declared dependency
    raise MissingDependencyError(
        "the simulation needs MuJoCo: pip install 'mujoco>=3.2'") from exc
