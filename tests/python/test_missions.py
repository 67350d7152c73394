"""The mission protocol and mission flights, through pymavlink.

Expectations come from /work/shared/spec/mavlink-interface.md (Missions), the research notes on
MAVSDK, QGroundControl and MAVProxy, and issue 4: every file in ``missions/`` uploads (mission,
fence and rally plans) and downloads unchanged, loads at start with ``--mission``, and flies to
completion with MISSION_ITEM_REACHED in order and the vehicle within the acceptance radius at
each waypoint; plate actions show in PLATE_STATUS at their items; bad uploads get the MISSION_ACK
code that names the problem, a stalled partner is retried then cancelled, and an upload that
fails or is cut off leaves the previous mission flying; a mission uploaded in flight replaces
the one being flown.

The files are parsed here independently of the simulator: WPL with pymavlink's ``mavwp`` (the
home line 0 is not an item, DO_JUMP targets shift down by one), ``.plan`` with ``json`` (the
planned home is not an item, DO_JUMP's doJumpId becomes an item index). Flights run at
``--speedup`` SVQUAD_MISSION_SPEEDUP (default 10); durations are simulation time.
"""

import json
import math
import os
import struct
import subprocess
import time
from collections import namedtuple

import pytest
from pymavlink import mavutil, mavwp

from client_support import send_plan_item
from conftest import (
    DIALECT_NAME,
    REPO,
    arm,
    arm_and_takeoff,
    assert_result,
    binary_path,
    command_int,
    command_long,
    drain,
    get_home,
    ground_distance_m,
    is_armed,
    is_from_vehicle,
    offset_latlon_e7,
    px4_custom_mode,
    set_mode,
    sim_now_s,
    wait_msg,
)

SPEEDUP = os.environ.get("SVQUAD_MISSION_SPEEDUP", "10")
FLIGHT = ("--speedup", SPEEDUP)
MISSIONS = REPO / "missions"
MISSION_FILES = sorted(p for p in MISSIONS.iterdir() if p.suffix in (".plan", ".waypoints"))

MISSION, FENCE, RALLY = 0, 1, 2
NAV_ACC_RAD = 2.0  # params/default.params
ALT_ACCEPT = 0.8  # PX4's NAV_MC_ALT_RAD, the vehicle's vertical acceptance
POSITION_MARGIN = 0.6  # the last GLOBAL_POSITION_INT before a MISSION_ITEM_REACHED is <= 1/30 s old
UPLOAD_RETRIES = 10  # src/mavlink/mission.rs: MAX_RETRIES

CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TIME = 16, 17, 19
CMD_RTL, CMD_LAND, CMD_TAKEOFF = 20, 21, 22
CMD_DO_JUMP, CMD_CHANGE_SPEED, CMD_SET_PLATES = 177, 178, 46100

Item = namedtuple(
    "Item", "command frame p1 p2 p3 p4 x y z current autocontinue", defaults=(0, 1)
)

GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}
LOCAL_FRAMES = {1, 4, 7, 8, 9, 12, 20, 21}


def encode_xy(frame, v):
    """x or y as MISSION_ITEM_INT carries it: degE7, metres x 1e4, or as is."""
    if frame in GLOBAL_FRAMES:
        return round(v * 1e7)
    if frame in LOCAL_FRAMES:
        return round(v * 1e4)
    return round(v)


def f32_bits(v):
    return struct.unpack("<I", struct.pack("<f", float(v)))[0]


def key(item):
    """An item with its floats as float32 bit patterns, so NaN compares equal to NaN."""
    return (
        int(item.command),
        int(item.frame),
        *(f32_bits(p) for p in (item.p1, item.p2, item.p3, item.p4)),
        int(item.x),
        int(item.y),
        f32_bits(item.z),
        int(item.current),
        int(item.autocontinue),
    )


def wpl_plans(path):
    """A QGC WPL 110 file's mission items, read with pymavlink's mavwp."""
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    items = []
    for i in range(1, loader.count()):  # line 0 is the planned home
        w = loader.wp(i)
        p1 = w.param1 - 1 if w.command == CMD_DO_JUMP else w.param1
        items.append(
            Item(
                w.command,
                w.frame,
                p1,
                w.param2,
                w.param3,
                w.param4,
                encode_xy(w.frame, w.x),
                encode_xy(w.frame, w.y),
                w.z,
                w.current,
                w.autocontinue,
            )
        )
    return {MISSION: items, FENCE: [], RALLY: []}


