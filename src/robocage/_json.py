"""The one JSON encoding of robocage, and the one read-only array helper.

Every JSON output (plan, check, simulate, sweep rows, report summaries) goes through
`plain` / `dumps`, so numpy scalars and arrays, enums, result values and
non-finite floats are handled the same everywhere.
"""

from __future__ import annotations

import enum
import json
import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["SCHEMA_VERSION", "plain", "dumps", "readonly"]

#: Version of every JSON output's layout (see ``docs/schema/``). Bump on a breaking change.
SCHEMA_VERSION = "2"


def plain(value: Any) -> Any:
    """``value`` as plain JSON types (dict, list, str, int, float, bool, None).

    Non-finite floats become ``None``; numpy arrays and scalars become lists and numbers;
    enums their value; objects with ``to_json()`` their JSON form; paths strings.

    Examples
    --------
    >>> import numpy as np
    >>> plain({"a": np.arange(2), "b": float("nan"), "c": (1.5,)})
    {'a': [0, 1], 'b': None, 'c': [1.5]}
    """
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, enum.Enum):
        return plain(value.value)
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, (str, int)):
        return value
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (np.ndarray, np.generic)):
        return plain(value.tolist())
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if hasattr(value, "to_json"):
        return plain(value.to_json())
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def dumps(value: Any, *, indent: int | None = None, sort_keys: bool = False) -> str:
    """JSON text of `plain` ``(value)``; compact unless ``indent`` is given."""
    seps = (",", ":") if indent is None else (",", ": ")
    return json.dumps(plain(value), indent=indent, sort_keys=sort_keys, separators=seps,
                      allow_nan=False)


def readonly(a: Any, shape: tuple[int, ...] | None = None, dtype: Any = float) -> np.ndarray:
    """A read-only copy of ``a`` as an array of ``dtype``, optionally checked for ``shape``.

    A ``-1`` in ``shape`` matches any length. Raises ``ValueError`` on a shape mismatch.

    Examples
    --------
    >>> r = readonly([[0, 1], [2, 3]], shape=(-1, 2))
    >>> r.flags.writeable
    False
    """
    arr = np.array(a, dtype=dtype)
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s in (-1, n) for s, n in zip(shape, arr.shape))
        if not ok:
            raise ValueError(f"expected an array of shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr
