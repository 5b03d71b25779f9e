"""simlink's exceptions: one base class, each subclass also the builtin it refines."""


class SimlinkError(Exception):
    """Base class of every error the ``simlink`` package raises on purpose."""


class ParameterError(SimlinkError, ValueError):
    """A vehicle or controller parameter is invalid (names the parameter and the value)."""


class TrajectoryFileError(SimlinkError, ValueError):
    """A trajectory CSV is malformed (names the file, line and column)."""