def plan_plans(path):
    """A QGC .plan's mission, fence and rally items, as QGroundControl uploads them to PX4."""
    doc = json.loads(path.read_text())
    raw = doc["mission"]["items"]
    jump_ids = [it.get("doJumpId", i + 1) for i, it in enumerate(raw)]
    nan = float("nan")
    mission = []
    for it in raw:
        p = [nan if v is None else float(v) for v in it["params"]]
        if it["command"] == CMD_DO_JUMP:
            p[0] = float(jump_ids.index(int(p[0])))
        x = 0.0 if math.isnan(p[4]) else p[4]
        y = 0.0 if math.isnan(p[5]) else p[5]
        mission.append(
            Item(
                it["command"],
                it["frame"],
                *p[:4],
                encode_xy(it["frame"], x),
                encode_xy(it["frame"], y),
                p[6],
                0,
                int(it["autoContinue"]),
            )
        )
    fence = []
    geofence = doc.get("geoFence", {})
    for poly in geofence.get("polygons", []):
        command = 5001 if poly["inclusion"] else 5002
        n = len(poly["polygon"])
        for lat, lon in poly["polygon"]:
            fence.append(Item(command, 0, n, 0, 0, 0, encode_xy(0, lat), encode_xy(0, lon), 0))
    for c in geofence.get("circles", []):
        command = 5003 if c["inclusion"] else 5004
        lat, lon = c["circle"]["center"]
        r = c["circle"]["radius"]
        fence.append(Item(command, 0, r, 0, 0, 0, encode_xy(0, lat), encode_xy(0, lon), 0))
    rally = [
        Item(5100, 3, 0, 0, 0, 0, encode_xy(3, lat), encode_xy(3, lon), alt)
        for lat, lon, alt in doc.get("rallyPoints", {}).get("points", [])
    ]
    return {MISSION: mission, FENCE: fence, RALLY: rally}


def file_plans(path):
    return wpl_plans(path) if path.suffix == ".waypoints" else plan_plans(path)


def item_of(msg):
    return Item(
        msg.command,
        msg.frame,
        msg.param1,
        msg.param2,
        msg.param3,
        msg.param4,
        msg.x,
        msg.y,
        msg.z,
        msg.current,
        msg.autocontinue,
    )


def send_count(conn, n, mission_type=MISSION):
    conn.mav.mission_count_send(1, 1, n, mission_type=mission_type)


def me(conn):
    """The (system, component) a connection sends as."""
    return conn.mav.srcSystem, conn.mav.srcComponent


def for_me(conn, msg):
    """True when a vehicle message is addressed to this connection's system (links send every
    reply to every peer, so others' replies arrive too)."""
    return msg.target_system == me(conn)[0]


def wait_mission_ack(conn, mission_type=MISSION, timeout=10.0):
    return wait_msg(
        conn,
        "MISSION_ACK",
        lambda a: a.mission_type == mission_type and for_me(conn, a),
        timeout=timeout,
    )


def upload(conn, items, mission_type=MISSION, stop_after=None, timeout=15.0, start=True):
    """Uploads ``items`` answering each MISSION_REQUEST_INT; returns the final MISSION_ACK.

    With ``stop_after`` the uploader goes silent after sending that many items and the
    function returns None (an upload cut off halfway). With ``start=False`` no MISSION_COUNT
    is sent: the requests of an upload already under way are answered (to resume one).
    """
    if start:
        send_count(conn, len(items), mission_type)
    deadline = time.monotonic() + timeout
    sent = set()
    while time.monotonic() < deadline:
        msg = conn.recv_match(
            type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
            blocking=True,
            timeout=0.5,
        )
        if msg is None or not is_from_vehicle(msg) or not for_me(conn, msg):
            continue
        kind = msg.get_type()
        assert kind != "MISSION_REQUEST", "the vehicle must ask for MISSION_ITEM_INT"
        if kind == "MISSION_ACK":
            if msg.mission_type == mission_type:
                return msg
            continue
        # Addressed to the uploader (MAVProxy answers nothing else), for the right plan.
        assert (msg.target_system, msg.target_component) == me(conn), msg
        assert msg.mission_type == mission_type, msg
        if stop_after is not None and len(sent) >= stop_after and msg.seq not in sent:
            return None
        send_plan_item(conn, items[msg.seq], msg.seq, mission_type)
        sent.add(msg.seq)
    raise AssertionError(f"upload of {len(items)} items did not finish within {timeout} s")


def download(conn, mission_type=MISSION):
    """(items, MISSION_COUNT) of a plan, downloaded as QGroundControl does."""
    conn.mav.mission_request_list_send(1, 1, mission_type=mission_type)
    count = wait_msg(
        conn,
        "MISSION_COUNT",
        lambda c: c.mission_type == mission_type and for_me(conn, c),
        timeout=5,
    )
    items = []
    for seq in range(count.count):
        conn.mav.mission_request_int_send(1, 1, seq, mission_type=mission_type)
        msg = wait_msg(
            conn,
            "MISSION_ITEM_INT",
            lambda i, s=seq: i.seq == s and i.mission_type == mission_type and for_me(conn, i),
            timeout=5,
        )
        assert (msg.target_system, msg.target_component) == me(conn)
        items.append(item_of(msg))
    conn.mav.mission_ack_send(1, 1, 0, mission_type=mission_type)
    return items, count


