"""Many vehicles in one process (``--count``), bounded runs (``--duration``), telemetry pacing.

Each test drives the real binary over loopback with pymavlink.
"""

import re
import subprocess
import time

import pytest
from pymavlink import mavutil

from conftest import (
    GCS_COMPID,
    GCS_SYSID,
    binary_path,
    send_gcs_heartbeat,
    wait_msg,
)

NAN = float("nan")


def heartbeat_sysids(conn, wall_s):
    """The system ids of autopilot heartbeats seen within ``wall_s`` seconds."""
    seen = set()
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        send_gcs_heartbeat(conn)
        msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
        if msg is not None and msg.get_srcComponent() == 1 and msg.type != 6:
            seen.add(msg.get_srcSystem())
    return seen


def udpout(port):
    return mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}",
        source_system=GCS_SYSID,
        source_component=GCS_COMPID,
        dialect="svquad",
    )


@pytest.mark.timeout(60)
def test_vehicles_sharing_a_link_answer_only_what_is_addressed_to_them(sim):
    s = sim("--count", "3", "--shared-links")
    conn = s.connect()
    assert heartbeat_sysids(conn, 2.5) == {1, 2, 3}

    m = mavutil.mavlink
    conn.mav.command_long_send(2, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = wait_msg(conn, "COMMAND_ACK", lambda a: a.command == 400, src=(2, 1))
    assert ack.result == m.MAV_RESULT_ACCEPTED
    # Vehicle 2 is armed, 1 and 3 are not, and only vehicle 2 answered.
    for sysid, armed in [(2, True), (1, False), (3, False)]:
        hb = wait_msg(conn, "HEARTBEAT", src=(sysid, 1), timeout=5)
        assert bool(hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED) == armed, sysid
    others = [a for a in conn.svquad_acks if a.get_srcSystem() != 2 and a.command == 400]
    assert others == []


@pytest.mark.timeout(60)
def test_each_vehicle_of_a_fleet_has_its_own_links_and_system_id(sim):
    s = sim("--count", "2")
    assert len(s.udp_ports) == 2, s.udp_ports
    for index, port in enumerate(s.udp_ports):
        conn = udpout(port)
        try:
            assert heartbeat_sysids(conn, 2.0) == {index + 1}
        finally:
            conn.close()


# With no link at all nothing can ever arrive; the run must still go on to its duration.
@pytest.mark.timeout(60)
@pytest.mark.parametrize("links", [["--udp", "127.0.0.1:0"], []], ids=["one-link", "no-links"])
def test_a_bounded_run_stops_by_itself_and_reports_what_it_did(tmp_path, links):
    binary = binary_path()
    out = subprocess.run(
        [
            str(binary),
            "--gcs",
            "off",
            "--api",
            "off",
            "--tcp",
            "off",
            *links,
            "--state-dir",
            str(tmp_path),
            "--count",
            "5",
            "--speedup",
            "max",
            "--duration",
            "20",
        ],
        capture_output=True,
        text=True,
        timeout=50,
    )
    assert out.returncode == 0, out.stderr
    summary = [line for line in out.stdout.splitlines() if "simulated" in line]
    assert summary, out.stdout
    match = re.search(r"simulated ([\d.]+) s for (\d+) vehicle\(s\)", summary[0])
    assert match and float(match.group(1)) == pytest.approx(20.0, abs=0.01)
    assert int(match.group(2)) == 5


@pytest.mark.timeout(60)
def test_telemetry_rates_follow_simulation_time_at_any_speed_up(sim):
    # 10 s of simulation at 20x: ATTITUDE at 50 Hz and HEARTBEAT at 1 Hz of *simulation* time.
    s = sim("--speedup", "20")
    conn = s.connect()
    first = wait_msg(conn, "ATTITUDE")
    counts = {"ATTITUDE": 0, "HEARTBEAT": 0}
    last = first
    started = time.monotonic()
    while last.time_boot_ms - first.time_boot_ms < 10_000 and time.monotonic() - started < 20:
        msg = conn.recv_match(type=["ATTITUDE", "HEARTBEAT"], blocking=True, timeout=0.5)
        if msg is None or msg.get_srcSystem() != 1 or msg.get_srcComponent() != 1:
            continue
        if msg.get_type() == "HEARTBEAT" and msg.type == 6:
            continue
        counts[msg.get_type()] += 1
        if msg.get_type() == "ATTITUDE":
            last = msg
    wall = time.monotonic() - started
    assert counts["ATTITUDE"] == pytest.approx(500, rel=0.05)
    assert counts["HEARTBEAT"] == pytest.approx(10, abs=1)
    assert wall < 10.0 / 20 * 3, f"10 s of simulation took {wall:.2f} s of wall time at 20x"


def consecutive_free_udp_ports(n):
    """A base port with ``n`` free consecutive UDP ports on 127.0.0.1, held open until used."""
    import socket

    for _ in range(50):
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", 0))
        base = probe.getsockname()[1]
        probe.close()
        if base + n > 65535:
            continue
        held = []
        try:
            for p in range(base, base + n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                s.bind(("127.0.0.1", p))
                held.append(s)
        except OSError:
            continue
        finally:
            for s in held:
                s.close()
        if len(held) == n:
            return base
    raise AssertionError(f"no {n} consecutive free UDP ports")


@pytest.mark.timeout(60)
def test_a_fleet_shows_on_one_ground_station_port_and_each_vehicle_on_its_own_api_port(sim):
    """As PX4 SITL's instances: every vehicle's GCS link goes to one port (14550 by default),
    so one listener there sees the whole fleet; vehicle N's API link goes to its own port
    (14540+N by default), where only it is heard and only it answers."""
    gcs = consecutive_free_udp_ports(1)
    api = consecutive_free_udp_ports(3)
    vehicle = sim(
        "--count",
        "3",
        "--gcs",
        f"127.0.0.1:{gcs}",
        "--api",
        f"127.0.0.1:{api}",
        "--bind",
        "127.0.0.1:0",
    )
    listener = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{gcs}",
        source_system=GCS_SYSID,
        source_component=GCS_COMPID,
        dialect="svquad",
    )
    try:
        assert heartbeat_sysids(listener, 3.0) == {1, 2, 3}
    finally:
        listener.close()
    m = mavutil.mavlink
    for n in range(3):
        conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{api + n}",
            source_system=GCS_SYSID,
            source_component=GCS_COMPID,
            dialect="svquad",
        )
        try:
            assert heartbeat_sysids(conn, 2.0) == {n + 1}, f"API port {api + n}"
            # Addressed to "any system" (0), only the vehicle on this link answers.
            conn.mav.command_long_send(0, 0, m.MAV_CMD_REQUEST_MESSAGE, 0, 242, 0, 0, 0, 0, 0, 0)
            ack = wait_msg(
                conn, "COMMAND_ACK", lambda a: a.command == m.MAV_CMD_REQUEST_MESSAGE, src=None
            )
            assert ack.get_srcSystem() == n + 1
        finally:
            conn.close()
    assert vehicle.proc.poll() is None
