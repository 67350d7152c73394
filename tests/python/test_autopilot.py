"""The autopilot through pymavlink, as a ground station or a test script sees it.

Every test starts its own simulator (free loopback ports, see conftest.py) and talks to it over
UDP as GCS 255/190 with the pymavlink module generated from svquad.xml. Expectations come from
/work/shared/spec/mavlink-interface.md: PX4 identity and custom modes, one COMMAND_ACK per
command, PX4-style takeoff/goto/land, offboard setpoints, the plate messages and command, message
intervals and the speed-up.

Durations are measured in simulation time (message timestamps) wherever possible, because the
simulator may run faster than real time; timeouts are wall time. Flight tests run at
``--speedup`` SVQUAD_TEST_SPEEDUP (default 5) to keep the suite short; the speed-up test runs
its own factors.
"""

import math
import os
import time

import pytest
from pymavlink import mavutil

from conftest import (
    NAN,
    Streamer,
    arm_and_takeoff,
    assert_result,
    collect,
    command_int,
    command_long,
    disarm,
    drain,
    get_home,
    ground_distance_m,
    is_armed,
    is_from_vehicle,
    land,
    offset_latlon_e7,
    px4_custom_mode,
    px4_mode_of,
    quaternion_from_euler,
    rate_hz,
    request_message,
    set_mode,
    sim_now_s,
    wait_ack,
    wait_alt,
    wait_armed,
    wait_msg,
    wrap_pi,
)

SPEEDUP = os.environ.get("SVQUAD_TEST_SPEEDUP", "5")
FLIGHT = ("--speedup", SPEEDUP)

# Collective thrust that balances the weight, as SET_ATTITUDE_TARGET's normalised thrust
# (0..1 of the four motors' maximum): m·g/4 = 4.63 N per motor out of T_max = 12 N
# (vehicle-model.md). Only used to keep the attitude test near its altitude.
HOVER_THRUST = 4.63 / 12.0

# A command id that no dialect defines (MAV_CMD is a uint16).
UNKNOWN_COMMAND = 65000


def wait_statustext(conn, since, timeout=3.0):
    """A STATUSTEXT from the vehicle received after index ``since`` of the connection's log."""
    deadline = time.monotonic() + timeout
    while True:
        texts = [t for t in conn.svquad_statustexts[since:] if is_from_vehicle(t)]
        if texts:
            return texts
        if time.monotonic() > deadline:
            raise AssertionError(f"no STATUSTEXT from the vehicle within {timeout} s")
        drain(conn, 0.1)


def acks_for(conn, command, since=0):
    """The vehicle's COMMAND_ACKs for ``command`` in the connection's log from index ``since``."""
    return [a for a in conn.svquad_acks[since:] if a.command == command and is_from_vehicle(a)]


def stream_warmup(conn):
    """Lets a setpoint stream run for about one second of simulation time."""
    drain(conn, 1.0 / float(conn.svquad_sim.speedup) + 0.3)


def typemask(dialect, *names):
    """OR of POSITION_TARGET_TYPEMASK_<name>_IGNORE bits."""
    mask = 0
    for name in names:
        mask |= getattr(dialect, f"POSITION_TARGET_TYPEMASK_{name}_IGNORE")
    return mask


# --------------------------------------------------------------------------------------------
# Identity and modes
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_heartbeat_identifies_a_px4_quadrotor_over_mavlink2(sim, dialect):
    m = dialect
    conn = sim().connect()
    hb = wait_msg(conn, "HEARTBEAT")
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.type == m.MAV_TYPE_QUADROTOR
    assert hb.autopilot == m.MAV_AUTOPILOT_PX4
    assert hb.base_mode & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not is_armed(hb)
    assert hb.system_status == m.MAV_STATE_STANDBY
    assert hb.mavlink_version == 3
    assert hb.get_msgbuf()[0] == 0xFD, "HEARTBEAT must be a MAVLink 2 frame"

    # 1 Hz (at speed-up 1): count heartbeats over three seconds of wall time.
    start = time.monotonic()
    count = 0
    while time.monotonic() - start < 3.0:
        if wait_msg(conn, "HEARTBEAT", timeout=3.0) is not None:
            count += 1
    assert 2 <= count <= 5


