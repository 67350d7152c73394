"""The multicopter commands PX4 accepts beyond the basic actions, sent as a ground station
sends them (pymavlink, COMMAND_LONG and COMMAND_INT): the region of interest, a change of
altitude, the mission's landing (DO_LAND_START), the motor test (DO_MOTOR_TEST and
QGroundControl's ACTUATOR_TEST), CONDITION_YAW in a mission, and the Orbit mode by number.

Every constant comes from the generated svquad dialect (the ``dialect`` fixture), never from a
number written here; the figures are read from the vehicle's own telemetry.
"""

import math

import pytest

from client_support import PlanItem, upload_plan
from conftest import (
    NAN,
    Streamer,
    arm_and_takeoff,
    assert_result,
    command_int,
    command_long,
    get_home,
    ground_distance_m,
    offset_latlon_e7,
    wait_armed,
    wait_msg,
    wait_text,
    wrap_pi,
)

SPEEDUP = ("--speedup", "10")


@pytest.mark.timeout(90)
def test_roi_location_turns_the_holding_vehicle_to_face_the_point_and_roi_none_stops(
    sim, dialect
):
    m = dialect
    conn = sim(*SPEEDUP).connect()
    home = arm_and_takeoff(conn, 8.0)
    lat, lon = offset_latlon_e7(home.latitude, home.longitude, -40.0, 0.0)  # due south
    ack = command_int(
        conn, m.MAV_CMD_DO_SET_ROI_LOCATION, m.MAV_FRAME_GLOBAL, 0, 0, 0, 0, lat, lon, home.altitude / 1e3
    )
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    att = wait_msg(conn, "ATTITUDE", lambda a: abs(wrap_pi(a.yaw - math.pi)) < 0.05, timeout=20, hold_s=1.0)
    print(f"yaw facing the ROI: {math.degrees(att.yaw):.1f} deg")
    assert_result(command_long(conn, m.MAV_CMD_DO_SET_ROI_NONE), m.MAV_RESULT_ACCEPTED)
    # The deprecated DO_SET_ROI with MAV_ROI_LOCATION does the same; another ROI mode is unsupported.
    ack = command_long(conn, m.MAV_CMD_DO_SET_ROI, m.MAV_ROI_WPNEXT)
    assert_result(ack, m.MAV_RESULT_UNSUPPORTED)


@pytest.mark.timeout(90)
def test_change_altitude_climbs_where_the_vehicle_holds_in_each_frame(sim, dialect):
    m = dialect
    conn = sim(*SPEEDUP).connect()
    home = arm_and_takeoff(conn, 5.0)
    ack = command_long(conn, m.MAV_CMD_DO_CHANGE_ALTITUDE, 12.0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "LOCAL_POSITION_NED", lambda p: abs(-p.z - 12.0) < 0.3, timeout=30, hold_s=1.0)
    ack = command_long(conn, m.MAV_CMD_DO_CHANGE_ALTITUDE, home.altitude / 1e3 + 7.0, m.MAV_FRAME_GLOBAL)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    p = wait_msg(conn, "LOCAL_POSITION_NED", lambda p: abs(-p.z - 7.0) < 0.3, timeout=30, hold_s=1.0)
    assert math.hypot(p.x, p.y) < 0.5, "it changes height where it is"
    ack = command_long(conn, m.MAV_CMD_DO_CHANGE_ALTITUDE, 10.0, m.MAV_FRAME_LOCAL_NED)
    assert_result(ack, m.MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME)