def assert_same_items(got, expected, what):
    assert len(got) == len(expected), f"{what}: {len(got)} items, expected {len(expected)}"
    for i, (g, e) in enumerate(zip(got, expected)):
        assert key(g) == key(e), f"{what} item {i}: {g} != {e}"


def expected_reached(items):
    """The items a flight reaches, in order: DO_JUMPs followed (and not reported), RTL last."""
    out, jumps, seq = [], {}, 0
    while seq < len(items) and len(out) < 10_000:
        it = items[seq]
        if it.command == CMD_DO_JUMP:
            done = jumps.get(seq, 0)
            if it.p2 < 0 or done < it.p2:
                jumps[seq] = done + 1
                seq = int(it.p1)
                continue
            seq += 1
            continue
        out.append(seq)
        if it.command == CMD_RTL:
            break
        seq += 1
    return out


def quiet_telemetry(conn):
    """Switches off the 50 Hz attitude streams the tests do not read (lighter under speed-up)."""
    m = mavutil.mavlink
    for msg_id in (m.MAVLINK_MSG_ID_ATTITUDE, m.MAVLINK_MSG_ID_ATTITUDE_QUATERNION):
        command_long(conn, m.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, -1)


Reached = namedtuple("Reached", "seq position plates_before")


class Flight:
    """What a flight showed: items reached (with the position and plates at that moment),
    the plate status after each, mission states, the fastest ground speed between items."""

    def __init__(self):
        self.reached = []
        self.plates_after = {}
        self.currents = []
        self.states = []
        self.modes = []
        self.max_speed_after = {}
        self.plates_seen_after = {}


def watch(conn, until, timeout):
    """Reads the vehicle's messages into a Flight until ``until(flight, msg)`` is true."""
    flight = Flight()
    last_gpi = last_plates = None
    awaiting_plates = []
    deadline = time.monotonic() + timeout
    types = [
        "MISSION_ITEM_REACHED",
        "GLOBAL_POSITION_INT",
        "PLATE_STATUS",
        "MISSION_CURRENT",
        "HEARTBEAT",
    ]
    while time.monotonic() < deadline:
        msg = conn.recv_match(type=types, blocking=True, timeout=0.5)
        if msg is None or not is_from_vehicle(msg):
            continue
        kind = msg.get_type()
        current = flight.reached[-1].seq if flight.reached else None
        if kind == "MISSION_ITEM_REACHED":
            flight.reached.append(Reached(msg.seq, last_gpi, last_plates))
            awaiting_plates.append(msg.seq)
        elif kind == "GLOBAL_POSITION_INT":
            last_gpi = msg
            speed = math.hypot(msg.vx, msg.vy) / 100.0
            if current is not None:
                flight.max_speed_after[current] = max(flight.max_speed_after.get(current, 0), speed)
        elif kind == "PLATE_STATUS":
            last_plates = msg
            for seq in awaiting_plates:
                flight.plates_after.setdefault(seq, msg)
            awaiting_plates.clear()
            if current is not None:
                flight.plates_seen_after.setdefault(current, []).append(msg)
        elif kind == "MISSION_CURRENT":
            flight.currents.append(msg)
            flight.states.append((msg.seq, msg.mission_state))
        elif kind == "HEARTBEAT":
            flight.modes.append((msg.custom_mode, is_armed(msg)))
        if until(flight, msg):
            flight.last_position = last_gpi
            return flight
    raise AssertionError(
        f"flight did not end within {timeout} s: reached {[r.seq for r in flight.reached]}, "
        f"states {flight.states[-3:]}"
    )


def disarmed_after(last_seq):
    """End of a flight: the last item reached, then a disarmed HEARTBEAT."""

    def until(flight, msg):
        done = any(r.seq == last_seq for r in flight.reached)
        return done and msg.get_type() == "HEARTBEAT" and not is_armed(msg)

    return until


