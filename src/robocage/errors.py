"""The one exception hierarchy of robocage.

Every error raised on purpose by robocage derives from `RobocageError`, and the
input errors also derive from the matching built-in (``ValueError``, ``OSError``), so
``except ValueError`` keeps working for callers that do not know robocage.

The CLI turns any `RobocageError` into one line on stderr and exit code 2.
"""

from __future__ import annotations

__all__ = [
    "RobocageError",
    "InvalidInputError",
    "InvalidShapeError",
    "InvalidParameterError",
    "ShapeFileError",
    "CollisionError",
    "NotCageableError",
    "SimulationError",
    "ConfigError",
    "MissingDependencyError",
    "LimitExceededError",
    "SearchBudgetError",
    "OutputError",
    "MeshError",
    "ClusterError",
    "ResultsFileError",
    "StoredPlanError",
    "WorldError",
]


class RobocageError(Exception):
    """Base class of every error robocage raises on purpose."""


class InvalidInputError(RobocageError, ValueError):
    """An argument is malformed (NaN, wrong shape, out of range)."""


class InvalidShapeError(InvalidInputError):
    """A shape is invalid: self-intersecting, degenerate, non-finite, unknown syntax."""


class InvalidParameterError(InvalidInputError):
    """A numeric parameter is out of its range (e.g. a negative robot radius)."""


class ShapeFileError(RobocageError, OSError):
    """A shape file cannot be read or parsed."""


class CollisionError(InvalidInputError):
    """The start configuration already overlaps a robot, so caging is undefined."""


class NotCageableError(RobocageError):
    """No formation with the allowed number of robots meets the requirement."""


class SimulationError(RobocageError):
    """The physics simulation could not be set up or run."""


class ConfigError(InvalidInputError):
    """A sweep or experiment configuration is invalid."""


class MissingDependencyError(RobocageError, ImportError):
    """An optional dependency is needed for this feature and is not installed."""


class LimitExceededError(InvalidInputError):
    """An input is larger than a documented limit (vertices, object size, samples, grid).

    The message names the limit, so the caller can simplify the input or raise the limit.
    """


class SearchBudgetError(RobocageError, RuntimeError):
    """An exact formation search ran out of its work budget (not bad input)."""


class OutputError(RobocageError, OSError):
    """An output path is unusable (bad extension, missing or read-only directory)."""


class MeshError(ShapeFileError):
    """A mesh file cannot be used: not a mesh, empty, several bodies, not repairable."""


class ClusterError(RobocageError, RuntimeError):
    """The compute cluster failed (scheduler lost, unreachable, no workers): not a result."""


class ResultsFileError(RobocageError, OSError):
    """A results file is unusable (written by another version, not writable, corrupt)."""


class StoredPlanError(InvalidInputError):
    """A plan read from a file does not re-certify (shape, robots or verdict differ)."""


class WorldError(InvalidInputError):
    """A world file or value is invalid (schema, geometry, starts), or a task cannot be laid out in it."""
