"""Results files of sweeps: JSON Lines rows, the one writer, and `ResultSet`.

Row layout (plain JSON, one row a line)::

    {"type": "episode", "key": str, "status": "ok" | "error", "spec": {...},
     "shape_spec": str, "robot_count": int, "controller": "virtual" | "leader",
     "period": float, "noise": float, "seed": int, "label": str, "grid": str,
     "plan_key": str | None, "result": {...} | None, "error": str | None,
     "wall_seconds": float, "versions": {"package", "planner", "scenario", "mujoco"}}
    {"type": "plan", "key": str, "status": "ok", "shape_spec": str,
     "request": "least" | int, "robot_count": int, "plan": {...}, "planar_mode": str,
     "plan_seconds": float, "versions": {...}}
    {"type": "meta", "config": {...}, "started": ISO time, "versions": {...}}

Rules, chosen so that a results file is data that can be trusted:

* **First final row wins.** An ``ok`` row is final. A later row with the key of a final
  row (a forged or repeated row) is ignored and counted in ``duplicate_rows`` with a
  warning; it never replaces the real row. An ``error`` row may be superseded by a later
  row of the same key (``retry_errors``).
* **Unreadable lines are counted**, never silently dropped: ``skipped_lines``.
* **Nothing written is lost.** On resume (`repair_results`) the size (at most
  `MAX_RESULTS_BYTES`) and the format (first line a sweep row) are checked before
  any repair; a complete last row without its newline is kept (the newline is added); only
  a last line that does not parse is cut, and its bytes go to ``RESULTS.corrupt``.
* **Versions.** Rows carry `robocage.versions.versions`; rows written before
  versions existed read as ``None`` versions. Rows without ``controller`` read as
  ``"virtual"``, older names (``k``, ``object``) as ``robot_count`` and ``shape_spec``.
* **Writability first.** `ResultsWriter` refuses directories, devices, read-only files
  and read-only folders with a `ResultsFileError` before anything
  runs, and never appends to a file that is not a results file (one whose first line is not
  a sweep row: a configuration cannot make a sweep write into ``~/.bashrc``); a failed write
  (disk full) stops the sweep with every earlier row intact.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._deprecation import deprecated
from .._io import DEFAULT_MAX_BYTES, check_regular_file, read_bytes
from .._json import SCHEMA_VERSION, dumps, plain
from .._result import ResultMixin, as_axes
from ..errors import ConfigError, ResultsFileError

__all__ = ["read_results", "repair_results", "Repair", "MAX_RESULTS_BYTES", "ResultsWriter",
           "ResultSet", "load_results", "row_signature",
           "check_results_path", "version_key",
           "normalize_row", "VOLATILE_FIELDS", "final_rows"]

#: fields that depend on the machine and load, not on the episode (excluded by
#: `row_signature` when comparing runs)
VOLATILE_FIELDS = frozenset({"wall_seconds", "realtime_factor", "plan_seconds", "setup_seconds",
                             "worker"})

#: largest results file read or repaired (bytes): 256 MiB
MAX_RESULTS_BYTES = DEFAULT_MAX_BYTES

#: older row field names and the vocabulary names they read as
_LEGACY = {"k": "robot_count", "object": "shape_spec"}


class _Row(dict):
    """A loaded row; reading an old name (``k``, ``object``) warns and gives the new one.

    ``line`` is the row's line number (1-based) in its file, for messages.
    """

    line: int | None = None

    def __missing__(self, name: str) -> Any:
        if name in _LEGACY:
            deprecated(f"row field {name!r}", repr(_LEGACY[name]))
            return self[_LEGACY[name]]
        raise KeyError(name)

    def get(self, name: str, default: Any = None) -> Any:
        if name not in self and name in _LEGACY:
            return self.__missing__(name) if _LEGACY[name] in self else default
        return super().get(name, default)


def normalize_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """Return a row in today's vocabulary (older names renamed, ``controller`` defaulted)."""
    d = _Row(row)
    for old, new in _LEGACY.items():
        if old in d and new not in d:
            d[new] = dict.pop(d, old)
    if d.get("type") == "episode":
        spec = d.get("spec") if isinstance(d.get("spec"), Mapping) else {}
        d.setdefault("controller", spec.get("controller", "virtual"))
        d.setdefault("shape_spec", spec.get("object"))
        d.setdefault("robot_count", spec.get("robots"))
    d.setdefault("versions", None)
    return d


