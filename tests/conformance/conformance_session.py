"""Scripted MAVLink sessions that run unchanged against simlink and against PX4 SITL.

Every session is a plain pymavlink ground station on a connection the client binds
(``udpin:127.0.0.1:PORT``): PX4's API link sends to 127.0.0.1:14540+N, its GCS link to
127.0.0.1:14550; simlink is served with ``udpout`` links to the same kind of ports
(:func:`conformance_targets.simlink_target`). Each session records what a client can observe
into a flat ``dict`` of JSON-able values, keyed by row name (``docs/conformance.md`` lists the
rows, :mod:`conformance_rows` how two values are compared). The ground station itself is
:class:`conformance_recorder.Recorder`.

All durations are in the *vehicle's* time: the ``time_boot_ms`` of the messages it sends, so a
vehicle running at 5x real time, or slowed by a busy CPU, measures the same. Every wait is
bounded in wall time as well.
"""

from __future__ import annotations

import bisect
import math
import sys
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mav

sys.path.insert(0, str(Path(__file__).resolve().parent))
from conformance_recorder import PARAM_TYPES, Recorder, ftp, offset_e7, param_value  # noqa: E402

from mission.mavlink.vocabulary import (  # noqa: E402
    MAVLINK_MSG_ID,
    FlightMode,
    MavCmd,
    MavFrame,
    MavResult,
    PositionTargetTypemask,
)

C = MavCmd
#: SET_POSITION_TARGET_LOCAL_NED type_mask with every bit but the position's set (4088)
POSITION_ONLY = sum(int(b) for b in PositionTargetTypemask
                    if b.name not in ("X_IGNORE", "Y_IGNORE", "Z_IGNORE"))

#: the messages whose rates the report compares (per link)
RATE_MESSAGES = ("HEARTBEAT", "SYS_STATUS", "EXTENDED_SYS_STATE", "ATTITUDE",
                 "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "ALTITUDE",
                 "VFR_HUD", "GPS_RAW_INT", "BATTERY_STATUS", "HOME_POSITION", "ESTIMATOR_STATUS",
                 "HIGHRES_IMU", "ODOMETRY", "SYSTEM_TIME", "MISSION_CURRENT", "TIMESYNC")

#: parameters MAVSDK, QGroundControl and ``mission fly`` read (name → compared by type + value)
CLIENT_PARAMS = (
    "SYS_AUTOSTART", "MAV_SYS_ID", "MAV_COMP_ID", "MAV_TYPE",
    "MPC_XY_CRUISE", "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_MAX_DN", "MPC_TKO_SPEED",
    "MPC_LAND_SPEED", "MPC_ACC_HOR", "MPC_ACC_UP_MAX", "MPC_ACC_DOWN_MAX", "MPC_JERK_AUTO",
    "MPC_TILTMAX_AIR", "MPC_YAWRAUTO_MAX", "MPC_LAND_ALT1", "MPC_LAND_ALT2", "MPC_TKO_RAMP_T",
    "COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_DISARM_LAND", "COM_DISARM_PRFLT", "COM_RC_IN_MODE",
    "COM_FAIL_ACT_T", "COM_SPOOLUP_TIME", "COM_ARM_WO_GPS", "COM_LOW_BAT_ACT",
    "NAV_ACC_RAD", "NAV_DLL_ACT", "NAV_RCL_ACT", "NAV_MC_ALT_RAD",
    "RTL_RETURN_ALT", "RTL_DESCEND_ALT", "RTL_LAND_DELAY", "RTL_MIN_DIST",
    "MIS_TAKEOFF_ALT", "MIS_YAW_ERR", "MIS_DIST_1WP",
    "GF_ACTION", "GF_MAX_HOR_DIST", "GF_MAX_VER_DIST",
    "BAT1_N_CELLS", "BAT_LOW_THR", "BAT_CRIT_THR", "BAT_EMERGEN_THR",
    "MAV_SIGN_CFG", "SDLOG_MODE",
)

def link_session(r: Recorder, vehicle_s: float = 4.0) -> dict[str, Any]:
    """Heartbeat identity and the stream rates a client sees on this link (no requests)."""
    hb = r.wait(lambda m: m.get_type() == "HEARTBEAT" and m.type != mav.MAV_TYPE_GCS, 5.0)
    rates = r.rates(vehicle_s)
    out: dict[str, Any] = {"heartbeat": None if hb is None else
                           {"type": hb.type, "autopilot": hb.autopilot,
                            "mavlink_version": hb.mavlink_version}}
    out["rates_hz"] = {k: rates.get(k, 0.0) for k in RATE_MESSAGES}
    out["messages"] = sorted(rates)
    out["total_hz"] = round(sum(rates.values()), 1)
    return out


