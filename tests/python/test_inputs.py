"""Virtual-joystick input (MANUAL_CONTROL) and legacy stream requests (REQUEST_DATA_STREAM),
against the real binary over loopback.
"""

import threading
import time

import pytest
from pymavlink import mavutil

from conftest import arm_and_takeoff, collect, set_mode, wait_msg

SPEEDUP = "5"


class Sticks:
    """Sends MANUAL_CONTROL at 25 Hz of wall time from a thread while in use."""

    def __init__(self, conn, x=0, y=0, z=500, r=0):
        self.conn = conn
        self.values = [x, y, z, r]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            x, y, z, r = self.values
            self.conn.mav.manual_control_send(1, x, y, z, r, 0)
            time.sleep(0.04)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


@pytest.mark.timeout(90)
def test_posctl_pitch_stick_flies_forward_and_centred_sticks_hold(sim):
    conn = sim("--speedup", SPEEDUP).connect()
    arm_and_takeoff(conn, 10.0)
    set_mode(conn, "POSCTL")
    start = wait_msg(conn, "LOCAL_POSITION_NED")
    with Sticks(conn, x=500) as sticks:
        # Heading north: half forward stick flies north at about half of MPC_XY_VEL_MAX.
        fast = wait_msg(conn, "LOCAL_POSITION_NED", lambda p: p.vx > 4.0, timeout=20)
        assert abs(fast.vy) < 0.5
        assert fast.x > start.x
        sticks.values = [0, 0, 500, 0]
        stopped = wait_msg(
            conn, "LOCAL_POSITION_NED", lambda p: abs(p.vx) < 0.1 and abs(p.vy) < 0.1, timeout=30, hold_s=2.0
        )
        window = collect(conn, "LOCAL_POSITION_NED", 3.0)
    drift = max(abs(p.x - stopped.x) + abs(p.y - stopped.y) for p in window)
    assert drift < 0.3, f"the vehicle should hold where it stopped, drifted {drift:.2f} m"
    assert abs(stopped.z + 10.0) < 0.5, "altitude held with the throttle centred"


@pytest.mark.timeout(90)
def test_altctl_throttle_climbs_and_roll_stick_tilts(sim):
    conn = sim("--speedup", SPEEDUP).connect()
    arm_and_takeoff(conn, 10.0)
    set_mode(conn, "ALTCTL")
    with Sticks(conn, z=1000):
        wait_msg(conn, "LOCAL_POSITION_NED", lambda p: -p.vz > 2.0, timeout=20)
        wait_msg(conn, "LOCAL_POSITION_NED", lambda p: p.z < -15.0, timeout=20)
    with Sticks(conn, y=500):
        att = wait_msg(conn, "ATTITUDE", lambda a: a.roll > 0.25, timeout=10)
        assert abs(att.pitch) < 0.05


@pytest.mark.timeout(60)
def test_stick_modes_need_stick_input_to_arm(sim):
    conn = sim().connect()
    m = mavutil.mavlink
    set_mode(conn, "STABILIZED", check=False)
    conn.mav.command_long_send(1, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = wait_msg(conn, "COMMAND_ACK", lambda a: a.command == 400)
    assert ack.result == m.MAV_RESULT_DENIED
    text = wait_msg(conn, "STATUSTEXT", lambda t: "manual control" in t.text)
    assert "STABILIZED" in text.text
    with Sticks(conn, z=0):
        time.sleep(0.3)
        conn.mav.command_long_send(1, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = wait_msg(conn, "COMMAND_ACK", lambda a: a.command == 400)
        assert ack.result == m.MAV_RESULT_ACCEPTED


@pytest.mark.timeout(60)
def test_request_data_stream_sets_the_rate_of_a_group_on_its_link(sim):
    conn = sim().connect()
    m = mavutil.mavlink
    conn.mav.request_data_stream_send(1, 1, m.MAV_DATA_STREAM_EXTRA1, 4, 1)
    time.sleep(0.3)
    window = collect(conn, "ATTITUDE", 5.0)
    rate = (len(window) - 1) / ((window[-1].time_boot_ms - window[0].time_boot_ms) / 1000)
    assert rate == pytest.approx(4.0, rel=0.1)
    conn.mav.request_data_stream_send(1, 1, m.MAV_DATA_STREAM_EXTRA1, 4, 0)
    time.sleep(0.3)
    while conn.recv_match(type="ATTITUDE", blocking=False) is not None:
        pass
    assert conn.recv_match(type="ATTITUDE", blocking=True, timeout=1.5) is None
    # Other streams are untouched.
    wait_msg(conn, "LOCAL_POSITION_NED", timeout=2)