def check_positions(flight, items, home, from_the_ground=True):
    """At each reached position item the vehicle is within its acceptance radius (a takeoff
    item is only checked when the flight started on the ground)."""
    for r in flight.reached:
        it = items[r.seq]
        if it.command == CMD_TAKEOFF and not from_the_ground:
            continue
        p = r.position
        assert p is not None, f"no position before item {r.seq}"
        rel_alt = p.relative_alt / 1e3
        if it.command in (CMD_WAYPOINT, CMD_LOITER_TIME, CMD_LOITER_UNLIM):
            radius = it.p2 if it.command == CMD_WAYPOINT and it.p2 > 0 else NAV_ACC_RAD
            d = ground_distance_m(p.lat, p.lon, it.x, it.y)
            assert d <= radius + POSITION_MARGIN, f"item {r.seq}: {d:.2f} m from it (r {radius})"
            assert it.frame == 3, "the missions/ files use relative altitudes"
            assert abs(rel_alt - it.z) <= ALT_ACCEPT + POSITION_MARGIN, (
                f"item {r.seq}: at {rel_alt:.2f} m, item at {it.z} m"
            )
        elif it.command == CMD_TAKEOFF:
            assert abs(rel_alt - it.z) <= ALT_ACCEPT + POSITION_MARGIN, (
                f"takeoff item {r.seq}: at {rel_alt:.2f} m, item at {it.z} m"
            )
            d = ground_distance_m(p.lat, p.lon, home.latitude, home.longitude)
            assert d < 1.5, f"takeoff climbed {d:.2f} m away from where it started"
        elif it.command == CMD_LAND:
            assert rel_alt < 0.5, f"land item {r.seq} reached at {rel_alt:.2f} m"
            if (it.x, it.y) != (0, 0):
                d = ground_distance_m(p.lat, p.lon, it.x, it.y)
                assert d <= NAV_ACC_RAD + POSITION_MARGIN, f"landed {d:.2f} m from item {r.seq}"


def check_plates(flight, items):
    """Each DO_SET_PLATES shows in the first PLATE_STATUS after it, and not before."""
    m = mavutil.mavlink
    state = [0.0, 0.0, m.PLATE_MODE_MANUAL]
    for r in flight.reached:
        it = items[r.seq]
        if it.command != CMD_SET_PLATES:
            continue
        before = r.plates_before
        assert before is not None
        assert before.mode == state[2], f"item {r.seq}: mode {before.mode} before, not {state[2]}"
        if state[2] == m.PLATE_MODE_MANUAL:
            assert abs(before.ep1_setpoint - state[0]) < 1e-6, (r.seq, before)
            assert abs(before.ep2_setpoint - state[1]) < 1e-6, (r.seq, before)
        for i, p in enumerate((it.p1, it.p2)):
            if not math.isnan(p):
                state[i] = p
        if not math.isnan(it.p3):
            state[2] = int(it.p3)
        after = flight.plates_after[r.seq]
        assert after.mode == state[2], f"item {r.seq}: mode {after.mode} after, not {state[2]}"
        if state[2] == m.PLATE_MODE_MANUAL:
            assert abs(after.ep1_setpoint - state[0]) < 1e-6, (r.seq, after)
            assert abs(after.ep2_setpoint - state[1]) < 1e-6, (r.seq, after)


def start_mission_vehicle(sim, *extra):
    vehicle = sim(*FLIGHT, *extra)
    conn = vehicle.connect()
    quiet_telemetry(conn)
    return vehicle, conn


# --------------------------------------------------------------------------------------------
# Files: upload, download, load at start
# --------------------------------------------------------------------------------------------


def test_missions_folder_holds_the_issue_s_missions():
    names = {p.name for p in MISSION_FILES}
    assert {".plan", ".waypoints"} <= {p.suffix for p in MISSION_FILES}
    assert len(names) >= 4, names
    commands = {p.name: {i.command for i in file_plans(p)[MISSION]} for p in MISSION_FILES}
    assert any({CMD_TAKEOFF, CMD_LAND} <= c for c in commands.values()), "takeoff–square–land"
    assert any(CMD_SET_PLATES in c for c in commands.values()), "plate actions"
    assert any(CMD_RTL in c for c in commands.values()), "a mission ending in RTL"


@pytest.mark.timeout(90)
def test_every_mission_file_uploads_and_downloads_unchanged(sim, dialect):
    m = dialect
    conn = sim().connect()
    quiet_telemetry(conn)
    for path in MISSION_FILES:
        plans = file_plans(path)
        ids = {}
        for mission_type, items in plans.items():
            ack = upload(conn, items, mission_type)
            assert ack.type == m.MAV_MISSION_ACCEPTED, f"{path.name} type {mission_type}: {ack}"
            got, count = download(conn, mission_type)
            assert_same_items(got, items, f"{path.name} type {mission_type}")
            # The plan's opaque id: the same in the upload's ACK and the download's COUNT.
            assert count.opaque_id == ack.opaque_id
            assert (count.opaque_id != 0) == bool(items)
            ids[mission_type] = ack.opaque_id
        current = wait_msg(
            conn, "MISSION_CURRENT", lambda c: c.rally_points_id == ids[RALLY], timeout=5
        )
        assert current.total == len(plans[MISSION])
        assert current.mission_state == m.MISSION_STATE_NOT_STARTED
        assert (current.mission_id, current.fence_id) == (ids[MISSION], ids[FENCE])


