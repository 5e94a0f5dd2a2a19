"""argparse value types with documented bounds: a bad value is a one-line usage error."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["int_in", "float_in", "limited"]


def int_in(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: an integer in ``lo..hi``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer in {lo}..{hi}, "
                                             f"got {text[:40]!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi}, got {value}")
        return value

    parse.__name__ = "integer"
    return parse


def float_in(lo: float, hi: float, *, open_lo: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``open_lo``)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        ok = math.isfinite(value) and (value > lo if open_lo else value >= lo) and value <= hi
        if not ok:
            bracket = "(" if open_lo else "["
            raise argparse.ArgumentTypeError(f"must be a number in {bracket}{lo:g}, {hi:g}], "
                                             f"got {text[:40]!r}")
        return value

    parse.__name__ = "number"
    return parse


def limited(name: str) -> Callable[[str], float | int]:
    """An argparse type for the value of `robocage.limits.LIMITS` ``[name]``.

    The flag and a sweep configuration's field of the same name obey one limit, in the
    same words.
    """
    from ..limits import LIMITS

    lim = LIMITS[name]

    def parse(text: str) -> float | int:
        try:
            value: float | int = int(text) if lim.integer else float(text)
        except ValueError:
            kind = "an integer" if lim.integer else "a number"
            raise argparse.ArgumentTypeError(f"must be {kind} in {lim.range_text}, "
                                             f"got {text[:40]!r}") from None
        found = lim.problem(value)
        if found is not None:
            raise argparse.ArgumentTypeError(f"must be in {lim.range_text}, got {text[:40]!r}")
        return value

    parse.__name__ = "integer" if lim.integer else "number"
    return parse
