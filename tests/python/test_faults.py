"""Failsafes and injected failures against the real binary, over UDP with pymavlink.

Failsafes: data-link loss (NAV_DLL_ACT after COM_DL_LOSS_T without a ground-station
heartbeat, in AUTO and OFFBOARD), offboard-stream loss (COM_OBL_RC_ACT after COM_OF_LOSS_T)
and battery depletion (warning at BAT_LOW_THR, return at BAT_CRIT_THR, land at
BAT_EMERGEN_THR with COM_LOW_BAT_ACT 3). Failures: MAV_CMD_INJECT_FAILURE (param1 unit:
101 motor, 4 GPS (FAILURE_UNIT_SENSOR_GPS), 150 plate; param2 type: 0 OK, 1 OFF, 2 STUCK; param3 instance, 0 = all),
allowed only with SYS_FAILURE_EN 1.

Times are simulation time: a failsafe's delay is measured from the timestamp of the newest
message received just before the last heartbeat (or setpoint) was sent to the timestamp of the
newest message received just before the failsafe's STATUSTEXT. The timers that wait for a
client run out only once their time has passed on the wall clock too (a client keeps wall
time), so a client-loss delay is also measured in wall time, from the last send to the
STATUSTEXT's arrival. Flights run at --speedup
SVQUAD_FAULT_SPEEDUP (default 10), with the high-rate streams the tests do not read switched
off and the position streams slowed down, so that Python keeps up with the telemetry.
"""

import math
import os
import re
import struct
import time
from pathlib import Path
from xml.etree import ElementTree

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common

from conftest import (
    NAN,
    Streamer,
    arm_and_takeoff,
    assert_result,
    collect,
    command_int,
    command_long,
    drain,
    ground_distance_m,
    is_armed,
    is_from_vehicle,
    offset_latlon_e7,
    px4_custom_mode,
    px4_mode_of,
    send_gcs_heartbeat,
    set_mode,
    vehicle_texts,
    wait_armed,
    wait_landed,
    wait_msg,
    wait_text,
)

SPEEDUP = float(os.environ.get("SVQUAD_FAULT_SPEEDUP", "10"))
FLIGHT = ("--speedup", str(SPEEDUP))
ALT_M = 5.0

# PX4 custom modes (main, sub).
LOITER = px4_custom_mode(4, 3)
RTL = px4_custom_mode(4, 5)
LAND = px4_custom_mode(4, 6)

# The numbers come from the dialect pymavlink generates from common.xml (the plate unit from
# svquad.xml), never written here a second time.
INJECT = common.MAV_CMD_INJECT_FAILURE
UNIT_GPS, UNIT_MOTOR = common.FAILURE_UNIT_SENSOR_GPS, common.FAILURE_UNIT_SYSTEM_MOTOR
UNIT_PLATE = int(
    ElementTree.parse(Path(__file__).resolve().parents[2] / "svquad.xml")
    .find(".//entry[@name='FAILURE_UNIT_SVQUAD_PLATE']")
    .get("value")
)
OK, OFF, STUCK = common.FAILURE_TYPE_OK, common.FAILURE_TYPE_OFF, common.FAILURE_TYPE_STUCK


def wall(sim_s):
    """A wall-clock timeout for ``sim_s`` seconds of simulation, with room for a loaded host."""
    return 2.0 * sim_s / SPEEDUP + 5.0


def params_file(tmp_path, **values):
    """A --params file with NAME VALUE lines."""
    path = tmp_path / "faults.params"
    path.write_text("".join(f"{name} {value}\n" for name, value in values.items()))
    return path


def quiet_streams(conn):
    """Switches off the streams these tests do not read and slows the position streams, so that
    Python keeps up with the telemetry at the speed-up (rates are per link, simulation time)."""
    m = mavutil.mavlink
    for msg_id, interval_us in (
        (m.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, -1),
        (m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, -1),
        (m.MAVLINK_MSG_ID_VFR_HUD, -1),
        (m.MAVLINK_MSG_ID_ATTITUDE, 50_000),
        (m.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 100_000),
        (m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 100_000),
    ):
        ack = command_long(conn, m.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us)
        assert_result(ack, m.MAV_RESULT_ACCEPTED)


def fly(sim, tmp_path, alt_m=ALT_M, heartbeats=None, **params):
    """A simulator at the test speed-up with ``params``, connected, armed and hovering at
    ``alt_m`` in AUTO.LOITER; returns (sim, conn, HOME_POSITION).

    ``heartbeats``: None for the harness's own ground-station heartbeats, or a function that
    is given the connection (made without them) and starts the test's own before the flight.
    """
    args = list(FLIGHT)
    if params:
        args += ["--params", str(params_file(tmp_path, **params))]
    s = sim(*args)
    conn = s.connect(heartbeat=heartbeats is None)
    if heartbeats is not None:
        heartbeats(conn)
    quiet_streams(conn)
    home = arm_and_takeoff(conn, alt_m, timeout=wall(40))
    wait_msg(conn, "HEARTBEAT", lambda h: h.custom_mode == LOITER, timeout=wall(10))
    return s, conn, home


def sim_time_of(msg):
    """The simulation timestamp of a vehicle message [s], or None when it carries none."""
    if hasattr(msg, "time_boot_ms"):
        return msg.time_boot_ms / 1e3
    if hasattr(msg, "time_usec"):
        return msg.time_usec / 1e6
    return None