@pytest.mark.timeout(120)
def test_do_land_start_flies_the_missions_landing_from_its_marker(sim, dialect):
    m = dialect
    conn = sim(*SPEEDUP).connect()
    home = get_home(conn)
    rel = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    far = offset_latlon_e7(home.latitude, home.longitude, 300.0, 0.0)
    landing = offset_latlon_e7(home.latitude, home.longitude, 0.0, 15.0)
    items = [
        PlanItem(m.MAV_CMD_NAV_TAKEOFF, rel, 0, 0, 0, NAN, home.latitude, home.longitude, 6.0),
        PlanItem(m.MAV_CMD_NAV_WAYPOINT, rel, 0, 0, 0, NAN, *far, 6.0),
        PlanItem(m.MAV_CMD_DO_LAND_START, rel, 0, 0, 0, 0, 0, 0, 0.0),
        PlanItem(m.MAV_CMD_NAV_LAND, rel, 0, 0, 0, NAN, *landing, 0.0),
    ]
    assert upload_plan(conn, items).type == m.MAV_MISSION_ACCEPTED
    assert_result(command_long(conn, m.MAV_CMD_DO_LAND_START), m.MAV_RESULT_DENIED)
    assert_result(command_long(conn, m.MAV_CMD_MISSION_START, 0, 0), m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "MISSION_CURRENT", lambda c: c.seq == 1, timeout=30)
    assert_result(command_long(conn, m.MAV_CMD_DO_LAND_START), m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "MISSION_CURRENT", lambda c: c.seq == 3, timeout=10)
    wait_armed(conn, False, timeout=90)
    pos = wait_msg(conn, "GLOBAL_POSITION_INT", timeout=5)
    d = ground_distance_m(pos.lat, pos.lon, *landing)
    assert d < 1.0, f"landed {d:.2f} m from the landing item"


@pytest.mark.timeout(60)
def test_motor_test_and_actuator_test_spin_one_motor_disarmed_and_stop(sim, dialect):
    m = dialect
    conn = sim().connect()
    ack = command_long(
        conn, m.MAV_CMD_DO_MOTOR_TEST, 3, m.MOTOR_TEST_THROTTLE_PERCENT, 25, 2.0, 1, 0
    )
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    out = wait_msg(conn, "SERVO_OUTPUT_RAW", lambda s: s.servo3_raw > 1100, timeout=5)
    assert (out.servo1_raw, out.servo2_raw, out.servo4_raw) == (1000, 1000, 1000), out
    assert out.servo3_raw == 1250, out
    wait_msg(conn, "SERVO_OUTPUT_RAW", lambda s: s.servo3_raw == 1000, timeout=5)
    # QGroundControl's motor test: ACTUATOR_TEST, a motor's value 0…1, output function MOTOR2.
    ack = command_long(
        conn, m.MAV_CMD_ACTUATOR_TEST, 0.5, 2.0, 0, 0, m.ACTUATOR_OUTPUT_FUNCTION_MOTOR2
    )
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    out = wait_msg(conn, "SERVO_OUTPUT_RAW", lambda s: s.servo2_raw > 1100, timeout=5)
    assert out.servo2_raw == 1500, out
    ack = command_long(conn, m.MAV_CMD_ACTUATOR_TEST, NAN, 0, 0, 0, m.ACTUATOR_OUTPUT_FUNCTION_MOTOR2)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "SERVO_OUTPUT_RAW", lambda s: s.servo2_raw == 1000, timeout=5)
    ack = command_long(conn, m.MAV_CMD_ACTUATOR_TEST, 0.0, 1.0, 0, 0, m.ACTUATOR_OUTPUT_FUNCTION_SERVO1)
    assert_result(ack, m.MAV_RESULT_UNSUPPORTED)
    ack = command_long(conn, m.MAV_CMD_DO_MOTOR_TEST, 7, m.MOTOR_TEST_THROTTLE_PERCENT, 25, 1.0)
    assert_result(ack, m.MAV_RESULT_DENIED)
    wait_text(conn, r"^Motor test denied: no motor 7 \(1 to 4\)$")