def armable_session(r: Recorder, vehicle_s: float = 40.0) -> dict[str, Any]:
    """From connect (right after boot): ARM once per vehicle second until accepted (then
    disarm): the first refusal, the vehicle time of the accepted one, the pre-arm bit meanwhile."""
    out: dict[str, Any] = {"first_arm_refusal": None, "first_refusal_texts": [],
                           "prearm_bit_while_refused": None}
    r.until(lambda: r.last_sys_status is not None, 5.0)
    t_end = r.vt_s + vehicle_s
    accepted = None
    while r.vt_s < t_end:
        a = r.command(C.COMPONENT_ARM_DISARM, 1.0, vehicle_s=0.0)
        if a.result == MavResult.ACCEPTED:
            accepted = r.vt_s
            r.disarm()
            break
        if out["first_arm_refusal"] is None:
            out["first_arm_refusal"] = a.result
            out["prearm_bit_while_refused"] = r.prearm_ok
        r.hold(1.0)
        out["first_refusal_texts"] = out["first_refusal_texts"] or [
            t.strip() for t in a.texts + tuple(r.texts[-3:]) if "arm" in t.lower()
            or "fail" in t.lower()][:2]
    out["time_to_armable_s"] = None if accepted is None else round(accepted, 1)
    r.hold(1.0)
    return out


def ground_session(r: Recorder) -> dict[str, Any]:
    """On the ground, before arming: time to armable, an early ARM, commands, parameters."""
    out: dict[str, Any] = {}
    # REQUEST_MESSAGE AUTOPILOT_VERSION (148) and an unknown id
    a = r.command(C.REQUEST_MESSAGE, float(MAVLINK_MSG_ID["AUTOPILOT_VERSION"]), vehicle_s=0.5)
    out["request_message_ack"] = a.result
    out["autopilot_version_sent"] = "AUTOPILOT_VERSION" in r.last
    ver = r.last.get("AUTOPILOT_VERSION")
    out["autopilot_capabilities"] = None if ver is None else int(ver.capabilities)
    out["request_message_unknown_ack"] = r.command(C.REQUEST_MESSAGE, 60000.0,
                                                   vehicle_s=0.2).result
    # SET_MESSAGE_INTERVAL: ALTITUDE (141) at 4 Hz, then measured
    altitude = float(MAVLINK_MSG_ID["ALTITUDE"])
    out["set_message_interval_ack"] = r.command(C.SET_MESSAGE_INTERVAL, altitude, 250000.0,
                                                vehicle_s=0.3).result
    out["set_message_interval_rate_hz"] = r.rates(3.0).get("ALTITUDE", 0.0)
    # parameters: name → (type, value) or None when the vehicle does not have it
    params: dict[str, Any] = {}
    count = None
    for name in CLIENT_PARAMS:
        m = r.read_param(name)
        if m is None:
            params[name] = None
            continue
        count = int(m.param_count)
        params[name] = [PARAM_TYPES.get(m.param_type, str(m.param_type)),
                        param_value(m)]
    out["params"] = params
    out["param_count"] = count
    # MAVLink FTP: list "/" (3), reset sessions (2), an unknown opcode (0x55)
    out["ftp_list_dir"] = ftp(r, 3, b"/")
    out["ftp_reset_sessions"] = ftp(r, 2)
    out["ftp_unknown_opcode"] = ftp(r, 0x55)
    # battery on the ground
    ss = r.last_sys_status
    bs = r.last.get("BATTERY_STATUS")
    out["battery"] = {
        "sys_status_remaining_pct": None if ss is None else int(ss.battery_remaining),
        "sys_status_voltage_valid": None if ss is None else ss.voltage_battery not in (0, 65535),
        "battery_status_sent": bs is not None,
        "battery_status_remaining_pct": None if bs is None else int(bs.battery_remaining),
    }
    return out


def touchdown_s(trace: list[tuple[float, float, float, float]], t_ground: float,
                window_s: float = 0.3, sink_mps: float = 0.2) -> float | None:
    """The end of the descent before ``t_ground``: the last trace time (vt_s, x, y, z NED) whose
    sink over the ``window_s`` before it was faster than ``sink_mps``. Over a window, not from
    one sample to the next: PX4 sends LOCAL_POSITION_NED every 0.03 s, and without a range
    finder its estimate's centimetre noise alone reads as 0.3 m/s from sample to sample (a CI
    landing measured 0.02 s from "touchdown" to ON_GROUND that way). The estimate's own drift
    on the ground (~0.1 m/s) stays below ``sink_mps``."""
    times = [p[0] for p in trace]
    t_touch = None
    for tb, _, _, zb in trace:
        if tb > t_ground:
            break
        j = bisect.bisect_right(times, tb - window_s) - 1
        if j >= 0 and (zb - trace[j][3]) / (tb - trace[j][0]) > sink_mps:
            t_touch = tb
    return t_touch