@pytest.mark.timeout(90)
@pytest.mark.parametrize("path", MISSION_FILES, ids=lambda p: p.name)
def test_every_mission_file_loads_at_start_with_dash_dash_mission(sim, dialect, path):
    conn = sim("--mission", path).connect()
    for mission_type, items in file_plans(path).items():
        got, _ = download(conn, mission_type)
        assert_same_items(got, items, f"{path.name} type {mission_type}")


WPL_HOME = "0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1"
WPL_TAKEOFF = "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1"


@pytest.mark.parametrize(
    "items, expected",
    [
        # Found by the parser.
        (["1\t0\t3\t16\t0\t0"], "line 3: expected 12 fields"),
        # Found by the checks an upload gets: the line still, and the item's seq.
        (
            [WPL_TAKEOFF, "2\t0\t77\t16\t0\t0\t0\t0\t47.39\t8.54\t10\t1"],
            "line 4 (mission item 1): frame 77",
        ),
        (
            [WPL_TAKEOFF, "2\t0\t2\t177\t99\t1\t0\t0\t0\t0\t0\t1"],
            "line 4 (mission item 1): DO_JUMP to item 98 (counted from 0), past the last item",
        ),
    ],
    ids=["parse", "frame", "jump"],
)
def test_a_bad_mission_file_stops_the_start_naming_the_line(tmp_path, items, expected):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("\n".join(["QGC WPL 110", WPL_HOME, *items]) + "\n")
    args = ["--gcs", "off", "--api", "off", "--tcp", "off", "--udp", "127.0.0.1:0"]
    args += ["--state-dir", str(tmp_path / "s"), "--mission", str(bad)]
    result = subprocess.run(
        [str(binary_path()), *args],
        capture_output=True,
        text=True,
        timeout=15,
        env={"PATH": "/usr/bin:/bin"},
    )
    assert result.returncode != 0
    assert f"bad.waypoints: {expected}" in result.stderr, result.stderr


# --------------------------------------------------------------------------------------------
# Flights
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(150)
@pytest.mark.parametrize("path", MISSION_FILES, ids=lambda p: p.name)
def test_every_mission_file_flies_to_completion_reaching_each_item_in_order(
    sim, dialect, path
):
    m = dialect
    plans = file_plans(path)
    items = plans[MISSION]
    vehicle, conn = start_mission_vehicle(sim)
    ends_in_rtl = items[-1].command == CMD_RTL
    if ends_in_rtl:
        # RTL climbs to RTL_RETURN_ALT (60 m by default) first; keep the flight short.
        conn.mav.param_set_send(1, 1, b"RTL_RETURN_ALT", 15.0, m.MAV_PARAM_TYPE_REAL32)
        wait_msg(conn, "PARAM_VALUE", lambda p: p.param_value == 15.0, timeout=5)
    for mission_type, plan in plans.items():
        assert upload(conn, plan, mission_type).type == m.MAV_MISSION_ACCEPTED
    home = get_home(conn)

    arm(conn)
    set_mode(conn, "MISSION")
    expected = expected_reached(items)
    flight = watch(conn, disarmed_after(expected[-1]), timeout=120)

    assert [r.seq for r in flight.reached] == expected
    check_positions(flight, items, home)
    check_plates(flight, items)
    assert any(st == m.MISSION_STATE_COMPLETE for _, st in flight.states), flight.states
    assert any(st == m.MISSION_STATE_ACTIVE for _, st in flight.states)
    landed = flight.last_position
    assert landed.relative_alt / 1e3 < 0.5
    if ends_in_rtl:
        assert px4_custom_mode(4, 5) in [mode for mode, _ in flight.modes], "RTL mode"
        d = ground_distance_m(landed.lat, landed.lon, home.latitude, home.longitude)
        assert d <= 2.0, f"RTL landed {d:.2f} m from home"

    # Speed items: the mission's cruise speed is the DO_CHANGE_SPEED one.
    for r in flight.reached:
        it = items[r.seq]
        if it.command == CMD_CHANGE_SPEED and it.p2 > 0:
            fastest = flight.max_speed_after.get(r.seq, 0)
            # The speed-limited position loop overshoots its limit a little while it
            # accelerates (more with plate assist, which tilts the vehicle further).
            assert fastest <= 1.1 * it.p2 + 0.5, f"{fastest:.1f} m/s after a change to {it.p2}"
            if it.p2 >= 10:
                assert fastest >= it.p2 - 2.0, f"only {fastest:.1f} m/s after {it.p2}"
        # Plate assist during the dash: the plates move with the tilt.
        if it.command == CMD_SET_PLATES and it.p3 == m.PLATE_MODE_ASSIST:
            moved = [
                abs(p.ep1_pos) + abs(p.ep2_pos)
                for seq in range(r.seq, len(items))
                for p in flight.plates_seen_after.get(seq, [])
                if p.mode == m.PLATE_MODE_ASSIST
            ]
            assert moved and max(moved) > 0.02, "assist never moved the plates"


