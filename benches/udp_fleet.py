"""A flying fleet over real UDP links at --speedup max: how fast the real binary runs N vehicles
in the air with every vehicle's telemetry on the wire.

    .venv/bin/python benches/udp_fleet.py [--count 100,1000] [--seconds 60] [--quick]

For each N it starts ``svquad --count N --gcs 127.0.0.1:PORT --api off --tcp off --web off
--speedup max --duration SECONDS`` (simulated seconds) with a ground station of its own on PORT.
The ground station sends each vehicle its heartbeat, MAV_CMD_COMPONENT_ARM_DISARM and
MAV_CMD_NAV_TAKEOFF (as QGroundControl's Takeoff action does), again every half second of wall
time until it sees the vehicle above 1 m in GLOBAL_POSITION_INT; it reads in bursts between
short sleeps, so that it does not take the cores it measures, and the kernel drops what it
leaves. It prints svquad's closing line (simulated time, wall time, speed-up, frames sent) and
how many vehicles it saw in the air; they take off within the first simulated seconds. Run it
as is and with RAYON_NUM_THREADS=1, for the fleet stepped on every core and on one.

A benchmark, not a test: it asserts nothing about speed; CI runs it with --quick only to see
that it runs.
"""

import argparse
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def fly_fleet(binary, count, seconds):
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 24)
    gcs.bind(("127.0.0.1", 0))
    gcs.setblocking(False)
    port = gcs.getsockname()[1]
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    mav.robust_parsing = True
    cmd = [
        str(binary), "--count", str(count), "--gcs", f"127.0.0.1:{port}", "--api", "off", "--tcp", "off",
        "--web", "off", "--speedup", "max", "--duration", str(seconds),
    ]
    state_home = Path(os.environ.get("TMPDIR", "/tmp")) / f"svquad-udp-fleet-{os.getpid()}"
    env = dict(os.environ, XDG_STATE_HOME=str(state_home))
    # Its start-up lines (one per vehicle and link) go to a file: a pipe nobody reads while the
    # fleet flies would fill and stop it.
    log = tempfile.TemporaryFile(mode="w+")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True, env=env)
    # Vehicle i sends its GCS link from 127.0.0.1:18570+i (PX4 SITL's ports): it is told there,
    # whether or not its heartbeat made it through the flood. Its system id is 1+i, past 254
    # starting again at 1 (svquad's rule for big fleets), so it is known by its port.
    addrs = {i: ("127.0.0.1", 18570 + i) for i in range(count)}
    sysid_of = {i: i % 254 + 1 for i in range(count)}
    vehicle_at = {port: i for i, (_, port) in addrs.items()}
    heartbeat = mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(mav)

    def commands(i):
        sysid = sysid_of[i]
        arm = mav.command_long_encode(sysid, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        takeoff = mav.command_long_encode(
            sysid, 1, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, math.nan, math.nan, math.nan, math.nan
        )
        return [heartbeat, arm.pack(mav), takeoff.pack(mav)]

    seen, flying = set(), set()
    told_at = 0.0
    try:
        while proc.poll() is None:
            now = time.monotonic()
            # Until a vehicle is seen in the air, it is told again every half second of wall
            # time (a command lost in a full socket buffer is sent again, as a GCS retries).
            if now - told_at > 0.5:
                told_at = now
                for i, addr in addrs.items():
                    if i not in flying:
                        for frame in commands(i):
                            try:
                                gcs.sendto(frame, addr)
                            except OSError:
                                pass
            # The ground station reads in bursts and sleeps between them: the kernel drops
            # what it does not read, and its Python does not take the cores it measures.
            for _ in range(400):
                try:
                    data, (_, port) = gcs.recvfrom(65536)
                except (socket.timeout, BlockingIOError):
                    break
                i = vehicle_at.get(port)
                if i is None:
                    continue
                seen.add(i)
                for msg in mav.parse_buffer(data) or []:
                    if msg.get_type() == "GLOBAL_POSITION_INT" and msg.relative_alt > 1000:
                        flying.add(i)
            time.sleep(0.02)
        log.seek(0)
        out = log.read()
    finally:
        log.close()
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        gcs.close()
        subprocess.run(["rm", "-rf", str(state_home)])
    closing = [line for line in out.splitlines() if line.startswith("svquad: simulated ")]
    if proc.returncode != 0 or not closing:
        sys.exit(f"svquad --count {count} failed (exit {proc.returncode}):\n{out[-2000:]}")
    return closing[-1], len(seen), len(flying)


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
        print(f"{n} vehicles over UDP ({threads} thread(s)): {closing}; {flying} of the {seen} heard from were seen in the air")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