@pytest.mark.timeout(60)
def test_px4_custom_modes_decode_and_switch_with_pymavlink(sim, dialect):
    m = dialect
    conn = sim().connect()
    assert conn.mode_mapping() is mavutil.px4_map, "a PX4 autopilot gets pymavlink's PX4 table"

    hb = wait_msg(conn, "HEARTBEAT")
    main, sub = px4_mode_of(hb.custom_mode)
    assert hb.custom_mode == px4_custom_mode(main, sub), "only bits 16..31 carry the mode"
    assert main in range(1, 8)
    if main == mavutil.PX4_CUSTOM_MAIN_MODE_AUTO:
        assert sub in range(1, 7)
    if (main, sub) != (mavutil.PX4_CUSTOM_MAIN_MODE_AUTO, mavutil.PX4_CUSTOM_SUB_MODE_AUTO_READY):
        assert conn.flightmode in conn.mode_mapping(), conn.flightmode

    # DO_SET_MODE with the (base, main, sub) tuples of mode_mapping().
    for name in ("POSCTL", "ALTCTL", "STABILIZED", "POSCTL"):
        set_mode(conn, name)
        wait_msg(conn, "HEARTBEAT")
        assert conn.flightmode == name

    # pymavlink's own set_mode (PX4 flavour: DO_SET_MODE 176 with p1 = 65 for ALTCTL).
    conn.set_mode("ALTCTL")
    assert_result(wait_ack(conn, m.MAV_CMD_DO_SET_MODE), m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "HEARTBEAT", lambda h: h.custom_mode == px4_custom_mode(2))
    assert conn.flightmode == "ALTCTL"

    # The SET_MODE message, as QGroundControl sends it.
    conn.mav.set_mode_send(1, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, px4_custom_mode(3))
    wait_msg(conn, "HEARTBEAT", lambda h: h.custom_mode == px4_custom_mode(3))
    assert conn.flightmode == "POSCTL"


@pytest.mark.timeout(60)
def test_pymavlink_arm_and_disarm_on_the_ground(sim, dialect):
    m = dialect
    conn = sim().connect()
    wait_msg(conn, "HEARTBEAT")
    assert not conn.motors_armed()

    conn.arducopter_arm()
    assert_result(wait_ack(conn, m.MAV_CMD_COMPONENT_ARM_DISARM), m.MAV_RESULT_ACCEPTED)
    hb = wait_armed(conn, True)
    assert conn.motors_armed()
    assert hb.system_status == m.MAV_STATE_ACTIVE

    conn.arducopter_disarm()
    assert_result(wait_ack(conn, m.MAV_CMD_COMPONENT_ARM_DISARM), m.MAV_RESULT_ACCEPTED)
    hb = wait_armed(conn, False)
    assert not conn.motors_armed()
    assert hb.system_status == m.MAV_STATE_STANDBY


