"""Random sites are valid scenarios, deterministic per seed."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.core.errors import ScenarioError
from mission.core.geometry import signed_distance
from mission.scenario.model import Scenario
from mission.scenario.sitegen import (
    BAND_3D_M,
    box_row_site,
    flat,
    low_box_site,
    random_site,
    random_site_3d,
    unbounded,
)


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


@settings(max_examples=25)
@given(st.integers(0, 10_000), st.integers(1, 20))
def test_hidden_style_3d_sites_validate_walls_boxes_and_pois_from_1_to_15_m(seed, n):
    d = random_site_3d(seed, n)
    assert d == random_site_3d(seed, n)
    sc = Scenario.from_dict(d)  # validation: band, POIs in the band, clear of the prisms
    assert sc.is_3d and (sc.min_altitude_m, sc.max_altitude_m) == BAND_3D_M
    assert sc.min_altitude_m <= 1.0 and sc.max_altitude_m >= 15.0
    assert np.all((sc.poi_z_m >= 1.0) & (sc.poi_z_m <= 15.0))
    for o in sc.obstacles:  # a wall (never overflown) or a low box
        assert o.height_m is None or o.height_m > sc.max_altitude_m or 1.0 <= o.height_m <= 6.0
    # the layout is random_site's: the same footprints, the same POIs beside them
    flat_sc = Scenario.from_dict(random_site(n, seed=seed))
    assert [o.id for o in sc.obstacles] == [o.id for o in flat_sc.obstacles]
    np.testing.assert_array_equal(sc.poi_xy_m[:n], flat_sc.poi_xy_m)
    # POIs on top of low boxes: inside the footprint, above the top by the safety distance
    for p in sc.pois[n:]:
        box = next(o for o in sc.obstacles if f"{o.id}top" == p.id)
        assert signed_distance([box], np.array([p.xy_m]))[0] < 0
        assert p.z_m >= box.height_m + sc.vehicle.safety_distance_m


def test_hidden_style_sites_have_walls_boxes_and_pois_on_top_across_seeds():
    sites = [Scenario.from_dict(random_site_3d(s, 10)) for s in range(6)]
    tops = [o.top_m for sc in sites for o in sc.obstacles]
    assert any(np.isinf(t) for t in tops) and any(20 < t < np.inf for t in tops)
    assert any(t <= 6 for t in tops)
    assert sum(len(sc.pois) - 10 for sc in sites) > 0
    z = np.concatenate([sc.poi_z_m for sc in sites])
    assert z.min() < 3.0 and z.max() > 13.0
    assert random_site_3d(0, 10) != random_site_3d(1, 10)


def test_unbounded_and_flat_strip_heights_and_leave_the_input_alone():
    d = box_row_site()
    walls, two_d = unbounded(d), flat(d)
    assert all("height_m" not in o for o in walls["obstacles"])
    assert [p["z_m"] for p in walls["pois"]] == [p["z_m"] for p in d["pois"]]
    assert not Scenario.from_dict(two_d).is_3d
    assert "min_altitude_m" not in two_d and all("z_m" not in p for p in two_d["pois"])
    assert d == box_row_site()  # copies, not edits
    assert "height_m" not in low_box_site(None)["obstacles"][0]
    assert low_box_site(7.5)["obstacles"][0]["height_m"] == 7.5


def test_without_pois_on_top_the_site_is_otherwise_the_same():
    for seed in range(5):
        full, beside = random_site_3d(seed, 8), random_site_3d(seed, 8, on_top_share=0.0)
        assert beside["obstacles"] == full["obstacles"]
        assert beside["pois"] == full["pois"][:8] and len(beside["pois"]) == 8
        Scenario.from_dict(unbounded(beside))  # every POI clear of the walls too


def test_a_poi_at_1_m_needs_the_band_lowered():
    d = random_site_3d(0, 4)
    d["pois"][0]["z_m"] = 1.0
    Scenario.from_dict(d)
    del d["min_altitude_m"]
    with pytest.raises(ScenarioError,
                       match=r"pois\[0\]\.z_m = 1: outside the altitude band \[2, 20\] m"):
        Scenario.from_dict(d)
