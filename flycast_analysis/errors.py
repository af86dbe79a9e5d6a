"""Exception and warning types of flycast_analysis.

Every error subclasses both :class:`FlycastError` (so the CLI can catch the
project's own errors and nothing else) and the builtin that fits it, and says
what was wrong, where (file and line/column, or config key) and the bad value.
"""

from __future__ import annotations

import errno


class FlycastError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(FlycastError, ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""


class TakeFormatError(FlycastError, ValueError):
    """A take file cannot be read: of no known format, or a broken file of its format."""


class MotiveFormatError(TakeFormatError):
    """A file is not a readable OptiTrack Motive CSV export."""


class C3DFormatError(TakeFormatError):
    """A file is not a readable C3D take (broken, no 3-D points, every point invalid, bad units)."""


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


class TakeError(FlycastError, ValueError):
    """A take cannot enter the loop (it does not follow its robot file, a field is bad, ...)."""


class LoopError(FlycastError, ValueError):
    """An iteration of the loop cannot be designed (a refused calibration, missing takes, ...)."""


class SimulationError(FlycastError, RuntimeError):
    """The rod simulation failed (non-finite state, bad input motion)."""


class DataQualityWarning(UserWarning):
    """A data-quality problem that does not stop the run; it is also recorded in the result."""


#: errno values of a failure of the machine (disk full, quota, I/O error,
#: read-only or stale file system, no memory, too many open files), not of
#: the data being read: a step that meets one must fail (so that Snakemake
#: reruns it once the machine is fixed), never record it as a property of a
#: trial.
MACHINE_ERRNOS: frozenset[int] = frozenset(
    getattr(errno, name)
    for name in (
        "ENOSPC",
        "EDQUOT",
        "EIO",
        "EROFS",
        "ESTALE",
        "ENOMEM",
        "ENOBUFS",
        "EMFILE",
        "ENFILE",
        "EFBIG",
        "ENOLCK",
        "ETIMEDOUT",
        "EREMOTEIO",
    )
    if hasattr(errno, name)
)
#: Exit code of ``flycast`` after a machine error (BSD sysexits EX_IOERR);
#: 1 is a refused input or config, which the workflow records as a rejection.
EXIT_MACHINE_ERROR = 74
#: The words that open the one-line message of a machine error (``flycast
#: reject`` refuses to record a log that ends with one).
MACHINE_ERROR_MARK = "machine error (not a data problem)"


def is_machine_error(exc: BaseException) -> bool:
    """True for an error of the machine (:data:`MACHINE_ERRNOS`, MemoryError), not of the data."""
    if isinstance(exc, MemoryError):
        return True
    return isinstance(exc, OSError) and exc.errno in MACHINE_ERRNOS
