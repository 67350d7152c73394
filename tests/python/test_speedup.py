"""A mission flown over pymavlink at 100x real time (issue 6): the clients stay connected and
every item is reached in order, with simulation-time telemetry; and an upload waits for a
client that pauses in wall time.
"""

import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from conftest import arm, command_long, get_home, ground_distance_m, set_mode, wait_msg
from test_missions import (
    MISSION,
    assert_same_items,
    disarmed_after,
    download,
    expected_reached,
    file_plans,
    upload,
    watch,
)

REPO = Path(__file__).resolve().parents[2]

# Streams these tests do not read. Stream rates are in simulation time, so at 100x the default
# set is some 21,000 messages per wall second (about 210 per simulated second), more than
# pymavlink parses on a loaded 2-core machine: its socket overflows and it misses the mission
# protocol's replies.
UNREAD_STREAMS = (
    "SYS_STATUS",
    "GPS_RAW_INT",
    "ATTITUDE",
    "ATTITUDE_QUATERNION",
    "LOCAL_POSITION_NED",
    "SERVO_OUTPUT_RAW",
    "VFR_HUD",
    "ALTITUDE",
    "BATTERY_STATUS",
    "PLATE_STATUS",
)
GLOBAL_POSITION_INT_US = 200_000  # 5 Hz of simulation time, 500 per wall second at 100x


def sparse_telemetry(conn):
    """Only what the tests read, GLOBAL_POSITION_INT at 5 Hz: every interval sent at once,
    then each again with its COMMAND_ACK awaited (the first acks may drown in the flood)."""
    m = mavutil.mavlink
    intervals = [(getattr(m, f"MAVLINK_MSG_ID_{name}"), -1) for name in UNREAD_STREAMS]
    intervals.append((m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, GLOBAL_POSITION_INT_US))
    for msg_id, us in intervals:
        conn.mav.command_long_send(
            1, 1, m.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, us, 0, 0, 0, 0, 0
        )
    for msg_id, us in intervals:
        ack = command_long(conn, m.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, us)
        assert ack.result == m.MAV_RESULT_ACCEPTED, (msg_id, ack)


@pytest.mark.timeout(120)
def test_a_mission_flies_to_completion_at_100x_real_time(sim, dialect):
    m = dialect
    items = file_plans(REPO / "missions" / "square.waypoints")[MISSION]
    conn = sim("--speedup", "100").connect()
    sparse_telemetry(conn)
    assert upload(conn, items).type == m.MAV_MISSION_ACCEPTED
    home = get_home(conn)
    arm(conn)
    t0_ms = wait_msg(conn, "GLOBAL_POSITION_INT").time_boot_ms
    started = time.monotonic()
    set_mode(conn, "MISSION")
    expected = expected_reached(items)
    flight = watch(conn, disarmed_after(expected[-1]), timeout=60)
    wall = time.monotonic() - started
    assert [r.seq for r in flight.reached] == expected
    # Positions are checked item by item by test_missions at 10x; at 100x the client samples
    # GLOBAL_POSITION_INT too sparsely for that, so here: the flight ended landed at home.
    landed = flight.last_position
    assert landed.relative_alt / 1e3 < 0.5
    assert ground_distance_m(landed.lat, landed.lon, home.latitude, home.longitude) < 3.0
    sim_s = (flight.last_position.time_boot_ms - t0_ms) / 1000
    assert sim_s / wall > 30, f"{sim_s:.0f} s of flight took {wall:.1f} s of wall time"


@pytest.mark.timeout(60)
def test_an_upload_waits_for_a_client_that_pauses_at_100x_real_time(sim):
    # The vehicle's retry budget is 5 s of silence. A client that stops for a second of wall
    # time has been silent for 100 s of simulation: the upload must wait for it all the same,
    # because the client lives on the wall clock.
    items = file_plans(REPO / "missions" / "square.waypoints")[MISSION]
    conn = sim("--speedup", "100").connect()
    sparse_telemetry(conn)
    assert upload(conn, items, stop_after=3) is None
    time.sleep(1.0)
    ack = upload(conn, items, start=False)
    assert ack.type == mavutil.mavlink.MAV_MISSION_ACCEPTED, ack
    got, _ = download(conn)
    assert_same_items(got, items, "mission after a paused upload")
