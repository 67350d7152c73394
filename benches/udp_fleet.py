"""A flying fleet over real UDP links at --speedup max: how fast the real binary runs N vehicles
in the air with every vehicle's telemetry on the wire.

    .venv/bin/python benches/udp_fleet.py [--count 100,1000] [--seconds 60] [--quick]

For each N it starts ``svquad --count N --gcs 127.0.0.1:PORT --api off --tcp off --web off
--speedup max --duration SECONDS`` (simulated seconds) with a ground station of its own on PORT
(``fleet_gcs.py``), which sends each vehicle its heartbeat, MAV_CMD_COMPONENT_ARM_DISARM and
MAV_CMD_NAV_TAKEOFF, again every half second of wall time until it sees the vehicle above 1 m
in GLOBAL_POSITION_INT. It prints svquad's closing line (simulated time, wall time, speed-up,
frames sent) and how many vehicles it saw in the air; they take off within the first simulated
seconds. Run it as is and with RAYON_NUM_THREADS=1, for the fleet stepped on every core and on
one.

A benchmark, not a test: it asserts nothing about speed; CI runs it with --quick only to see
that it runs.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fleet_gcs import FleetGcs

REPO = Path(__file__).resolve().parents[1]


def fly_fleet(binary, count, seconds):
    gcs = FleetGcs(count)
    cmd = [
        str(binary), "--count", str(count), "--gcs", f"127.0.0.1:{gcs.port}", "--api", "off",
        "--tcp", "off", "--web", "off", "--speedup", "max", "--duration", str(seconds),
    ]
    state_home = Path(os.environ.get("TMPDIR", "/tmp")) / f"svquad-udp-fleet-{os.getpid()}"
    env = dict(os.environ, XDG_STATE_HOME=str(state_home))
    # Its start-up lines (one per vehicle and link) go to a file: a pipe nobody reads while the
    # fleet flies would fill and stop it.
    log = tempfile.TemporaryFile(mode="w+")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True, env=env)
    told_at = 0.0
    try:
        while proc.poll() is None:
            now = time.monotonic()
            if now - told_at > 0.5:
                told_at = now
                gcs.tell()
            gcs.listen()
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
    return closing[-1], len(gcs.seen), len(gcs.flying)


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