def _parse_row(line: bytes, number: int) -> dict[str, Any] | None:
    """Return the row of one line, or ``None`` if it is not a complete JSON sweep row."""
    if not line.strip():
        return None
    try:
        row = json.loads(line)
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError):
        return None
    if isinstance(row, dict) and row.get("type") in ("episode", "plan", "meta") \
            and (row["type"] == "meta" or isinstance(row.get("key"), str)):
        d = normalize_row(row)
        if isinstance(d, _Row):
            d.line = number
        return d
    return None


@dataclass(frozen=True)
class Repair:
    """What `repair_results` did to the end of a results file.

    Attributes
    ----------
    newline_added : bool
        The last row was complete but lacked its newline; the newline was added (the row kept).
    moved_bytes : int
        Bytes of an unparsable last line cut from the file (0: none).
    corrupt_path : str or None
        The file those bytes were appended to (``RESULTS.corrupt``), never deleted.
    """

    newline_added: bool = False
    moved_bytes: int = 0
    corrupt_path: str | None = None

    def message(self, path: Any) -> str | None:
        """One line for the user, or ``None`` if nothing was changed."""
        if self.moved_bytes:
            return (f"results file {path}: its last line ({self.moved_bytes} bytes) was not a "
                    f"complete row; it was moved to {self.corrupt_path} and its episode will "
                    "run again")
        if self.newline_added:
            return f"results file {path}: its complete last row lacked a newline; added it"
        return None


def _check_size(p: Path) -> None:
    if p.exists() or p.is_symlink():
        check_regular_file(p, "results file", ResultsFileError, MAX_RESULTS_BYTES)


def repair_results(path: str | os.PathLike) -> Repair:
    """Make the end of a results file whole, losing nothing.

    Size and format are checked first (`MAX_RESULTS_BYTES`, a regular file whose first
    line is a sweep row; `ResultsFileError` otherwise, and nothing is
    changed). Then, if the file does not end with a newline:

    * a last line that is a complete row is kept, and the newline is added;
    * a last line that does not parse (a killed run's half row) is cut, and its bytes are
      appended to ``RESULTS.corrupt`` next to the file (flushed before the cut).

    Lines in the middle of the file are never changed (unreadable ones are counted by
    `read_results`).
    """
    p = Path(path)
    if not (p.exists() or p.is_symlink()):
        return Repair()
    _check_size(p)
    if not _looks_like_results(p):
        raise ResultsFileError(f"{p} is not a robocage results file (its first line is not a "
                               "sweep row); nothing was repaired")
    data = read_bytes(p, "results file", ResultsFileError, MAX_RESULTS_BYTES)
    end = data.rfind(b"\n") + 1
    tail = data[end:]
    if not tail:
        return Repair()
    try:
        if _parse_row(tail, data.count(b"\n") + 1) is not None:
            with open(p, "ab") as fh:
                fh.write(b"\n")
                fh.flush()
                os.fsync(fh.fileno())
            return Repair(newline_added=True)
        corrupt = p.with_name(p.name + ".corrupt")
        with open(corrupt, "ab") as fh:
            fh.write(tail + b"\n")
            fh.flush()
            os.fsync(fh.fileno())
        with open(p, "r+b") as fh:
            fh.truncate(end)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        raise ResultsFileError(f"cannot repair results file {p}: {exc.strerror or exc}; "
                               "nothing was lost") from None
    return Repair(moved_bytes=len(tail), corrupt_path=os.fspath(corrupt))


def read_results(path: str | os.PathLike, repair: bool = False) -> tuple[list[dict], int]:
    """Read the rows of a results file.

    Parameters
    ----------
    path : path
        JSON Lines file; a missing file has no rows.
    repair : bool
        First make the end of the file whole (`repair_results`: a complete last row
        gets its newline; an unparsable last line is moved to ``RESULTS.corrupt``).

    Returns
    -------
    rows : list of dict
        In file order, normalised (`normalize_row`); each knows its ``line``.
    skipped_lines : int
        Lines that were not complete JSON row objects (counted, ignored).

    Raises
    ------
    ResultsFileError
        If the path cannot be read (a directory, no permission), or is larger than
        `MAX_RESULTS_BYTES`.
    """
    p = Path(path)
    if repair:
        repair_results(p)
    if not (p.exists() or p.is_symlink()):
        return [], 0
    _check_size(p)
    data = read_bytes(p, "results file", ResultsFileError, MAX_RESULTS_BYTES)
    rows: list[dict] = []
    skipped = 0
    for number, line in enumerate(data.split(b"\n"), start=1):
        if not line.strip():
            continue
        row = _parse_row(line, number)
        if row is None:
            skipped += 1
        else:
            rows.append(row)
    return rows, skipped


