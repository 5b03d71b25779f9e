"""The vehicle's stored plans: mission, geofence and rally items per MAV_MISSION_TYPE.

Pure data with validation, shared by the MAVLink mission server (which fills and reads it) and
the mission executor (which flies ``MISSION``). Items are
:class:`mission.mavlink.missionitem.MissionItem`.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Iterable

from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavMissionType
from simlink.errors import SimlinkError

log = logging.getLogger(__name__)

MAV_MISSION_TYPE_MISSION = int(MavMissionType.MISSION)
MAV_MISSION_TYPE_FENCE = int(MavMissionType.FENCE)
MAV_MISSION_TYPE_RALLY = int(MavMissionType.RALLY)
MAV_MISSION_TYPE_ALL = int(MavMissionType.ALL)
MISSION_TYPES = (MAV_MISSION_TYPE_MISSION, MAV_MISSION_TYPE_FENCE, MAV_MISSION_TYPE_RALLY)


class MissionStoreError(SimlinkError, ValueError):
    """A plan that cannot be stored or a sequence number out of range (names the value)."""


class MissionStore:
    """Items per mission type plus the current mission item.

    Parameters
    ----------
    capacity : int
        Maximum items per type (a larger upload is refused: MAV_MISSION_NO_SPACE).

    Attributes
    ----------
    current_seq : int
        Index of the current mission item (0 when the mission is empty).
    mission_id : int
        Increases with every change of the mission items (an upload or a clear), so the
        executor and MISSION_ACK.opaque_id can tell plans apart.
    fence_id : int
        The same for the fence items (the autopilot reloads its fence when it changes).
    """

    def __init__(self, capacity: int = 2000):
        if capacity < 1:
            raise MissionStoreError(f"capacity = {capacity}: must be >= 1")
        self.capacity = capacity
        self._items: dict[int, tuple[MissionItem, ...]] = {t: () for t in MISSION_TYPES}
        self.current_seq = 0
        self.mission_id = 0
        self.fence_id = 0

    @staticmethod
    def _check_type(mission_type: int) -> int:
        if mission_type not in MISSION_TYPES:
            raise MissionStoreError(f"mission_type = {mission_type}: must be 0 (mission), "
                                    "1 (fence) or 2 (rally)")
        return mission_type

    def items(self, mission_type: int = MAV_MISSION_TYPE_MISSION) -> tuple[MissionItem, ...]:
        """The stored items of one type, in seq order."""
        return self._items[self._check_type(mission_type)]

    def count(self, mission_type: int = MAV_MISSION_TYPE_MISSION) -> int:
        return len(self.items(mission_type))

    def set_items(self, mission_type: int, items: Iterable[MissionItem]) -> None:
        """Replace the plan of ``mission_type``. Seqs must be 0..n-1 in order.

        Items are stored with ``mission_type`` set to the plan's type. A new mission resets
        :attr:`current_seq` to 0 (as PX4).

        Raises
        ------
        MissionStoreError
            For a wrong seq, a foreign mission_type or more items than :attr:`capacity`.
        """
        self._check_type(mission_type)
        stored = []
        for i, item in enumerate(items):
            if item.seq != i:
                raise MissionStoreError(f"item {i}: seq = {item.seq}: must be {i}")
            if item.mission_type not in (mission_type, 0):
                raise MissionStoreError(f"item {i}: mission_type = {item.mission_type}: "
                                        f"must be {mission_type}")
            stored.append(dataclasses.replace(item, mission_type=mission_type, current=0))
        if len(stored) > self.capacity:
            raise MissionStoreError(f"{len(stored)} items: more than the capacity "
                                    f"{self.capacity}")
        self._items[mission_type] = tuple(stored)
        if mission_type == MAV_MISSION_TYPE_MISSION:
            self.current_seq = 0
            self.mission_id += 1
        elif mission_type == MAV_MISSION_TYPE_FENCE:
            self.fence_id += 1
        log.info("stored %d items of mission_type %d", len(stored), mission_type)

    def clear(self, mission_type: int = MAV_MISSION_TYPE_MISSION) -> None:
        """Delete the plan of one type, or of all with 255 (MAV_MISSION_TYPE_ALL)."""
        types = MISSION_TYPES if mission_type == MAV_MISSION_TYPE_ALL else (
            self._check_type(mission_type),)
        for t in types:
            self._items[t] = ()
        if MAV_MISSION_TYPE_MISSION in types:
            self.current_seq = 0
            self.mission_id += 1
        if MAV_MISSION_TYPE_FENCE in types:
            self.fence_id += 1

    def set_current(self, seq: int) -> None:
        """Make ``seq`` the current mission item.

        Raises
        ------
        MissionStoreError
            If there is no mission item ``seq``.
        """
        n = self.count()
        if not 0 <= seq < n:
            raise MissionStoreError(f"current seq = {seq}: must be within 0..{n - 1}"
                                    if n else f"current seq = {seq}: no mission stored")
        self.current_seq = int(seq)

    def items_for_download(self, mission_type: int = MAV_MISSION_TYPE_MISSION
                           ) -> tuple[MissionItem, ...]:
        """The items as a download sends them: ``current = 1`` on the current mission item."""
        items = self.items(mission_type)
        if mission_type != MAV_MISSION_TYPE_MISSION:
            return items
        return tuple(dataclasses.replace(it, current=int(it.seq == self.current_seq))
                     for it in items)
