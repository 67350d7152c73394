"""A flying fleet over real UDP links at --speedup max: how fast the real binary runs N vehicles
in the air with every vehicle's telemetry on the wire.

    .venv/bin/python benches/udp_fleet.py [--count 100,1000] [--seconds 60] [--quick]

For each N it starts ``svquad --count N --gcs 127.0.0.1:PORT --api off --tcp off --web off
--speedup max --duration SECONDS`` (simulated seconds) with a ground station of its own on PORT: as
each vehicle's first HEARTBEAT arrives, the ground station answers with its own heartbeat and
sends it MAV_CMD_COMPONENT_ARM_DISARM and MAV_CMD_NAV_TAKEOFF, as QGroundControl's Takeoff
action does, then keeps reading every datagram (decoding one in 50 once all are commanded). It prints svquad's closing line (simulated time, wall time,
speed-up, frames sent) and how many vehicles were seen in the air (GLOBAL_POSITION_INT
relative_alt above 1 m) at the end. The vehicles wait on the ground for their commands, which
arrive within the first simulated seconds. Run it twice, as is and with RAYON_NUM_THREADS=1, for the
fleet stepped on every core and on one.

A benchmark, not a test: it asserts nothing about speed; CI runs it with --quick only to see
that it runs.
"""

import argparse
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def fly_fleet(binary, count, seconds):
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 24)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(0.2)
    port = gcs.getsockname()[1]
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    mav.robust_parsing = True
    cmd = [
        str(binary), "--count", str(count), "--gcs", f"127.0.0.1:{port}", "--api", "off", "--tcp", "off",
        "--web", "off", "--speedup", "max", "--duration", str(seconds),
    ]
    state_home = Path(os.environ.get("TMPDIR", "/tmp")) / f"svquad-udp-fleet-{os.getpid()}"
    env = dict(os.environ, XDG_STATE_HOME=str(state_home))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    told, altitude = set(), {}
    heartbeat = mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(mav)
    received = 0
    try:
        while proc.poll() is None:
            try:
                data, addr = gcs.recvfrom(65536)
            except socket.timeout:
                continue
            received += 1
            # Every datagram is read; once each vehicle has its commands, only one in 50 is
            # decoded, so that the ground station's Python does not take the cores it measures.
            if len(told) == count and received % 50:
                continue
            for msg in mav.parse_buffer(data) or []:
                sysid = msg.get_srcSystem()
                kind = msg.get_type()
                if kind == "HEARTBEAT" and sysid not in told:
                    told.add(sysid)
                    gcs.sendto(heartbeat, addr)
                    arm = mav.command_long_encode(sysid, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
                    takeoff = mav.command_long_encode(
                        sysid, 1, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, math.nan, math.nan, math.nan, math.nan
                    )
                    gcs.sendto(arm.pack(mav), addr)
                    gcs.sendto(takeoff.pack(mav), addr)
                elif kind == "GLOBAL_POSITION_INT":
                    altitude[sysid] = msg.relative_alt / 1000.0
        out = proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        gcs.close()
        subprocess.run(["rm", "-rf", str(state_home)])
    closing = [line for line in out.splitlines() if line.startswith("svquad: simulated ")]
    flying = sum(1 for a in altitude.values() if a > 1.0)
    return (closing[-1] if closing else out[-2000:]), len(told), flying


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", default="100,1000", help="fleet sizes, comma-separated")
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per fleet")
    ap.add_argument("--bin", default=os.environ.get("SVQUAD_BIN", REPO / "target" / "release" / "svquad"))
    ap.add_argument("--quick", action="store_true", help="a fleet of 10 for 5 s: only see that it runs")
    args = ap.parse_args()
    counts = [10] if args.quick else [int(c) for c in args.count.split(",")]
    seconds = 5.0 if args.quick else args.seconds
    threads = os.environ.get("RAYON_NUM_THREADS", "every core")
    for n in counts:
        closing, seen, flying = fly_fleet(args.bin, n, seconds)
        print(f"{n} vehicles over UDP ({threads} thread(s)): {closing}; {flying} of {seen} seen in the air at the end")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