def flight_session(r: Recorder, lat_deg: float, lon_deg: float) -> dict[str, Any]:
    """Arm, take off to 5 m, offboard loss, DO_CHANGE_SPEED, DO_REPOSITION, a mission, RTL."""
    out: dict[str, Any] = {}
    r.quiet_streams()
    if r.home_amsl_m is None:
        r.until(lambda: r.home_amsl_m is not None, 3.0)
    g = r.global_pos
    home_amsl = (r.home_amsl_m if r.home_amsl_m is not None
                 else (g.alt - g.relative_alt) / 1000.0 if g is not None else 0.0)
    # -- RTL_RETURN_ALT 12 m (PARAM_SET echo)
    echo = r.set_param("RTL_RETURN_ALT", 12.0, mav.MAV_PARAM_TYPE_REAL32)
    out["param_set_echo"] = None if echo is None else round(float(echo.param_value), 3)
    # -- mission upload in frame 3 (GLOBAL_RELATIVE_ALT), download: frames back
    lat1, lon1 = offset_e7(lat_deg, lon_deg, 15.0, 0.0)
    lat2, lon2 = offset_e7(lat_deg, lon_deg, 15.0, 10.0)
    f3 = MavFrame.GLOBAL_RELATIVE_ALT
    items = [(f3, C.NAV_WAYPOINT, 0, 0.5, 0, math.nan, lat1, lon1, 5.0),
             (f3, C.NAV_WAYPOINT, 0, 0.5, 0, math.nan, lat2, lon2, 5.0)]
    out["mission_upload_ack"] = r.upload_items(items)
    dl = r.download_items()
    out["mission_download_frames"] = None if dl is None else [f for f, _ in dl]
    # -- arm + takeoff to 5 m; heights from where the estimate stood at the takeoff command
    # (without a range finder PX4's local z drifts decimetres on the ground, 0.3 m in the
    # 2-3 s from arming to takeoff in some runs, which then read as a liftoff before the
    # spool-up), distances from where it stood at arm
    t_arm = r.vt_s
    home_xy = (r.pos[1], r.pos[2])
    out["arm_ack"] = r.arm().result
    # 5 m above where the vehicle's estimate stands, not 5 m above the home read before arming:
    # without a range finder PX4's estimate drifts on the ground (0.8 m above that home at one
    # arming, so "home + 5 m" climbed 4.3 m and never reached the 4.5 m this row times). The
    # home of the arming (HOME_POSITION asked for now) gives the altitude and local down that
    # place the estimate, as QGroundControl's takeoff altitude is above the home it shows.
    t_ask = r.vt_s
    r.command(C.REQUEST_MESSAGE, float(mav.MAVLINK_MSG_ID_HOME_POSITION), vehicle_s=0.0)
    r.until(lambda: r.home_vt_s >= t_ask, 2.0)
    z0 = r.alt_m

    def height() -> float:
        return r.alt_m - z0
    takeoff_amsl = (r.home_amsl_m + r.home_z_m + z0 + 5.0
                    if r.home_amsl_m is not None else home_amsl + 5.0)
    out["takeoff_ack"] = r.command(C.NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                                   takeoff_amsl, vehicle_s=0.0).result
    t_to = r.vt_s
    lifted = r.until(lambda: height() > 0.3, 10.0)
    out["liftoff_after_takeoff_s"] = round(r.vt_s - t_to, 2) if lifted else None
    t_lift = r.vt_s
    up = r.until(lambda: height() > 4.5, 20.0)
    out["climb_0p3_to_4p5_s"] = round(r.vt_s - t_lift, 2) if up else None
    r.hold(4.0)
    out["takeoff_height_m"] = round(height(), 2)
    out["modes_takeoff"] = r.modes_since(t_arm)
    out["landed_states_takeoff"] = [s for t, s in r.landed if t >= t_arm]
    # -- offboard: stream a setpoint here, switch, then stop streaming
    x0, y0 = r.pos[1], r.pos[2]
    mask = POSITION_ONLY

    def stream(n_s: float) -> None:
        end = r.vt_s + n_s
        while r.vt_s < end:
            r.conn.mav.set_position_target_local_ned_send(
                int(r.vt_ms), r.conn.target_system, r.conn.target_component, MavFrame.LOCAL_NED,
                mask,
                x0, y0, -(z0 + 5.0), 0, 0, 0, 0, 0, 0, 0, 0)
            r.until(lambda: False, 0.1)
    stream(1.0)
    out["offboard_mode_ack"] = r.command(C.DO_SET_MODE, *FlightMode.OFFBOARD.do_set_mode_params(),
                                      vehicle_s=0.0).result
    stream(2.0)
    out["offboard_entered"] = r.mode == "Offboard"
    t_stop = r.vt_s
    left = r.until(lambda: r.mode != "Offboard", 10.0)
    out["offboard_loss_failsafe_s"] = round(r.vt_s - t_stop, 2) if left else None
    out["offboard_loss_mode"] = r.mode
    out["hold_mode_ack"] = r.command(C.DO_SET_MODE, *FlightMode.HOLD.do_set_mode_params(),
                                    vehicle_s=2.0).result
    # -- DO_CHANGE_SPEED, DO_REPOSITION 20 m east (COMMAND_INT as MAVSDK sends it)
    out["change_speed_ack"] = r.command(C.DO_CHANGE_SPEED, 1.0, 3.0, -1.0,
                                        vehicle_s=0.0).result
    lat_r, lon_r = offset_e7(lat_deg, lon_deg, 0.0, 20.0)
    t_rep = r.vt_s
    # MAV_FRAME_GLOBAL (0) first: PX4 answers 9 (UNSUPPORTED_MAV_FRAME), frame 5 is accepted
    out["reposition_frame0_ack"] = r.command_int(C.DO_REPOSITION, -1.0, 1.0, 0.0,
                                                 math.nan, frame=MavFrame.GLOBAL, x=lat_r,
                                                 y=lon_r, z=home_amsl + 5.0)
    out["reposition_ack"] = r.command_int(C.DO_REPOSITION, -1.0, 1.0, 0.0, math.nan,
                                          frame=MavFrame.GLOBAL_INT, x=lat_r, y=lon_r,
                                          z=home_amsl + 5.0)
    moved = r.until(lambda: abs(r.pos[2] - 20.0) < 1.0, 25.0)
    out["reposition_reached"] = moved
    # where the vehicle settles, not where it was when it first came within 1 m (that moment's
    # position is a transient: 18.8-20.1 m on PX4 from run to run)
    r.hold(4.0)
    out["reposition_settled_east_m"] = round(r.pos[2], 1)
    out["modes_reposition"] = r.modes_since(t_rep)
    # -- the mission: Mission mode, progress, what happens at the last item
    t_mis = r.vt_s
    out["mission_mode_ack"] = r.command(C.DO_SET_MODE, *FlightMode.MISSION.do_set_mode_params(),
                                       vehicle_s=0.0).result
    n_reached = len(r.reached)
    done = r.until(lambda: any(s == 1 for _, s in r.reached[n_reached:]), 40.0)
    r.hold(3.0)
    out["mission_finished"] = done
    out["mission_reached_seqs"] = sorted({s for _, s in r.reached[n_reached:]})
    out["mission_current_seq_state"] = [[s, st] for t, s, st in r.current if t >= t_mis]
    out["modes_mission"] = r.modes_since(t_mis)
    out["after_last_item_mode"] = r.mode
    # -- RTL: climb to RTL_RETURN_ALT, return, descend, land, disarm
    t_rtl = r.vt_s
    n_trace = len(r.trace)
    out["rtl_ack"] = r.command(C.NAV_RETURN_TO_LAUNCH, vehicle_s=0.0).result
    disarmed = r.until(lambda: r.armed is False, 90.0)
    tr = r.trace[n_trace:]
    out["rtl_disarmed"] = disarmed
    out["rtl_max_height_m"] = round(max(-z - z0 for _, _, _, z in tr), 1) if tr else None
    out["rtl_final_dist_m"] = round(math.hypot(r.pos[1] - home_xy[0], r.pos[2] - home_xy[1]), 1)
    out["modes_rtl"] = r.modes_since(t_rtl)
    landed = [(t, s) for t, s in r.landed if t >= t_rtl]
    out["landed_states_rtl"] = [s for _, s in landed]
    t_ground = next((t for t, s in landed if s == mav.MAV_LANDED_STATE_ON_GROUND), None)
    # the disarm STATUSTEXT (HEARTBEAT comes at 1 Hz only), else the heartbeat
    t_disarm = next((t for t, txt in r.timed_texts if t_ground is not None and t >= t_ground
                     and "disarm" in txt.lower()), None)
    if t_disarm is None:
        t_disarm = next((t for t, _, armed in r.modes if t >= t_rtl and not armed), None)
    t_touch = None if t_ground is None else touchdown_s(tr, t_ground)
    out["land_detect_s"] = (None if t_ground is None or t_touch is None
                            else round(t_ground - t_touch, 2))
    out["auto_disarm_after_landed_s"] = (None if t_ground is None or t_disarm is None
                                         else round(t_disarm - t_ground, 2))
    out["flight_texts"] = list(dict.fromkeys(r.texts))[-25:]
    r.home_xy = home_xy
    return out


