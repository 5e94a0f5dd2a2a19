"""What the options values of the API share: names, merging, replacing and JSON.

`robocage.PlanOptions` and `robocage.cspace.ToleranceOptions` are frozen dataclasses that
check their fields on construction; this base gives both the same behaviour around them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar, TypeVar

import numpy as np

from .errors import InvalidParameterError

__all__ = ["OptionsBase", "flag"]

_O = TypeVar("_O", bound="OptionsBase")


class OptionsBase:
    """Base of a frozen options dataclass; its options are the fields of the declaring class.

    The declaring class sets ``OPTIONS_OF`` (the call its options are for, e.g.
    ``"plan()"``) and ``OPTIONS_JSON`` (what its JSON is called, e.g. ``"plan options"``);
    a subclass that adds internal fields keeps the declaring class's option names.
    """

    OPTIONS_OF: ClassVar[str]
    OPTIONS_JSON: ClassVar[str]

    @classmethod
    def _declaring(cls) -> type:
        return next(c for c in cls.__mro__ if "OPTIONS_OF" in c.__dict__)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Return the option names, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls._declaring()))

    @classmethod
    def check_names(cls, given: Any, where: str) -> None:
        """Raise InvalidParameterError naming the keys of ``given`` that are not options."""
        unknown = sorted(set(given) - set(cls.names()))
        if unknown:
            word = "option" if len(unknown) == 1 else "options"
            raise InvalidParameterError(
                f"{where}: unknown {word} {', '.join(map(repr, unknown))}; valid: "
                f"{', '.join(cls.names())}")

    @classmethod
    def merged(cls: type[_O], options: _O | None, overrides: Mapping[str, Any],
               where: str | None = None) -> _O:
        """``options`` (default: all defaults) with ``overrides`` applied; an override wins.

        Raises
        ------
        InvalidParameterError
            An override is not an option (the message names it and the valid ones), or
            ``options`` is not of this class.
        """
        decl = cls._declaring()
        where = where or decl.OPTIONS_OF  # type: ignore[attr-defined]
        if options is not None and not isinstance(options, decl):
            raise InvalidParameterError(f"{where} options must be a {decl.__name__}, got "
                                        f"{type(options).__name__}")
        cls.check_names(overrides, where)
        base = decl() if options is None else options
        return base.replace(**overrides) if overrides else base

    def replace(self: _O, **changes: Any) -> _O:
        """Return a copy with ``changes`` applied (validated like the constructor)."""
        self.check_names(changes, f"{self._declaring().__name__}.replace()")
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def to_json(self) -> dict[str, Any]:
        """Return the options as plain JSON (``null`` for automatic ``None`` values)."""
        return {name: getattr(self, name) for name in self.names()}

    @classmethod
    def from_json(cls: type[_O], data: Any) -> _O:
        """Inverse of `to_json`; absent fields take their defaults, unknown ones are refused."""
        what = cls._declaring().OPTIONS_JSON  # type: ignore[attr-defined]
        if not isinstance(data, Mapping):
            raise InvalidParameterError(f"{what} JSON must be an object")
        cls.check_names(data, f"{what} JSON")
        return cls(**dict(data))


def flag(name: str, value: Any) -> bool:
    """``value`` as a bool; InvalidParameterError unless it is True or False."""
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidParameterError(f"{name} must be True or False, got {value!r}")
    return bool(value)