def newest_sim_time(conn, wall_s=0.5):
    """Reads everything already received and returns the newest simulation timestamp in it:
    the vehicle's clock now, to within a telemetry period."""
    newest = None
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        msg = conn.recv_match(blocking=False)
        if msg is None:
            if newest is not None:
                return newest
            msg = conn.recv_match(blocking=True, timeout=0.1)
            if msg is None:
                continue
        if is_from_vehicle(msg) and (t := sim_time_of(msg)) is not None:
            newest = t if newest is None else max(newest, t)
    assert newest is not None, "no timestamped message from the vehicle"
    return newest


# How much earlier than the truth a failsafe can seem to come: its STATUSTEXT goes out at once,
# while the telemetry that dates it is sent in batches (under load, several steps apart).
TIMING_SLACK_S = 0.3


# How much later than the truth a client-loss failsafe can seem to come in wall time: the
# STATUSTEXT crosses a socket and waits for Python to read it.
WALL_SLACK_S = 1.0


def assert_client_loss_delay(sim_s, wall_s, timeout_s, what):
    """A client-loss failsafe came ``sim_s`` of simulation and ``wall_s`` of wall time after
    the client's last ``what``: once ``timeout_s`` had passed on both clocks, and (at this
    speed-up, where wall time is the slower) not much later in wall time."""
    said = f"failsafe {sim_s:.2f} s (simulation) and {wall_s:.2f} s (wall) after the last {what}"
    assert sim_s >= timeout_s - TIMING_SLACK_S, f"{said}: before {timeout_s} s of simulation"
    assert sim_s <= SPEEDUP * (timeout_s + WALL_SLACK_S), f"{said}: too late"
    assert timeout_s <= wall_s <= timeout_s + WALL_SLACK_S, f"{said}, timeout {timeout_s} s"


def heartbeat_after(conn, text_s):
    """The first HEARTBEAT sent after a STATUSTEXT that ``wait_text_at`` timed at ``text_s``.
    One queued before it may still arrive after it (replies go out before telemetry), so this
    reads on from telemetry stamped well after the text: it was sent within one batch of steps
    (at most 0.2 s of simulation) after ``text_s``."""
    wait_msg(
        conn,
        "LOCAL_POSITION_NED",
        lambda p: p.time_boot_ms / 1000 >= text_s + 0.5,
        timeout=wall(2),
    )
    return wait_msg(conn, "HEARTBEAT", timeout=wall(2))


def wait_text_at(conn, pattern, within_s):
    """The first vehicle STATUSTEXT matching ``pattern`` within ``within_s`` seconds of
    simulation time, and the simulation time it came at (the newest timestamp received before
    it): (time, text)."""
    newest = start = None
    seen = []
    deadline = time.monotonic() + wall(within_s)
    while time.monotonic() < deadline:
        msg = conn.recv_match(blocking=True, timeout=0.2)
        if msg is None or not is_from_vehicle(msg):
            continue
        if msg.get_type() == "STATUSTEXT":
            seen.append(msg.text)
            if re.search(pattern, msg.text):
                assert newest is not None, "no timestamped message before the STATUSTEXT"
                return newest, msg.text
        elif (t := sim_time_of(msg)) is not None:
            newest = t if newest is None else max(newest, t)
            start = t if start is None else start
            if newest - start > within_s:
                break
    raise AssertionError(
        f"no STATUSTEXT matching {pattern!r} within {within_s} s of simulation; saw {seen}"
    )


def reposition(conn, home, north_m, east_m, speed_mps=-1):
    """DO_REPOSITION (COMMAND_INT, relative altitude ALT_M) ``north_m``/``east_m`` from home;
    returns the target (lat, lon) in degE7."""
    m = mavutil.mavlink
    lat, lon = offset_latlon_e7(home.latitude, home.longitude, north_m, east_m)
    ack = command_int(
        conn,
        m.MAV_CMD_DO_REPOSITION,
        m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        p1=speed_mps,
        p2=m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE,
        p3=0,
        p4=NAN,
        x=lat,
        y=lon,
        z=ALT_M,
    )
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    return lat, lon


def from_home_m(gpi, home):
    return ground_distance_m(gpi.lat, gpi.lon, home.latitude, home.longitude)


def inject(conn, unit, kind, instance=0):
    """MAV_CMD_INJECT_FAILURE; returns its ACK."""
    return command_long(conn, INJECT, unit, kind, instance)


def mode_name(custom_mode):
    main, sub = px4_mode_of(custom_mode)
    return f"{main}/{sub}"


def wait_disarmed_on_ground(conn, timeout):
    wait_landed(conn, timeout=timeout)
    wait_armed(conn, False, timeout=timeout)


def collect_heartbeats(conn, n):
    """The next ``n`` HEARTBEATs from the vehicle."""
    return [wait_msg(conn, "HEARTBEAT", timeout=wall(2)) for _ in range(n)]


def typemask(*names):
    mask = 0
    for name in names:
        mask |= getattr(mavutil.mavlink, f"POSITION_TARGET_TYPEMASK_{name}_IGNORE")
    return mask


# --------------------------------------------------------------------------------------------
# Data-link loss
# --------------------------------------------------------------------------------------------

DL_LOSS_T = 2.0