#: the mission commands QGroundControl's survey and camera sections and MAVSDK's mission
#: plugin write (seq: what it is), flown from the ground: takeoff, speed, waypoint, yaw, delay,
#: loiter time, camera and gimbal, a DO_JUMP back once, land
QGC_MISSION = (
    (C.NAV_TAKEOFF, "NAV_TAKEOFF 5 m"), (C.DO_CHANGE_SPEED, "DO_CHANGE_SPEED 3 m/s"),
    (C.NAV_WAYPOINT, "NAV_WAYPOINT 10 m N"), (C.NAV_DELAY, "NAV_DELAY 2 s"),
    (C.NAV_LOITER_TIME, "NAV_LOITER_TIME 2 s"),
    (C.DO_SET_CAM_TRIGG_DIST, "DO_SET_CAM_TRIGG_DIST 5 m"), (C.SET_CAMERA_MODE, "SET_CAMERA_MODE"),
    (C.DO_GIMBAL_MANAGER_PITCHYAW, "DO_GIMBAL_MANAGER_PITCHYAW -45 deg"),
    (C.DO_MOUNT_CONTROL, "DO_MOUNT_CONTROL"), (C.NAV_WAYPOINT, "NAV_WAYPOINT 10 m N 10 m E"),
    (C.DO_JUMP, "DO_JUMP to 2, once"), (C.NAV_LAND, "NAV_LAND"),
)


