"""``--tlog FILE``: every message in and out, in the standard telemetry-log format.

A tlog is a sequence of records, each an 8-byte big-endian timestamp in microseconds followed
by one MAVLink frame exactly as it went over the wire (what MAVProxy and QGroundControl write).
The test records a short session, checks the framing itself, then reads the file back with
pymavlink's own ``mavlogdump.py`` (run as a separate process from the venv, with the svquad
dialect importable so that the plate messages decode) and checks what it counts.
"""

import json
import os
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from client_support import isolate_home, isolation_args, supports_flag
from conftest import NAN, assert_result, collect, command_long, request_message


@pytest.fixture(autouse=True)
def _isolated_home(monkeypatch, tmp_path):
    """Nothing this suite starts writes to the real home directory."""
    return isolate_home(monkeypatch, tmp_path)


SPEEDUP = 2.0

# Runs the real mavlogdump.py with the generated svquad module importable as
# pymavlink.dialects.v20.svquad (the same route conftest.generate_dialect uses in-process).
BOOTSTRAP = """
import runpy, sys
import pymavlink.dialects.v20 as v20
v20.__path__.append(sys.argv[1])
script = sys.argv[2]
sys.argv = [script] + sys.argv[3:]
runpy.run_path(script, run_name="__main__")
"""


def mavlogdump_script():
    script = Path(sys.executable).parent / "mavlogdump.py"
    if not script.exists():
        pytest.fail(f"{script} missing: pymavlink installs it with the test requirements")
    return script


def read_records(path):
    """[(timestamp_us, frame bytes)] of a tlog; fails on any framing error."""
    data = path.read_bytes()
    records = []
    i = 0
    while i < len(data):
        assert len(data) - i >= 8 + 8, f"truncated record at byte {i}"
        stamp = int.from_bytes(data[i : i + 8], "big")
        i += 8
        magic = data[i]
        if magic == 0xFD:  # MAVLink 2: 10-byte header, payload, CRC, optional signature
            length = 12 + data[i + 1] + (13 if data[i + 2] & 0x01 else 0)
        elif magic == 0xFE:  # MAVLink 1
            length = 8 + data[i + 1]
        else:
            raise AssertionError(f"byte {i}: {magic:#04x} is no MAVLink frame start")
        frame = data[i : i + length]
        assert len(frame) == length, f"truncated frame at byte {i}"
        records.append((stamp, frame))
        i += length
    return records


def mavlogdump(dialect, path):
    """Every message mavlogdump.py prints for ``path`` (JSON format, with sources)."""
    module_dir = Path(dialect.__file__).parent
    cmd = [
        sys.executable,
        "-c",
        BOOTSTRAP,
        str(module_dir),
        str(mavlogdump_script()),
        "--dialect",
        "svquad",
        "--format",
        "json",
        "--show-source",
        str(path),
    ]
    env = {**os.environ, "MAVLINK20": "1", "PYTHONDONTWRITEBYTECODE": "1"}
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env, check=False)
    assert out.returncode == 0, f"mavlogdump.py failed ({out.returncode}):\n{out.stderr[-3000:]}"
    messages = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    assert messages, (
        f"mavlogdump.py printed no message:\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}"
    )
    return messages


@pytest.mark.timeout(90)
def test_tlog_records_both_directions_and_mavlogdump_reads_it_back(sim, dialect, tmp_path):
    m = dialect
    assert supports_flag("--tlog"), "svquad has no --tlog flag yet (issue 5, lead engineer)"
    tlog = tmp_path / "session.tlog"
    wall_start = time.time()
    vehicle = sim("--tlog", str(tlog), "--speedup", str(SPEEDUP), *isolation_args(tmp_path))
    conn = vehicle.connect()

    # One command we can find again in the log, and one request with its reply.
    ack = command_long(conn, m.MAV_CMD_DO_SET_PLATES, 0.08, NAN, m.PLATE_MODE_MANUAL)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    ack, version = request_message(conn, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    collect(conn, "ATTITUDE", 4.0)  # a few seconds of simulation time
    vehicle.stop()  # SIGTERM: the log must be complete and flushed
    wall_end = time.time()

    records = read_records(tlog)
    stamps = [s for s, _ in records]
    assert stamps == sorted(stamps), "timestamps go backwards"
    assert stamps[0] > 0
    if stamps[0] > 1e15:  # Unix-epoch microseconds, as MAVProxy writes them
        assert wall_start - 5 <= stamps[0] / 1e6 <= wall_end + 5
    for stamp, frame in records:  # every frame decodes with a valid CRC
        parser = dialect.MAVLink(None)
        parsed = parser.parse_buffer(frame)
        assert parsed and len(parsed) == 1 and parsed[0].get_type() != "BAD_DATA", (
            stamp,
            frame.hex(),
        )

    messages = mavlogdump(dialect, tlog)
    assert len(messages) == len(records), "mavlogdump.py and the raw framing disagree"
    counts = Counter(
        (msg["meta"]["type"], msg["meta"]["srcSystem"], msg["meta"]["srcComponent"])
        for msg in messages
    )
    by_source = Counter((msg["meta"]["srcSystem"], msg["meta"]["srcComponent"]) for msg in messages)
    assert by_source[(1, 1)] > 0 and by_source[(255, 190)] > 0, f"both directions: {by_source}"
    assert counts[("BAD_DATA", 0, 0)] == 0

    # HEARTBEATs out: one per simulated second.
    vehicle_times = [
        msg["data"]["time_boot_ms"] / 1e3
        for msg in messages
        if msg["meta"]["srcSystem"] == 1 and "time_boot_ms" in msg["data"]
    ]
    sim_span = max(vehicle_times) - min(vehicle_times)
    heartbeats_out = counts[("HEARTBEAT", 1, 1)]
    assert abs(heartbeats_out - sim_span) <= 2, (heartbeats_out, sim_span)
    assert counts[("HEARTBEAT", 255, 190)] >= 1, "the GCS heartbeats coming in are logged"

    # The command sent and its ACK, each exactly once.
    commands = [
        msg
        for msg in messages
        if msg["meta"]["type"] == "COMMAND_LONG" and msg["data"]["command"] == 46100
    ]
    assert len(commands) == 1 and commands[0]["meta"]["srcSystem"] == 255, commands
    assert commands[0]["data"]["param1"] == pytest.approx(0.08)
    acks = [
        msg
        for msg in messages
        if msg["meta"]["type"] == "COMMAND_ACK" and msg["data"]["command"] == 46100
    ]
    assert len(acks) == 1 and acks[0]["meta"]["srcSystem"] == 1, acks
    assert acks[0]["data"]["result"] == m.MAV_RESULT_ACCEPTED
    assert counts[("AUTOPILOT_VERSION", 1, 1)] >= 1
    assert any(
        msg["meta"]["type"] == "AUTOPILOT_VERSION"
        and msg["data"]["flight_sw_version"] == version.flight_sw_version
        for msg in messages
    )

    # The svquad dialect decodes: PLATE_STATUS at about 10 Hz of simulation time.
    plates = counts[("PLATE_STATUS", 1, 1)]
    assert plates == pytest.approx(10 * sim_span, rel=0.25), (plates, sim_span)
    assert any(
        msg["meta"]["type"] == "PLATE_STATUS" and abs(msg["data"]["ep1_setpoint"] - 0.08) < 1e-4
        for msg in messages
    )
