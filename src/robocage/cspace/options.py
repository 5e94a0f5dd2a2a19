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

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._options import OptionsBase, flag
from ..config import CERTIFIER_TOL
from ..errors import InvalidParameterError
from ..shapes import check_nonnegative, check_positive
from ._engine import N_SLABS0

__all__ = ["ToleranceOptions"]


@dataclass(frozen=True, kw_only=True)
class ToleranceOptions(OptionsBase):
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

    OPTIONS_OF: ClassVar[str] = "cage_tolerance()"
    OPTIONS_JSON: ClassVar[str] = "tolerance options"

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
            "combinatorial": flag("combinatorial", self.combinatorial),
            "slabs": flag("slabs", self.slabs),
            "upper_escape": flag("upper_escape", self.upper_escape),
            "require": check_nonnegative("require", self.require),
            "resolve": flag("resolve", self.resolve),
        }
        for name, value in values.items():
            object.__setattr__(self, name, value)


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