def final_rows(rows: Iterable[Mapping[str, Any]], kind: str) -> tuple[dict[str, dict], int]:
    """Rows of type ``kind`` by key under the first-final-row rule; and the ignored count."""
    out: dict[str, dict] = {}
    ignored = 0
    for row in rows:
        if row.get("type") != kind:
            continue
        key = row["key"]
        prev = out.get(key)
        if prev is not None and prev.get("status") == "ok":
            ignored += 1
            continue
        out[key] = dict(row) if not isinstance(row, _Row) else row
    return out, ignored


def _looks_like_results(path: Path) -> bool:
    """Whether ``path`` is empty or starts with a sweep row (never append to other files)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(1 << 20)
    except OSError as exc:
        raise ResultsFileError(f"cannot read results file {path}: {exc.strerror or exc}") from None
    if not head.strip():
        return True
    first = head.split(b"\n", 1)[0]
    if b"\n" not in head and len(head) == 1 << 20:
        return False
    try:
        row = json.loads(first)
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError):
        return b"\n" not in head  # a cut first line left by a killed run is repaired
    return isinstance(row, dict) and row.get("type") in ("episode", "plan", "meta")


def check_results_path(path: Path) -> None:
    """Raise `ResultsFileError` unless ``path`` can be appended to as a results file."""
    if path.is_dir():
        raise ResultsFileError(f"results file {path} is a directory")
    if path.exists():
        mode = path.stat().st_mode
        if not stat.S_ISREG(mode):
            raise ResultsFileError(f"results file {path} is not a regular file")
        if not os.access(path, os.W_OK):
            raise ResultsFileError(f"results file {path} is not writable")
        if not _looks_like_results(path):
            raise ResultsFileError(f"{path} is not a robocage results file (its first line is "
                                   "not a sweep row); choose another results path")
        return
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultsFileError(f"cannot create the folder of results file {path}: "
                               f"{exc.strerror or exc}") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ResultsFileError(f"results file {path}: folder {parent} is not writable")


class ResultsWriter:
    """The one writer of a results file: checks it, locks it, appends whole rows.

    Each row is one line, flushed and fsync'ed. A write that fails (disk full, file size
    limit) is cut back to the last complete row and raises `ResultsFileError`.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        check_results_path(self.path)
        try:
            self.fh = open(self.path, "ab", buffering=0)
        except OSError as exc:
            raise ResultsFileError(f"cannot open results file {self.path}: "
                                   f"{exc.strerror or exc}") from None
        self.rows = 0
        try:
            import fcntl

            fcntl.flock(self.fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # pragma: no cover - not POSIX
            pass
        except OSError:
            self.fh.close()
            raise ResultsFileError(f"results file {self.path} is in use by another sweep") from None

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row (plain JSON) as one line; all of it or nothing."""
        data = (dumps(dict(row), sort_keys=True) + "\n").encode()
        fd = self.fh.fileno()
        start = os.fstat(fd).st_size
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, start)
            raise ResultsFileError(f"cannot write results file {self.path}: "
                                   f"{exc.strerror or exc}; the {self.rows} row(s) written "
                                   "before are intact, rerun to resume") from None
        self.rows += 1

    def close(self) -> None:
        """Close the file (and its lock); a failed final flush is ignored."""
        with contextlib.suppress(OSError):
            self.fh.close()


def row_signature(row: Mapping[str, Any]) -> str:
    """Return the row as canonical JSON without machine-dependent fields (`VOLATILE_FIELDS`)."""

    def strip(v: Any) -> Any:
        if isinstance(v, Mapping):
            return {k: strip(x) for k, x in v.items() if k not in VOLATILE_FIELDS}
        if isinstance(v, list):
            return [strip(x) for x in v]
        return v

    return dumps(strip(plain(dict(row))), sort_keys=True)


@dataclass(frozen=True)
class ResultSet(ResultMixin):
    """The rows of a results file under the first-final-row rule.

    Attributes
    ----------
    path : str
    episodes : tuple of dict
        Episode rows sorted by key.
    plans : tuple of dict
        Plan rows sorted by key.
    config : dict or None
        The configuration of the latest run (its ``meta`` row), if any.
    skipped_lines : int
        Lines that could not be read (a truncated last line, garbage), ignored.
    duplicate_rows : int
        Rows ignored because their key already had a final row (forged or repeated).
    """

    path: str
    episodes: tuple[dict, ...]
    plans: tuple[dict, ...]
    config: dict | None = None
    skipped_lines: int = 0
    duplicate_rows: int = 0
    version_sets: tuple[tuple[tuple[str, str], ...] | None, ...] = field(default=())

    def __repr__(self) -> str:
        return (f"ResultSet({self.path!r}, {len(self.episodes)} episodes, {len(self.plans)} "
                f"plans, skipped_lines={self.skipped_lines})")

    @property
    def dropped(self) -> int:
        """Deprecated name of `skipped_lines`."""
        deprecated("ResultSet.dropped", "skipped_lines")
        return self.skipped_lines

    @property
    def plan_by_key(self) -> dict[str, dict]:
        """Plan rows by key."""
        return {p["key"]: p for p in self.plans}

    @property
    def versions(self) -> list[dict[str, str] | None]:
        """The distinct ``versions`` of the rows (``None`` for rows without versions)."""
        return [None if v is None else dict(v) for v in self.version_sets]

    def sweep_config(self) -> Any:
        """Return the `SweepConfig` of the latest run, or None."""
        from .config import SweepConfig

        return SweepConfig.from_json(self.config) if self.config else None

    def counts(self) -> dict[str, int]:
        """Numbers of episodes, ok and error episodes, plans, skipped lines, duplicates."""
        ok = sum(1 for r in self.episodes if r.get("status") == "ok")
        return {"episodes": len(self.episodes), "ok": ok, "errors": len(self.episodes) - ok,
                "plans": len(self.plans), "skipped_lines": self.skipped_lines,
                "duplicate_rows": self.duplicate_rows,
                "dropped": self.skipped_lines}  # older name, read by the report

    def to_json(self) -> dict[str, Any]:
        """Plain JSON: path, counts, versions, configuration and every row."""
        counts = self.counts()
        counts.pop("dropped")
        return {"schema_version": SCHEMA_VERSION, "path": self.path, "counts": counts,
                "versions": self.versions, "config": self.config,
                "episodes": [dict(r) for r in self.episodes],
                "plans": [dict(r) for r in self.plans]}

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Success rate per (object, controller, robots) and period; returns the Axes.

        The statistics are computed first (`robocage.experiments.rows.success_cells`)
        and drawn by `robocage.viz.report.plot_success`.
        """
        from ..viz.report import plot_success
        from .rows import success_cells

        fig = plot_success(list(success_cells(self.episodes).values()), ax=ax, **kwargs)
        return ax if ax is not None else as_axes(fig)


def version_key(v: Any) -> tuple[tuple[str, str], ...] | None:
    """Return a hashable form of a row's ``versions`` (``None`` stays ``None``)."""
    if not isinstance(v, Mapping):
        return None
    return tuple(sorted((str(k), str(x)) for k, x in v.items()))


def load_results(path: str | os.PathLike) -> ResultSet:
    """Read a results file into a `ResultSet`.

    Warns (``UserWarning``) when rows were ignored as duplicates of final rows.

    Raises
    ------
    ConfigError
        If the file does not exist or holds no row.
    ResultsFileError
        If it cannot be read.
    """
    p = Path(path)
    if not p.exists():
        raise ConfigError(f"results file not found: {p}")
    rows, skipped = read_results(p)
    episodes, dup_e = final_rows(rows, "episode")
    plans, dup_p = final_rows(rows, "plan")
    config = None
    for row in rows:
        if row.get("type") == "meta" and isinstance(row.get("config"), Mapping):
            config = dict(row["config"])
    if not episodes and not plans:
        raise ConfigError(f"results file {p} holds no episode or plan row")
    if dup_e + dup_p:
        warnings.warn(f"results file {p}: {dup_e + dup_p} row(s) repeat the key of an earlier "
                      "final row and were ignored (the first row wins)", UserWarning,
                      stacklevel=2)
    vs = list(dict.fromkeys(version_key(r.get("versions"))
                            for r in [*episodes.values(), *plans.values()]))
    return ResultSet(path=os.fspath(p), episodes=tuple(episodes[k] for k in sorted(episodes)),
                     plans=tuple(plans[k] for k in sorted(plans)), config=config,
                     skipped_lines=skipped, duplicate_rows=dup_e + dup_p,
                     version_sets=tuple(vs))
