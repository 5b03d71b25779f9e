"""WGS84 <-> ENU round trip through pymap3d."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mission.core.geodesy import GeoOrigin

ORIGIN = GeoOrigin(22.5431, 114.0579, 12.0)


@given(st.floats(-3000, 3000), st.floats(-3000, 3000), st.floats(-50, 200))
def test_round_trip_below_a_millimetre(e, n, u):
    geo = ORIGIN.to_geodetic([e, n, u])
    back = ORIGIN.to_enu(geo[0], geo[1], geo[2])
    assert np.linalg.norm(back - [e, n, u]) < 1e-3


def test_north_and_east_scale():
    # one arc-second of latitude is ~30.7 m here; longitude scales with cos(lat)
    p = ORIGIN.to_enu(22.5431 + 1 / 3600, 114.0579)
    assert abs(p[1] - 30.76) < 0.1 and abs(p[0]) < 1e-6
    q = ORIGIN.to_enu(22.5431, 114.0579 + 1 / 3600)
    assert abs(q[0] - 30.92 * np.cos(np.radians(22.5431))) < 0.2


def test_vectorised_shapes():
    pts = np.zeros((7, 3))
    assert ORIGIN.to_geodetic(pts).shape == (7, 3)
    np.testing.assert_allclose(ORIGIN.to_geodetic(pts[:, :2])[:, 2], 12.0, atol=1e-6)