@pytest.mark.parametrize(
    "action, mode, name",
    [(1, LOITER, "AUTO.LOITER"), (2, RTL, "AUTO.RTL"), (3, LAND, "AUTO.LAND")],
    ids=["hold", "return", "land"],
)
@pytest.mark.timeout(90)
def test_data_link_loss_acts_as_nav_dll_act_after_com_dl_loss_t(
    sim, dialect, tmp_path, action, mode, name
):
    m = dialect
    # The connection sends no heartbeats by itself: a ground station's are streamed by the test,
    # at 2 Hz of simulation time, through the takeoff and while the vehicle flies away from home
    # (AUTO.LOITER, goto), and then stopped.
    streams = []

    def heartbeats(conn):
        streams.append(
            Streamer(conn, lambda: send_gcs_heartbeat(conn), hz_sim=2.0, name="gcs-hb").start()
        )

    s, conn, home = fly(
        sim,
        tmp_path,
        heartbeats=heartbeats,
        NAV_DLL_ACT=action,
        COM_DL_LOSS_T=DL_LOSS_T,
        RTL_RETURN_ALT=0,
    )
    far = reposition(conn, home, 200.0, 0.0, speed_mps=5.0)
    wait_msg(conn, "GLOBAL_POSITION_INT", lambda g: from_home_m(g, home) > 10.0, timeout=wall(20))
    streams[0].stop()
    # The last heartbeat, sent from here so that its simulation time is known.
    last_heartbeat_s = newest_sim_time(conn)
    sent_wall = time.monotonic()
    send_gcs_heartbeat(conn)

    failsafe_s, text = wait_text_at(conn, r"Failsafe: data link lost", 3 * SPEEDUP * DL_LOSS_T)
    assert_client_loss_delay(
        failsafe_s - last_heartbeat_s, time.monotonic() - sent_wall, DL_LOSS_T, "heartbeat"
    )
    assert text == f"Failsafe: data link lost, {name}"
    hb = heartbeat_after(conn, failsafe_s)
    assert hb.custom_mode == mode, f"mode {mode_name(hb.custom_mode)} after the failsafe"
    assert hb.system_status == m.MAV_STATE_CRITICAL
    at_failsafe = wait_msg(conn, "GLOBAL_POSITION_INT", timeout=wall(1))

    if action == 1:
        # Hold: stops where the link was lost (after braking from 5 m/s) instead of going on
        # to the goto target, and stays there.
        wait_msg(
            conn,
            "LOCAL_POSITION_NED",
            lambda p: math.hypot(p.vx, p.vy) < 0.1,
            timeout=wall(15),
            hold_s=1.0,
        )
        held = collect(conn, "GLOBAL_POSITION_INT", 3.0, timeout=wall(6))
        assert ground_distance_m(held[0].lat, held[0].lon, held[-1].lat, held[-1].lon) < 0.3
        assert ground_distance_m(held[-1].lat, held[-1].lon, *far) > 20.0, "went on to the goto"
        assert ground_distance_m(held[-1].lat, held[-1].lon, at_failsafe.lat, at_failsafe.lon) < 4
        assert abs(held[-1].relative_alt / 1e3 - ALT_M) < 0.5
        assert all(h.custom_mode == LOITER for h in collect_heartbeats(conn, 2))
        # Heartbeats again: the link is back (and the vehicle goes on holding)...
        since = len(conn.svquad_statustexts)
        last_heartbeat_s = newest_sim_time(conn)
        sent_wall = time.monotonic()
        send_gcs_heartbeat(conn)
        wait_text(conn, r"Data link regained", since, timeout=wall(2))
        # ...and when it is lost again, the failsafe comes again, as late as the first time.
        failsafe_s, text = wait_text_at(conn, r"Failsafe: data link lost", 3 * SPEEDUP * DL_LOSS_T)
        assert text == f"Failsafe: data link lost, {name}"
        assert_client_loss_delay(
            failsafe_s - last_heartbeat_s, time.monotonic() - sent_wall, DL_LOSS_T, "heartbeat"
        )
    elif action == 2:
        # Return: flies home and lands there.
        wait_disarmed_on_ground(conn, timeout=wall(60))
        here = wait_msg(conn, "GLOBAL_POSITION_INT", timeout=wall(2))
        assert from_home_m(here, home) < 2.0, f"landed {from_home_m(here, home):.1f} m from home"
    else:
        # Land: where it is, not at home.
        wait_disarmed_on_ground(conn, timeout=wall(60))
        here = wait_msg(conn, "GLOBAL_POSITION_INT", timeout=wall(2))
        moved = ground_distance_m(here.lat, here.lon, at_failsafe.lat, at_failsafe.lon)
        assert moved < 8.0, f"landed {moved:.1f} m from where the link was lost"
        assert from_home_m(here, home) > 8.0


