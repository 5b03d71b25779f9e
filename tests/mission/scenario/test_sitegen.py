"""Random sites are valid scenarios, deterministic per seed."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mission.core.geometry import signed_distance
from mission.scenario.model import Scenario
from mission.scenario.sitegen import random_site


@given(st.integers(1, 30), st.integers(0, 10_000))
def test_random_sites_validate(n, seed):
    sc = Scenario.from_dict(random_site(n, seed=seed))
    assert len(sc.pois) == n
    d = signed_distance(sc.obstacles, sc.poi_xy_m)
    assert np.all(d >= sc.vehicle.safety_distance_m)


def test_deterministic():
    assert random_site(12, seed=3) == random_site(12, seed=3)
    assert random_site(12, seed=3) != random_site(12, seed=4)
