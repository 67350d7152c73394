"""Helpers for the suites that fly the vehicle from an asyncio client (MAVSDK native and gRPC).

Everything here stays on the loopback interface; waits are bounded in wall time, as the clients
time everything in wall time.
"""

import asyncio
import math
import time

from client_support import free_port, isolation_args

EARTH_RADIUS_M = 6_371_000.0


def start_vehicle(sim, tmp_path, *extra):
    """A simulator whose API link sends to a free port; returns (sim, api_port)."""
    api_port = free_port("udp")
    vehicle = sim("--api", f"127.0.0.1:{api_port}", *isolation_args(tmp_path), *extra)
    return vehicle, api_port


def run(coro, timeout):
    """Runs a test coroutine to completion, bounded in wall time."""
    asyncio.run(asyncio.wait_for(coro, timeout))


async def wait_for(getter, cond, timeout, what, hold_s=0.0, poll_s=0.05):
    """Polls ``await getter()`` until ``cond`` holds (for ``hold_s`` wall seconds)."""
    deadline = time.monotonic() + timeout
    held_since = None
    last = None
    while True:
        last = await getter()
        if cond(last):
            held_since = held_since if held_since is not None else time.monotonic()
            if time.monotonic() - held_since >= hold_s:
                return last
        else:
            held_since = None
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} not reached within {timeout} s; last value: {last}")
        await asyncio.sleep(poll_s)


async def next_matching(generator, cond, timeout, what):
    """The next item of an async generator satisfying ``cond``."""
    deadline = time.monotonic() + timeout
    last = None
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise AssertionError(f"no {what} within {timeout} s; last: {last}")
        try:
            last = await asyncio.wait_for(generator.__anext__(), remaining)
        except asyncio.TimeoutError:
            continue
        if cond(last):
            return last


def offset_deg(lat_deg, lon_deg, north_m, east_m):
    """The point ``north_m``/``east_m`` away (flat earth, fine below 1 km)."""
    dlat = math.degrees(north_m / EARTH_RADIUS_M)
    dlon = math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(lat_deg))))
    return lat_deg + dlat, lon_deg + dlon


def distance_m(a_lat, a_lon, b_lat, b_lon):
    """Horizontal distance between two points [m] (flat earth)."""
    north = math.radians(b_lat - a_lat) * EARTH_RADIUS_M
    east = math.radians(b_lon - a_lon) * EARTH_RADIUS_M * math.cos(math.radians(a_lat))
    return math.hypot(north, east)
