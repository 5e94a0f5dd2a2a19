"""A one-line frame counter on stderr for the long renders (``simulate --animate``, ``replay``)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class FrameProgress:
    """``progress(done, total)`` printing ``robocage: NAME: 40/150 frames (12 s)`` to stderr.

    On a terminal the line is rewritten in place; otherwise one line is printed at each
    quarter and at the end, so logs stay short.
    """

    def __init__(self, name: str, stream: TextIO | None = None) -> None:
        self.name = name
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._step = 0

    def __call__(self, done: int, total: int) -> None:
        total = max(int(total), 1)
        line = (f"robocage: {self.name}: {done}/{total} frames "
                f"({time.perf_counter() - self.t0:.0f} s)")
        if self.tty:
            end = "\n" if done >= total else ""
            print("\r" + line, end=end, file=self.stream, flush=True)
            return
        step = 4 * done // total  # 0..4
        if done == 1 or step > self._step:
            self._step = step
            print(line, file=self.stream, flush=True)
