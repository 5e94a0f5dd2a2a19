"""Argument helpers shared by the subcommands (shape syntax, JSON lists, output)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from ..errors import InvalidInputError, InvalidParameterError
from ..shapes import parse_shape

__all__ = ["add_shape_argument", "shape_from_args", "parse_points", "parse_floats",
           "print_json", "json_default"]

SHAPE_HELP = ("rect:W,H | triangle:S | regular:N,R | circle:R | polygon:x1,y1;x2,y2;... | "
              "paper:a..d | FILE.json")


def add_shape_argument(parser: argparse.ArgumentParser, flag: str = "--shape",
                       required: bool = True) -> None:
    """Add ``flag`` (shape syntax) and ``--planar-mode {band,projection}``."""
    parser.add_argument(flag, required=required, metavar="SHAPE", help=SHAPE_HELP)
    parser.add_argument("--planar-mode", choices=("band", "projection"), default="band",
                        help="planar shape of the ball paper:c (default band)")


def shape_from_args(args: argparse.Namespace, attr: str = "shape"):
    return parse_shape(getattr(args, attr), mode=getattr(args, "planar_mode", "band"))


def parse_points(text: str, name: str = "--robots") -> np.ndarray:
    """Parse ``'[[x, y], ...]'`` (JSON) into an ``(N, 2)`` float array."""
    try:
        data = json.loads(text)
        arr = np.asarray(data, dtype=float)
    except (json.JSONDecodeError, TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a JSON list of [x, y] pairs, got {text!r}") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) == 0:
        raise InvalidInputError(f"{name} must be a non-empty list of [x, y] pairs")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or infinite coordinates")
    return arr


def parse_floats(text: str, count: int, name: str) -> tuple[float, ...]:
    """Parse ``'a,b,c'`` into ``count`` finite floats."""
    try:
        vals = tuple(float(t) for t in text.split(","))
    except ValueError:
        raise InvalidParameterError(f"{name} must be {count} comma-separated numbers, got {text!r}") from None
    if len(vals) != count or not all(math.isfinite(v) for v in vals):
        raise InvalidParameterError(f"{name} must be {count} finite comma-separated numbers, got {text!r}")
    return vals


def json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if hasattr(obj, "to_json"):
        return obj.to_json()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def print_json(data: Any) -> None:
    json.dump(data, sys.stdout, default=json_default, allow_nan=False)
    sys.stdout.write("\n")