@pytest.mark.timeout(60)
def test_data_link_loss_during_a_landing_does_not_interrupt_it(sim, dialect, tmp_path):
    m = dialect
    streams = []

    def heartbeats(conn):
        streams.append(
            Streamer(conn, lambda: send_gcs_heartbeat(conn), hz_sim=2.0, name="gcs-hb").start()
        )

    s, conn, home = fly(
        sim, tmp_path, heartbeats=heartbeats, NAV_DLL_ACT=2, COM_DL_LOSS_T=DL_LOSS_T
    )
    assert_result(
        command_long(conn, m.MAV_CMD_NAV_LAND, 0, 0, 0, NAN, NAN, NAN, NAN), m.MAV_RESULT_ACCEPTED
    )
    wait_msg(conn, "HEARTBEAT", lambda h: h.custom_mode == LAND, timeout=wall(3))
    streams[0].stop()
    send_gcs_heartbeat(conn)
    # PX4 (Failsafe::checkStateAndMode, gcs_connection_loss_ignored) lets a landing finish
    # whatever NAV_DLL_ACT says; a return from here would climb to RTL_RETURN_ALT (60 m).
    since = len(conn.svquad_statustexts)
    on_ground = m.MAV_LANDED_STATE_ON_GROUND
    deadline = time.monotonic() + wall(20)
    landed = False
    while not landed and time.monotonic() < deadline:
        msg = conn.recv_match(type="EXTENDED_SYS_STATE", blocking=True, timeout=0.2)
        landed = msg is not None and is_from_vehicle(msg) and msg.landed_state == on_ground
        failsafes = [t for t in vehicle_texts(conn, since) if t.startswith("Failsafe")]
        assert not failsafes, f"a landing was interrupted: {failsafes}"
    assert landed, "not landed"
    wait_armed(conn, False, timeout=wall(5))


# --------------------------------------------------------------------------------------------
# Offboard loss
# --------------------------------------------------------------------------------------------

OF_LOSS_T = 1.5


@pytest.mark.parametrize(
    "action, mode, name", [(4, LAND, "AUTO.LAND"), (5, LOITER, "AUTO.LOITER")], ids=["land", "hold"]
)
@pytest.mark.timeout(90)
def test_offboard_loss_acts_as_com_obl_rc_act_after_com_of_loss_t(
    sim, dialect, tmp_path, action, mode, name
):
    m = dialect
    s, conn, home = fly(sim, tmp_path, COM_OBL_RC_ACT=action, COM_OF_LOSS_T=OF_LOSS_T)
    lpn = wait_msg(conn, "LOCAL_POSITION_NED", timeout=wall(2))
    # Offboard: hold 3 m north of here, 1 m higher.
    target = (lpn.x + 3.0, lpn.y, lpn.z - 1.0)
    mask = typemask("VX", "VY", "VZ", "AX", "AY", "AZ", "YAW_RATE")

    def setpoint():
        conn.mav.set_position_target_local_ned_send(
            0, 1, 1, m.MAV_FRAME_LOCAL_NED, mask, *target, 0, 0, 0, 0, 0, 0, 0.0, 0.0
        )

    with Streamer(conn, setpoint, hz_sim=20.0, name="offboard"):
        drain(conn, 0.5 / SPEEDUP + 0.2)
        set_mode(conn, "OFFBOARD", timeout=wall(3))
        wait_msg(
            conn,
            "LOCAL_POSITION_NED",
            lambda p: math.dist((p.x, p.y, p.z), target) < 0.3,
            timeout=wall(20),
            hold_s=0.5,
        )
    last_setpoint_s = newest_sim_time(conn)
    sent_wall = time.monotonic()
    setpoint()

    failsafe_s, text = wait_text_at(conn, r"Failsafe: offboard lost", 3 * SPEEDUP * OF_LOSS_T)
    assert_client_loss_delay(
        failsafe_s - last_setpoint_s, time.monotonic() - sent_wall, OF_LOSS_T, "setpoint"
    )
    assert text == f"Failsafe: offboard lost, {name}"
    hb = heartbeat_after(conn, failsafe_s)
    assert hb.custom_mode == mode, f"mode {mode_name(hb.custom_mode)} after the failsafe"
    if action == 4:
        wait_disarmed_on_ground(conn, timeout=wall(30))
        here = wait_msg(conn, "LOCAL_POSITION_NED", timeout=wall(2))
        assert math.hypot(here.x - target[0], here.y - target[1]) < 1.0, "landed elsewhere"
    else:
        held = collect(conn, "LOCAL_POSITION_NED", 3.0, timeout=wall(6))
        for p in held:
            assert math.dist((p.x, p.y, p.z), target) < 0.5, f"not holding: {p}"
        assert all(h.custom_mode == LOITER and is_armed(h) for h in collect_heartbeats(conn, 2))


