"""The flight report as a typed value: :class:`FlightReport`; its ``to_dict()`` is flight.json.

The numbers are computed by :func:`mission.fly.flyreport.build_report` (what the telemetry says
happened); this module owns their shape: the top-level fields of ``flight.json`` in file order,
each typed, and the nested sections (``tracking``, ``min_clearance``, ``coverage``, ``landing``,
``setpoints``, ...) as read-only mappings whose keys ``docs/interfaces.md`` lists.
:meth:`FlightReport.read` reads a ``flight.json`` back.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from mission.core.errors import MissionError

#: Fields written only when they have a value (absent from ``flight.json`` otherwise).
_OPTIONAL = frozenset({"arm_attempts", "home", "mission", "vehicle_after", "vehicle_setup",
                       "wall_time_s"})


@dataclass(frozen=True, kw_only=True)
class FlightReport:
    """What a flight did, as flown (``DIR/flight/flight.json``).

    Times are seconds of plan time (0 = the first trajectory setpoint) unless named otherwise;
    positions ENU metres about the scenario origin. ``None`` where a number is undefined (no
    telemetry, NaN): the file never holds NaN.
    """

    scenario: str  # the scenario's name
    mode: str  # "offboard" or "mission"
    outcome: str  # "completed", "aborted", "crashed" (mission.fly.flighttypes.Outcome values)
    reason: str
    planned_duration_s: float
    flown_duration_s: float
    final_mode: str | None  # the vehicle's flight mode when the client let go
    phases: Sequence[Mapping[str, Any]]  # [{"t_s", "phase"}] in order
    telemetry_samples: int
    takeoff_wait_s: float | None
    tracked_from_t_s: float | None  # tracking is measured from here on
    touchdown_from_t_s: float | None  # the final slow descent began here (None: not reached)
    arm_attempts: Sequence[Mapping[str, Any]] | None = None  # [{"t_s", "result", "text"}]
    # set and uploaded before arming, either mode: params {name: value}, params_from
    # {name: "mission.params" | "--vehicle-params"}, uploaded {"mission"|"fence"|"rally": n},
    # fence (a note), verified
    vehicle_setup: Mapping[str, Any] | None = None
    tracking: Mapping[str, Any]  # rmse_m, max_m (None without samples), max_at_t_s, lag_s ...
    max_speed_m_s: float | None
    max_accel_m_s2: float | None
    max_tilt_deg: float | None
    min_clearance: Mapping[str, Any]  # distance_m, obstacle, at_m, collision, airframe_radius_m
    coverage: Mapping[str, Any]  # covered, total, all_covered, pois {id: closest_m, covered...}
    landing: Mapping[str, Any]  # landed_state, armed, at_m, distance_to_end_m ...
    # the vehicle's home: from_start_m, alt_changes_in_flight, largest_alt_step_m, alt_range_m
    home: Mapping[str, Any] | None = None
    energy_used_j: float | None
    photos: int | None
    mission: Mapping[str, Any] | None = None  # Mission mode: items, items_done, photos
    setpoints: Mapping[str, Any]  # count, achieved_rate_hz, jitter_std_s, skipped ...
    mission_items_reached: Sequence[int]
    status_texts: Sequence[Mapping[str, Any]]  # the last 50 [{"t_s", "severity", "text"}]
    link: Mapping[str, Any]  # messages_in, messages_out
    vehicle_after: Mapping[str, Any] | None = None  # final_mode, armed, landed, failsafes, crash
    wall_time_s: float | None = None

    @property
    def completed(self) -> bool:
        """The flight flew its plan to the end and landed without touching anything."""
        return self.outcome == "completed"

    @property
    def all_covered(self) -> bool:
        """Every POI was within its radius of the track as flown."""
        return bool(self.coverage.get("all_covered", False))

    @property
    def min_clearance_m(self) -> float | None:
        """The least distance of the flown track to an obstacle (None: no obstacles)."""
        return self.min_clearance.get("distance_m")

    @property
    def tracking_rmse_m(self) -> float | None:
        return self.tracking.get("rmse_m")

    def to_dict(self) -> dict[str, Any]:
        """``flight.json``'s contents (a deep copy, keys in file order)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.name in _OPTIONAL:
                continue
            out[f.name] = copy.deepcopy(value)
        return out

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "flight report") -> FlightReport:
        """The report of ``data`` (``flight.json``'s contents); an unknown or missing field is a
        :class:`MissionError` naming it."""
        if not isinstance(data, Mapping):
            raise MissionError(f"{source}: expected a JSON object, got {type(data).__name__}")
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise MissionError(f"{source}: unknown field {unknown[0]!r}")
        missing = [n for n in names - _OPTIONAL if n not in data]
        if missing:
            raise MissionError(f"{source}: missing field {sorted(missing)[0]!r}")
        return cls(**copy.deepcopy(dict(data)))

    @classmethod
    def read(cls, path: str | Path) -> FlightReport:
        """Read a ``flight.json`` written by ``mission fly``."""
        p = Path(path)
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise MissionError(f"{p}: cannot read the flight report: {e}") from e
        return cls.from_dict(data, source=str(p))

    def __repr__(self) -> str:
        cov = self.coverage
        return (f"FlightReport({self.scenario!r}, {self.mode}, {self.outcome}: {self.reason!r}, "
                f"flown {self.flown_duration_s:.1f} of {self.planned_duration_s:.1f} s, "
                f"POIs {cov.get('covered', 0)}/{cov.get('total', 0)}, "
                f"tracking RMSE {_m(self.tracking_rmse_m)}, "
                f"min clearance {_m(self.min_clearance_m)})")


def _m(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3f} m"
