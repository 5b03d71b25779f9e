"""simlink vs PX4 SITL: run the conformance sessions against both and write the report.

    PYTHONPATH=$PWD python bench/conformance.py [--px4-dir DIR] [--speed 5]
                                                [--out docs/conformance.md] [--json FILE] [--pin]

Starts a served simlink and a PX4 SITL (``--px4-dir`` or ``$PX4_SITL_DIR``; instance from
``$PX4_SITL_INSTANCE`` or the first free one), runs the same scripted pymavlink sessions
(``tests/conformance/conformance_session.py``) against each, and writes a Markdown table: one row
per behaviour, simlink's and PX4's values, same / different (within the row's tolerance), and
the known reason for every difference. ``--pin`` also rewrites
``tests/conformance/px4_reference.py``, the PX4 values the tests pin. Exit code 2 on bad
arguments or a PX4 that cannot be started.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import logging
import os
import pprint
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "conformance"))
import conformance_rows as cr  # noqa: E402
import conformance_targets as ct  # noqa: E402

from mission.fly.px4_sitl import (  # noqa: E402
    PAPER_QUAD_PARAMS,
    SIH_NO_RANGE_FINDER,
    Px4Sitl,
    Px4SitlError,
)

log = logging.getLogger("bench.conformance")
PX4_VERSION = "PX4 SITL (SIH) v1.18-dev, upstream 02e73e3b6f48 (2026-03-02)"


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list | tuple):
        s = ", ".join(_fmt(x) for x in v)
        return f"[{s}]" if len(s) < 160 else f"[{s[:157]}…]"
    if isinstance(v, dict):
        return ", ".join(f"{k}={_fmt(x)}" for k, x in v.items())
    return str(v).replace("|", "\\|").replace("\t", " ")


#: facts the runs showed that are easy to get wrong (each is a row below)
NOTES = (
    "- PX4 refuses `CONDITION_YAW` (115) in a mission upload (MISSION_ACK 3, "
    "MAV_MISSION_UNSUPPORTED); so does simlink. NAV_DELAY, LOITER_TIME, DO_JUMP, "
    "DO_SET_CAM_TRIGG_DIST, SET_CAMERA_MODE (frame 2; frame 0 is refused), "
    "DO_GIMBAL_MANAGER_PITCHYAW, DO_MOUNT_CONTROL and DO_CHANGE_SPEED are accepted and flown.",
    "- DO_REPOSITION as COMMAND_INT in MAV_FRAME_GLOBAL (0) → PX4 answers 9 "
    "(UNSUPPORTED_MAV_FRAME); in MAV_FRAME_GLOBAL_INT (5) it is accepted and flown.",
    "- PX4 SITL's GCS link (14550) is not at the NORMAL profile: its startup script adds "
    "ATTITUDE, ATTITUDE_QUATERNION, LOCAL_POSITION_NED and GLOBAL_POSITION_INT at 50 Hz, ~370 "
    "messages/s in all; every PX4 instance sends there (a client must filter by system id; "
    "PX4 SITL's MAV_SYS_ID is 1 + instance).",
    "- COM_OF_LOSS_T: PX4's default is 1 s, PX4 SITL's startup sets it to the speed factor x 1 s "
    "(5 s here; `simlink serve --speed N` does the same). Without manual control an offboard "
    "loss ends in Return at once (COM_OBL_RC_ACT 0 → NAV_RCL_ACT 2).",
    "- After the last mission waypoint PX4 switches to Hold (\"Mission finished, loitering\"); "
    "MISSION_CURRENT.mission_state goes 3 (active) → 5 (complete). After an RTL landing and "
    "disarm PX4 reports Hold. A geofence breach (GF_MAX_HOR_DIST, GF_ACTION 2) holds.",
    "- The uploaded fence (PX4's `navigator/geofence.cpp`): a shape without home is dropped "
    "when the fence arrives (MISSION_ACK 0, \"Geofence invalid, doesn't contain Home "
    "position\"); a polygon of 2 vertices is refused (MISSION_ACK 1, MAV_MISSION_ERROR, no "
    "text); a mission with a waypoint outside is ACKed, then \"Geofence violation for "
    "waypoint 3\" and MISSION_START is denied (2). Leaving the fence in Offboard: \"Geofence: "
    "approaching or outside geofence\", \"Failsafe activated\", Hold (GF_ACTION 2; said "
    "0.1-1.0 m past the edge at 3 m/s, overshooting to 3.3-5.6 m and holding 0.4-1.6 m past, "
    "5 runs); a new fence re-checks the stored mission (\"Geofence violation for waypoint 1\"); "
    "landed outside, ARM is refused (1, \"Arming denied: Resolve system health failures "
    "first\") and the pre-arm bit is clear.",
    "- MAVLink FTP: PX4 ACKs ListDirectory and ResetSessions and NAKs an unknown opcode with "
    "error 7 (UnknownCommand) at once.",
    "- PX4 takes 4–5 s of its time from boot to armable here (first ARM: TEMPORARILY_REJECTED, "
    "\"heading estimate not stable\"); it spools up 1 s (COM_SPOOLUP_TIME) and ramps the "
    "takeoff (MPC_TKO_RAMP_T 3 s) before lifting off 2–4 s after the takeoff command; its land "
    "detector confirms a landing 0.9–4.4 s after touchdown (SIH without its range finder, as in "
    "the PX4 tier: `mission.fly.px4_sitl.SIH_NO_RANGE_FINDER`; 1.4–7 s with it); these vary "
    "from run to run, so those rows compare against PX4's measured range.",
)


def _groups(rows: list[cr.Row]) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for r in rows:
        n = out.setdefault(r.name.split(".", 1)[0], [0, 0, 0])
        n[2 if r.same is None else 0 if r.same else 1] += 1
    return out


def report(rows: list[cr.Row], meta: dict[str, Any]) -> str:
    """The Markdown report."""
    compared = [r for r in rows if r.same is not None]
    same = sum(r.same for r in compared)
    diff = [r for r in compared if not r.same]
    lines = [
        "# simlink vs PX4 SITL: conformance",
        "",
        "Generated by `PYTHONPATH=$PWD python bench/conformance.py` (do not edit by hand). "
        "The same scripted pymavlink sessions (`tests/conformance/conformance_session.py`) "
        "run against a served simlink and against PX4 SITL; each row is one thing a client "
        "can observe. "
        "PX4 is the reference: where they differ, PX4 is right.",
        "",
        f"- run: {meta['date']}, speed factor {meta['speed']:g} for both, wall "
        f"{meta['wall_s']:.0f} s" + ("" if meta.get("wall_simlink_s") is None else
                                      f" (simlink {meta['wall_simlink_s']:.0f} s, PX4 "
                                      f"{meta['wall_px4_s']:.0f} s)"),
        f"- reference: {PX4_VERSION}, paper airframe (SIH), home {ct.HOME}",
        f"- PX4 GCS link (14550) measured: {'yes' if meta['gcs_measured'] else 'no (port busy)'}",
        f"- **{same} same, {len(diff)} different** of {len(compared)} compared rows "
        f"({len(rows) - len(compared)} informational rows not compared)",
        "",
        "## Sessions",
        "",
        "1. *link*: bind the vehicle's link, send GCS heartbeats, count every message type from "
        "the autopilot (component 1) for 4 s of vehicle time → rates per link (`api.*`: PX4's "
        "onboard/API link 14540+N; `gcs.*`: its GCS link 14550, simlink's NORMAL-profile link).",
        "2. *arming* / *ground*: from boot, ARM once per second until accepted (first refusal, "
        "time to armable); "
        "REQUEST_MESSAGE (AUTOPILOT_VERSION and an unknown id), SET_MESSAGE_INTERVAL (ALTITUDE "
        "at 4 Hz, then measured), PARAM_REQUEST_READ of the parameters clients read "
        "(type, value), battery in SYS_STATUS / BATTERY_STATUS.",
        "3. *flight*: PARAM_SET RTL_RETURN_ALT 12 m; upload 2 waypoints in frame 3 and download "
        "them; ARM, NAV_TAKEOFF to 5 m (spool-up, climb, landed states); OFFBOARD with position "
        "setpoints, then the setpoints stop (failsafe delay and mode); Hold; DO_CHANGE_SPEED; "
        "DO_REPOSITION 20 m east as COMMAND_INT (as MAVSDK's goto_location); Mission mode to "
        "the end (MISSION_CURRENT, ITEM_REACHED, what happens after the last item); RTL "
        "(climb to RTL_RETURN_ALT, return, descend, land detection, auto-disarm).",
        "4. *qgc_mission*: a mission as QGroundControl / MAVSDK write it (takeoff, "
        "DO_CHANGE_SPEED, waypoints, NAV_DELAY, LOITER_TIME, camera trigger distance, camera "
        "mode, gimbal manager pitch/yaw, DO_MOUNT_CONTROL, DO_JUMP back once, land) flown from "
        "the ground in Mission mode; and a mission with CONDITION_YAW uploaded.",
        "5. *geofence*: GF_MAX_HOR_DIST 15 m (GF_ACTION default), take off, OFFBOARD setpoints "
        "moving east at 3 m/s to 30 m: the mode after the breach, where it stopped, then land "
        "(the modes until landed and disarmed).",
        "6. *fence*: the uploaded fence (MISSION_TYPE_FENCE). GF_MAX_HOR_DIST back to 0, ARM "
        "and disarm where it stands (home there), then upload a square 120 m east (without "
        "home), a 2-vertex polygon, an inclusion square 12 m about home; a mission with a "
        "waypoint 30 m east and MISSION_START; take off, OFFBOARD east at 3 m/s out of the "
        "square: the mode, the texts, where the text came and where it stopped past the edge; "
        "land out there, then ARM (and the pre-arm bit).",
        "",
        "Times are the vehicle's (`time_boot_ms`), so both run at any speed factor. "
        "Tolerances: durations max(0.5 s, 20 %), altitudes/distances 1.0 m, rates "
        "max(0.3 Hz, 15 %) (and a stream is sent by both or neither), parameters the same type "
        "and value; everything else equal. Durations and heights that vary from run to run on "
        "PX4 itself (spool-up, climb, land detection, auto-disarm, offboard-loss delay, time to "
        "armable, RTL height and landing spot, mission duration) are the same when inside "
        "PX4's range measured over several runs (`conformance_rows.PX4_RANGES`). "
        "Not measured yet: MAVSDK sessions (the same "
        "commands are sent as MAVSDK sends them), the GCS-link rows when 14550 is busy.",
        "",
        "## By session",
        "",
        "| session | same | different | info |",
        "|---|---|---|---|",
        *[f"| {g} | {n[0]} | {n[1]} | {n[2]} |" for g, n in _groups(rows).items()],
        "",
        "## What the measurements showed (2026-12-17 and 2026-12-20, PX4 v1.18-dev)",
        "",
        *NOTES,
        "",
        "## Rows",
        "",
        "| row | simlink | PX4 | tolerance | | reason (different rows) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        verdict = "info" if r.same is None else ("same" if r.same else "**different**")
        lines.append(f"| `{r.name}` | {_fmt(r.simlink)} | {_fmt(r.px4)} | "
                     f"{cr.tolerance(r.name) if r.same is not None else ''} | {verdict} | "
                     f"{r.reason if r.same is not True else ''} |")
    unexplained = [r.name for r in diff if not r.reason]
    lines += ["", f"Different rows without a recorded reason: {len(unexplained)}"
              + (": " + ", ".join(f"`{n}`" for n in unexplained) if unexplained else "."), ""]
    return "\n".join(lines)


def pin_module(px4_flat: dict[str, Any], same: list[str], date: str) -> str:
    """``tests/conformance/px4_reference.py``: PX4's measured values and the rows simlink
    matches."""
    body = pprint.pformat(px4_flat, width=100, sort_dicts=True)
    same_s = "\n".join(f"    {n!r}," for n in same)
    return (f'"""PX4\'s measured answers to the conformance sessions (generated by '
            f"``bench/conformance.py --pin``).\n\nMeasured {date} on\n{PX4_VERSION},\nspeed "
            f'factor 5, paper airframe.\n"""\n\nPX4_VERSION = {PX4_VERSION!r}\nMEASURED = '
            f"{date!r}\n\n#: row name → PX4's value\nPX4 = {body}\n\n"
            f"#: rows where simlink's value was the same as PX4's (pinned in "
            f"test_conformance_simlink.py)\nSAME_ROWS = (\n{same_s}\n)\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--px4-dir", default=os.environ.get("PX4_SITL_DIR"))
    ap.add_argument("--speed", type=float, default=5.0)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "conformance.md")
    ap.add_argument("--json", type=Path, default=None, help="also write the raw observations")
    ap.add_argument("--from-json", type=Path, default=None,
                    help="rebuild the report (and --pin) from a --json file, no vehicles")
    ap.add_argument("--pin", action="store_true",
                    help="rewrite tests/conformance/px4_reference.py from this run")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if a.from_json is not None:
        try:
            saved = json.loads(a.from_json.read_text())
            sim, px4, meta = saved["simlink"], saved["px4"], saved["meta"]
        except (OSError, ValueError, KeyError) as e:
            print(f"bench/conformance.py: --from-json {a.from_json}: {e}", file=sys.stderr)
            return 2
        return _write(a, sim, px4, meta)
    if not a.px4_dir:
        print("bench/conformance.py: give --px4-dir or set PX4_SITL_DIR", file=sys.stderr)
        return 2
    if not 1.0 <= a.speed <= 10.0:
        print(f"bench/conformance.py: --speed = {a.speed:g}: must be in [1, 10]", file=sys.stderr)
        return 2

    def start(lat: float, lon: float, alt: float, speed_factor: float) -> Px4Sitl:
        return Px4Sitl(Path(a.px4_dir), home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                       params={**PAPER_QUAD_PARAMS, **SIH_NO_RANGE_FINDER},
                       speed_factor=speed_factor).start()

    t0 = time.monotonic()
    sim = ct.observe_simlink(a.speed)
    t1 = time.monotonic()
    try:
        px4 = ct.observe_px4(a.speed, start)
    except Px4SitlError as e:
        print(f"bench/conformance.py: {e}", file=sys.stderr)
        return 2
    t2 = time.monotonic()
    date = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    meta = {"date": date, "speed": a.speed, "wall_s": t2 - t0, "wall_simlink_s": t1 - t0,
            "wall_px4_s": t2 - t1, "gcs_measured": "gcs" in px4}
    if a.json:
        a.json.write_text(json.dumps({"simlink": sim, "px4": px4, "meta": meta}, indent=1,
                                     default=str))
    return _write(a, sim, px4, meta)


def _write(a: argparse.Namespace, sim: dict, px4: dict, meta: dict) -> int:
    """The report (and with ``--pin`` the reference module) from two observations."""
    date = meta["date"]
    rows = cr.rows(sim, px4)
    a.out.write_text(report(rows, meta))
    compared = [r for r in rows if r.same is not None]
    print(f"{sum(r.same for r in compared)} same, {sum(not r.same for r in compared)} different "
          f"of {len(compared)} rows; wrote {a.out} ({meta['wall_s']:.0f} s)")
    if a.pin:
        same = [r.name for r in compared if r.same]
        path = ROOT / "tests" / "conformance" / "px4_reference.py"
        path.write_text(pin_module(cr.flatten(px4), same, date))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
