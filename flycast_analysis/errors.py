"""Exception and warning types of flycast_analysis.

Every error subclasses both :class:`FlycastError` (so the CLI can catch the
project's own errors and nothing else) and the builtin that fits it, and says
what was wrong, where (file and line/column, or config key) and the bad value.
"""

from __future__ import annotations


class FlycastError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(FlycastError, ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""


class MotiveFormatError(FlycastError, ValueError):
    """A file is not a readable OptiTrack Motive CSV export."""


class TrackError(FlycastError, ValueError):
    """The rod cannot be tracked in a take (missing marker, too many gaps, ...)."""


class EventNotFound(FlycastError, LookupError):
    """An event (the rod straight position, the arm stop) does not occur in a record."""


class IdentificationError(FlycastError, ValueError):
    """A record cannot identify the second-order model."""


class ShapingError(FlycastError, ValueError):
    """A shaped trajectory cannot be computed (ill-posed KKT system, bad parameters)."""


class TrajectoryError(FlycastError, ValueError):
    """A joint trajectory is malformed or breaks a configured joint limit."""


class SimulationError(FlycastError, RuntimeError):
    """The rod simulation failed (non-finite state, bad input motion)."""


class DataQualityWarning(UserWarning):
    """A data-quality problem that does not stop the run; it is also recorded in the result."""
