"""Physics simulation of the caging transport (needs MuJoCo).

A :class:`~robocage.planner.Plan` places k robots around the object; the scene
(:mod:`robocage.sim.scene`) puts the object on a flat start area in front of a ridge
(up 0.2 rad, down 0.2 rad) with the goal region beyond; a virtual leader follows a
potential-field path and every robot runs its own sampled controller
(:mod:`robocage.sim.control`); :func:`run_episode` (:mod:`robocage.sim.episode`)
steps the physics and reports the outcome ``delivered``, ``escaped``, ``jammed``,
``timeout`` or ``unstable`` with the formation metrics of the paper's Figs. 10-13.

Examples
--------
>>> from robocage.sim import EpisodeSpec, run_episode        # doctest: +SKIP
>>> res = run_episode(EpisodeSpec(object="paper:b", robots=3))  # doctest: +SKIP
>>> res.outcome                                               # doctest: +SKIP
'delivered'
"""

from __future__ import annotations

from .control import ControlConfig, LeaderPath, RobotControllers, potential_field_path
from .episode import (OUTCOMES, EpisodeConfig, EpisodeResult, EpisodeSpec, MonitorConfig,
                      rigid_fit_residuals, run_episode)
from .scene import Course, Scene, SceneConfig, ball_radius, build_scene, make_course

__all__ = [
    "OUTCOMES",
    "EpisodeSpec",
    "EpisodeConfig",
    "EpisodeResult",
    "MonitorConfig",
    "run_episode",
    "rigid_fit_residuals",
    "SceneConfig",
    "Scene",
    "Course",
    "build_scene",
    "make_course",
    "ball_radius",
    "ControlConfig",
    "LeaderPath",
    "RobotControllers",
    "potential_field_path",
]
