"""The exception root of dynid and its subclasses.

Every error dynid raises on purpose derives from :class:`DynidError`. Errors caused by bad input
also derive from :class:`ValueError`, so generic handlers still work, and carry what went wrong
(file, column, row, joint) as attributes. The CLI turns any :class:`DynidError` into a one-line
message and exit code 2. A refused model, which carries its report, is
:class:`dynid.workflow.report.IdentificationRefused` (an :class:`IdentificationError`), beside the
report.
"""

from __future__ import annotations

__all__ = [
    "ConstraintError",
    "DynidError",
    "DynidWarning",
    "FilterConfigError",
    "IdentifiabilityWarning",
    "IdentificationError",
    "InputError",
    "JointMismatchError",
    "LogFormatError",
    "MissingDependencyError",
    "ModelError",
    "SignalError",
    "SimulationError",
    "VisualizationError",
]


class DynidError(Exception):
    """Root of every error raised by dynid."""


class InputError(DynidError, ValueError):
    """Bad input given by the user (a file, an argument, an array).

    Args:
        message: what is wrong and what to do about it, on one line.
        file: the file concerned, if any.
        column: the column (or channel) concerned, if any.
        row: the row (or sample index) concerned, if any.
        joint: the joint concerned, if any.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        column: str | int | None = None,
        row: int | None = None,
        joint: str | None = None,
    ) -> None:
        super().__init__(message)
        self.file = file
        self.column = column
        self.row = row
        self.joint = joint


class FilterConfigError(InputError):
    """Invalid derivative-filter configuration (half-width, order, window, dt, axis)."""


class SignalError(InputError):
    """A signal that cannot be filtered (non-finite values, too few samples)."""


class ModelError(InputError):
    """A robot model that cannot be loaded or is not supported (malformed URDF, floating base)."""


class LogFormatError(InputError):
    """A log file that cannot be read (missing columns, text in a number, bad time stamps)."""


class JointMismatchError(InputError):
    """Joint names of a log and of a robot model that do not match."""


class ConstraintError(InputError):
    """Limits or constraints that cannot be met (trajectory design, set-points)."""


class MissingDependencyError(DynidError, ImportError):
    """An optional package needed for this feature is not installed."""


class SimulationError(DynidError, RuntimeError):
    """A simulation that diverged (non-finite state) or could not proceed."""


class IdentificationError(DynidError, RuntimeError):
    """An identification that could not produce an estimate."""


class VisualizationError(DynidError, RuntimeError):
    """The meshcat viewer server could not be started, or stopped answering."""


class DynidWarning(UserWarning):
    """Root of the warnings dynid emits."""


class IdentifiabilityWarning(DynidWarning):
    """A parameter or joint that the data identify poorly (rank deficiency, poor excitation)."""