def qgc_mission_items(lat_deg: float, lon_deg: float) -> list[tuple]:
    """:data:`QGC_MISSION` as upload rows (frame, cmd, p1..p4, lat_e7, lon_e7, alt)."""
    f3, f2 = MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.MISSION   # f2: commands without position
    la, lo = offset_e7(lat_deg, lon_deg, 0.0, 0.0)
    la1, lo1 = offset_e7(lat_deg, lon_deg, 10.0, 0.0)
    la2, lo2 = offset_e7(lat_deg, lon_deg, 10.0, 10.0)
    nan = math.nan
    return [
        (f3, C.NAV_TAKEOFF, 0, 0, 0, nan, la, lo, 5.0),
        (f2, C.DO_CHANGE_SPEED, 1, 3.0, -1, 0, 0, 0, 0.0),
        (f3, C.NAV_WAYPOINT, 0, 0.5, 0, nan, la1, lo1, 5.0),
        (f2, C.NAV_DELAY, 2.0, -1, -1, -1, 0, 0, 0.0),
        (f3, C.NAV_LOITER_TIME, 2.0, 0, 0, nan, la1, lo1, 5.0),
        (f2, C.DO_SET_CAM_TRIGG_DIST, 5.0, 0, 1, 0, 0, 0, 0.0),
        (f2, C.SET_CAMERA_MODE, 0, 0, nan, nan, 0, 0, 0.0),
        (f2, C.DO_GIMBAL_MANAGER_PITCHYAW, -45.0, 0, nan, nan, 0, 0, 0.0),
        (f2, C.DO_MOUNT_CONTROL, -45.0, 0, 0, 0, 0, 0, 2.0),
        (f3, C.NAV_WAYPOINT, 0, 0.5, 0, nan, la2, lo2, 5.0),
        (f2, C.DO_JUMP, 2, 1, 0, 0, 0, 0, 0.0),
        (f3, C.NAV_LAND, 0, 0, 0, nan, la2, lo2, 0.0),
    ]


