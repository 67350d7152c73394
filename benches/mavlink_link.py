"""Link figures of the real binary over loopback, measured with pymavlink.

    .venv/bin/python benches/mavlink_link.py [--quick] [--bin target/release/svquad]

Prints: time from process start to the first HEARTBEAT; COMMAND_LONG -> COMMAND_ACK latency
(p50, p99, max) at speed-up 1; telemetry rates achieved against those requested with
SET_MESSAGE_INTERVAL (counted on simulation timestamps and on wall time). A benchmark, not a
test: it asserts nothing about speed; CI runs it with --quick only to see that it runs.
"""

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))

from pymavlink import mavutil  # noqa: E402

import conftest  # noqa: E402  (dialect generation, shared with the tests)


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(binary, *args):
    return subprocess.Popen(
        [binary, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )


def first_heartbeat_ms(binary, runs):
    """Process start to the first HEARTBEAT on a GCS link we listen on."""
    times = []
    for _ in range(runs):
        port = free_udp_port()
        listener = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", dialect="svquad")
        t0 = time.perf_counter()
        proc = start(
            binary, "--gcs", f"127.0.0.1:{port}", "--bind", "127.0.0.1:0", "--api", "off", "--tcp", "off"
        )
        try:
            msg = listener.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
            if msg is None:
                raise RuntimeError("no heartbeat within 5 s")
            times.append((time.perf_counter() - t0) * 1000)
        finally:
            proc.kill()
            proc.wait()
            listener.close()
    return times


def connect(binary, *extra):
    proc = start(binary, "--gcs", "off", "--api", "off", "--tcp", "off", "--udp", "127.0.0.1:0", *extra)
    port = None
    for line in proc.stdout:
        if line.startswith("svquad: listening udp"):
            port = int(line.strip().rsplit(":", 1)[1])
        if line.strip() == "svquad: ready":
            break
    conn = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=255, source_component=190, dialect="svquad"
    )
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    conn.mav.heartbeat_send(6, 8, 0, 0, 0)
    conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    return proc, conn


def ack_latency_ms(binary, n):
    """Round trips of a harmless command (GET_MESSAGE_INTERVAL for ATTITUDE)."""
    proc, conn = connect(binary)
    m = mavutil.mavlink
    out = []
    try:
        # Only acks matter here: silence the streams on this link.
        for mid in (0, 1, 2, 24, 30, 31, 32, 33, 36, 42, 74, 141, 147, 242, 245, 53100):
            conn.mav.command_long_send(1, 1, m.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mid, -1, 0, 0, 0, 0, 0)
        time.sleep(0.3)
        while conn.recv_match(blocking=False) is not None:
            pass
        for _ in range(n):
            t0 = time.perf_counter()
            conn.mav.command_long_send(1, 1, m.MAV_CMD_GET_MESSAGE_INTERVAL, 0, 30, 0, 0, 0, 0, 0, 0)
            while True:
                ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=2)
                if ack is None or ack.command == m.MAV_CMD_GET_MESSAGE_INTERVAL:
                    break
            if ack is not None:
                out.append((time.perf_counter() - t0) * 1000)
    finally:
        proc.kill()
        proc.wait()
    return out


def achieved_rates(binary, requested, seconds):
    proc, conn = connect(binary)
    m = mavutil.mavlink
    results = []
    try:
        for hz in requested:
            conn.mav.command_long_send(
                1, 1, m.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 30, 1e6 / hz, 0, 0, 0, 0, 0
            )
            time.sleep(0.2)
            while conn.recv_match(blocking=False) is not None:
                pass
            stamps = []
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                msg = conn.recv_match(type="ATTITUDE", blocking=True, timeout=0.5)
                if msg is not None:
                    stamps.append((msg.time_boot_ms / 1000, time.perf_counter()))
            if len(stamps) > 1:
                sim_span = stamps[-1][0] - stamps[0][0]
                wall_span = stamps[-1][1] - stamps[0][1]
                results.append((hz, (len(stamps) - 1) / sim_span, (len(stamps) - 1) / wall_span))
    finally:
        proc.kill()
        proc.wait()
    return results


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--bin", default=os.environ.get("SVQUAD_BIN", "target/release/svquad"))
    ap.add_argument("--quick", action="store_true", help="a few samples only (CI smoke run)")
    a = ap.parse_args()
    conftest.generate_dialect(tempfile.mkdtemp(prefix="svquad-bench-"))

    runs, n, secs = (3, 50, 1.0) if a.quick else (20, 2000, 5.0)
    hb = first_heartbeat_ms(a.bin, runs)
    print(
        f"first HEARTBEAT after process start: median {statistics.median(hb):.1f} ms, "
        f"max {max(hb):.1f} ms ({runs} starts)"
    )
    lat = sorted(ack_latency_ms(a.bin, n))
    p = lambda q: lat[min(len(lat) - 1, int(q * len(lat)))]  # noqa: E731
    print(
        f"COMMAND_LONG -> COMMAND_ACK at speed-up 1: p50 {p(0.5):.3f} ms, p99 {p(0.99):.3f} ms, "
        f"max {lat[-1]:.3f} ms ({len(lat)} of {n} answered)"
    )
    for hz, sim_hz, wall_hz in achieved_rates(a.bin, [10, 50, 100, 250], secs):
        print(f"ATTITUDE requested {hz:>5.0f} Hz: {sim_hz:7.1f} Hz of sim time, {wall_hz:7.1f} Hz of wall time")


if __name__ == "__main__":
    main()