# --------------------------------------------------------------------------------------------
# Battery
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(90)
def test_battery_depletion_warns_then_returns_then_lands_at_the_thresholds(
    sim, dialect, tmp_path
):
    m = dialect
    low, crit, emergency = 0.5, 0.3, 0.15
    # 100 mAh lasts about half a minute of hover.
    s, conn, home = fly(
        sim,
        tmp_path,
        BAT1_CAPACITY=100,
        BAT_LOW_THR=low,
        BAT_CRIT_THR=crit,
        BAT_EMERGEN_THR=emergency,
        COM_LOW_BAT_ACT=3,
        RTL_RETURN_ALT=0,
    )
    reposition(conn, home, 30.0, 0.0, speed_mps=5.0)

    levels = []  # remaining % from BATTERY_STATUS and SYS_STATUS, as they came
    statuses = []  # BATTERY_STATUS
    events = []  # (remaining % when it came, text)
    modes = []  # (remaining %, custom_mode)
    distance_at = {}  # text kind -> distance from home [m] when it came
    last_distance = None
    deadline = time.monotonic() + wall(60)
    while time.monotonic() < deadline and not any("emergency" in t for _, t in events):
        msg = conn.recv_match(blocking=True, timeout=0.2)
        if msg is None or not is_from_vehicle(msg):
            continue
        kind = msg.get_type()
        if kind == "BATTERY_STATUS":
            levels.append(msg.battery_remaining)
            statuses.append(msg)
        elif kind == "SYS_STATUS":
            levels.append(msg.battery_remaining)
        elif kind == "GLOBAL_POSITION_INT":
            last_distance = from_home_m(msg, home)
        elif kind == "HEARTBEAT" and levels:
            modes.append((levels[-1], msg.custom_mode))
        elif kind == "STATUSTEXT" and re.search(r"(?i)battery", msg.text):
            events.append((levels[-1] if levels else None, msg.text))
            distance_at[len(events)] = last_distance

    texts = [t for _, t in events]
    assert len(events) == 3, f"battery texts: {texts}"
    (p_low, t_low), (p_crit, t_crit), (p_emer, t_emer) = events
    assert re.fullmatch(r"Battery low: \d+ % left", t_low), t_low
    assert t_crit.startswith("Failsafe: battery critical") and t_crit.endswith("AUTO.RTL"), t_crit
    assert t_emer.startswith("Failsafe: battery emergency") and t_emer.endswith("AUTO.LAND")
    # Each at its threshold: the charge the text gives, and the last report before it.
    checks = ((p_low, low, t_low), (p_crit, crit, t_crit), (p_emer, emergency, t_emer))
    for pct, thr, text in checks:
        said = int(re.search(r"(\d+) %", text).group(1))
        assert thr * 100 - 1 <= said <= thr * 100, f"{text!r} for a threshold of {thr}"
        assert thr * 100 - 0.5 <= pct <= thr * 100 + 3, f"{text!r} when {pct} % was reported"

    # BATTERY_STATUS/SYS_STATUS fell steadily the whole time (never up, from near full).
    assert levels[0] > low * 100 + 10 and levels[-1] <= emergency * 100 + 3, levels
    assert all(b <= a for a, b in zip(levels, levels[1:])), f"remaining went up: {levels}"

    # BATTERY_STATUS itself: remaining falling, consumed charge rising to match it (of the
    # 100 mAh), and the charge state stepping through OK, LOW, CRITICAL (EMERGENCY comes with
    # the last text).
    assert len(statuses) >= 10, f"{len(statuses)} BATTERY_STATUS"
    remaining = [b.battery_remaining for b in statuses]
    consumed = [b.current_consumed for b in statuses]
    assert all(b <= a for a, b in zip(remaining, remaining[1:])), remaining
    assert all(b >= a for a, b in zip(consumed, consumed[1:])), consumed
    assert remaining[-1] < remaining[0] - 40, remaining
    for b in statuses:
        assert abs(b.current_consumed - (100 - b.battery_remaining)) <= 1.5, b
        assert b.current_battery > 500, f"{b.current_battery / 100} A while flying"
    states = [b.charge_state for b in statuses]
    steps = [state for i, state in enumerate(states) if i == 0 or state != states[i - 1]]
    assert steps[:3] == [
        m.MAV_BATTERY_CHARGE_STATE_OK,
        m.MAV_BATTERY_CHARGE_STATE_LOW,
        m.MAV_BATTERY_CHARGE_STATE_CRITICAL,
    ], states

    # The modes: LOITER until critical, RTL between critical and emergency, then LAND.
    assert all(mode == LOITER for pct, mode in modes if pct > crit * 100 + 1), modes
    assert any(mode == RTL for pct, mode in modes if emergency * 100 < pct <= crit * 100), modes
    wait_msg(conn, "HEARTBEAT", lambda h: h.custom_mode == LAND, timeout=wall(2))
    # RTL flew home while it lasted: closer to home at the emergency than at the critical level.
    assert distance_at[3] < distance_at[2] - 3.0, distance_at
    # And the emergency landing comes down where it is.
    alt = [a.altitude_relative for a in collect(conn, "ALTITUDE", 2.0, timeout=wall(4))]
    assert alt[-1] < alt[0] - 0.5, f"not descending after the emergency: {alt}"


# --------------------------------------------------------------------------------------------
# Failure injection: permission and refusals
# --------------------------------------------------------------------------------------------


def gps_fix(conn):
    return wait_msg(conn, "GPS_RAW_INT", timeout=wall(2)).fix_type


@pytest.mark.timeout(60)
def test_inject_failure_is_denied_until_sys_failure_en_is_set(sim, dialect):
    m = dialect
    conn = sim(*FLIGHT).connect()
    for unit, kind in ((UNIT_GPS, OFF), (UNIT_MOTOR, OFF), (UNIT_PLATE, STUCK)):
        since = len(conn.svquad_statustexts)
        assert_result(inject(conn, unit, kind, 1), m.MAV_RESULT_DENIED)
        wait_text(conn, r"SYS_FAILURE_EN is 0", since)
    assert gps_fix(conn) == m.GPS_FIX_TYPE_3D_FIX
    assert wait_msg(conn, "HEARTBEAT").system_status == m.MAV_STATE_STANDBY
    assert not wait_msg(conn, "PLATE_STATUS").flags & (
        m.PLATE_STATUS_FLAGS_EP1_STUCK | m.PLATE_STATUS_FLAGS_EP2_STUCK
    )

    # PARAM_SET SYS_FAILURE_EN 1: the same GPS failure is now accepted, and undone by type OK.
    # (INT32 parameters travel bytewise in the float, PX4's PARAM_ENCODE_BYTEWISE.)
    one = struct.unpack("<f", struct.pack("<i", 1))[0]
    conn.mav.param_set_send(1, 1, b"SYS_FAILURE_EN", one, m.MAV_PARAM_TYPE_INT32)
    wait_msg(
        conn,
        "PARAM_VALUE",
        lambda p: p.param_id == "SYS_FAILURE_EN"
        and struct.unpack("<i", struct.pack("<f", p.param_value))[0] == 1,
    )
    assert_result(inject(conn, UNIT_GPS, OFF), m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "GPS_RAW_INT", lambda g: g.fix_type == m.GPS_FIX_TYPE_NO_FIX, timeout=wall(2))
    wait_msg(
        conn, "HEARTBEAT", lambda h: h.system_status == m.MAV_STATE_CRITICAL, timeout=wall(3)
    )
    status = wait_msg(conn, "SYS_STATUS", timeout=wall(2))
    assert not status.onboard_control_sensors_health & m.MAV_SYS_STATUS_SENSOR_GPS
    assert_result(inject(conn, UNIT_GPS, OK), m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "GPS_RAW_INT", lambda g: g.fix_type == m.GPS_FIX_TYPE_3D_FIX, timeout=wall(2))
    wait_msg(conn, "GLOBAL_POSITION_INT", timeout=wall(2))
    wait_msg(
        conn, "HEARTBEAT", lambda h: h.system_status == m.MAV_STATE_STANDBY, timeout=wall(3)
    )
    status = wait_msg(conn, "SYS_STATUS", timeout=wall(2))
    assert status.onboard_control_sensors_health & m.MAV_SYS_STATUS_SENSOR_GPS