def qgc_mission_session(r: Recorder, lat_deg: float, lon_deg: float) -> dict[str, Any]:
    """Upload :data:`QGC_MISSION`, Mission mode, arm: what is reached, in which order, whether
    it lands and disarms at the end (run on the ground, disarmed, after the flight)."""
    out: dict[str, Any] = {}
    r.until(lambda: bool(r.prearm_ok), 15.0)
    la, lo = offset_e7(lat_deg, lon_deg, 0.0, 0.0)
    out["condition_yaw_upload_ack"] = r.upload_items(
        [(MavFrame.GLOBAL_RELATIVE_ALT, C.NAV_TAKEOFF, 0, 0, 0, math.nan, la, lo, 5.0),
         (MavFrame.MISSION, C.CONDITION_YAW, 90.0, 30.0, 1, 0, 0, 0, 0.0),
         (MavFrame.GLOBAL_RELATIVE_ALT, C.NAV_LAND, 0, 0, 0, math.nan, la, lo, 0.0)])
    out["upload_ack"] = r.upload_items(qgc_mission_items(lat_deg, lon_deg))
    dl = r.download_items()
    out["download_frames"] = None if dl is None else [f for f, _ in dl]
    t0 = r.vt_s
    n_reached, n_texts = len(r.reached), len(r.texts)
    out["mission_mode_ack"] = r.command(C.DO_SET_MODE, *FlightMode.MISSION.do_set_mode_params(),
                                       vehicle_s=0.5).result
    t_arm = r.vt_s   # modes from here: the disarmed Mission before it is seen or not (1 Hz)
    out["arm_ack"] = r.arm().result
    disarmed = r.until(lambda: r.armed is False and r.vt_s - t0 > 5.0, 100.0)
    out["landed_and_disarmed"] = disarmed
    out["duration_s"] = round(r.vt_s - t0, 1)
    reached: list[int] = []
    for _, s in r.reached[n_reached:]:
        if not reached or reached[-1] != s:
            reached.append(s)
    out["reached_seqs"] = reached
    seqs: list[int] = []
    for t, s, _ in r.current:
        if t >= t0 and (not seqs or seqs[-1] != s):
            seqs.append(s)
    out["current_seqs"] = seqs
    # the positional items (waypoints 2 and 9, land 11): short DO items and the 2 s loiter are
    # not always seen at MISSION_CURRENT's 1 Hz (measured on PX4), the waypoints always are
    out["waypoints_reached"] = [s for s in reached if s in (2, 9, 11)]
    out["waypoints_current"] = [s for i, s in enumerate(seqs) if s in (2, 9, 11)
                                and (i == 0 or seqs[i - 1] != s)]
    out["modes"] = r.modes_since(t_arm)
    out["texts"] = list(dict.fromkeys(r.texts[n_texts:]))[-15:]
    return out


def offboard_east_until_left(r: Any, out: dict[str, Any], x0: float, y0: float,
                             z0: float) -> tuple[float, int]:
    """OFFBOARD from (``x0``, ``y0``) local NED, 3 m above ``z0``, to 30 m east at 3 m/s, until a
    failsafe takes the vehicle out of Offboard (at most 30 s): ``out["offboard_ack"]`` and
    ``out["breach_mode"]``, then 4 s of holding. Returns the start's vehicle time and text
    count."""
    t0, n_texts = r.vt_s, len(r.texts)
    entered = False
    while r.vt_s - t0 < 30.0:
        r.conn.mav.set_position_target_local_ned_send(
            int(r.vt_ms), r.conn.target_system, r.conn.target_component, MavFrame.LOCAL_NED,
            POSITION_ONLY, x0, y0 + min(30.0, 3.0 * (r.vt_s - t0)), z0 - 3.0,
            0, 0, 0, 0, 0, 0, 0, 0)
        if not entered and r.vt_s - t0 > 1.0:
            out["offboard_ack"] = r.command(
                C.DO_SET_MODE, *FlightMode.OFFBOARD.do_set_mode_params(), vehicle_s=0.0).result
            entered = True
        r.until(lambda: False, 0.1)
        if entered and r.vt_s - t0 > 3.0 and r.mode != "Offboard":
            break
    out["breach_mode"] = r.mode
    r.hold(4.0)
    return t0, n_texts


def geofence_session(r: Recorder, home_xy: tuple[float, float]) -> dict[str, Any]:
    """GF_MAX_HOR_DIST 15 m, take off, fly OFFBOARD east at 3 m/s to 30 m from home: the
    breach action (the mode it leaves Offboard for), where it stops (distance from home
    ``home_xy``, local NED), the texts; then land (run on the ground, disarmed)."""
    out: dict[str, Any] = {}
    echo = r.set_param("GF_MAX_HOR_DIST", 15.0, mav.MAV_PARAM_TYPE_REAL32)
    out["param_set_echo"] = None if echo is None else round(float(echo.param_value), 3)
    r.hold(1.0)
    r.until(lambda: bool(r.prearm_ok), 15.0)
    z0 = r.pos[3]
    out["arm_ack"] = r.arm().result
    r.command(C.NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan, vehicle_s=0.0)
    r.until(lambda: z0 - r.pos[3] > 2.0, 20.0)
    r.hold(2.0)

    def from_home() -> float:
        return math.hypot(r.pos[1] - home_xy[0], r.pos[2] - home_xy[1])
    t0, n_texts = offboard_east_until_left(r, out, home_xy[0], home_xy[1], z0)
    d = from_home()
    out["stopped_dist_from_home_m"] = round(d, 1)
    out["stopped_short_of_30m"] = d <= 26.0   # PX4: 22-28 m (braking past the 15 m fence)
    out["breach_texts"] = [t.strip() for t in r.texts[n_texts:]][:4]
    t_land = r.vt_s
    r.command(C.NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan, vehicle_s=0.0)
    out["landed_after"] = r.until(lambda: r.armed is False, 40.0)
    r.hold(1.5)   # the mode once landed and disarmed (HEARTBEAT at 1 Hz)
    out["modes_land"] = r.modes_since(t_land)
    return out


