"""MissionStore: plans per mission type, current item, validation."""

from __future__ import annotations

import pytest

from mission.mavlink.missionitem import MissionItem
from simlink.autopilot.mission_store import MissionStore, MissionStoreError


def items(n: int, mission_type: int = 0) -> list[MissionItem]:
    return [MissionItem(i, 6, 16, x=i, y=i, z=5.0, mission_type=mission_type) for i in range(n)]


def test_store_per_type_and_clear() -> None:
    s = MissionStore()
    s.set_items(0, items(3))
    s.set_items(1, items(4, 1))
    s.set_items(2, items(1, 2))
    assert (s.count(0), s.count(1), s.count(2)) == (3, 4, 1)
    assert all(it.mission_type == 1 for it in s.items(1))
    s.clear(1)
    assert s.count(1) == 0 and s.count(0) == 3
    s.clear(255)
    assert s.count(0) == s.count(2) == 0


def test_current_and_download_flags() -> None:
    s = MissionStore()
    s.set_items(0, items(3))
    assert s.current_seq == 0
    s.set_current(2)
    assert [it.current for it in s.items_for_download()] == [0, 0, 1]
    with pytest.raises(MissionStoreError, match="current seq = 3: must be within 0..2"):
        s.set_current(3)
    s.set_items(0, items(2))                 # a new mission resets the current item
    assert s.current_seq == 0


def test_mission_id_changes_with_the_mission() -> None:
    s = MissionStore()
    ids = [s.mission_id]
    s.set_items(0, items(2))
    ids.append(s.mission_id)
    s.set_items(1, items(2, 1))              # a fence upload is not a new mission
    ids.append(s.mission_id)
    s.clear(0)
    ids.append(s.mission_id)
    assert ids[0] < ids[1] == ids[2] < ids[3]


def test_bad_plans_rejected() -> None:
    s = MissionStore(capacity=2)
    with pytest.raises(MissionStoreError, match="item 1: seq = 5: must be 1"):
        s.set_items(0, [MissionItem(0, 6, 16), MissionItem(5, 6, 16)])
    with pytest.raises(ValueError, match="capacity"):
        s.set_items(0, items(3))
    with pytest.raises(MissionStoreError, match="mission_type = 7"):
        s.items(7)
    with pytest.raises(MissionStoreError, match="mission_type = 2: must be 1"):
        s.set_items(1, items(1, 2))
    with pytest.raises(MissionStoreError, match="no mission"):
        s.set_current(0)
    assert s.count(0) == 0
