"""Physics simulation of the caging transport (needs MuJoCo).

A `Plan` places k robots around the object; the scene
(`robocage.sim.scene`) puts the object on a flat start area in front of a ridge
(up 0.2 rad, down 0.2 rad) with the goal region beyond; a reference point follows a
potential-field path and every robot runs its own sampled controller, in ``virtual`` or
``leader`` mode (`robocage.sim.control`). `Episode`
(`robocage.sim.episode`) steps the physics one control period at a time and
`run_episode` runs it to the end; the monitor (`robocage.sim.monitor`) reports
the outcome ``delivered``, ``escaped`` (with its kind), ``jammed``, ``timeout`` or
``unstable`` with the formation metrics of the paper's Figs. 10-13.

Examples
--------
>>> from robocage.sim import EpisodeSpec, run_episode           # doctest: +SKIP
>>> res = run_episode(EpisodeSpec("paper:b", robot_count=3))    # doctest: +SKIP
>>> res.outcome                                                  # doctest: +SKIP
'delivered'
"""

from __future__ import annotations

from .control import CONTROLLERS, ControlConfig, LeaderPath, RobotControllers, potential_field_path
from .episode import Episode, run_episode
from .monitor import OUTCOMES, CageChecker, EscapeKind, Monitor, Outcome, Stop
from .result import EpisodeResult, rigid_fit_residuals
from .scene import Course, Scene, SceneConfig, ball_radius, build_scene, make_course
from .spec import EpisodeConfig, EpisodeSpec, MonitorConfig

__all__ = [
    "OUTCOMES",
    "Outcome",
    "EscapeKind",
    "Stop",
    "Monitor",
    "CageChecker",
    "EpisodeSpec",
    "EpisodeConfig",
    "EpisodeResult",
    "MonitorConfig",
    "Episode",
    "run_episode",
    "rigid_fit_residuals",
    "SceneConfig",
    "Scene",
    "Course",
    "build_scene",
    "make_course",
    "ball_radius",
    "CONTROLLERS",
    "ControlConfig",
    "LeaderPath",
    "RobotControllers",
    "potential_field_path",
]
