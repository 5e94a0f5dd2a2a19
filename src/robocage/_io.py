"""Reading user files with typed, one-line errors (shape JSON, plan JSON, sweep TOML)."""

from __future__ import annotations

import os
from typing import Any

__all__ = ["read_text"]


def read_text(path: Any, what: str, error: type[Exception]) -> str:
    """Return the UTF-8 text of ``path``; raise ``error`` with a one-line message naming
    ``what`` (e.g. ``"shape file"``) if it is missing or unreadable."""
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as fh:
            return fh.read()
    except FileNotFoundError:
        raise error(f"{what} not found: {p}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"cannot read {what} {p}: {exc}") from None
