"""Gymnasium environments of the caging transport (needs the ``rl`` extra: gymnasium).

* :class:`RidgeTransportEnv`, registered as ``robocage/RidgeTransport-v0``: k robots carry
  a caged object over the ridge; the agent gives one planar velocity command per robot and
  control period; the episode ends by the same monitor as :func:`robocage.sim.run_episode`.
* :class:`FormationPolicy`: the virtual-leader formation controller as a scripted policy.
* :func:`register_envs`: the ``gymnasium.envs`` entry point (called by gymnasium itself
  for an installed robocage; importing :mod:`robocage.envs` registers as well).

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

from .policy import FormationPolicy

__all__ = ["ENV_ID", "RidgeTransportEnv", "RewardWeights", "EnvOptions", "FormationPolicy",
           "register_envs"]

#: the registered environment id
ENV_ID = "robocage/RidgeTransport-v0"


def register_envs() -> None:
    """Register ``robocage/RidgeTransport-v0`` and ``robocage/WorldTransport-v0`` (idempotent)."""
    # the registration module, not the gymnasium package: this also runs while gymnasium
    # itself is loading its plugins
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="robocage.envs.env:RidgeTransportEnv")
    if "robocage/WorldTransport-v0" not in registry:  # the whole task in a world (world=)
        register(id="robocage/WorldTransport-v0", entry_point="robocage.envs.world_env:WorldTransportEnv")


try:
    register_envs()
except ImportError:  # pragma: no cover - without the rl extra only the policy is usable
    pass


def __getattr__(name: str) -> Any:  # the env module imports gymnasium: load it lazily
    if name in ("RidgeTransportEnv", "RewardWeights", "EnvOptions"):
        from . import env

        return getattr(env, name)
    raise AttributeError(f"module 'robocage.envs' has no attribute {name!r}")
