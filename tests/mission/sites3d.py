"""3-D test sites (issue 16), importable from every mission test folder (see conftest.py)."""

from __future__ import annotations

import copy

from mission.scenario.model import Scenario

LOW_BOX_SITE = {
    "name": "lowbox", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
    "bounds": {"x_min_m": 0, "x_max_m": 60, "y_min_m": 0, "y_max_m": 40},
    "altitude_m": 5.0, "min_altitude_m": 1.0, "max_altitude_m": 20.0,
    "start": {"x_m": 5.0, "y_m": 20.0}, "end": {"x_m": 55.0, "y_m": 20.0},
    "coverage_radius_m": 2.0,
    "pois": [{"id": "A", "x_m": 15.0, "y_m": 20.0, "z_m": 3.0},
             {"id": "B", "x_m": 45.0, "y_m": 20.0, "z_m": 3.0}],
    "obstacles": [{"id": "box", "type": "polygon",
                   "vertices_m": [[25, 5], [35, 5], [35, 35], [25, 35]], "height_m": 4.0}]}
"""Two POIs at 3 m either side of a 10 m x 30 m box across the way, band 1-20 m."""


def low_box(height_m: float | None = 4.0) -> Scenario:
    """The low-box site with the box's top at ``height_m`` (None: unbounded, a wall)."""
    d = copy.deepcopy(LOW_BOX_SITE)
    if height_m is None:
        del d["obstacles"][0]["height_m"]
    else:
        d["obstacles"][0]["height_m"] = height_m
    return Scenario.from_dict(d, source="lowbox.json")