def reached_seq(conn, seq, timeout=60.0):
    return wait_msg(conn, "MISSION_ITEM_REACHED", lambda r: r.seq == seq, timeout=timeout)


@pytest.mark.timeout(150)
def test_an_upload_cut_off_halfway_leaves_the_old_mission_flying(sim, dialect):
    m = dialect
    square = file_plans(MISSIONS / "square.plan")[MISSION]
    other = file_plans(MISSIONS / "rtl.plan")[MISSION]
    vehicle, conn = start_mission_vehicle(sim)
    assert upload(conn, square).type == m.MAV_MISSION_ACCEPTED
    # MISSION_START arms and starts (PX4), from the ground, because item 0 is a takeoff.
    ack = command_long(conn, m.MAV_CMD_MISSION_START, 0, 0)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    reached_seq(conn, 1)

    assert upload(conn, other, stop_after=len(other) // 2) is None
    # The vehicle asks again and again, then gives up (after 5 s of silence in wall time as
    # well as in simulation time, so at a speed-up the square may be flown to its end
    # meanwhile); the square is flown on all along.
    expected = expected_reached(square)
    cancelled, landed, later = None, False, []
    deadline = time.monotonic() + 120
    while cancelled is None or not landed:
        assert time.monotonic() < deadline, f"cancelled {cancelled}, reached {later}"
        msg = conn.recv_match(
            type=["MISSION_ACK", "MISSION_ITEM_REACHED", "HEARTBEAT"], blocking=True, timeout=0.5
        )
        if msg is None or not is_from_vehicle(msg):
            continue
        kind = msg.get_type()
        if kind == "MISSION_ACK" and msg.mission_type == MISSION and for_me(conn, msg):
            cancelled = msg
        elif kind == "MISSION_ITEM_REACHED":
            later.append(msg.seq)
        elif kind == "HEARTBEAT" and expected[-1] in later and not is_armed(msg):
            landed = True
    assert cancelled.type == m.MAV_MISSION_OPERATION_CANCELLED
    assert later == expected[len(expected) - len(later) :], f"{later} is not the rest of {expected}"
    assert later[-1] == len(square) - 1
    got, _ = download(conn)
    assert_same_items(got, square, "the mission after a cut-off upload")


@pytest.mark.timeout(150)
def test_a_mission_uploaded_while_flying_another_replaces_it_cleanly(sim, dialect):
    m = dialect
    square = file_plans(MISSIONS / "square.waypoints")[MISSION]
    plates = file_plans(MISSIONS / "plates_at_waypoints.waypoints")[MISSION]
    vehicle, conn = start_mission_vehicle(sim)
    first = upload(conn, square)
    arm(conn)
    set_mode(conn, "MISSION")
    reached_seq(conn, 2)

    second = upload(conn, plates)
    assert second.type == m.MAV_MISSION_ACCEPTED and second.opaque_id != first.opaque_id
    # The new mission is flown from its first item, from where the vehicle is; the takeoff
    # item is passed at once (already above 8 m). Nothing of the square is reported again.
    expected = expected_reached(plates)
    flight = watch(conn, disarmed_after(expected[-1]), timeout=120)
    assert [r.seq for r in flight.reached] == expected
    current = next(c for c in flight.currents if c.total == len(plates))
    assert current.mission_id == second.opaque_id
    assert current.mission_state == m.MISSION_STATE_ACTIVE and current.seq in (0, 1)
    check_positions(flight, plates, get_home(conn), from_the_ground=False)
    check_plates(flight, plates)
    got, _ = download(conn)
    assert_same_items(got, plates, "the replacing mission")


@pytest.mark.timeout(150)
def test_set_current_pause_and_resume_continue_the_mission(sim, dialect):
    m = dialect
    square = file_plans(MISSIONS / "square.plan")[MISSION]
    vehicle, conn = start_mission_vehicle(sim)
    upload(conn, square)
    set_mode(conn, "MISSION")  # on the ground, disarmed: arming then starts the mission
    arm(conn)
    reached_seq(conn, 1)
    # Pause: hold (AUTO.LOITER); the mission reports PAUSED and the vehicle stays put.
    set_mode(conn, "LOITER")
    paused = wait_msg(
        conn, "MISSION_CURRENT", lambda c: c.mission_state == m.MISSION_STATE_PAUSED, timeout=5
    )
    assert paused.seq == 2
    drain(conn, 0.3)
    # Jump ahead while paused: MISSION_CURRENT answers at once with that item.
    conn.mav.mission_set_current_send(1, 1, 4)
    assert wait_msg(conn, "MISSION_CURRENT", lambda c: c.seq == 4, timeout=2).seq == 4
    # Resume: the mission continues at the current item.
    set_mode(conn, "MISSION")
    wait_msg(
        conn, "MISSION_CURRENT", lambda c: c.mission_state == m.MISSION_STATE_ACTIVE, timeout=5
    )
    nxt = wait_msg(conn, "MISSION_ITEM_REACHED", timeout=60)
    assert nxt.seq == 4, f"resumed at {nxt.seq}"
    # DO_SET_MISSION_CURRENT (the command) jumps too, and the ACK comes with MISSION_CURRENT.
    ack = command_long(conn, m.MAV_CMD_DO_SET_MISSION_CURRENT, 6, 0)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "MISSION_CURRENT", lambda c: c.seq == 6, timeout=2)
    reached_seq(conn, 6)
    wait_msg(conn, "HEARTBEAT", lambda h: not is_armed(h), timeout=60)


