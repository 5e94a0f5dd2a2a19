"""The paper's claims (Section VI) as data, and their verdicts from sweep results."""

from __future__ import annotations

__all__ = ["PAPER_LEAST_ROBOTS"]

#: least robot counts the paper reports for its objects (Section VI, DESIGN.md)
PAPER_LEAST_ROBOTS = {"paper:a": 4, "paper:b": 3, "paper:c": 3, "paper:d": 3}
