"""PX4's failsafe decisions (offboard loss, geofence) as pure functions of the parameters."""

from __future__ import annotations

import numpy as np
import pytest

from simlink.autopilot.failsafe import geofence_action, geofence_breach, offboard_loss_action
from simlink.autopilot.params_px4 import ParamStore


@pytest.mark.parametrize("obl,rcl,action", [
    (0, 2, "Return"),      # PX4 SITL's defaults: Position needs manual control -> NAV_RCL_ACT
    (1, 1, "Hold"), (2, 3, "Land"), (0, 0, "Return"), (0, 7, "Return"), (0, 6, "Disarm"),
    (3, 1, "Return"), (4, 2, "Land"), (5, 2, "Hold"), (6, 2, "Terminate"), (7, 2, "Disarm"),
])
def test_offboard_loss_action(obl: int, rcl: int, action: str) -> None:
    assert offboard_loss_action(ParamStore({"COM_OBL_RC_ACT": obl, "NAV_RCL_ACT": rcl})) == action


def test_geofence_limits_about_home_and_off_by_default() -> None:
    home = np.array([10.0, -5.0, 0.0])
    far_high = home + [30.0, 0.0, -50.0]
    assert geofence_breach(ParamStore(), far_high, home) is None          # 0: no limit
    p = ParamStore({"GF_MAX_HOR_DIST": 15.0, "GF_MAX_VER_DIST": 20.0})
    assert geofence_breach(p, home + [9.0, 11.99, -19.99], home) is None  # < 15 m, < 20 m
    # PX4 (geofence.cpp): inside only while strictly below the limit
    assert geofence_breach(p, home + [9.0, 12.0, -5.0], home) == "maximum distance to Home"
    assert geofence_breach(p, home + [0.0, 0.0, -20.0], home) == "maximum altitude above Home"


@pytest.mark.parametrize("gf,action", [(0, None), (1, None), (2, "Hold"), (3, "Return"),
                                       (4, "Terminate"), (5, "Land")])
def test_geofence_action(gf: int, action: str | None) -> None:
    assert geofence_action(ParamStore({"GF_ACTION": gf})) == action