@pytest.mark.timeout(90)
def test_condition_yaw_in_a_mission_turns_before_the_next_item(sim, dialect):
    m = dialect
    conn = sim(*SPEEDUP).connect()
    home = get_home(conn)
    rel = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    ahead = offset_latlon_e7(home.latitude, home.longitude, 20.0, 0.0)
    items = [
        PlanItem(m.MAV_CMD_NAV_TAKEOFF, rel, 0, 0, 0, NAN, home.latitude, home.longitude, 5.0),
        PlanItem(m.MAV_CMD_CONDITION_YAW, rel, 90.0, 20.0, 1, 0, 0, 0, 0.0),
        PlanItem(m.MAV_CMD_NAV_WAYPOINT, rel, 0, 0, 0, NAN, *ahead, 5.0),
    ]
    assert upload_plan(conn, items).type == m.MAV_MISSION_ACCEPTED
    assert_result(command_long(conn, m.MAV_CMD_MISSION_START, 0, 0), m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "MISSION_ITEM_REACHED", lambda r: r.seq == 1, timeout=40)
    att = wait_msg(conn, "ATTITUDE", timeout=5)
    assert abs(wrap_pi(att.yaw - math.pi / 2)) < math.radians(12.5), math.degrees(att.yaw)
    pos = wait_msg(conn, "LOCAL_POSITION_NED", timeout=5)
    assert math.hypot(pos.x, pos.y) < 0.5, "it turned where it was"
    wait_msg(conn, "MISSION_ITEM_REACHED", lambda r: r.seq == 2, timeout=40)
    att = wait_msg(conn, "ATTITUDE", timeout=5)
    assert abs(wrap_pi(att.yaw - math.pi / 2)) < 0.1, "the heading is kept on the next leg"


@pytest.mark.timeout(60)
def test_orbit_by_mode_number_circles_where_the_vehicle_is(sim, dialect):
    m = dialect
    conn = sim(*SPEEDUP).connect()
    arm_and_takeoff(conn, 5.0)
    base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    ack = command_long(conn, m.MAV_CMD_DO_SET_MODE, base, 3, 1)  # POSCTL, sub-mode ORBIT
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    status = wait_msg(conn, "ORBIT_EXECUTION_STATUS", timeout=5)
    assert status.radius == pytest.approx(1.0), "PX4's default orbit: 1 m, clockwise"
    assert status.frame == m.MAV_FRAME_GLOBAL
    # A yaw behaviour that ORBIT_YAW_BEHAVIOUR does not have is refused, and the orbit goes on.
    ack = command_long(conn, m.MAV_CMD_DO_ORBIT, 5.0, 1.0, 9, NAN, NAN, NAN, NAN)
    assert_result(ack, m.MAV_RESULT_DENIED)
    wait_text(conn, r"^Orbit denied: yaw behaviour 9 is unknown$")
    assert wait_msg(conn, "ORBIT_EXECUTION_STATUS", timeout=5).radius == pytest.approx(1.0)


@pytest.mark.timeout(60)
def test_the_sticks_steer_an_orbit_and_centred_sticks_leave_it(sim, dialect):
    m = dialect
    conn = sim(*SPEEDUP).connect()
    arm_and_takeoff(conn, 5.0)
    ack = command_long(conn, m.MAV_CMD_DO_ORBIT, 30.0, 2.0, NAN, NAN, NAN, NAN, NAN)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "ORBIT_EXECUTION_STATUS", lambda s: s.radius == pytest.approx(30.0), timeout=5)
    # MANUAL_CONTROL: x is the pitch stick (forward +), z the throttle (500 = centred).
    with Streamer(conn, lambda: conn.mav.manual_control_send(1, 500, 0, 500, 0, 0), hz_sim=20.0):
        shrunk = wait_msg(conn, "ORBIT_EXECUTION_STATUS", lambda s: s.radius < 20.0, timeout=20)
    print(f"radius after the pitch stick: {shrunk.radius:.1f} m")
    with Streamer(conn, lambda: conn.mav.manual_control_send(1, 0, 0, 500, 0, 0), hz_sim=20.0):
        a = wait_msg(conn, "ORBIT_EXECUTION_STATUS", timeout=5)
        b = wait_msg(conn, "ORBIT_EXECUTION_STATUS", lambda s: s.time_usec > a.time_usec + 2e6, timeout=10)
    assert b.radius == pytest.approx(a.radius), "centred sticks change nothing"