# --------------------------------------------------------------------------------------------
# The protocol's error paths
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(90)
def test_mission_acks_for_count_0_count_65535_order_and_unsupported_items(sim, dialect):
    m = dialect
    square = file_plans(MISSIONS / "square.plan")[MISSION]
    conn = sim(*FLIGHT).connect()
    quiet_telemetry(conn)
    assert upload(conn, square).type == m.MAV_MISSION_ACCEPTED

    # 65535 items: no space; the stored mission is untouched.
    send_count(conn, 65535)
    assert wait_mission_ack(conn).type == m.MAV_MISSION_NO_SPACE
    assert_same_items(download(conn)[0], square, "after a refused count")

    # Out of order: item 2 answering the request for item 0.
    send_count(conn, 3)
    wait_msg(conn, "MISSION_REQUEST_INT", lambda r: r.seq == 0, timeout=5)
    send_plan_item(conn, square[2], 2, MISSION)
    assert wait_mission_ack(conn).type == m.MAV_MISSION_INVALID_SEQUENCE
    assert_same_items(download(conn)[0], square, "after an out-of-order item")

    # Unsupported command (defined, not a mission item here), unknown command id, bad frame.
    nan = float("nan")
    bad_items = [
        (Item(m.MAV_CMD_DO_DIGICAM_CONTROL, 2, 0, 0, 0, 0, 0, 0, 0), m.MAV_MISSION_UNSUPPORTED),
        (Item(60000, 3, 0, 0, 0, 0, 1, 1, 5), m.MAV_MISSION_UNSUPPORTED),
        (Item(CMD_WAYPOINT, 77, 0, 0, 0, nan, 1, 1, 5), m.MAV_MISSION_UNSUPPORTED_FRAME),
        (Item(CMD_WAYPOINT, 4, 0, 0, 0, nan, 1, 1, 5), m.MAV_MISSION_UNSUPPORTED_FRAME),
        (Item(CMD_WAYPOINT, 3, 0, 0, 0, nan, 950_000_000, 1, 5), m.MAV_MISSION_INVALID_PARAM5_X),
        (Item(CMD_SET_PLATES, 2, 0, 0, 9, 0, 0, 0, 0), m.MAV_MISSION_INVALID_PARAM3),
    ]
    for bad, code in bad_items:
        ack = upload(conn, [square[0], bad])
        assert ack.type == code, f"{bad}: {ack}"
    assert_same_items(download(conn)[0], square, "after refused items")

    # The float protocol is not served (PX4): MISSION_REQUEST gets UNSUPPORTED.
    conn.mav.mission_request_send(1, 1, 0, mission_type=MISSION)
    assert wait_mission_ack(conn).type == m.MAV_MISSION_UNSUPPORTED

    # A count of 0 clears the plan.
    send_count(conn, 0)
    assert wait_mission_ack(conn).type == m.MAV_MISSION_ACCEPTED
    assert download(conn)[0] == []
    wait_msg(
        conn, "MISSION_CURRENT", lambda c: c.mission_state == m.MISSION_STATE_NO_MISSION, timeout=5
    )
    # MISSION_CLEAR_ALL of every plan type.
    assert upload(conn, square).type == m.MAV_MISSION_ACCEPTED
    conn.mav.mission_clear_all_send(1, 1, mission_type=m.MAV_MISSION_TYPE_ALL)
    ack = wait_mission_ack(conn, mission_type=m.MAV_MISSION_TYPE_ALL)
    assert ack.type == m.MAV_MISSION_ACCEPTED
    assert download(conn)[0] == []


