"""The planning library's exceptions: one base class, each subclass also the builtin it refines."""

from __future__ import annotations


class MissionError(Exception):
    """Base class of every error the ``mission`` package raises on purpose."""


class ScenarioError(MissionError, ValueError):
    """A scenario file or value is malformed or impossible.

    The message names the file, the field path and the bad value, e.g.
    ``substation.json: pois[3].radius_m = -2: must be > 0``.
    """

    def __init__(self, message: str, *, source: str = "", field: str = "", value: object = None):
        self.source = source
        self.field = field
        self.value = value
        super().__init__(message)

    @classmethod
    def at(cls, source: str, field: str, value: object, problem: str) -> ScenarioError:
        """Build the standard ``file: field = value: problem`` message."""
        prefix = f"{source}: " if source else ""
        text = f"{prefix}{field} = {_show(value)}: {problem}" if field else f"{prefix}{problem}"
        return cls(text, source=source, field=field, value=value)


class PlanningError(MissionError, RuntimeError):
    """Planning could not produce a plan that passes verification."""


class OutputError(MissionError):
    """An output directory cannot be (or must not be) replaced."""


class LinkError(MissionError, ConnectionError):
    """A MAVLink link failed: no answer, a timeout, a rejection."""


def _show(value: object) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    try:
        text = repr(value)
    except RecursionError:  # a value nested deeper than repr goes
        text = f"<a deeply nested {type(value).__name__}>"
    return text if len(text) <= 60 else text[:57] + "..."