@pytest.mark.timeout(60)
def test_unsimulated_failures_are_unsupported_and_unknown_instances_denied(
    sim, dialect, tmp_path
):
    m = dialect
    conn = sim(*FLIGHT, "--params", str(params_file(tmp_path, SYS_FAILURE_EN=1))).connect()
    cases = [
        ((UNIT_GPS, m.FAILURE_TYPE_GARBAGE, 0), m.MAV_RESULT_UNSUPPORTED),
        ((UNIT_PLATE, OFF, 1), m.MAV_RESULT_UNSUPPORTED),
        ((UNIT_MOTOR, STUCK, 1), m.MAV_RESULT_UNSUPPORTED),
        # The gyro and the baro fail OFF and STUCK only, as in PX4's SITL.
        ((m.FAILURE_UNIT_SENSOR_GYRO, m.FAILURE_TYPE_WRONG, 0), m.MAV_RESULT_UNSUPPORTED),
        ((m.FAILURE_UNIT_SENSOR_BARO, m.FAILURE_TYPE_DRIFT, 0), m.MAV_RESULT_UNSUPPORTED),
        ((42, OFF, 0), m.MAV_RESULT_UNSUPPORTED),  # no such unit at all
        ((UNIT_GPS, m.FAILURE_TYPE_INTERMITTENT, 0), m.MAV_RESULT_UNSUPPORTED),
        ((UNIT_MOTOR, OFF, 9), m.MAV_RESULT_DENIED),  # a quadrotor has motors 1…4
        ((UNIT_PLATE, STUCK, 3), m.MAV_RESULT_DENIED),  # plates 1 and 2
    ]
    for params, expected in cases:
        since = len(conn.svquad_statustexts)
        ack = inject(conn, *params)
        assert ack.result == expected, f"{params}: {ack}"
        wait_text(conn, r"Failure injection", since)
    # Nothing was injected by any of them.
    assert wait_msg(conn, "HEARTBEAT").system_status == m.MAV_STATE_STANDBY
    assert gps_fix(conn) == m.GPS_FIX_TYPE_3D_FIX
    status = wait_msg(conn, "SYS_STATUS")
    assert status.onboard_control_sensors_health & m.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    assert not wait_msg(conn, "PLATE_STATUS").flags & (
        m.PLATE_STATUS_FLAGS_EP1_STUCK | m.PLATE_STATUS_FLAGS_EP2_STUCK
    )


# --------------------------------------------------------------------------------------------
# Failure injection: GPS, plate, motor
# --------------------------------------------------------------------------------------------


class Recorder:
    """Records every vehicle message of the given types from now on, through the connection's
    message hooks (whatever part of the test happens to be reading)."""

    def __init__(self, conn, *types):
        self.types = set(types)
        self.msgs = []
        self._conn = conn
        conn.message_hooks.append(self._hook)

    def _hook(self, _conn, msg):
        if msg.get_type() in self.types and is_from_vehicle(msg):
            self.msgs.append(msg)

    def of(self, kind):
        return [msg for msg in self.msgs if msg.get_type() == kind]

    def stop(self):
        self._conn.message_hooks.remove(self._hook)


GPS_OFF_ALT_M = 8.0


