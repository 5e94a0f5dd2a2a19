"""The one table of input limits, shared by the command line, the Python API and sweep configs.

Every number a user gives robocage (a CLI flag, a field of an
`EpisodeSpec`, an entry of a sweep configuration, a parameter of
`robocage.planner.plan`) is checked against the same `Limit`, so a value refused
on the command line is refused in a file too, with the same words. The sweep configuration
schema (``robocage/schema/sweep-config.schema.json``) is built from this table
(``python -m robocage.schema._sweep_config``; a test keeps the file and the table equal).

Examples
--------
>>> LIMITS["period"].check(0.064)
0.064
>>> LIMITS["period"].check(11.0)
Traceback (most recent call last):
...
robocage.errors.LimitExceededError: period 11 s is above the limit of 10 s
>>> LIMITS["robot_count"].check(2)
Traceback (most recent call last):
...
robocage.errors.InvalidParameterError: robot_count must be at least 3, got 2
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .errors import InvalidParameterError, LimitExceededError

__all__ = ["Limit", "LIMITS", "MAX_EPISODES", "MAX_NESTING", "check_limit", "fmt"]

#: most episodes one sweep configuration may describe (all grids together)
MAX_EPISODES = 200_000

#: deepest nesting of lists and tables accepted in a configuration or a stored JSON value
MAX_NESTING = 32


def fmt(value: float, unit: str = "") -> str:
    """Format a number as a user reads it: enough digits to tell it from a nearby limit.

    Examples
    --------
    >>> fmt(1_001_000.0, "m"), fmt(1e6, "m"), fmt(0.064, "s"), fmt(1e308)
    ('1001000 m', '1000000 m', '0.064 s', '1e+308')
    """
    text = f"{value:.12g}" if isinstance(value, float) else str(value)
    return f"{text} {unit}" if unit else text


@dataclass(frozen=True)
class Limit:
    """The accepted range of one input.

    Attributes
    ----------
    name : str
        The parameter's name (an `EpisodeSpec` field or a
        configuration key).
    lo, hi : float
        Smallest and largest accepted value (``lo`` excluded with ``open_lo``).
    unit : str
        Unit of the value (``"m"``, ``"s"``, ``""`` for counts).
    flag : str
        The command-line flag that takes this value (``""`` if none).
    integer : bool
        Only integers are accepted.
    open_lo : bool
        ``lo`` itself is refused (a value must be greater).
    """

    name: str
    lo: float
    hi: float
    unit: str = ""
    flag: str = ""
    integer: bool = False
    open_lo: bool = False

    @property
    def range_text(self) -> str:
        """``(0, 10] s`` or ``3..64``."""
        if self.integer:
            return f"{int(self.lo)}..{int(self.hi)}"
        return (f"{'(' if self.open_lo else '['}{fmt(float(self.lo))}, {fmt(float(self.hi))}]"
                + (f" {self.unit}" if self.unit else ""))

    def problem(self, value: Any) -> tuple[type[Exception], str] | None:
        """``None`` if ``value`` is accepted, else the error type and its one-line message."""
        name = self.name
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                and not _is_numpy_number(value):
            kind = "an integer" if self.integer else "a number"
            return InvalidParameterError, f"{name} must be {kind}, got {_show(value)}"
        if self.integer:
            if isinstance(value, float) and not (math.isfinite(value) and value == int(value)):
                return InvalidParameterError, f"{name} must be an integer, got {_show(value)}"
            v: float = int(value)
        else:
            v = float(value)
            if not math.isfinite(v):
                return InvalidParameterError, f"{name} must be finite, got {_show(value)}"
        unit = self.unit
        if v > self.hi:
            return LimitExceededError, (f"{name} {fmt(v, unit)} is above the limit of "
                                        f"{fmt(self.hi if self.integer else float(self.hi), unit)}")
        if v < self.lo or (self.open_lo and v == self.lo):
            if self.integer:
                return InvalidParameterError, f"{name} must be at least {int(self.lo)}, got {v}"
            word = "greater than" if self.open_lo else "at least"
            return InvalidParameterError, (f"{name} must be {word} {fmt(float(self.lo), unit)}, "
                                           f"got {fmt(v, unit)}")
        return None

    def check(self, value: Any, name: str | None = None) -> Any:
        """Return ``value`` (an ``int`` or ``float``) or raise the typed error of `problem`.

        ``name`` replaces the parameter's name in the message (e.g. ``"--period"``).
        """
        found = self.problem(value)
        if found is not None:
            cls, msg = found
            if name is not None:
                msg = name + msg[len(self.name):]
            raise cls(msg)
        return int(value) if self.integer else float(value)

    def json_schema(self) -> dict[str, Any]:
        """Return the limit as a JSON Schema (draft 2020-12) of one value."""
        d: dict[str, Any] = {"title": self.name, "type": "integer" if self.integer else "number"}
        d["exclusiveMinimum" if self.open_lo else "minimum"] = self.lo
        d["maximum"] = self.hi
        flag = f", CLI {self.flag}" if self.flag else ""
        d["description"] = f"{self.range_text}{flag}"
        return d


def _is_numpy_number(value: Any) -> bool:
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a dependency
        return False
    return isinstance(value, (np.integer, np.floating)) and not isinstance(value, np.bool_)


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


_TABLE = (
    # episode (simulate --..., EpisodeSpec, sweep [defaults] and grid axes)
    Limit("period", 0.002, 10.0, "s", "--period"),
    Limit("noise", 0.0, 1.0, "m", "--noise"),
    Limit("speed_noise", 0.0, 10.0, "m/s", "--speed-noise"),
    Limit("max_time", 0.0, 3600.0, "s", "--max-time", open_lo=True),
    Limit("seed", 0, 2**63 - 1, "", "--seed", integer=True),
    Limit("robot_count", 3, 64, "", "--robots", integer=True),
    Limit("robot_radius", 0.0, 10.0, "m", "--robot-radius", open_lo=True),
    Limit("robot_height", 0.0, 10.0, "m", "--robot-height", open_lo=True),
    Limit("height", 0.0, 100.0, "m", "--height", open_lo=True),
    Limit("mass", 0.0, 1e6, "kg", "--mass", open_lo=True),
    Limit("density", 0.0, 1e5, "kg/m^3", "--density", open_lo=True),
    # planner (plan --...)
    Limit("max_robots", 3, 64, "", "--max-robots", integer=True),
    Limit("samples", 3, 4000, "", "--samples", integer=True),
    Limit("candidates", 1, 1000, "", "--candidates", integer=True),
    # sweep configuration
    Limit("seeds", 1, MAX_EPISODES, "", "--seeds", integer=True),
    Limit("series_seeds", 0, MAX_EPISODES, "", "", integer=True),
)

#: every limit by name
LIMITS: dict[str, Limit] = {lim.name: lim for lim in _TABLE}


def check_limit(name: str, value: Any, label: str | None = None) -> Any:
    """Check ``value`` against ``LIMITS[name]`` (see `Limit.check`)."""
    return LIMITS[name].check(value, label)
