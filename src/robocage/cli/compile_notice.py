"""One line on stderr when a command has to compile the planner's kernels (cold cache).

numba compiles the kernels on their first use and caches them; only a cold cache (a fresh
install without ``python -m robocage.warmup``, or changed kernel sources) makes a command
wait, and then it says so once, at the first compile.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from typing import TextIO

from ..warmup import on_kernel_compile

__all__ = ["NOTICE", "compile_notice"]

#: The line printed (measured with an empty cache on 2 cores: 21-30 s of CPU for the first
#: plan of a convex shape, 27-30 s more for the first non-convex one; `make venv` runs the
#: warm-up).
NOTICE = ("robocage: compiling the planner's kernels once (about 25 s, and 30 s more for the "
          "first non-convex shape; `python -m robocage.warmup` does it ahead); later runs "
          "start at once")


@contextlib.contextmanager
def compile_notice(stream: TextIO | None = None) -> Iterator[None]:
    """Print `NOTICE` to ``stream`` (stderr) at the first kernel compile in the block."""
    said: list[str] = []

    def say(name: str) -> None:
        if not said:
            said.append(name)
            print(NOTICE, file=stream if stream is not None else sys.stderr, flush=True)

    with on_kernel_compile(say):
        yield