@pytest.mark.timeout(90)
def test_gps_off_in_a_hover_lands_level_without_position_and_refuses_posctl(
    sim, dialect, tmp_path
):
    m = dialect
    s, conn, home = fly(sim, tmp_path, alt_m=GPS_OFF_ALT_M, SYS_FAILURE_EN=1)
    wait_msg(conn, "GLOBAL_POSITION_INT", timeout=wall(2))
    since = len(conn.svquad_statustexts)
    rec = Recorder(
        conn, "ATTITUDE", "ALTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "GPS_RAW_INT"
    )
    assert_result(inject(conn, UNIT_GPS, OFF), m.MAV_RESULT_ACCEPTED)
    wait_text(conn, r"Failure injected: GPS off", since, timeout=wall(2))
    # The estimate dead-reckons for EKF2_NOAID_TOUT (5 s) before the position-loss fallback.
    wait_text(
        conn,
        # (STATUSTEXT carries 50 characters: the mode comes in the second chunk.)
        r"Failsafe activated: Autopilot disengaged",
        since,
        timeout=wall(10),
    )
    wait_msg(conn, "GPS_RAW_INT", lambda g: g.fix_type == m.GPS_FIX_TYPE_NO_FIX, timeout=wall(2))
    hb = wait_msg(conn, "HEARTBEAT", lambda h: h.custom_mode == LAND, timeout=wall(3))
    assert hb.system_status == m.MAV_STATE_CRITICAL and is_armed(hb)

    # Position modes are refused while the GPS is off: DO_SET_MODE and SET_MODE.
    since = len(conn.svquad_statustexts)
    ack = command_long(conn, m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 3, 0)
    assert_result(ack, m.MAV_RESULT_DENIED)
    wait_text(conn, r"POSCTL denied: no position fix", since)
    since = len(conn.svquad_statustexts)
    conn.mav.set_mode_send(1, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, px4_custom_mode(3))
    wait_text(conn, r"POSCTL denied: no position fix", since)
    ack = command_long(conn, m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3)
    assert_result(ack, m.MAV_RESULT_DENIED)
    hb = wait_msg(conn, "HEARTBEAT", timeout=wall(2))
    assert hb.custom_mode == LAND, f"mode {mode_name(hb.custom_mode)} without GPS"

    # The descent is level (no position to hold: attitude zero) and ends on the ground.
    wait_landed(conn, timeout=wall(30))
    wait_armed(conn, False, timeout=wall(5))
    rec.stop()
    failsafes = [t for t in vehicle_texts(conn) if t.startswith("Failsafe")]
    # (One failsafe, said once; STATUSTEXT carries 50 characters, the rest is a second chunk.)
    assert len(failsafes) == 1, failsafes
    assert failsafes[0].startswith("Failsafe activated: Autopilot disengaged"), failsafes
    no_fix = m.GPS_FIX_TYPE_NO_FIX
    fix_lost_s = min(sim_time_of(g) for g in rec.of("GPS_RAW_INT") if g.fix_type == no_fix)
    positions = [
        p.get_type() for p in rec.of("GLOBAL_POSITION_INT") + rec.of("LOCAL_POSITION_NED")
        if sim_time_of(p) > fix_lost_s
    ]
    assert not positions, f"position messages after the fix was lost: {positions[:5]}"
    assert all(g.fix_type == no_fix for g in rec.of("GPS_RAW_INT") if sim_time_of(g) > fix_lost_s)
    alts = [a.altitude_relative for a in rec.of("ALTITUDE")]
    assert alts[0] > GPS_OFF_ALT_M - 0.5 and alts[-1] < 0.3, alts
    # 0.15 m, not 0.05: the altitude is the estimate's, noisy by the baro's noise, and it holds
    # for the dead-reckoning (EKF2_NOAID_TOUT) before the descent.
    assert all(b <= a + 0.15 for a, b in zip(alts, alts[1:])), f"not a steady descent: {alts}"
    attitudes = [a for a in rec.of("ATTITUDE") if sim_time_of(a) > fix_lost_s]
    tilt = max(max(abs(a.roll), abs(a.pitch)) for a in attitudes)
    assert math.degrees(tilt) < 3.0, f"tilted {math.degrees(tilt):.1f}° in a level descent"
    assert wait_msg(conn, "HEARTBEAT").system_status == m.MAV_STATE_CRITICAL


