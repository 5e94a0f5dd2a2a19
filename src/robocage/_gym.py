"""Register robocage's Gymnasium environments whenever gymnasium is imported (private).

Gymnasium 1.x no longer loads the ``gymnasium.envs`` plugin entry point, so ``import
robocage`` arranges the registration itself, without importing gymnasium (0.5-0.7 s) or
MuJoCo: if gymnasium is already imported it registers at once; otherwise a one-shot import
hook registers right after ``import gymnasium`` finishes. Either order of ``import
gymnasium`` and ``import robocage`` therefore makes ``gymnasium.make(ENV_ID)`` work.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
from typing import Any

ENV_ID = "robocage/RidgeTransport-v0"

#: every environment id -> its entry point (the whole task in a world: ``world=``)
ENVS = {ENV_ID: "robocage.envs.env:RidgeTransportEnv",
        "robocage/WorldTransport-v0": "robocage.envs.world_env:WorldTransportEnv"}


def register() -> None:
    """Register every id of `ENVS` with gymnasium (idempotent; needs gymnasium)."""
    # the registration module, not the gymnasium package: this also runs while gymnasium
    # itself is loading
    from gymnasium.envs.registration import register as _register
    from gymnasium.envs.registration import registry

    for env_id, entry_point in ENVS.items():
        if env_id not in registry:
            _register(id=env_id, entry_point=entry_point)


class _Loader(importlib.abc.Loader):
    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:  # resource readers, is_package, ...
        return getattr(self._inner, name)

    def create_module(self, spec: Any) -> Any:
        return self._inner.create_module(spec)

    def exec_module(self, module: Any) -> None:
        self._inner.exec_module(module)
        try:
            register()
        except Exception:  # noqa: BLE001 - never break the user's import of gymnasium
            pass


class _Finder(importlib.abc.MetaPathFinder):
    """Wraps the loader of the top-level ``gymnasium`` package once, then removes itself."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Any:  # noqa: ARG002
        if fullname != "gymnasium":
            return None
        uninstall()
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is None or spec.loader is None:
            return spec
        spec.loader = _Loader(spec.loader)
        return spec


_FINDER = _Finder()


def uninstall() -> None:
    """Remove the import hook (if installed)."""
    if _FINDER in sys.meta_path:
        sys.meta_path.remove(_FINDER)


def install() -> None:
    """Register now if gymnasium is loaded, else when it is first imported."""
    if "gymnasium" in sys.modules:
        try:
            register()
        except Exception:  # noqa: BLE001 - a broken gymnasium must not break import robocage
            pass
    elif _FINDER not in sys.meta_path:
        sys.meta_path.insert(0, _FINDER)