def ceiling_session(r: Recorder, ceiling_m: float = 6.0) -> dict[str, Any]:
    """GF_MAX_VER_DIST ``ceiling_m`` (GF_ACTION default), take off, climb OFFBOARD at 1 m/s over
    home (where it stands at the start) towards ``ceiling_m`` + 4 m: the mode it leaves Offboard
    for, the highest point and where it stops above home, the texts; then land. Not part of
    :func:`observe` (the reference table): tests/px4/test_px4_site_params.py and
    tests/integration/test_upload_params.py run it on each vehicle."""
    out: dict[str, Any] = {}
    echo = r.set_param("GF_MAX_VER_DIST", ceiling_m, mav.MAV_PARAM_TYPE_REAL32)
    out["param_set_echo"] = None if echo is None else round(float(echo.param_value), 3)
    r.hold(1.0)
    r.until(lambda: bool(r.prearm_ok), 15.0)
    z0, home_xy = r.pos[3], (r.pos[1], r.pos[2])  # on the ground at home
    out["arm_ack"] = r.arm().result
    r.command(C.NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan, vehicle_s=0.0)
    r.until(lambda: z0 - r.pos[3] > 2.0, 20.0)
    r.hold(2.0)

    def height() -> float:
        """Above home as the fence measures it (GLOBAL_POSITION_INT.relative_alt: the
        altitude less home's; the local estimate's z drifts from it by up to 0.8 m on PX4)."""
        g = r.global_pos
        return g.relative_alt / 1000.0 if g is not None else z0 - r.pos[3]
    start_m = height()
    t0, n_texts = r.vt_s, len(r.texts)
    entered = False
    top_m = start_m
    while r.vt_s - t0 < 30.0:
        up = min(ceiling_m + 4.0, start_m + 1.0 * (r.vt_s - t0))
        r.conn.mav.set_position_target_local_ned_send(
            int(r.vt_ms), r.conn.target_system, r.conn.target_component, MavFrame.LOCAL_NED,
            POSITION_ONLY, home_xy[0], home_xy[1], z0 - up, 0, 0, 0, 0, 0, 0, 0, 0)
        if not entered and r.vt_s - t0 > 1.0:
            out["offboard_ack"] = r.command(
                C.DO_SET_MODE, *FlightMode.OFFBOARD.do_set_mode_params(), vehicle_s=0.0).result
            entered = True
        r.until(lambda: False, 0.1)
        top_m = max(top_m, height())
        if entered and r.vt_s - t0 > 3.0 and r.mode != "Offboard":
            break
    out["breach_mode"] = r.mode
    out["breach_height_m"] = round(height(), 2)
    t_hold = r.vt_s
    while r.vt_s - t_hold < 4.0:
        r.until(lambda: False, 0.1)
        top_m = max(top_m, height())
    out["top_m"] = round(top_m, 2)
    out["stopped_m"] = round(height(), 2)
    out["texts"] = [t.strip() for t in r.texts[n_texts:]][:4]
    r.command(C.NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan, vehicle_s=0.0)
    out["landed_after"] = r.until(lambda: r.armed is False, 40.0)
    return out


#: the fence session's commands: inclusion polygon vertex, its square's half side (m)
FENCE_POLYGON_INCLUSION = int(C.NAV_FENCE_POLYGON_VERTEX_INCLUSION)
FENCE_HALF_M = 12.0


def _fence_square(lat_deg: float, lon_deg: float, north_m: float, east_m: float,
                  half_m: float) -> list[tuple]:
    """Upload rows of an inclusion square ``half_m`` about the point ``north_m``, ``east_m``
    from (``lat_deg``, ``lon_deg``)."""
    corners = [(north_m - half_m, east_m - half_m), (north_m - half_m, east_m + half_m),
               (north_m + half_m, east_m + half_m), (north_m + half_m, east_m - half_m)]
    return [(MavFrame.GLOBAL_INT, FENCE_POLYGON_INCLUSION, 4.0, 0, 0, 0,
             *offset_e7(lat_deg, lon_deg, n, e), 0.0) for n, e in corners]