@pytest.mark.timeout(60)
def test_home_position_and_autopilot_version_are_answered_on_request(sim, dialect):
    m = dialect
    conn = sim().connect()

    home = get_home(conn)
    assert home.get_type() == "HOME_POSITION"
    assert_result(command_long(conn, m.MAV_CMD_GET_HOME_POSITION), m.MAV_RESULT_ACCEPTED)
    again = wait_msg(conn, "HOME_POSITION")
    assert (again.latitude, again.longitude, again.altitude) == (
        home.latitude,
        home.longitude,
        home.altitude,
    )

    ack, version = request_message(conn, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    assert version.flight_sw_version != 0
    needed = (
        m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | m.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        | m.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | m.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    )
    assert version.capabilities & needed == needed, hex(version.capabilities)


# --------------------------------------------------------------------------------------------
# Flying
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(240)
def test_takeoff_goto_and_land_end_disarmed_on_the_ground(sim, dialect):
    m = dialect
    conn = sim(*FLIGHT).connect()

    home = arm_and_takeoff(conn, 10.0)
    lpn = wait_alt(conn, 10.0, tol_m=0.5)
    assert abs(lpn.z - (-10.0)) <= 0.5
    wait_msg(conn, "EXTENDED_SYS_STATE", lambda e: e.landed_state == m.MAV_LANDED_STATE_IN_AIR)
    assert wait_msg(conn, "HEARTBEAT").system_status == m.MAV_STATE_ACTIVE

    # Goto 50 m away (30 m north, 40 m east) at the same height: DO_REPOSITION as COMMAND_INT,
    # frame GLOBAL (AMSL altitude), lat/lon in degE7, as MAVSDK's goto_location does.
    lat, lon = offset_latlon_e7(home.latitude, home.longitude, 30.0, 40.0)
    ack = command_int(
        conn,
        m.MAV_CMD_DO_REPOSITION,
        m.MAV_FRAME_GLOBAL,
        p1=-1,
        p2=m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE,
        p3=0,
        p4=NAN,
        x=lat,
        y=lon,
        z=home.altitude / 1e3 + 10.0,
    )
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    gpi = wait_msg(
        conn,
        "GLOBAL_POSITION_INT",
        lambda g: ground_distance_m(g.lat, g.lon, lat, lon) <= 1.0,
        timeout=120,
        hold_s=1.0,
    )
    assert abs(gpi.relative_alt / 1e3 - 10.0) <= 1.0

    land(conn)
    hb = wait_msg(conn, "HEARTBEAT")
    assert not is_armed(hb)
    gpi = wait_msg(conn, "GLOBAL_POSITION_INT")
    assert ground_distance_m(gpi.lat, gpi.lon, lat, lon) <= 3.0, "NAV_LAND lands where it is"
    assert abs(gpi.relative_alt / 1e3) <= 0.5


@pytest.mark.timeout(120)
def test_disarm_in_the_air_without_force_is_refused_with_a_reason(sim, dialect):
    # COMPONENT_ARM_DISARM without the force code must not stop the motors of a flying vehicle.
    m = dialect
    conn = sim(*FLIGHT).connect()
    arm_and_takeoff(conn, 10.0)

    since = len(conn.svquad_statustexts)
    ack = disarm(conn, force=False)
    assert_result(ack, m.MAV_RESULT_DENIED, m.MAV_RESULT_TEMPORARILY_REJECTED)
    wait_statustext(conn, since)
    assert is_armed(wait_msg(conn, "HEARTBEAT"))
    wait_alt(conn, 10.0, tol_m=1.0, timeout=10.0)


@pytest.mark.timeout(180)
def test_offboard_position_setpoints_are_reached(sim, dialect):
    m = dialect
    conn = sim(*FLIGHT).connect()
    arm_and_takeoff(conn, 10.0)
    start = wait_msg(conn, "LOCAL_POSITION_NED")
    yaw = wait_msg(conn, "ATTITUDE").yaw

    target = [start.x + 10.0, start.y - 5.0, -12.0]
    mask = typemask(m, "VX", "VY", "VZ", "AX", "AY", "AZ", "YAW_RATE")

    def send():
        conn.mav.set_position_target_local_ned_send(
            0, 1, 1, m.MAV_FRAME_LOCAL_NED, mask, *target, 0, 0, 0, 0, 0, 0, yaw, 0
        )

    def near_target(p, tol=0.5):
        return math.dist((p.x, p.y, p.z), target) <= tol

    with Streamer(conn, send, hz_sim=20.0):
        stream_warmup(conn)  # OFFBOARD is only entered while setpoints stream
        set_mode(conn, "OFFBOARD")
        wait_msg(conn, "LOCAL_POSITION_NED", near_target, timeout=90, hold_s=1.0)

        target[:] = [start.x - 5.0, start.y + 8.0, -10.0]
        wait_msg(conn, "LOCAL_POSITION_NED", near_target, timeout=90, hold_s=1.0)
        hb = wait_msg(conn, "HEARTBEAT")
        assert px4_mode_of(hb.custom_mode) == (mavutil.PX4_CUSTOM_MAIN_MODE_OFFBOARD, 0)


@pytest.mark.timeout(180)
def test_offboard_velocity_setpoints_are_followed(sim, dialect):
    m = dialect
    conn = sim(*FLIGHT).connect()
    arm_and_takeoff(conn, 10.0)

    velocity = (2.0, -1.0, 0.0)
    mask = typemask(m, "X", "Y", "Z", "AX", "AY", "AZ", "YAW")

    def send():
        conn.mav.set_position_target_local_ned_send(
            0, 1, 1, m.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, *velocity, 0, 0, 0, 0, 0
        )

    with Streamer(conn, send, hz_sim=20.0):
        stream_warmup(conn)
        set_mode(conn, "OFFBOARD")
        lpn = wait_msg(
            conn,
            "LOCAL_POSITION_NED",
            lambda p: math.dist((p.vx, p.vy, p.vz), velocity) <= 0.3,
            timeout=60,
            hold_s=2.0,
        )
    assert abs(lpn.z - (-10.0)) <= 1.5, "vz = 0 keeps the height"


@pytest.mark.timeout(180)
def test_offboard_attitude_target_holds_a_roll_of_0_6_rad(sim, dialect):
    m = dialect
    conn = sim(*FLIGHT).connect()
    arm_and_takeoff(conn, 15.0)  # some height in hand: a banked vehicle may sink a little
    yaw = wait_msg(conn, "ATTITUDE").yaw

    roll = 0.6
    q = quaternion_from_euler(roll, 0.0, yaw)
    thrust = HOVER_THRUST / math.cos(roll)
    mask = (
        m.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
        | m.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
        | m.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
    )

    def send():
        conn.mav.set_attitude_target_send(0, 1, 1, mask, q, 0, 0, 0, thrust)

    with Streamer(conn, send, hz_sim=20.0):
        stream_warmup(conn)
        set_mode(conn, "OFFBOARD")
        held = wait_msg(
            conn, "ATTITUDE", lambda a: abs(a.roll - roll) <= 0.05, timeout=30, hold_s=2.0
        )
        assert abs(held.pitch) <= 0.05
        assert abs(wrap_pi(held.yaw - yaw)) <= 0.1


# --------------------------------------------------------------------------------------------
# The plates
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(180)
def test_ep1_step_in_altctl_rolls_right_and_drifts_right_with_yaw_unchanged(sim, dialect):
    # The paper's experiment 2: from a hover with level attitude setpoints, EP1 stepped to
    # +0.15 m. The plate settles well under a second; the vehicle takes a steady positive roll
    # (toward the plate's side, body right), drifts to the right ever faster, and keeps its yaw.
    m = dialect
    conn = sim(*FLIGHT).connect()
    arm_and_takeoff(conn, 10.0)
    set_mode(conn, "ALTCTL")

    assert_result(
        command_long(conn, m.MAV_CMD_DO_SET_PLATES, 0.0, 0.0, m.PLATE_MODE_MANUAL),
        m.MAV_RESULT_ACCEPTED,
    )
    wait_msg(
        conn,
        "PLATE_STATUS",
        lambda s: abs(s.ep1_pos) <= 0.005 and abs(s.ep2_pos) <= 0.005,
        timeout=10,
        hold_s=0.5,
    )
    yaw0 = wait_msg(conn, "ATTITUDE").yaw
    p0 = wait_msg(conn, "LOCAL_POSITION_NED")
    right = (-math.sin(yaw0), math.cos(yaw0))  # body +y in NED at this heading

    conn.mav.plate_setpoint_send(1, 1, 0.15, NAN, 255)
    status = wait_msg(conn, "PLATE_STATUS", lambda s: abs(s.ep1_pos - 0.15) <= 0.005, timeout=10)
    assert status.ep1_setpoint == pytest.approx(0.15, abs=1e-4)
    assert abs(status.ep2_pos) <= 0.005
    assert status.mode == m.PLATE_MODE_MANUAL

    drain(conn, 1.0 / float(SPEEDUP) + 0.2)  # let the roll settle (about 1 s of sim time)
    window = collect(conn, ["ATTITUDE", "LOCAL_POSITION_NED"], 3.0)
    attitudes = [w for w in window if w.get_type() == "ATTITUDE"]
    positions = [w for w in window if w.get_type() == "LOCAL_POSITION_NED"]

    rolls = [a.roll for a in attitudes]
    assert min(rolls) > 0.0, f"roll must stay positive (toward EP1), got min {min(rolls):.4f}"
    assert sum(rolls) / len(rolls) > 0.005
    assert max(rolls) - min(rolls) < 0.05, "the roll is steady"
    worst_yaw = max(abs(wrap_pi(a.yaw - yaw0)) for a in attitudes)
    assert worst_yaw <= 0.05, f"yaw moved by {worst_yaw:.3f} rad"

    def lateral(p):
        return (p.x - p0.x) * right[0] + (p.y - p0.y) * right[1]

    def lateral_speed(p):
        return p.vx * right[0] + p.vy * right[1]

    third = len(positions) // 3
    assert 0.0 < lateral(positions[third]) < lateral(positions[-1]), "drifts right, away from start"
    assert lateral(positions[-1]) > 0.2
    assert lateral_speed(positions[-1]) > lateral_speed(positions[0]) > 0.0, "ever faster"
    if abs(wrap_pi(yaw0)) < 0.1:  # facing north, right is east: y grows
        ys = [p.y for p in positions]
        assert all(b >= a - 1e-3 for a, b in zip(ys[:-1], ys[1:], strict=True))


@pytest.mark.timeout(60)
def test_plate_setpoint_selects_modes_and_keeps_what_it_is_told_to_keep(sim, dialect):
    m = dialect
    conn = sim().connect()
    wait_msg(conn, "PLATE_STATUS")

    conn.mav.plate_setpoint_send(1, 1, NAN, NAN, m.PLATE_MODE_ASSIST)
    wait_msg(conn, "PLATE_STATUS", lambda s: s.mode == m.PLATE_MODE_ASSIST, timeout=5)

    # mode 255 keeps the mode; NaN keeps the setpoints.
    conn.mav.plate_setpoint_send(1, 1, NAN, NAN, 255)
    drain(conn, 0.3)
    assert all(s.mode == m.PLATE_MODE_ASSIST for s in collect(conn, "PLATE_STATUS", 1.0))

    conn.mav.plate_setpoint_send(1, 1, 0.05, -0.05, m.PLATE_MODE_MANUAL)
    wait_msg(
        conn,
        "PLATE_STATUS",
        lambda s: (
            s.mode == m.PLATE_MODE_MANUAL
            and abs(s.ep1_setpoint - 0.05) <= 1e-4
            and abs(s.ep2_setpoint + 0.05) <= 1e-4
        ),
        timeout=5,
    )

    # Outside the travel: not applied, and a STATUSTEXT says why.
    since = len(conn.svquad_statustexts)
    conn.mav.plate_setpoint_send(1, 1, 0.3, NAN, 255)
    wait_statustext(conn, since)
    for s in collect(conn, "PLATE_STATUS", 1.0):
        assert s.ep1_setpoint == pytest.approx(0.05, abs=1e-4)
        assert s.ep2_setpoint == pytest.approx(-0.05, abs=1e-4)
        assert s.mode == m.PLATE_MODE_MANUAL

    # Streamed at 10 Hz by default.
    assert rate_hz(collect(conn, "PLATE_STATUS", 3.0)) == pytest.approx(10.0, rel=0.2)


@pytest.mark.timeout(60)
def test_do_set_plates_applies_valid_values_and_denies_the_rest_unchanged(sim, dialect):
    m = dialect
    conn = sim().connect()
    cmd = m.MAV_CMD_DO_SET_PLATES

    assert_result(command_long(conn, cmd, NAN, NAN, m.PLATE_MODE_MANUAL), m.MAV_RESULT_ACCEPTED)
    assert_result(command_long(conn, cmd, 0.1, -0.05, NAN), m.MAV_RESULT_ACCEPTED)
    wait_msg(
        conn,
        "PLATE_STATUS",
        lambda s: abs(s.ep1_setpoint - 0.1) <= 1e-4 and abs(s.ep2_setpoint + 0.05) <= 1e-4,
        timeout=5,
    )
    wait_msg(
        conn,
        "PLATE_STATUS",
        lambda s: abs(s.ep1_pos - 0.1) <= 0.005 and abs(s.ep2_pos + 0.05) <= 0.005,
        timeout=10,
    )

    refused = [
        (NAN, 0.3, NAN),  # EP2 out of travel (EP1 kept): nothing changes
        (0.3, NAN, NAN),  # EP1 out of travel
        (-0.3, 0.0, NAN),  # EP1 out of travel, EP2 valid: the valid half is not applied either
        (math.inf, NAN, NAN),  # not finite
        (NAN, NAN, 7),  # no such PLATE_MODE
    ]
    for params in refused:
        since = len(conn.svquad_statustexts)
        ack = command_long(conn, cmd, *params)
        assert_result(ack, m.MAV_RESULT_DENIED)
        wait_statustext(conn, since)
        drain(conn, 0.2)
        for s in collect(conn, "PLATE_STATUS", 0.5):
            assert s.ep1_setpoint == pytest.approx(0.1, abs=1e-4), params
            assert s.ep2_setpoint == pytest.approx(-0.05, abs=1e-4), params
            assert s.mode == m.PLATE_MODE_MANUAL, params

    ack, status = request_message(conn, m.MAVLINK_MSG_ID_PLATE_STATUS)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    assert status.get_type() == "PLATE_STATUS"


# --------------------------------------------------------------------------------------------
# Telemetry rates, speed-up, command protocol
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_set_message_interval_sets_attitude_to_10_hz_and_minus_one_stops_it(sim, dialect):
    m = dialect
    conn = sim().connect()
    attitude = m.MAVLINK_MSG_ID_ATTITUDE

    assert rate_hz(collect(conn, "ATTITUDE", 2.0)) == pytest.approx(50.0, rel=0.2)

    ack = command_long(conn, m.MAV_CMD_SET_MESSAGE_INTERVAL, attitude, 100_000)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    drain(conn, 0.3)  # frames already in flight at the old rate
    assert rate_hz(collect(conn, "ATTITUDE", 3.0)) == pytest.approx(10.0, rel=0.2)
    # Other streams keep their rates.
    assert rate_hz(collect(conn, "LOCAL_POSITION_NED", 2.0)) == pytest.approx(30.0, rel=0.2)

    ack = command_long(conn, m.MAV_CMD_SET_MESSAGE_INTERVAL, attitude, -1)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    drain(conn, 0.3)
    window = collect(conn, ["LOCAL_POSITION_NED", "ATTITUDE"], 2.0)
    assert not [w for w in window if w.get_type() == "ATTITUDE"], "interval -1 disables ATTITUDE"


def fly_takeoff_and_land(sim, *args):
    """Arms, takes off to 5 m and lands; returns (simulated seconds, wall seconds)."""
    conn = sim(*args).connect()
    sim_start, wall_start = sim_now_s(conn), time.monotonic()
    arm_and_takeoff(conn, 5.0)
    land(conn)
    sim_end, wall_end = sim_now_s(conn), time.monotonic()
    return sim_end - sim_start, wall_end - wall_start


@pytest.mark.timeout(300)
def test_speedup_20_flies_takeoff_and_land_over_ten_times_faster_than_real_time(sim):
    sim_1, wall_1 = fly_takeoff_and_land(sim, "--speedup", "1")
    sim_20, wall_20 = fly_takeoff_and_land(sim, "--speedup", "20")
    report = (
        f"speed-up 1: {sim_1:.1f} s simulated in {wall_1:.1f} s; "
        f"speed-up 20: {sim_20:.1f} s simulated in {wall_20:.2f} s"
    )
    assert 0.8 <= sim_1 / wall_1 <= 1.25, report
    assert sim_20 / wall_20 > 10.0, report
    assert wall_20 < wall_1 / 8.0, report


@pytest.mark.timeout(60)
def test_unknown_and_unimplemented_commands_get_exactly_one_unsupported_ack(sim, dialect):
    m = dialect
    conn = sim().connect()

    cases = [
        (UNKNOWN_COMMAND, (1, 1)),  # no dialect defines it
        (m.MAV_CMD_DO_DIGICAM_CONTROL, (1, 1)),  # defined, but this vehicle has no camera
        (m.MAV_CMD_DO_SET_CAM_TRIGG_DIST, (1, 0)),  # to every component of system 1
    ]
    for command, target in cases:
        ack = command_long(conn, command, target=target)
        assert_result(ack, m.MAV_RESULT_UNSUPPORTED)
    ack = command_int(conn, UNKNOWN_COMMAND + 1, m.MAV_FRAME_GLOBAL)
    assert_result(ack, m.MAV_RESULT_UNSUPPORTED)

    drain(conn, 1.5)  # a duplicate would show up here
    for command in [c for c, _ in cases] + [UNKNOWN_COMMAND + 1]:
        assert len(acks_for(conn, command)) == 1, f"command {command}: {acks_for(conn, command)}"


@pytest.mark.timeout(60)
def test_every_command_gets_exactly_one_ack(sim, dialect):
    m = dialect
    conn = sim().connect()
    sent = [
        (m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_HOME_POSITION),
        (m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_ATTITUDE, 20_000),
        (m.MAV_CMD_GET_HOME_POSITION,),
        (m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1),
        (m.MAV_CMD_DO_SET_PLATES, NAN, NAN, m.PLATE_MODE_MANUAL),
        (m.MAV_CMD_DO_SET_PLATES, 0.5, NAN, NAN),  # denied: still exactly one ACK
        (m.MAV_CMD_COMPONENT_ARM_DISARM, 1),
        (m.MAV_CMD_COMPONENT_ARM_DISARM, 0),
    ]
    for command, *params in sent:
        command_long(conn, command, *params)
        drain(conn, 0.2)
    drain(conn, 1.5)
    for command in {c for c, *_ in sent}:
        expected = sum(1 for c, *_ in sent if c == command)
        assert len(acks_for(conn, command)) == expected, command