@pytest.mark.timeout(90)
def test_a_plate_stuck_at_its_stop_stays_there_and_the_vehicle_still_flies(
    sim, dialect, tmp_path
):
    m = dialect
    s, conn, home = fly(sim, tmp_path, SYS_FAILURE_EN=1)
    travel = 0.15
    assert_result(
        command_long(conn, m.MAV_CMD_DO_SET_PLATES, travel, NAN, m.PLATE_MODE_MANUAL),
        m.MAV_RESULT_ACCEPTED,
    )
    wait_msg(
        conn,
        "PLATE_STATUS",
        lambda p: p.flags & m.PLATE_STATUS_FLAGS_EP1_AT_STOP and p.ep1_pos >= travel - 1e-3,
        timeout=wall(10),
        hold_s=0.5,
    )
    wait_alt_tolerant(conn)

    since = len(conn.svquad_statustexts)
    assert_result(inject(conn, UNIT_PLATE, STUCK, 1), m.MAV_RESULT_ACCEPTED)
    text = wait_text(conn, r"Plate stuck", since, timeout=wall(2))
    assert "EP1" in text and "+0.150" in text, text
    both = m.PLATE_STATUS_FLAGS_EP1_AT_STOP | m.PLATE_STATUS_FLAGS_EP1_STUCK
    wait_msg(conn, "PLATE_STATUS", lambda p: p.flags & both == both, timeout=wall(2))
    assert wait_msg(conn, "HEARTBEAT").system_status == m.MAV_STATE_CRITICAL

    # Later setpoints are accepted, but EP1 stays at its stop (EP2 still follows its own).
    assert_result(
        command_long(conn, m.MAV_CMD_DO_SET_PLATES, -0.1, 0.05, NAN), m.MAV_RESULT_ACCEPTED
    )
    conn.mav.plate_setpoint_send(1, 1, 0.0, NAN, 255)
    drain(conn, 0.2 / SPEEDUP + 0.1)
    statuses = collect(conn, "PLATE_STATUS", 3.0, timeout=wall(6))
    for p in statuses:
        assert p.ep1_pos >= travel - 2e-3, f"EP1 moved off its stop: {p.ep1_pos:.4f} m"
        assert p.flags & both == both, f"flags {p.flags:#x}"
    assert statuses[-1].ep2_pos == pytest.approx(0.05, abs=5e-3), "EP2 no longer follows"

    # A goto 20 m away is still reached, with the tilt bounded all the way.
    lat, lon = reposition(conn, home, 20.0, 0.0)
    tilt = 0.0
    reached = None
    deadline = time.monotonic() + wall(40)
    while time.monotonic() < deadline and reached is None:
        msg = conn.recv_match(type=["ATTITUDE", "GLOBAL_POSITION_INT"], blocking=True, timeout=0.2)
        if msg is None or not is_from_vehicle(msg):
            continue
        if msg.get_type() == "ATTITUDE":
            assert all(math.isfinite(v) for v in (msg.roll, msg.pitch, msg.yaw))
            tilt = max(tilt, abs(msg.roll), abs(msg.pitch))
        elif ground_distance_m(msg.lat, msg.lon, lat, lon) < 1.0:
            reached = msg
    assert reached is not None, "the goto target was not reached with a stuck plate"
    # SV_ATT_LIM (0.6 rad, 34°) bounds the tilt the position controller asks for.
    assert math.degrees(tilt) < 40.0, f"tilt reached {math.degrees(tilt):.1f}°"
    # And it comes to rest there, level and at its height.
    wait_msg(
        conn,
        "LOCAL_POSITION_NED",
        lambda p: math.hypot(p.vx, p.vy) < 0.1 and abs(p.vz) < 0.1,
        timeout=wall(15),
        hold_s=1.0,
    )
    held = collect(conn, "ATTITUDE", 1.0, timeout=wall(3))
    assert max(max(abs(a.roll), abs(a.pitch)) for a in held) < math.radians(2)
    here = wait_msg(conn, "GLOBAL_POSITION_INT", timeout=wall(2))
    assert ground_distance_m(here.lat, here.lon, lat, lon) < 1.0
    assert abs(here.relative_alt / 1e3 - ALT_M) < 0.5
    assert wait_msg(conn, "PLATE_STATUS").ep1_pos >= travel - 2e-3

    # Type OK frees it: the flag goes, and EP1 goes to its latest setpoint (0, from
    # PLATE_SETPOINT) at last.
    since = len(conn.svquad_statustexts)
    assert_result(inject(conn, UNIT_PLATE, OK, 1), m.MAV_RESULT_ACCEPTED)
    wait_text(conn, r"EP1 moving again", since, timeout=wall(2))
    freed = wait_msg(
        conn, "PLATE_STATUS", lambda p: abs(p.ep1_pos) < 5e-3, timeout=wall(10), hold_s=0.5
    )
    assert not freed.flags & (m.PLATE_STATUS_FLAGS_EP1_STUCK | m.PLATE_STATUS_FLAGS_EP1_AT_STOP)
    wait_msg(conn, "HEARTBEAT", lambda h: h.system_status == m.MAV_STATE_ACTIVE, timeout=wall(3))


def wait_alt_tolerant(conn):
    """Waits until the vehicle has settled at ALT_M again after a plate moved."""
    wait_msg(
        conn,
        "LOCAL_POSITION_NED",
        lambda p: abs(-p.z - ALT_M) < 0.5 and math.hypot(p.vx, p.vy) < 0.3,
        timeout=wall(15),
        hold_s=0.5,
    )


@pytest.mark.timeout(90)
def test_a_motor_off_in_flight_ends_in_flight_termination_on_the_ground(
    sim, dialect, tmp_path
):
    m = dialect
    s, conn, home = fly(sim, tmp_path, alt_m=10.0, SYS_FAILURE_EN=1)
    since = len(conn.svquad_statustexts)
    assert_result(inject(conn, UNIT_MOTOR, OFF, 1), m.MAV_RESULT_ACCEPTED)
    wait_text(conn, r"^Motor 1 failed", since, timeout=wall(2))
    assert wait_msg(conn, "HEARTBEAT", timeout=wall(2)).system_status == m.MAV_STATE_CRITICAL
    status = wait_msg(conn, "SYS_STATUS", timeout=wall(2))
    assert not status.onboard_control_sensors_health & m.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    # Three rotors cannot hold a '+' quadrotor's yaw: COM_ACT_FAIL_ACT (default 4) terminates
    # the flight at once, and the vehicle falls to the ground.
    wait_text(conn, r"^Failsafe: motor failure, flight terminated", since, timeout=wall(2))
    wait_armed(conn, False, timeout=wall(3))
    wait_landed(conn, timeout=wall(30))
    att = wait_msg(conn, "ATTITUDE", timeout=wall(2))
    assert all(math.isfinite(v) for v in (att.roll, att.pitch, att.yaw, att.rollspeed))
    lpn = wait_msg(conn, "LOCAL_POSITION_NED", timeout=wall(2))
    assert all(math.isfinite(v) for v in (lpn.x, lpn.y, lpn.z, lpn.vx, lpn.vy, lpn.vz))
    assert abs(lpn.z) < 0.5, f"not on the ground: {lpn}"
    hb = wait_msg(conn, "HEARTBEAT", timeout=wall(2))
    assert hb.system_status == m.MAV_STATE_CRITICAL and not is_armed(hb)
