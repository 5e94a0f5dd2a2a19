"""Reading user files with typed, one-line errors (shape JSON, plan JSON, sweep TOML, meshes).

Only regular files are read (a device such as ``/dev/zero`` or a FIFO would never end), and
never more than a size limit, so a hostile path cannot hang or exhaust the machine.
"""

from __future__ import annotations

import os
import stat
from typing import Any

__all__ = ["read_text", "read_bytes", "check_regular_file", "DEFAULT_MAX_BYTES"]

#: Default largest file read (bytes): 256 MiB.
DEFAULT_MAX_BYTES = 256 * 1024**2


def check_regular_file(path: Any, what: str, error: type[Exception],
                       max_bytes: int = DEFAULT_MAX_BYTES) -> int:
    """Return the size (bytes) of ``path``; raise ``error`` unless it is a readable regular
    file of at most ``max_bytes`` bytes."""
    p = os.fspath(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise error(f"{what} not found: {p}") from None
    except (OSError, ValueError) as exc:
        raise error(f"cannot read {what} {p}: {exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"cannot read {what} {p}: it is a directory")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"cannot read {what} {p}: not a regular file")
    if st.st_size > max_bytes:
        raise error(f"{what} {p} is {st.st_size / 2**20:.0f} MiB, larger than the limit of "
                    f"{max_bytes / 2**20:.0f} MiB")
    return int(st.st_size)


def read_bytes(path: Any, what: str, error: type[Exception],
               max_bytes: int = DEFAULT_MAX_BYTES) -> bytes:
    """Return the bytes of the regular file ``path`` (see `check_regular_file`)."""
    p = os.fspath(path)
    check_regular_file(p, what, error, max_bytes)
    try:
        with open(p, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc}") from None
    if len(data) > max_bytes:  # the file grew after the check
        raise error(f"{what} {p} is larger than the limit of {max_bytes / 2**20:.0f} MiB")
    return data


def read_text(path: Any, what: str, error: type[Exception],
              max_bytes: int = DEFAULT_MAX_BYTES) -> str:
    """Return the UTF-8 text of ``path``; raise ``error`` with a one-line message naming
    ``what`` (e.g. ``"shape file"``) if it is missing, unreadable, not a regular file or
    larger than ``max_bytes``."""
    p = os.fspath(path)
    data = read_bytes(p, what, error, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"cannot read {what} {p}: not UTF-8 text ({exc.reason} at byte "
                    f"{exc.start})") from None
