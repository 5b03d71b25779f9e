"""3-D test sites (issue 16), importable from every mission test folder (see conftest.py): the
low-box site of ``mission.scenario.sitegen`` as a ``Scenario``."""

from __future__ import annotations

from mission.scenario.model import Scenario
from mission.scenario.sitegen import low_box_site

LOW_BOX_SITE = low_box_site()
"""Two POIs at 3 m either side of a 10 m x 30 m box across the way, band 1-20 m."""


def low_box(height_m: float | None = 4.0) -> Scenario:
    """The low-box site with the box's top at ``height_m`` (None: unbounded, a wall)."""
    return Scenario.from_dict(low_box_site(height_m), source="lowbox.json")
