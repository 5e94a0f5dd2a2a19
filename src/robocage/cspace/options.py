"""`ToleranceOptions`: the tuning knobs of `robocage.cspace.cage_tolerance` in one value.

``cage_tolerance(shape, robots, r, options=ToleranceOptions(resolution=2e-3))`` is the 1.0
way; ``cage_tolerance(shape, robots, r, resolution=2e-3)`` keeps working (a keyword is an
override of one field, and wins over the same field of ``options``).

Examples
--------
>>> from robocage.cspace import ToleranceOptions
>>> opts = ToleranceOptions(resolution=2e-3)
>>> opts.replace(require=0.01).require, opts.require
(0.01, 0.0)
>>> ToleranceOptions.from_json(opts.to_json()) == opts
True
>>> ToleranceOptions(max_slabs=10)
Traceback (most recent call last):
...
robocage.errors.InvalidParameterError: max_slabs must be >= 32, got 10
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..config import CERTIFIER_TOL
from ..errors import InvalidParameterError
from ..shapes import check_nonnegative, check_positive
from ._engine import N_SLABS0

__all__ = ["ToleranceOptions"]


@dataclass(frozen=True, kw_only=True)
class ToleranceOptions:
    """How `robocage.cspace.cage_tolerance` searches ``eps*``, validated on construction.

    Attributes
    ----------
    resolution : float
        Stop bisecting when the unresolved interval ``[eps_star, upper]`` is narrower
        (m, > 0, default 0.001).
    band : float
        ``band`` of each `robocage.cspace.check_cage` call (m, > 0, default 0.01).
    max_slabs : int
        Slab budget of each call (32..``CERTIFIER_TOL.max_slabs``, default 2048).
    combinatorial : bool
        Use the combinatorial proofs (as in `robocage.cspace.check_cage`).
    slabs : bool
        Also bisect with the slab engine above the combinatorial bound (slower; it can
        prove more for cages the combinatorial proofs do not capture). Always used when
        no combinatorial proof applies.
    upper_escape : bool
        Search a certified escape at ``upper`` so that ``upper_verdict`` can read
        ``escapes`` (one more check); otherwise it is ``uncertain`` (not proven caged).
    require : float
        A tolerance (m, >= 0) the caller needs. The radii reduced by ``require`` are then
        checked first; their proof also proves ``caged``. When it is not proven, the
        formation itself is checked with at most 128 slabs (``verdict_at_zero``
        ``uncertain`` may mean that budget, raised to ``max_slabs`` once, see
        ``resolve``; ``caged`` and ``escapes`` are proven as always) and the search stops
        there (``eps_star`` < ``require`` is not excluded, ``upper`` = ``require``). 0
        (the default) always searches to the resolution.
    resolve : bool
        With ``require``: re-check with ``max_slabs`` an ``uncertain`` verdict of the
        formation itself that the 128 slabs stopped, unless its caging run already holds
        a path to infinity through slabs at the band (the formation is then within the
        band of an escape, which more slabs rarely certify). False: search no escape of a
        formation that misses the requirement (its verdict is then ``caged`` or
        ``uncertain``), for a caller that only needs to know whether ``require`` holds
        (default True).
    """

    resolution: float = 1e-3
    band: float = 0.01
    max_slabs: int = 2048
    combinatorial: bool = True
    slabs: bool = False
    upper_escape: bool = False
    require: float = 0.0
    resolve: bool = True

    def __post_init__(self) -> None:
        values = {
            "resolution": check_positive("resolution", self.resolution),
            "band": check_positive("band", self.band),
            "max_slabs": _slabs(self.max_slabs),
            "combinatorial": _flag("combinatorial", self.combinatorial),
            "slabs": _flag("slabs", self.slabs),
            "upper_escape": _flag("upper_escape", self.upper_escape),
            "require": check_nonnegative("require", self.require),
            "resolve": _flag("resolve", self.resolve),
        }
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Return the option names, in declaration order."""
        return tuple(f.name for f in fields(ToleranceOptions))

    @classmethod
    def merged(cls, options: ToleranceOptions | None, overrides: Mapping[str, Any],
               where: str = "cage_tolerance()") -> ToleranceOptions:
        """``options`` (default `ToleranceOptions()`) with ``overrides``; an override wins.

        Raises
        ------
        InvalidParameterError
            An override is not an option (the message names it and the valid ones), or
            ``options`` is not a `ToleranceOptions`.
        """
        if options is not None and not isinstance(options, ToleranceOptions):
            raise InvalidParameterError(f"{where} options must be a ToleranceOptions, got "
                                        f"{type(options).__name__}")
        _check_names(overrides, where)
        base = ToleranceOptions() if options is None else options
        return base.replace(**overrides) if overrides else base

    def replace(self, **changes: Any) -> ToleranceOptions:
        """Return a copy with ``changes`` applied (validated like the constructor)."""
        _check_names(changes, "ToleranceOptions.replace()")
        return dataclasses.replace(self, **changes)

    def to_json(self) -> dict[str, Any]:
        """Return the options as plain JSON."""
        return {name: getattr(self, name) for name in self.names()}

    @classmethod
    def from_json(cls, data: Any) -> ToleranceOptions:
        """Inverse of `to_json`; absent fields take their defaults, unknown ones are refused."""
        if not isinstance(data, Mapping):
            raise InvalidParameterError("tolerance options JSON must be an object")
        _check_names(data, "tolerance options JSON")
        return cls(**dict(data))


def _check_names(given: Any, where: str) -> None:
    unknown = sorted(set(given) - set(ToleranceOptions.names()))
    if unknown:
        word = "option" if len(unknown) == 1 else "options"
        raise InvalidParameterError(
            f"{where}: unknown {word} {', '.join(map(repr, unknown))}; valid: "
            f"{', '.join(ToleranceOptions.names())}")


def _slabs(value: Any) -> int:
    if isinstance(value, (bool, np.bool_)):
        raise InvalidParameterError(f"max_slabs must be an integer, got {value!r}")
    try:
        ms = int(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidParameterError(f"max_slabs must be an integer, got {value!r}") from None
    if ms != value:
        raise InvalidParameterError(f"max_slabs must be an integer, got {value!r}")
    if ms < N_SLABS0:
        raise InvalidParameterError(f"max_slabs must be >= {N_SLABS0}, got {value!r}")
    if ms > CERTIFIER_TOL.max_slabs:
        raise InvalidParameterError(f"max_slabs must be <= {CERTIFIER_TOL.max_slabs} "
                                    f"(limit max_slabs), got {value!r}")
    return ms


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidParameterError(f"{name} must be True or False, got {value!r}")
    return bool(value)
