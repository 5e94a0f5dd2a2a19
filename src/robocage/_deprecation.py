"""The one place deprecated 0.1 names are announced, with their removal date.

Every 0.1 name (``Plan.k``, ``CageResult.tolerance``, ``EpisodeSpec(object=)``,
``plan(robots=)``, ``--object``, ...) still works in 1.x and warns once per call site with
the date after which it may go, as Drake dates its deprecations.
"""

from __future__ import annotations

import warnings

__all__ = ["REMOVAL", "deprecated"]

#: when the 0.1 names may be removed: the first release after this date
REMOVAL = "2027-06-30"


def deprecated(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Warn that ``old`` is deprecated in favour of ``new`` (DeprecationWarning)."""
    warnings.warn(f"{old} is deprecated, use {new}; it will be removed after {REMOVAL}",
                  DeprecationWarning, stacklevel=stacklevel)
