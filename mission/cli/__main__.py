"""The ``mission`` command, run as ``python -m`` on this package."""

from mission.cli.main import entry

entry()
