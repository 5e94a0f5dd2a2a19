"""Gymnasium environments of the caging transport (needs the ``rl`` extra: gymnasium).

* `RidgeTransportEnv`, registered as ``robocage/RidgeTransport-v0``: k robots carry
  a caged object over the ridge; the agent gives one planar velocity command per robot and
  control period; the episode ends by the same monitor as `robocage.sim.run_episode`.
* `FormationPolicy`: the virtual-leader formation controller as a scripted policy.
* `register_envs`: registers the environment. ``import robocage`` already arranges it
  (at once if gymnasium is loaded, else right after ``import gymnasium``), because
  gymnasium 1.x does not load the ``gymnasium.envs`` plugin entry point.

Examples
--------
>>> import gymnasium as gym                                          # doctest: +SKIP
>>> from robocage.envs import FormationPolicy
>>> env = gym.make("robocage/RidgeTransport-v0", object="paper:b", robot_count=3)  # doctest: +SKIP
>>> policy = FormationPolicy.from_env(env)                           # doctest: +SKIP
>>> obs, info = env.reset(seed=0)                                    # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

from .. import _gym
from .policy import FormationPolicy

__all__ = ["ENV_ID", "RidgeTransportEnv", "RewardWeights", "EnvOptions", "FormationPolicy",
           "register_envs"]

#: the registered environment id
ENV_ID = _gym.ENV_ID


def register_envs() -> None:
    """Register ``robocage/RidgeTransport-v0`` and ``robocage/WorldTransport-v0`` (idempotent)."""
    _gym.register()


try:
    register_envs()
except ImportError:  # pragma: no cover - without the rl extra only the policy is usable
    pass


def __getattr__(name: str) -> Any:  # the env module imports gymnasium: load it lazily
    if name in ("RidgeTransportEnv", "RewardWeights", "EnvOptions"):
        from . import env

        return getattr(env, name)
    raise AttributeError(f"module 'robocage.envs' has no attribute {name!r}")
