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


@given(st.integers(1, 30), st.integers(0, 10_000))
def test_random_3d_sites_validate_with_the_2d_layout(n, seed):
    flat = Scenario.from_dict(random_site(n, seed=seed))
    sc = Scenario.from_dict(random_site(n, seed=seed, heights=True))
    assert sc.is_3d and len(sc.pois) == n
    np.testing.assert_array_equal(sc.poi_xy_m, flat.poi_xy_m)
    assert [o.id for o in sc.obstacles] == [o.id for o in flat.obstacles]
    assert np.all((sc.poi_z_m >= sc.min_altitude_m) & (sc.poi_z_m <= sc.max_altitude_m))