@pytest.mark.timeout(90)
def test_a_stalled_partner_is_asked_again_then_cancelled_and_others_are_denied(sim, dialect):
    m = dialect
    square = file_plans(MISSIONS / "square.plan")[MISSION]
    vehicle = sim(*FLIGHT)
    conn = vehicle.connect()
    quiet_telemetry(conn)
    other = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{vehicle.udp_port}",
        source_system=245,
        source_component=190,
        dialect=DIALECT_NAME,
    )
    try:
        assert upload(conn, square).type == m.MAV_MISSION_ACCEPTED
        t0 = sim_now_s(conn)
        send_count(conn, 5)
        # Another partner meanwhile: denied, for an upload and for a clear.
        send_count(other, 2)
        ack = wait_mission_ack(other, timeout=5)
        assert ack.type == m.MAV_MISSION_DENIED
        assert (ack.target_system, ack.target_component) == (245, 190)
        other.mav.mission_clear_all_send(1, 1, mission_type=MISSION)
        assert wait_mission_ack(other, timeout=5).type == m.MAV_MISSION_DENIED
        # Silence: the request for item 0 comes again, then the upload is cancelled. The
        # vehicle waits 5 s of silence on both clocks: its own, and the client's wall clock.
        requests = 0
        wall0 = time.monotonic()
        deadline = wall0 + 30
        while True:
            assert time.monotonic() < deadline, f"no cancellation ({requests} requests)"
            msg = conn.recv_match(
                type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=0.5
            )
            if msg is None or not is_from_vehicle(msg) or not for_me(conn, msg):
                continue
            if msg.get_type() == "MISSION_REQUEST_INT":
                assert msg.seq == 0
                requests += 1
                continue
            assert msg.type == m.MAV_MISSION_OPERATION_CANCELLED, msg
            break
        elapsed = sim_now_s(conn) - t0
        wall = time.monotonic() - wall0
        assert requests == 1 + UPLOAD_RETRIES, requests
        assert elapsed >= 4.0, f"cancelled after {elapsed:.1f} s of simulation time"
        assert 4.5 <= wall <= 15.0, f"cancelled after {wall:.1f} s of wall time"
        assert_same_items(download(conn)[0], square, "after a stalled upload")
        # The other partner may upload now.
        assert upload(other, square[:2]).type == m.MAV_MISSION_ACCEPTED
    finally:
        other.close()


# --------------------------------------------------------------------------------------------
# Geofence
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(120)
def test_leaving_the_geofence_triggers_the_configured_action_rtl(sim, dialect):
    m = dialect
    vehicle, conn = start_mission_vehicle(sim)
    conn.mav.param_set_send(1, 1, b"RTL_RETURN_ALT", 8.0, m.MAV_PARAM_TYPE_REAL32)
    wait_msg(conn, "PARAM_VALUE", lambda p: p.param_value == 8.0, timeout=5)
    home = get_home(conn)
    circle = Item(5003, 0, 25.0, 0, 0, 0, home.latitude, home.longitude, 0)
    assert upload(conn, [circle], FENCE).type == m.MAV_MISSION_ACCEPTED
    current = wait_msg(conn, "MISSION_CURRENT", lambda c: c.fence_id != 0, timeout=5)
    assert current.fence_id != 0
    arm_and_takeoff(conn, 8.0)
    # Fly to 60 m north: the fence (25 m) is crossed on the way.
    lat, lon = offset_latlon_e7(home.latitude, home.longitude, 60.0, 0.0)
    frame = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    ack = command_int(conn, m.MAV_CMD_DO_REPOSITION, frame, -1, 1, 0, 0, lat, lon, 8.0)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    wait_msg(conn, "HEARTBEAT", lambda h: h.custom_mode == px4_custom_mode(4, 5), timeout=30)
    at = wait_msg(conn, "GLOBAL_POSITION_INT", timeout=5)
    d = ground_distance_m(at.lat, at.lon, home.latitude, home.longitude)
    assert 20.0 <= d <= 40.0, f"breach action at {d:.1f} m from home (fence 25 m)"
    texts = [t.text for t in conn.svquad_statustexts if is_from_vehicle(t)]
    assert any("Geofence" in t for t in texts), texts
    # It returns home and lands there.
    wait_msg(conn, "HEARTBEAT", lambda h: not is_armed(h), timeout=90)
    landed = wait_msg(conn, "GLOBAL_POSITION_INT", timeout=5)
    assert ground_distance_m(landed.lat, landed.lon, home.latitude, home.longitude) <= 2.0
