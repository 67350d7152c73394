"""What the live view costs and how fast it draws, with the real binary and headless Chromium.

    .venv/bin/python benches/web_view.py [--quick] [--bin target/release/svquad]

Prints:

* the simulation's speed at ``--speedup max`` with a vehicle flying an orbit, over the same wall
  time without a page and with the page open in headless Chromium (it asks for 60 snapshots a
  second), and the cost of the page as the fraction of speed lost;
* the frames per second the fleet view draws in headless Chromium (WebGL in SwiftShader, on the
  CPU) with 100 and 1,000 vehicles in the air at 1x (a ground station, ``fleet_gcs.py``, takes
  each off on its GCS link first), read from the page's own counter.

A benchmark, not a test: it asserts nothing about speed; CI runs it with --quick only to see
that it runs.
"""

import argparse
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))

from playwright.sync_api import sync_playwright  # noqa: E402
from pymavlink import mavutil  # noqa: E402

import conftest  # noqa: E402  (dialect generation, shared with the tests)
from fleet_gcs import FleetGcs  # noqa: E402
from test_web_view import launch  # noqa: E402

STATS = re.compile(r"simulated ([\d.]+) s for (\d+) vehicle\(s\) in ([\d.]+) s wall")
VIEW = re.compile(r"^svquad: view at (http://\S+/)")


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Svquad:
    """The binary with a UDP server link and the view on free ports."""

    def __init__(self, binary, state_dir, *args, udp=True, gcs="off"):
        self.udp = free_udp_port()
        links = ["--udp", f"127.0.0.1:{self.udp}"] if udp else []
        self.log = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen(
            [binary, "--gcs", gcs, "--api", "off", "--tcp", "off", *links,
             "--web", "127.0.0.1:0", "--state-dir", state_dir, "--log-dir", "off", *args],
            stdout=subprocess.PIPE,
            stderr=self.log,
            text=True,
        )
        self.url = None
        for line in self.proc.stdout:
            m = VIEW.match(line)
            if m:
                self.url = m.group(1)
            if line.strip() == "svquad: ready":
                break
        if self.url is None:
            self.log.seek(0)
            raise RuntimeError(f"svquad did not print its view address: {self.log.read()}")

    def stop(self):
        """Stops it and returns (simulated s, wall s) from its closing line."""
        self.proc.terminate()
        out = self.proc.stdout.read()
        self.proc.wait(timeout=10)
        m = STATS.search(out)
        if not m:
            raise RuntimeError(f"no closing line in: {out!r}")
        return float(m.group(1)), float(m.group(3))


def fly_an_orbit(port):
    """Arms, takes off and orbits (radius 10 m, 5 m/s), then leaves the link."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                      source_component=190, dialect="svquad")
    deadline = time.monotonic() + 10
    while conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2) is None:
        conn.mav.heartbeat_send(6, 8, 0, 0, 0)
        if time.monotonic() > deadline:
            raise RuntimeError("no heartbeat")
    mav = conn.mav
    cmd = mavutil.mavlink
    mav.command_long_send(1, 1, cmd.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    mav.command_long_send(1, 1, cmd.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, float("nan"), float("nan"),
                          float("nan"), 498.0)
    time.sleep(0.05)
    mav.command_long_send(1, 1, cmd.MAV_CMD_DO_ORBIT, 0, 10.0, 5.0, float("nan"), float("nan"),
                          float("nan"), float("nan"), float("nan"))
    conn.close()


def page_cost(binary, seconds, browser):
    """Speed-up at --speedup max over `seconds` of wall time, without and with a page."""
    results = {}
    for with_page in (False, True):
        with tempfile.TemporaryDirectory() as state:
            sv = Svquad(binary, state, "--speedup", "max")
            fly_an_orbit(sv.udp)
            page = None
            if with_page:
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.goto(sv.url)
                page.wait_for_function("() => window.svquad && window.svquad.state !== null")
            time.sleep(seconds)
            fps = page.evaluate("window.svquad.fps") if page else None
            snapshots = page.evaluate("window.svquad.snapshots") if page else None
            sim_s, wall_s = sv.stop()
            if page:
                page.close()
            results[with_page] = (sim_s / wall_s, fps, snapshots)
    return results


def fleet_fps(binary, count, seconds, browser):
    """The fleet view's frame rate with `count` vehicles in the air, each taken off by a ground
    station on its GCS link, and how many of them were in the air."""
    gcs = FleetGcs(count)
    with tempfile.TemporaryDirectory() as state:
        sv = Svquad(binary, state, "--count", str(count), udp=False, gcs=f"127.0.0.1:{gcs.port}")
        try:
            deadline = time.monotonic() + 120
            while len(gcs.flying) < count and time.monotonic() < deadline:
                gcs.tell()
                for _ in range(25):
                    gcs.listen()
                    time.sleep(0.02)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(sv.url)
            page.wait_for_function(
                f"() => window.svquad && window.svquad.state !== null && "
                f"window.svquad.vehicles === {count}",
                timeout=60000,
            )
            time.sleep(2)
            samples = []
            for _ in range(int(seconds)):
                time.sleep(1)
                samples.append(page.evaluate("window.svquad.fps"))
            snaps0 = page.evaluate("window.svquad.snapshots")
            time.sleep(1)
            snaps_per_s = page.evaluate("window.svquad.snapshots") - snaps0
            page.close()
            return sum(samples) / len(samples), snaps_per_s, len(gcs.flying)
        finally:
            sv.stop()
            gcs.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default=str(conftest.binary_path()))
    ap.add_argument("--quick", action="store_true", help="short runs (CI smoke)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        conftest.generate_dialect(Path(d))
        # Long enough that loading the page (its scripts, the shaders) is a small part of it.
        seconds = 2 if args.quick else 20
        with sync_playwright() as p:
            browser = launch(p)
            cost = page_cost(args.bin, seconds, browser)
            without, with_page = cost[False][0], cost[True][0]
            print(f"orbiting vehicle at --speedup max, {seconds} s of wall time each:")
            print(f"  without a page: speed-up {without:,.0f}")
            print(f"  with the page open: speed-up {with_page:,.0f} "
                  f"(page at {cost[True][1]:.1f} fps, {cost[True][2]} snapshots taken)")
            print(f"  cost of the open page: {100 * (1 - with_page / without):.1f} % of the speed")
            for count in (100,) if args.quick else (100, 1000):
                fps, snaps, flying = fleet_fps(args.bin, count, seconds, browser)
                print(f"fleet view, {count} vehicles ({flying} in the air): {fps:.1f} frames/s "
                      f"drawn, {snaps} snapshots/s received")
            browser.close()


if __name__ == "__main__":
    main()