def fence_session(r: Recorder) -> dict[str, Any]:
    """The uploaded fence (MISSION_TYPE_FENCE): run on the ground, disarmed, after
    :func:`geofence_session` (GF_MAX_HOR_DIST back to 0). Arm and disarm where it stands (home
    is set there), then upload: a square 120 m east (without home), a 2-vertex polygon, a square
    ``FENCE_HALF_M`` about home; a mission with a waypoint 30 m east (outside), MISSION_START;
    take off, fly OFFBOARD east at 3 m/s out of the square: the breach action, the texts, where
    the text came and where it stops past the edge; land out there and try to arm."""
    out: dict[str, Any] = {}
    echo = r.set_param("GF_MAX_HOR_DIST", 0.0, mav.MAV_PARAM_TYPE_REAL32)
    out["param_set_echo"] = None if echo is None else round(float(echo.param_value), 3)
    r.command(C.DO_SET_MODE, *FlightMode.HOLD.do_set_mode_params(), vehicle_s=0.0)
    r.hold(1.0)
    r.until(lambda: bool(r.prearm_ok), 15.0)
    out["home_arm_ack"] = r.arm().result          # home := here (both set home on arming)
    r.hold(0.5)
    r.disarm()
    r.hold(1.5)
    # where it stands: a fresh GLOBAL_POSITION_INT (the flight session switched its stream off)
    before = r.last.get("GLOBAL_POSITION_INT")
    for _ in range(3):
        r.command(C.REQUEST_MESSAGE, float(MAVLINK_MSG_ID["GLOBAL_POSITION_INT"]), vehicle_s=0.5)
        if r.until(lambda: r.last.get("GLOBAL_POSITION_INT") is not before, 1.0):
            break
    g = r.last["GLOBAL_POSITION_INT"]
    out["position_fresh"] = g is not before
    lat, lon = g.lat * 1e-7, g.lon * 1e-7
    x0, y0, z0 = r.pos[1], r.pos[2], r.pos[3]

    def fence_texts(n: int) -> list[str]:
        return [t.strip() for t in r.texts[n:] if "eofence" in t or "Failsafe" in t]

    def upload(rows: list[tuple], mission_type: int = 1) -> tuple[int | None, list[str]]:
        n = len(r.texts)
        ack = r.upload_items(rows, mission_type)
        r.hold(2.0)
        return ack, fence_texts(n)

    out["far_ack"], out["far_texts"] = upload(_fence_square(lat, lon, 0.0, 120.0, 20.0))
    out["two_vertices_ack"], _ = upload([(*row[:2], 2.0, *row[3:]) for row in
                                         _fence_square(lat, lon, 0.0, 0.0, FENCE_HALF_M)[:2]])
    out["upload_ack"], out["upload_texts"] = upload(
        _fence_square(lat, lon, 0.0, 0.0, FENCE_HALF_M))

    def wp(east_m: float, cmd: int = C.NAV_WAYPOINT, alt_m: float = 5.0) -> tuple:
        return (MavFrame.GLOBAL_RELATIVE_ALT_INT, cmd, 0, 0.5, 0, math.nan,
                *offset_e7(lat, lon, 0.0, east_m), alt_m)
    out["mission_outside_ack"], out["mission_outside_texts"] = upload(
        [wp(0.0, C.NAV_TAKEOFF), wp(6.0), wp(30.0), wp(0.0, C.NAV_LAND, 0.0)], 0)
    out["mission_outside_start"] = r.command(C.MISSION_START, 0.0, 0.0).result
    r.hold(1.0)

    out["arm_ack"] = r.arm().result
    r.command(C.NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan, vehicle_s=0.0)
    r.until(lambda: z0 - r.pos[3] > 2.0, 20.0)
    r.hold(2.0)
    t0, n_texts = offboard_east_until_left(r, out, x0, y0, z0)
    out["breach_texts"] = fence_texts(n_texts)[:4]
    flown = [p for p in r.trace if p[0] >= t0]
    text_t = next((t for t, s in r.timed_texts if t >= t0 and "eofence" in s), None)
    at_text = next((p for p in flown if text_t is not None and p[0] >= text_t), None)
    out["text_past_edge_m"] = None if at_text is None else round(at_text[2] - y0 - FENCE_HALF_M,
                                                                  2)
    out["max_past_edge_m"] = round(max(p[2] for p in flown) - y0 - FENCE_HALF_M, 2)
    past = r.pos[2] - y0 - FENCE_HALF_M
    out["stopped_past_edge_m"] = round(past, 2)
    out["stopped_outside_within_5m"] = 0.0 < past < 5.0   # PX4: 1.6 m past (3.6 at most)
    r.command(C.NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan, vehicle_s=0.0)
    out["landed_after"] = r.until(lambda: r.armed is False, 40.0)
    r.hold(1.5)
    r.command(C.DO_SET_MODE, *FlightMode.HOLD.do_set_mode_params(), vehicle_s=0.0)
    r.hold(1.5)
    out["prearm_bit_outside"] = r.prearm_ok
    out["arm_outside_ack"] = r.arm().result
    if r.armed:
        r.disarm()
    c = r.conn
    c.mav.mission_clear_all_send(c.target_system, c.target_component, 1)   # the fence
    r.hold(1.0)
    return out
