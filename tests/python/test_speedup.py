"""A mission flown over pymavlink at 100x real time (issue 6): the clients stay connected and
every item is reached in order, with simulation-time telemetry; and an upload waits for a
client that pauses in wall time.
"""

import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from conftest import arm, get_home, ground_distance_m, set_mode, wait_msg
from test_missions import (
    MISSION,
    assert_same_items,
    disarmed_after,
    download,
    expected_reached,
    file_plans,
    quiet_telemetry,
    upload,
    watch,
)

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(120)
def test_a_mission_flies_to_completion_at_100x_real_time(sim, dialect):
    m = dialect
    items = file_plans(REPO / "missions" / "square.waypoints")[MISSION]
    conn = sim("--speedup", "100").connect()
    quiet_telemetry(conn)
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
    quiet_telemetry(conn)
    assert upload(conn, items, stop_after=3) is None
    time.sleep(1.0)
    ack = upload(conn, items, start=False)
    assert ack.type == mavutil.mavlink.MAV_MISSION_ACCEPTED, ack
    got, _ = download(conn)
    assert_same_items(got, items, "mission after a paused upload")
