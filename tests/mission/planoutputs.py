"""Two output directories of ``mission plan`` compared byte for byte, every file (PNGs included),
``report.json`` without its clock readings (they differ run to run)."""

from __future__ import annotations

import json
from pathlib import Path

CLOCKS = ("stage_times_s", "stage_cpu_s", "total_time_s", "time_s", "compute_time_s")
"""The report's wall and CPU clock readings (every other value is the plan's)."""


def untimed(report: object) -> object:
    """``report`` (parsed JSON) without the :data:`CLOCKS` keys, at any depth."""
    if isinstance(report, dict):
        return {k: untimed(v) for k, v in report.items() if k not in CLOCKS}
    return report


def differing_files(a: Path, b: Path) -> list[str]:
    """The names of the files that are in only one of ``a`` and ``b`` or differ; [] if the two
    directories hold the same files."""
    names_a = {p.name for p in a.iterdir()}
    names_b = {p.name for p in b.iterdir()}
    differ = sorted(names_a ^ names_b)
    for name in sorted(names_a & names_b):
        x, y = (a / name).read_bytes(), (b / name).read_bytes()
        if name == "report.json":
            x, y = (untimed(json.loads(r)) for r in (x, y))
        if x != y:
            differ.append(name)
    return differ
