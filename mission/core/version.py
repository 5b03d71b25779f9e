"""The software's version (``report.json``'s ``software.version``, ``mission --version``)."""

__version__ = "0.1.0"
