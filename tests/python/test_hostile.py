"""Hostile input: the vehicle keeps flying, changes nothing it must not, and answers as PX4 does.

Every test drives the real binary over real UDP sockets on 127.0.0.1 (one simulator per test,
many cases per simulator) and ends by checking that the vehicle still works: its process runs,
HEARTBEATs keep coming, and a valid command is still answered. Where a case must change
nothing, the test compares what a client can see before and after: armed state, mode,
position, every parameter (a full download), the stored mission (a download), the plate
setpoints.

"Nothing was answered" is checked without sleeping: the vehicle handles one link's frames in
the order they arrive and sends its replies in that order, so once the reply to a PING sent
after the hostile frames has arrived, every reply those frames could have caused has arrived
too (``sync``).

Decisions (what a real autopilot does, and so what svquad must do):

* Non-finite numbers. MAVLink gives NaN a meaning in many command parameters ("unset": use the
  default, keep the current value), and clients send NaN in every parameter a command does not
  use (MAVSDK and QGroundControl do). So NaN is accepted where the command gives it a meaning,
  with exactly that meaning, and parameters a command does not use are not looked at (PX4 does
  not either). An infinity is never a meaningful value: in a parameter the command uses it is
  refused (MAV_RESULT_DENIED), as svquad already does for plate setpoints, parameters, mission
  items and setpoints. (PX4 itself tests most command parameters with ``PX4_ISFINITE`` and so
  treats ±Inf like NaN; svquad is stricter on purpose, consistently with its mission items.)
  Setpoints have no reply in MAVLink: a setpoint with a non-finite value in a field its type
  mask uses is dropped whole (and svquad says so in a STATUSTEXT); NaN in a field the mask
  ignores is what MAVSDK sends and is fine. MANUAL_CONTROL has no float field (all int16).
* MAVLink 1: PX4's receiver parses both framings (mavlink_parse_char) and answers a MAVLink 1
  peer; once a link runs MAVLink 2 it stays there (mavlink.io, "MAVLink 2 / version
  handshaking"). svquad sends MAVLink 2 from the start, so it accepts MAVLink 1 frames and
  answers them in MAVLink 2.
* Addressing: a message with a target system other than 0 or ours, or a target component
  other than 0 or 1, is not for us: no effect and no reply (the command protocol: only the
  addressed component acknowledges).
"""

import math
import random
import struct
import time
from collections import namedtuple

import pytest
from pymavlink import mavutil

from client_support import (
    PlanItem,
    download_params,
    download_plan,
    long_msg,
    plan_item_key,
    raw_frame,
    send_plan_item,
    upload_plan,
)
from conftest import (
    GCS_COMPID,
    GCS_SYSID,
    NAN,
    Streamer,
    arm,
    arm_and_takeoff,
    assert_result,
    command_int,
    command_long,
    disarm,
    drain,
    get_home,
    ground_distance_m,
    is_armed,
    is_from_vehicle,
    offset_latlon_e7,
    px4_custom_mode,
    quaternion_from_euler,
    request_message,
    result_name,
    set_mode,
    wait_armed,
    wait_msg,
    wrap_pi,
)

SPEEDUP = "10"
FLIGHT = ("--speedup", SPEEDUP)
INF = float("inf")
# Least simulation time between two identical "Setpoint ignored" notices, s (the vehicle's
# SETPOINT_NOTICE_EVERY_S), with a margin.
SETPOINT_NOTICE_EVERY_S = 1.05
NON_FINITE = (NAN, INF, -INF)
MISSION = 0

# Replies a hostile frame could cause; ``sync`` collects them.
REPLIES = [
    "COMMAND_ACK",
    "PARAM_VALUE",
    "PARAM_ERROR",
    "MISSION_REQUEST_INT",
    "MISSION_REQUEST",
    "MISSION_ACK",
    "MISSION_COUNT",
    "MISSION_ITEM_INT",
    "STATUSTEXT",
    "PING",
    "AUTOPILOT_VERSION",
    "TIMESYNC",
    "FILE_TRANSFER_PROTOCOL",
    "MESSAGE_INTERVAL",
]


def f32(v):
    """``v`` rounded to float32, as it travels in a float field."""
    return struct.unpack("<f", struct.pack("<f", float(v)))[0]


def fmt(v):
    return repr(v) if isinstance(v, float) else str(v)


# --------------------------------------------------------------------------------------------
# Order of replies, state snapshots, liveness
# --------------------------------------------------------------------------------------------


class Replies:
    """Every reply-type message from the vehicle, in arrival order (a message hook)."""

    def __init__(self, conn):
        self.msgs = []

        def hook(_conn, msg):
            if msg.get_type() in REPLIES and is_from_vehicle(msg):
                self.msgs.append(msg)

        conn.message_hooks.append(hook)
        self._ping_seq = 1000

    def mark(self):
        return len(self.msgs)

    def since(self, mark, kind=None):
        return [m for m in self.msgs[mark:] if kind is None or m.get_type() == kind]


def sync(conn, replies, timeout=10.0):
    """Sends a PING and waits for its reply: every reply to what was sent before is in."""
    replies._ping_seq += 1
    seq = replies._ping_seq
    conn.mav.ping_send(int(time.time() * 1e6), seq, 0, 0)
    deadline = time.monotonic() + timeout
    while True:
        for m in replies.msgs:
            if m.get_type() == "PING" and m.seq == seq:
                replies.msgs.remove(m)
                return
        remaining = deadline - time.monotonic()
        assert remaining > 0, f"no reply to PING {seq} within {timeout} s"
        conn.recv_match(blocking=True, timeout=min(remaining, 0.2))


State = namedtuple("State", "armed custom_mode pos yaw mission_id fence_id current plates")


def fresh(conn, kind, since_ms, timeout=10.0):
    """The next ``kind`` message stamped at or after ``since_ms`` of simulation time."""
    return wait_msg(conn, kind, lambda m: m.time_boot_ms >= since_ms, timeout=timeout)


def snapshot(conn):
    """What a client sees of the vehicle's state now: only telemetry generated at least 0.1 s
    of simulation time after the first message read here, so nothing from before what was
    sent last (telemetry and replies travel in separate queues)."""
    t0 = wait_msg(conn, "ATTITUDE").time_boot_ms + 100
    att = fresh(conn, "ATTITUDE", t0)
    lpn = fresh(conn, "LOCAL_POSITION_NED", t0)
    plates = fresh(conn, "PLATE_STATUS", t0)
    hb = wait_msg(conn, "HEARTBEAT")
    cur = wait_msg(conn, "MISSION_CURRENT")
    return State(
        is_armed(hb),
        hb.custom_mode,
        (lpn.x, lpn.y, lpn.z),
        att.yaw,
        cur.mission_id,
        cur.fence_id,
        cur.seq,
        (plates.ep1_setpoint, plates.ep2_setpoint, plates.mode),
    )


def assert_same_state(before, after, pos_tol=0.05, yaw_tol=0.05, what=""):
    assert after.armed == before.armed, f"{what}: armed {before.armed} -> {after.armed}"
    assert after.custom_mode == before.custom_mode, (
        f"{what}: mode {before.custom_mode:#x} -> {after.custom_mode:#x}"
    )
    assert all(math.isfinite(v) for v in after.pos), f"{what}: position {after.pos}"
    moved = math.dist(before.pos, after.pos)
    assert moved <= pos_tol, f"{what}: moved {moved:.2f} m ({before.pos} -> {after.pos})"
    assert abs(wrap_pi(after.yaw - before.yaw)) <= yaw_tol, (
        f"{what}: yaw {before.yaw:.3f} -> {after.yaw:.3f}"
    )
    assert (after.mission_id, after.fence_id) == (before.mission_id, before.fence_id), (
        f"{what}: plans changed"
    )
    assert after.current == before.current, f"{what}: current item {after.current}"
    assert after.plates == before.plates, f"{what}: plates {before.plates} -> {after.plates}"


def assert_alive(sim_instance, conn):
    """The process runs, HEARTBEATs keep coming and a valid command is still ACKed."""
    assert sim_instance.proc.poll() is None, f"svquad exited\n{sim_instance.describe()}"
    for _ in range(2):
        wait_msg(conn, "HEARTBEAT", timeout=5)
    ack, home = request_message(conn, mavutil.mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    assert_result(ack, mavutil.mavlink.MAV_RESULT_ACCEPTED)
    assert home is not None


def wait_time(conn, sim_s):
    """Lets ``sim_s`` seconds of simulation time pass (reading telemetry meanwhile)."""
    t0 = wait_msg(conn, "ATTITUDE").time_boot_ms
    wait_msg(conn, "ATTITUDE", lambda a: a.time_boot_ms - t0 >= sim_s * 1e3, timeout=30)


def square_items(home, alt=10.0):
    """A small mission around home: takeoff, two waypoints, land."""
    lat, lon = home.latitude, home.longitude
    n_lat, n_lon = offset_latlon_e7(lat, lon, 15.0, 0.0)
    e_lat, e_lon = offset_latlon_e7(lat, lon, 15.0, 15.0)
    return [
        PlanItem(22, 3, 0, 0, 0, NAN, lat, lon, alt),
        PlanItem(16, 3, 0, 1.5, 0, NAN, n_lat, n_lon, alt),
        PlanItem(16, 3, 2.0, 0, 0, 90.0, e_lat, e_lon, alt),
        PlanItem(21, 3, 0, 0, 0, NAN, lat, lon, 0),
    ]


def assert_plan(conn, expected, what):
    got, count = download_plan(conn)
    assert [plan_item_key(i) for i in got] == [plan_item_key(i) for i in expected], (
        f"{what}: stored mission {got} != {expected}"
    )
    return count


# --------------------------------------------------------------------------------------------
# Bytes: garbage, bad CRC, truncated frames, unknown ids
# --------------------------------------------------------------------------------------------


def harmful_messages(m, home):
    """Messages that would each change something visible if they got through."""
    return [
        long_msg(m, (1, 1), m.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196),
        long_msg(m, (1, 1), m.MAV_CMD_DO_SET_MODE, 1, 4, 3),
        long_msg(m, (1, 1), 22, NAN, 0, 0, NAN, NAN, NAN, home.altitude / 1e3 + 5),  # takeoff
        m.MAVLink_param_set_message(1, 1, b"SV_ALT_P", 3.0, m.MAV_PARAM_TYPE_REAL32),
        m.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 7.0, m.MAV_PARAM_TYPE_REAL32),
        m.MAVLink_mission_clear_all_message(1, 1, MISSION),
        m.MAVLink_mission_count_message(1, 1, 0, MISSION, 0),
        m.MAVLink_plate_setpoint_message(1, 1, 0.1, -0.1, 255),
        m.MAVLink_set_mode_message(1, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, px4_custom_mode(2)),
        long_msg(m, (1, 1), m.MAV_CMD_REQUEST_MESSAGE, 148),
        m.MAVLink_param_request_read_message(1, 1, b"SV_ALT_P", -1),
        m.MAVLink_mission_request_list_message(1, 1, MISSION),
    ]


def corruptions(frame, rng):
    """Broken copies of one valid frame: every way its bytes can be wrong."""
    out = []
    header = 10 if frame[0] == 0xFD else 6
    crc_at = len(frame) - 2
    out.append(frame[:crc_at] + bytes([frame[crc_at] ^ 0xFF]) + frame[crc_at + 1 :])  # CRC byte
    out.append(frame[:-1] + bytes([frame[-1] ^ 0x01]))  # one bit of the CRC
    body = bytearray(frame)
    if frame[1]:
        body[header + rng.randrange(frame[1])] ^= 0x40  # a payload bit
        out.append(bytes(body))
    longer = bytearray(frame)
    longer[1] = (frame[1] + 1) % 256  # a length that disagrees with the CRC'd bytes
    out.append(bytes(longer))
    shorter = bytearray(frame)
    shorter[1] = max(0, frame[1] - 1)
    out.append(bytes(shorter))
    msgid = bytearray(frame)
    msgid[7 if header == 10 else 5] ^= 0x01  # another message id: its CRC_EXTRA differs
    out.append(bytes(msgid))
    for cut in sorted({1, 3, header - 1, header, header + 1, len(frame) // 2, crc_at, crc_at + 1}):
        out.append(frame[:cut])  # truncated
    return out


def unknown_id_frame(msgid, payload, seq=0):
    """A well-formed MAVLink 2 frame with a message id no dialect defines (CRC with extra 0)."""
    ids = [msgid & 0xFF, (msgid >> 8) & 0xFF, msgid >> 16]
    header = bytes([len(payload), 0, 0, seq, 250, 1, *ids])
    crc = mavutil.x25crc(header + payload)
    crc.accumulate(bytes([0]))
    return b"\xfd" + header + payload + struct.pack("<H", crc.crc)


@pytest.mark.timeout(90)
def test_garbage_bad_crc_truncated_frames_and_unknown_ids_change_nothing(sim, dialect):
    """Seeded random datagrams (also of 0 and 65,507 bytes), every harmful command with its
    CRC, length or message id broken or cut short, and well-formed frames of unknown message
    ids: none is acted on or answered, nothing changes, and a valid command is ACKed after all
    of it, also inside a datagram of garbage or after a false start marker."""
    m = dialect
    vehicle = sim("--speedup", "5")
    conn = vehicle.connect()
    replies = Replies(conn)
    home = get_home(conn)
    mission = square_items(home)
    assert upload_plan(conn, mission).type == m.MAV_MISSION_ACCEPTED
    params = download_params(conn)
    before = snapshot(conn)

    rng = random.Random(20240611)
    sock = conn.port  # the client's own socket: replies, if any, would come back to it
    dest = ("127.0.0.1", vehicle.udp_port)
    datagrams = [b"", bytes(65507), bytes(rng.getrandbits(8) for _ in range(65507))]
    datagrams += [b"\xfd" * 300, b"\xfe" * 300, b"\xfd\xff" * 150, b"\xfe\xff" * 150]
    for _ in range(400):
        datagrams.append(bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 1400))))
    broken = []
    for i, msg in enumerate(harmful_messages(m, home)):
        for mavlink1 in (False, True):
            if mavlink1 and msg.id > 255:
                continue
            frame = raw_frame(m, msg, mavlink1=mavlink1, seq=i)
            broken += corruptions(frame, rng)
    datagrams += broken
    datagrams.append(b"".join(broken))  # all of them back to back in one datagram
    for msgid in (0x7FFFFF, 0x123456, 60000, 53199, 12000, 255):
        assert msgid not in m.mavlink_map
        for n in (0, 1, 40, 255):
            datagrams.append(unknown_id_frame(msgid, bytes(rng.getrandbits(8) for _ in range(n))))
    mark = replies.mark()
    for d in datagrams:
        sock.sendto(d, dest)
    sync(conn, replies)
    answered = replies.since(mark)
    assert not answered, f"broken frames were answered: {answered[:5]}"

    # A valid command inside garbage (garbage without a start marker, so it cannot swallow it).
    plain = bytes(b for b in (rng.getrandbits(8) for _ in range(3000)) if b not in (0xFD, 0xFE))
    cmd = long_msg(m, (1, 1), m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_HOME_POSITION)
    mark = replies.mark()
    sock.sendto(plain[:700] + raw_frame(m, cmd) + plain[700:1400], dest)
    # ... and right after a frame with a broken CRC, in the same datagram.
    bad = corruptions(raw_frame(m, harmful_messages(m, home)[0]), rng)[0]
    sock.sendto(bad + raw_frame(m, cmd), dest)
    # ... and after false start markers (MAVLink 1 and 2) announcing more bytes than the
    # datagram holds: the datagram ends, so they cannot be frames, and framing resumes.
    sock.sendto(b"\xfe\xfd" + raw_frame(m, cmd), dest)
    sock.sendto(b"\x00\xfd\xf0\x00" + raw_frame(m, cmd) + raw_frame(m, cmd), dest)
    sync(conn, replies)
    acks = replies.since(mark, "COMMAND_ACK")
    assert [(a.command, a.result) for a in acks] == [
        (m.MAV_CMD_REQUEST_MESSAGE, m.MAV_RESULT_ACCEPTED)
    ] * 5, acks

    after = snapshot(conn)
    assert_same_state(before, after, what="after broken frames")
    assert download_params(conn) == params
    assert_plan(conn, mission, "after broken frames")
    assert_alive(vehicle, conn)


# --------------------------------------------------------------------------------------------
# Addressing
# --------------------------------------------------------------------------------------------


def addressed_messages(m, home, sys, comp):
    """Every kind of addressed message the vehicle acts on or answers, to (sys, comp)."""
    out = [
        long_msg(m, (sys, comp), m.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196),
        long_msg(m, (sys, comp), m.MAV_CMD_DO_SET_MODE, 1, 4, 3),
        long_msg(m, (sys, comp), m.MAV_CMD_REQUEST_MESSAGE, 148),
        long_msg(m, (sys, comp), 60000),  # unknown id
        m.MAVLink_command_int_message(
            sys, comp, 6, m.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, 0,
            home.latitude + 1000, home.longitude, 5,
        ),
        m.MAVLink_command_int_message(sys, comp, 6, 60001, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        m.MAVLink_param_set_message(sys, comp, b"SV_ALT_P", 3.0, m.MAV_PARAM_TYPE_REAL32),
        m.MAVLink_param_request_read_message(sys, comp, b"SV_ALT_P", -1),
        m.MAVLink_param_request_read_message(sys, comp, b"", 3),
        m.MAVLink_param_request_list_message(sys, comp),
        m.MAVLink_mission_count_message(sys, comp, 2, MISSION, 0),
        m.MAVLink_mission_clear_all_message(sys, comp, MISSION),
        m.MAVLink_mission_clear_all_message(sys, comp, m.MAV_MISSION_TYPE_ALL),
        m.MAVLink_mission_request_list_message(sys, comp, MISSION),
        m.MAVLink_mission_request_int_message(sys, comp, 0, MISSION),
        m.MAVLink_mission_request_message(sys, comp, 0, MISSION),
        m.MAVLink_mission_set_current_message(sys, comp, 2),
        m.MAVLink_mission_item_int_message(
            sys, comp, 0, 3, 16, 0, 1, 0, 0, 0, 0, home.latitude, home.longitude, 10, MISSION
        ),
        m.MAVLink_mission_item_int_message(
            sys, comp, 0, 3, 60002, 0, 1, 0, 0, 0, 0, 0, 0, 0, MISSION
        ),  # an unknown command
        m.MAVLink_plate_setpoint_message(sys, comp, 0.1, -0.1, 1),
        m.MAVLink_request_data_stream_message(sys, comp, m.MAV_DATA_STREAM_ALL, 0, 0),
        m.MAVLink_file_transfer_protocol_message(0, sys, comp, bytes(251)),
    ]
    if comp in (0, 1):  # messages with a target system only
        out += [
            m.MAVLink_set_mode_message(sys, 1, px4_custom_mode(2)),  # 1: CUSTOM_MODE_ENABLED
            m.MAVLink_manual_control_message(sys, 0, 0, 500, 0, 0),
        ]
    return out


@pytest.mark.timeout(90)
def test_messages_for_another_system_or_component_are_ignored(sim, dialect):
    """Commands, parameter and mission messages, plate setpoints, stream requests and stick
    input addressed to another system (2, 255) or another component (2, 190) of ours or of a
    broadcast system: no ACK, no PARAM_VALUE/PARAM_ERROR, no mission reply, nothing changes.
    The same messages to (1, 1), (1, 0) and (0, 0) are answered (the check can fail). Stick
    input for another system does not count as ours: arming in STABILIZED stays refused."""
    m = dialect
    vehicle = sim("--speedup", "5")
    conn = vehicle.connect()
    replies = Replies(conn)
    home = get_home(conn)
    mission = square_items(home)
    assert upload_plan(conn, mission).type == m.MAV_MISSION_ACCEPTED
    params = download_params(conn)
    before = snapshot(conn)

    mark = replies.mark()
    foreign = [(2, 1), (2, 0), (255, 1), (1, 2), (1, 190), (0, 2), (0, 190)]
    for sys, comp in foreign:
        for msg in addressed_messages(m, home, sys, comp):
            conn.mav.send(msg)
    sync(conn, replies)
    answered = replies.since(mark)
    assert not answered, f"messages for others were answered: {answered[:6]}"
    drain(conn, 0.3)
    after = snapshot(conn)
    assert_same_state(before, after, what="after messages for others")
    wait_msg(conn, "ATTITUDE", timeout=2)  # REQUEST_DATA_STREAM for others stopped nothing
    assert download_params(conn) == params
    assert_plan(conn, mission, "after messages for others")

    # Stick input for system 2 is not ours: STABILIZED needs ours to arm.
    set_mode(conn, "STABILIZED")
    with Streamer(conn, lambda: conn.mav.manual_control_send(2, 0, 0, 0, 0, 0), hz_sim=20.0):
        drain(conn, 0.3)
        ack = command_long(conn, m.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0)
        assert_result(ack, m.MAV_RESULT_DENIED)
    with Streamer(conn, lambda: conn.mav.manual_control_send(1, 0, 0, 0, 0, 0), hz_sim=20.0):
        drain(conn, 0.3)
        arm(conn)
        disarm(conn)
        wait_armed(conn, False)
    set_mode(conn, "POSCTL")

    # Controls: the same kinds of message addressed to us are answered.
    for target in ((1, 1), (1, 0), (0, 0)):
        mark = replies.mark()
        conn.mav.param_request_read_send(*target, b"SV_ALT_P", -1)
        conn.mav.command_long_send(*target, m.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        conn.mav.command_long_send(*target, 60000, 0, 0, 0, 0, 0, 0, 0, 0)
        conn.mav.mission_request_list_send(*target, mission_type=MISSION)
        sync(conn, replies)
        kinds = [r.get_type() for r in replies.since(mark)]
        for kind in ("PARAM_VALUE", "COMMAND_ACK", "AUTOPILOT_VERSION", "MISSION_COUNT"):
            assert kind in kinds, f"{target}: no {kind} in {kinds}"
        assert kinds.count("COMMAND_ACK") == 2, kinds
    assert_alive(vehicle, conn)


# --------------------------------------------------------------------------------------------
# MAVLink 1
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_mavlink1_frames_are_accepted_and_answered_in_mavlink2(sim, dialect):
    """A MAVLink 1 peer is served as PX4 serves it: its COMMAND_LONG is executed and ACKed,
    its PARAM_REQUEST_READ (by name and by index) and PARAM_SET answered with PARAM_VALUE, its
    MISSION_REQUEST_LIST with MISSION_COUNT and its PING with a PING; every answer addressed
    to it and framed MAVLink 2 (svquad speaks MAVLink 2 from the start, as PX4 does once it
    has switched). A MAVLink 1 command for another system, or with a broken CRC, is ignored."""
    m = dialect
    vehicle = sim("--speedup", "5")
    conn = vehicle.connect()
    replies = Replies(conn)
    me = (GCS_SYSID, GCS_COMPID)

    def v1(msg):
        frame = raw_frame(m, msg, src=me, mavlink1=True)
        assert frame[0] == 0xFE
        return frame

    conn.write(v1(m.MAVLink_heartbeat_message(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)))

    mark = replies.mark()
    conn.write(v1(long_msg(m, (1, 1), m.MAV_CMD_REQUEST_MESSAGE, 148)))
    conn.write(v1(m.MAVLink_param_request_read_message(1, 1, b"SV_ALT_P", -1)))
    conn.write(v1(m.MAVLink_param_request_read_message(1, 1, b"", 0)))
    conn.write(v1(m.MAVLink_mission_request_list_message(1, 1, 0)))
    conn.write(v1(m.MAVLink_ping_message(123456, 77, 0, 0)))
    # Ignored: for another system, and a broken CRC.
    conn.write(v1(long_msg(m, (2, 1), m.MAV_CMD_REQUEST_MESSAGE, 148)))
    broken = bytearray(v1(long_msg(m, (1, 1), m.MAV_CMD_REQUEST_MESSAGE, 148)))
    broken[-1] ^= 0xFF
    conn.write(bytes(broken))
    sync(conn, replies)
    got = replies.since(mark)
    kinds = [r.get_type() for r in got]
    assert kinds.count("COMMAND_ACK") == 1, kinds
    assert kinds.count("AUTOPILOT_VERSION") == 1, "a broken or foreign MAVLink 1 command was run"
    ack = next(r for r in got if r.get_type() == "COMMAND_ACK")
    assert (ack.command, ack.result) == (m.MAV_CMD_REQUEST_MESSAGE, m.MAV_RESULT_ACCEPTED)
    assert (ack.target_system, ack.target_component) == me
    values = [r for r in got if r.get_type() == "PARAM_VALUE"]
    assert len(values) == 2 and values[0].param_id == "SV_ALT_P", values
    assert values[1].param_index == 0, values
    count = next(r for r in got if r.get_type() == "MISSION_COUNT")
    assert (count.count, count.target_system) == (0, GCS_SYSID)
    ping = next(r for r in got if r.get_type() == "PING" and r.seq == 77)
    assert (ping.time_usec, ping.target_system, ping.target_component) == (123456, *me)
    for r in got:
        assert r.get_msgbuf()[0] == 0xFD, f"{r.get_type()} answered in MAVLink 1"

    # A MAVLink 1 PARAM_SET is applied and echoed; MAVLink 1 arm and disarm work.
    mark = replies.mark()
    conn.write(v1(m.MAVLink_param_set_message(1, 1, b"SV_ALT_P", 9.5, m.MAV_PARAM_TYPE_REAL32)))
    sync(conn, replies)
    echo = [r for r in replies.since(mark, "PARAM_VALUE") if r.param_id == "SV_ALT_P"]
    assert [e.param_value for e in echo] == [9.5], echo
    conn.write(v1(long_msg(m, (1, 1), m.MAV_CMD_COMPONENT_ARM_DISARM, 1)))
    wait_armed(conn, True)
    conn.write(v1(long_msg(m, (1, 1), m.MAV_CMD_COMPONENT_ARM_DISARM)))
    wait_armed(conn, False)
    arm_acks = [a for a in replies.since(mark, "COMMAND_ACK") if a.command == 400]
    assert [a.result for a in arm_acks] == [m.MAV_RESULT_ACCEPTED] * 2, arm_acks
    assert_alive(vehicle, conn)


# --------------------------------------------------------------------------------------------
# NaN and ±Inf: setpoints
# --------------------------------------------------------------------------------------------

# SET_ATTITUDE_TARGET's normalised thrust that balances the weight (m·g/4 = 4.63 N of 12 N).
HOVER_THRUST = 4.63 / 12.0
IGNORED = "ignored"  # a case whose bad value sits in a field the type mask ignores: accepted


def typemask(m, *names):
    mask = 0
    for name in names:
        mask |= getattr(m, f"POSITION_TARGET_TYPEMASK_{name}_IGNORE")
    return mask


def position_target_masks(m):
    """For each float field of SET_POSITION_TARGET_*: a type mask that uses it."""
    pos, vel, acc = ("X", "Y", "Z"), ("VX", "VY", "VZ"), ("AX", "AY", "AZ")
    uses_pos = typemask(m, *vel, *acc, "YAW_RATE")
    uses_vel = typemask(m, *pos, *acc, "YAW_RATE")
    uses_acc = typemask(m, *pos, *vel, "YAW_RATE")
    uses_rate = typemask(m, *vel, *acc, "YAW")
    return {
        "x": uses_pos, "y": uses_pos, "z": uses_pos, "alt": uses_pos, "yaw": uses_pos,
        "vx": uses_vel, "vy": uses_vel, "vz": uses_vel,
        "afx": uses_acc, "afy": uses_acc, "afz": uses_acc,
        "yaw_rate": uses_rate,
    }


def setpoint_cases(m, hold, hold_gpi, yaw):
    """(label, message, expected) for every float field of every setpoint message and each
    non-finite value, plus NaN in fields the mask ignores and absurd finite values."""
    masks = position_target_masks(m)
    pos, vel, acc = ("X", "Y", "Z"), ("VX", "VY", "VZ"), ("AX", "AY", "AZ")
    local = dict(
        time_boot_ms=0, target_system=1, target_component=1,
        coordinate_frame=m.MAV_FRAME_LOCAL_NED, x=hold[0], y=hold[1], z=hold[2],
        vx=0.0, vy=0.0, vz=0.0, afx=0.0, afy=0.0, afz=0.0, yaw=yaw, yaw_rate=0.0,
    )
    glob = dict(
        time_boot_ms=0, target_system=1, target_component=1,
        coordinate_frame=m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, lat_int=hold_gpi.lat,
        lon_int=hold_gpi.lon, alt=hold_gpi.relative_alt / 1e3,
        vx=0.0, vy=0.0, vz=0.0, afx=0.0, afy=0.0, afz=0.0, yaw=yaw, yaw_rate=0.0,
    )
    q = list(quaternion_from_euler(0.0, 0.0, yaw))
    att_fields = ["body_roll_rate", "body_pitch_rate", "body_yaw_rate", "thrust"]
    has_thrust_body = "thrust_body" in m.MAVLink_set_attitude_target_message.fieldnames
    att = dict(
        time_boot_ms=0, target_system=1, target_component=1, type_mask=0, q=q,
        body_roll_rate=0.0, body_pitch_rate=0.0, body_yaw_rate=0.0, thrust=HOVER_THRUST,
    )
    if has_thrust_body:
        att["thrust_body"] = [0.0, 0.0, -HOVER_THRUST]
    rates_ignored = 1 | 2 | 4
    attitude_ignored = 128

    cases = []
    for field in ["x", "y", "z", "vx", "vy", "vz", "afx", "afy", "afz", "yaw", "yaw_rate"]:
        for v in NON_FINITE:
            msg = m.MAVLink_set_position_target_local_ned_message(
                **{**local, "type_mask": masks[field], field: v}
            )
            cases.append((f"LOCAL_NED {field}={fmt(v)}", msg, "dropped"))
    for field in ["alt", "vx", "vy", "vz", "afx", "afy", "afz", "yaw", "yaw_rate"]:
        for v in NON_FINITE:
            msg = m.MAVLink_set_position_target_global_int_message(
                **{**glob, "type_mask": masks[field], field: v}
            )
            cases.append((f"GLOBAL_INT {field}={fmt(v)}", msg, "dropped"))
    for i in range(4):
        for v in NON_FINITE:
            qq = list(q)
            qq[i] = v
            msg = m.MAVLink_set_attitude_target_message(
                **{**att, "type_mask": rates_ignored, "q": qq}
            )
            cases.append((f"ATTITUDE_TARGET q[{i}]={fmt(v)}", msg, "dropped"))
    for field in att_fields:
        mask = rates_ignored if field == "thrust" else attitude_ignored
        for v in NON_FINITE:
            msg = m.MAVLink_set_attitude_target_message(**{**att, "type_mask": mask, field: v})
            cases.append((f"ATTITUDE_TARGET {field}={fmt(v)}", msg, "dropped"))
    if has_thrust_body:
        # svquad, like PX4 for a multicopter, flies the collective `thrust`; thrust_body is
        # not looked at.
        for i in range(3):
            for v in NON_FINITE:
                tb = [0.0, 0.0, -HOVER_THRUST]
                tb[i] = v
                msg = m.MAVLink_set_attitude_target_message(
                    **{**att, "type_mask": rates_ignored, "thrust_body": tb}
                )
                cases.append((f"ATTITUDE_TARGET thrust_body[{i}]={fmt(v)}", msg, IGNORED))

    # NaN in fields the type mask ignores (what MAVSDK sends): the setpoint is taken.
    uses_pos = typemask(m, *vel, *acc, "YAW_RATE")
    for field in ["vx", "vy", "vz", "afx", "afy", "afz", "yaw_rate"]:
        msg = m.MAVLink_set_position_target_local_ned_message(
            **{**local, "type_mask": uses_pos, field: NAN}
        )
        cases.append((f"LOCAL_NED ignored {field}=nan", msg, IGNORED))
    msg = m.MAVLink_set_position_target_local_ned_message(
        **{**local, "type_mask": typemask(m, *vel, *acc, "YAW"), "yaw": NAN}
    )
    cases.append(("LOCAL_NED ignored yaw=nan", msg, IGNORED))
    msg = m.MAVLink_set_attitude_target_message(
        **{**att, "type_mask": rates_ignored, "body_roll_rate": NAN, "body_yaw_rate": INF}
    )
    cases.append(("ATTITUDE_TARGET ignored rates", msg, IGNORED))

    # Absurd finite values: refused as out of range (the yaw-rate one since this test).
    for field, v in [("x", 1e6), ("y", -1e6), ("z", -1e9), ("vx", 1e6), ("vz", -1e6),
                     ("afy", 1e6), ("yaw_rate", 1e30), ("yaw_rate", -1e30)]:
        msg = m.MAVLink_set_position_target_local_ned_message(
            **{**local, "type_mask": masks[field], field: v}
        )
        cases.append((f"LOCAL_NED {field}={v:g}", msg, "dropped"))
    for field, v in [("alt", -1e9), ("alt", 1e9), ("yaw_rate", 1e30)]:
        msg = m.MAVLink_set_position_target_global_int_message(
            **{**glob, "type_mask": masks[field], field: v}
        )
        cases.append((f"GLOBAL_INT {field}={v:g}", msg, "dropped"))
    for lat, lon in [(900_000_001, hold_gpi.lon), (hold_gpi.lat, -1_800_000_001),
                     (-2**31, 2**31 - 1)]:
        msg = m.MAVLink_set_position_target_global_int_message(
            **{**glob, "type_mask": masks["alt"], "lat_int": lat, "lon_int": lon}
        )
        cases.append((f"GLOBAL_INT lat/lon {lat}/{lon}", msg, "dropped"))
    for field, v in [("body_roll_rate", 1e30), ("body_yaw_rate", -1e6), ("thrust", 1e30)]:
        mask = rates_ignored if field == "thrust" else attitude_ignored
        msg = m.MAVLink_set_attitude_target_message(**{**att, "type_mask": mask, field: v})
        cases.append((f"ATTITUDE_TARGET {field}={v:g}", msg, "dropped"))
    msg = m.MAVLink_set_attitude_target_message(
        **{**att, "type_mask": rates_ignored, "q": [1e30, 0.0, 0.0, 0.0]}
    )
    cases.append(("ATTITUDE_TARGET q=1e30", msg, "dropped"))
    return cases


def ignored_texts(replies, mark):
    return [
        t for t in replies.since(mark, "STATUSTEXT") if t.text.startswith("Setpoint ignored")
    ]


@pytest.mark.timeout(120)
def test_non_finite_and_absurd_setpoints_are_dropped_and_the_vehicle_holds(sim, dialect):
    """Hovering in OFFBOARD on a position setpoint stream: NaN, +Inf and -Inf in every float
    field of SET_POSITION_TARGET_LOCAL_NED, SET_POSITION_TARGET_GLOBAL_INT and
    SET_ATTITUDE_TARGET (with a type mask that uses the field), and absurd finite values
    (positions 10^6 m and 10^9 m away, velocities and accelerations of 10^6, a yaw rate of
    1e30 rad/s, invalid latitudes), are each dropped with a "Setpoint ignored" STATUSTEXT,
    told once for three copies (the same reason at most once per second of simulation time);
    NaN in fields the mask ignores is accepted. The vehicle does not move off its hold
    point meanwhile (every LOCAL_POSITION_NED is checked), and a stream of nothing but NaN
    setpoints does not keep OFFBOARD alive: the offboard-loss failsafe (COM_OF_LOSS_T, set
    to 5 s here, COM_OBL_RC_ACT 0 = POSCTL) takes over and the vehicle holds where it is."""
    m = dialect
    vehicle = sim(*FLIGHT)
    conn = vehicle.connect()
    replies = Replies(conn)
    # A loaded test machine may not run this process for a while: 5 s of simulation time
    # (0.5 s of wall time) before offboard counts as lost.
    conn.mav.param_set_send(1, 1, b"COM_OF_LOSS_T", 5.0, m.MAV_PARAM_TYPE_REAL32)
    wait_msg(conn, "PARAM_VALUE", lambda p: p.param_id == "COM_OF_LOSS_T" and p.param_value == 5)
    arm_and_takeoff(conn, 8.0)
    lpn = wait_msg(conn, "LOCAL_POSITION_NED")
    hold = (lpn.x, lpn.y, lpn.z)
    hold_gpi = wait_msg(conn, "GLOBAL_POSITION_INT")
    yaw = wait_msg(conn, "ATTITUDE").yaw

    worst = {"dev": 0.0, "bad": None}

    def watch(_conn, msg):
        if msg.get_type() == "LOCAL_POSITION_NED" and is_from_vehicle(msg):
            p = (msg.x, msg.y, msg.z)
            if not all(math.isfinite(v) for v in p):
                worst["bad"] = p
            else:
                worst["dev"] = max(worst["dev"], math.dist(p, hold))

    good_mask = position_target_masks(m)["x"]

    def send_hold():
        conn.mav.set_position_target_local_ned_send(
            0, 1, 1, m.MAV_FRAME_LOCAL_NED, good_mask, *hold, 0, 0, 0, 0, 0, 0, yaw, 0
        )

    failures = []
    with Streamer(conn, send_hold, hz_sim=20.0):
        drain(conn, 0.3)
        set_mode(conn, "OFFBOARD")
        wait_time(conn, 1.0)
        conn.message_hooks.append(watch)
        # The hold stream goes on meanwhile: a bad setpoint that were taken would show as a
        # missing "Setpoint ignored" (and a NaN one would poison the controller for good).
        for label, msg, expected in setpoint_cases(m, hold, hold_gpi, yaw):
            # Past the previous case's notice, so that this one's reason is told even when it
            # is the same text.
            wait_time(conn, SETPOINT_NOTICE_EVERY_S)
            mark = replies.mark()
            for _ in range(3):
                conn.mav.send(msg)
            sync(conn, replies)
            n = len(ignored_texts(replies, mark))
            want = 0 if expected == IGNORED else 1
            if n != want:
                failures.append(f"{label}: {n} 'Setpoint ignored' for 3 sent, expected {want}")
        wait_time(conn, 1.0)
        hb = wait_msg(conn, "HEARTBEAT")
    assert not failures, "\n".join(failures)
    assert worst["bad"] is None, f"position became {worst['bad']}"
    assert worst["dev"] < 0.5, f"moved {worst['dev']:.2f} m off the hold point"
    assert hb.custom_mode == px4_custom_mode(6) and is_armed(hb), "left OFFBOARD"

    # Only NaN setpoints from now on: they are not setpoints, so offboard is lost.
    nan_mask = position_target_masks(m)["x"]
    with Streamer(
        conn,
        lambda: conn.mav.set_position_target_local_ned_send(
            0, 1, 1, m.MAV_FRAME_LOCAL_NED, nan_mask, NAN, NAN, NAN, 0, 0, 0, 0, 0, 0, yaw, 0
        ),
        hz_sim=20.0,
    ):
        wait_msg(conn, "HEARTBEAT", lambda h: h.custom_mode == px4_custom_mode(3), timeout=20)
        wait_time(conn, 1.0)
    assert worst["bad"] is None, f"position became {worst['bad']}"
    assert worst["dev"] < 0.5, f"moved {worst['dev']:.2f} m off the hold point"
    assert_alive(vehicle, conn)


@pytest.mark.timeout(60)
def test_plate_setpoint_nan_keeps_and_inf_or_bad_modes_change_nothing(sim, dialect):
    """PLATE_SETPOINT (the dialect's): NaN keeps a setpoint and 255 the mode, as documented;
    ±Inf, absurd values and undefined modes refuse the whole message (a STATUSTEXT says why)
    and leave both setpoints and the mode as they were, whatever the other fields say."""
    m = dialect
    vehicle = sim("--speedup", "5")
    conn = vehicle.connect()
    replies = Replies(conn)
    conn.mav.plate_setpoint_send(1, 1, 0.05, -0.05, m.PLATE_MODE_MANUAL)
    sync(conn, replies)
    base = snapshot(conn)
    assert base.plates == (f32(0.05), f32(-0.05), m.PLATE_MODE_MANUAL), base.plates
    refused = [
        (INF, 0.1, 1), (-INF, 0.1, 1), (0.1, INF, 1), (0.1, -INF, 1), (NAN, INF, 255),
        (INF, NAN, 255), (1e30, 0.0, 255), (0.0, -1e30, 255), (0.16, 0.0, 255),
        (0.1, 0.1, 3), (0.1, 0.1, 254), (NAN, NAN, 3),
    ]
    failures = []
    for ep1, ep2, mode in refused:
        mark = replies.mark()
        conn.mav.plate_setpoint_send(1, 1, ep1, ep2, mode)
        sync(conn, replies)
        texts = [t.text for t in replies.since(mark, "STATUSTEXT")]
        if not any(t.startswith("Setpoint ignored") for t in texts):
            failures.append(f"({ep1}, {ep2}, {mode}): no refusal, STATUSTEXTs {texts}")
    after = snapshot(conn)
    assert not failures, "\n".join(failures)
    assert after.plates == base.plates, f"plates changed to {after.plates}"

    # NaN keeps: nothing moves, no complaint; then the mode changes alone.
    mark = replies.mark()
    conn.mav.plate_setpoint_send(1, 1, NAN, NAN, 255)
    conn.mav.plate_setpoint_send(1, 1, NAN, NAN, m.PLATE_MODE_LOCKED)
    conn.mav.plate_setpoint_send(1, 1, NAN, NAN, m.PLATE_MODE_MANUAL)
    sync(conn, replies)
    assert not replies.since(mark, "STATUSTEXT"), replies.since(mark, "STATUSTEXT")
    assert snapshot(conn).plates == base.plates
    assert_alive(vehicle, conn)


# --------------------------------------------------------------------------------------------
# NaN and ±Inf: command parameters
# --------------------------------------------------------------------------------------------

INT32_MAX = 2**31 - 1
CmdCase = namedtuple("CmdCase", "label kind command params frame expected bug")


def r(m, *names):
    return frozenset(getattr(m, f"MAV_RESULT_{n}") for n in names)


def vary(m, name, command, base, kind, frame, used, nan_means, inf_bug=()):
    """One case per parameter of ``base`` and per non-finite value.

    ``used``: indices of parameters the command reads (the others must not matter: the result
    is the baseline's). ``nan_means``: indices where NaN is a documented "unset" (accepted as
    the baseline is); NaN elsewhere in ``used`` and ±Inf in ``used`` are DENIED. ``inf_bug``:
    indices where ±Inf once passed as "unset" (checked by their own test below)."""
    m_ok = r(m, "ACCEPTED")
    base_result = m_ok
    cases = []
    names = ["p1", "p2", "p3", "p4", "x", "y", "z"] if kind == "int" else [
        f"p{i}" for i in range(1, 8)
    ]
    for i in range(len(base)):
        for v in NON_FINITE:
            if kind == "int" and i in (4, 5):
                continue  # x, y are integers in COMMAND_INT
            p = list(base)
            p[i] = v
            if i not in used:
                expected, bug = base_result, False
            elif math.isnan(v) and i in nan_means:
                expected, bug = base_result, False
            else:
                expected, bug = r(m, "DENIED"), (i in inf_bug and not math.isnan(v))
            label = f"{name} {kind} {names[i]}={fmt(v)}"
            cases.append(CmdCase(label, kind, command, p, frame, expected, bug))
    return cases


def ground_command_cases(m, home):
    """NAV_TAKEOFF and NAV_LAND, disarmed on the ground (both accepted there, as PX4 does:
    TAKEOFF waits for arming in AUTO.TAKEOFF, LAND switches to AUTO.LAND)."""
    h = home.altitude / 1e3
    cases = vary(m, "NAV_TAKEOFF", 22, [NAN, 0, 0, NAN, NAN, NAN, h + 5], "long", 0,
                 used={3, 6}, nan_means={3, 6}, inf_bug={3, 6})
    cases += vary(m, "NAV_TAKEOFF", 22, [NAN, 0, 0, NAN, INT32_MAX, INT32_MAX, 5.0], "int", 6,
                  used={3, 6}, nan_means={3, 6}, inf_bug={3, 6})
    cases += vary(m, "NAV_LAND", 21, [0, 0, 0, NAN, NAN, NAN, NAN], "long", 0,
                  used={3}, nan_means={3}, inf_bug={3})
    return cases


def flight_command_cases(m, home):
    """Commands sent while hovering in AUTO.LOITER, each with a baseline that changes nothing."""
    cases = vary(m, "DO_REPOSITION", 192, [-1, 0, 0, NAN, NAN, NAN, NAN], "long", 0,
                 used={0, 3, 4, 5, 6}, nan_means={0, 3, 4, 5, 6}, inf_bug={0, 3, 4, 5, 6})
    cases += vary(m, "DO_REPOSITION", 192, [-1, 0, 0, NAN, INT32_MAX, INT32_MAX, NAN], "int", 6,
                  used={0, 3, 6}, nan_means={0, 3, 6}, inf_bug={0, 3, 6})
    cases += vary(m, "DO_SET_PLATES", 46100, [NAN] * 7, "long", 0,
                  used={0, 1, 2}, nan_means={0, 1, 2})
    cases += vary(m, "DO_SET_PLATES", 46100, [NAN, NAN, NAN, NAN, 0, 0, NAN], "int", 2,
                  used={0, 1, 2}, nan_means={0, 1, 2})
    # Speed type (p1) is not looked at: every speed is a ground speed for a multicopter.
    cases += vary(m, "DO_CHANGE_SPEED", 178, [1, -1, -1, 0, 0, 0, 0], "long", 0,
                  used={1}, nan_means=set())
    unsupported_or_denied = r(m, "UNSUPPORTED", "DENIED")
    for c in vary(m, "CONDITION_YAW", 115, [90, 10, 1, 0, 0, 0, 0], "long", 0,
                  used={0, 1, 2, 3}, nan_means=set()):
        cases.append(c._replace(expected=unsupported_or_denied))
    denied = r(m, "DENIED")
    refusals = r(m, "DENIED", "TEMPORARILY_REJECTED")
    lat, lon, alt = home.latitude / 1e7, home.longitude / 1e7, home.altitude / 1e3
    for label, command, params, expected in [
        ("ARM p1=nan", 400, [NAN, 0], denied),
        ("ARM p1=nan force", 400, [NAN, 21196], denied),
        ("ARM p1=inf force", 400, [INF, 21196], denied),
        ("ARM p1=-inf", 400, [-INF, 0], denied),
        ("ARM arm p2=nan (armed already)", 400, [1, NAN], r(m, "ACCEPTED")),
        ("ARM disarm p2=nan (in the air)", 400, [0, NAN], refusals),
        ("ARM disarm p2=inf (in the air)", 400, [0, INF], refusals),
        ("DO_SET_MODE p1=nan", 176, [NAN, 3, 0], denied),
        ("DO_SET_MODE p1=inf", 176, [INF, 3, 0], denied),
        ("DO_SET_MODE p2=nan", 176, [1, NAN, 0], denied),
        ("DO_SET_MODE p2=-inf", 176, [1, -INF, 0], denied),
        ("DO_SET_HOME lat=nan", 179, [0, 0, 0, 0, NAN, lon, alt], denied),
        ("DO_SET_HOME lon=inf", 179, [0, 0, 0, 0, lat, INF, alt], denied),
        ("DO_SET_HOME alt=-inf", 179, [0, 0, 0, 0, lat, lon, -INF], denied),
        ("SET_MESSAGE_INTERVAL interval=nan", 511, [30, NAN], denied),
        ("SET_MESSAGE_INTERVAL interval=inf", 511, [30, INF], denied),
        ("SET_MESSAGE_INTERVAL id=nan", 511, [NAN, 1000], r(m, "UNSUPPORTED", "DENIED")),
        ("REQUEST_MESSAGE id=nan", 512, [NAN], denied),
        ("REQUEST_MESSAGE id=inf", 512, [INF], denied),
        ("MISSION_START p1=inf", 300, [INF, 0], denied),
        ("DO_SET_MISSION_CURRENT p1=nan", 224, [NAN, 0], denied),
        ("DO_PAUSE_CONTINUE p1=nan", 193, [NAN], denied),
    ]:
        p = list(params) + [0.0] * (7 - len(params))
        cases.append(CmdCase(label, "long", command, p, 0, expected, False))
    return cases


def run_command(conn, case):
    if case.kind == "long":
        return command_long(conn, case.command, *case.params)
    p1, p2, p3, p4, x, y, z = case.params
    return command_int(conn, case.command, case.frame, p1, p2, p3, p4, x, y, z)


def run_command_cases(conn, cases, after=None):
    failures = []
    for case in cases:
        ack = run_command(conn, case)
        if ack.result not in case.expected:
            want = sorted(result_name(e) for e in case.expected)
            failures.append(f"{case.label}: {result_name(ack.result)}, expected {want}")
        if after is not None:
            after(case, ack)
    return failures


def back_to_posctl(m, conn):
    """After an accepted TAKEOFF or LAND on the ground: back to POSCTL for the next case."""

    def after(case, ack):
        if ack.result == m.MAV_RESULT_ACCEPTED and case.command in (21, 22):
            assert_result(command_long(conn, 176, 1, 3, 0), m.MAV_RESULT_ACCEPTED)

    return after


def flown_home_and_state(conn):
    home = get_home(conn)
    return (home.latitude, home.longitude, home.altitude), snapshot(conn)


@pytest.mark.timeout(120)
def test_non_finite_command_parameters_are_refused_or_mean_unset(sim, dialect):
    """COMMAND_LONG and COMMAND_INT of NAV_TAKEOFF, NAV_LAND (on the ground), DO_REPOSITION,
    DO_SET_PLATES, DO_CHANGE_SPEED, CONDITION_YAW, COMPONENT_ARM_DISARM, DO_SET_MODE,
    DO_SET_HOME, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE and the mission commands (in flight),
    NaN, +Inf and -Inf in each parameter in turn: NaN where the command defines it as unset
    is accepted as the baseline is (and changes nothing more than the baseline); a parameter
    the command does not use does not matter; a used parameter without a NaN meaning (and
    ±Inf in DO_SET_PLATES, DO_CHANGE_SPEED, ARM/DISARM, ...) is DENIED. Throughout, nothing
    moves: the vehicle stays on the ground and disarmed, then holds its hover, heading,
    plates, mode and home; it never disarms in the air. (±Inf in what TAKEOFF,
    LAND and REPOSITION use has its own test below.)"""
    m = dialect
    vehicle = sim(*FLIGHT)
    conn = vehicle.connect()
    home = get_home(conn)
    ground = [c for c in ground_command_cases(m, home) if not c.bug]
    after = back_to_posctl(m, conn)
    failures = run_command_cases(conn, ground, after)
    on_ground = snapshot(conn)
    assert not on_ground.armed and abs(on_ground.pos[2]) < 0.2, on_ground
    assert on_ground.custom_mode == px4_custom_mode(3), on_ground

    arm_and_takeoff(conn, 8.0)
    set_mode(conn, "LOITER")
    wait_time(conn, 1.0)
    home_before, before = flown_home_and_state(conn)
    failures += run_command_cases(conn, [c for c in flight_command_cases(m, home) if not c.bug])
    home_after, after_state = flown_home_and_state(conn)
    assert not failures, "\n".join(failures)
    assert home_after == home_before, "home moved"
    assert_same_state(before, after_state, pos_tol=0.5, what="after non-finite commands")
    wait_msg(conn, "ATTITUDE", timeout=2)  # SET_MESSAGE_INTERVAL refusals stopped nothing
    assert_alive(vehicle, conn)


@pytest.mark.timeout(120)
def test_infinite_takeoff_land_and_reposition_parameters_are_denied(sim, dialect):
    """±Inf in a parameter NAV_TAKEOFF, NAV_LAND or DO_REPOSITION uses (yaw, altitude,
    latitude, longitude, speed) is DENIED and changes nothing, as for mission items
    (MAV_MISSION_INVALID_PARAMn) and DO_SET_PLATES; NaN keeps its meaning."""
    m = dialect
    vehicle = sim(*FLIGHT)
    conn = vehicle.connect()
    home = get_home(conn)
    after = back_to_posctl(m, conn)
    failures = run_command_cases(conn, [c for c in ground_command_cases(m, home) if c.bug], after)
    arm_and_takeoff(conn, 8.0)
    set_mode(conn, "LOITER")
    before = snapshot(conn)
    failures += run_command_cases(conn, [c for c in flight_command_cases(m, home) if c.bug])
    assert not failures, "\n".join(failures)
    assert_same_state(before, snapshot(conn), pos_tol=0.5, what="after infinite parameters")


# --------------------------------------------------------------------------------------------
# Parameters: non-finite values, 16-character names, undefined types
# --------------------------------------------------------------------------------------------


def int_bits(v):
    """The INT32 value whose bytes are float ``v``'s (PX4's byte-wise encoding)."""
    return struct.unpack("<i", struct.pack("<f", v))[0]


def param_replies(replies, mark, name):
    got = replies.since(mark)
    errors = [g for g in got if g.get_type() == "PARAM_ERROR" and g.param_id == name]
    values = [g for g in got if g.get_type() == "PARAM_VALUE" and g.param_id == name]
    return errors, values


@pytest.mark.timeout(60)
def test_param_set_with_non_finite_or_absurd_values_gets_param_error_and_changes_nothing(
    sim, dialect
):
    """PARAM_SET of NaN, ±Inf and ±1e30 (REAL32 parameters), of the bytes of NaN and ±Inf as
    an INT32 (integer parameters), and of NaN typed REAL32 for an integer parameter: each is
    answered with PARAM_ERROR (VALUE_OUT_OF_RANGE, TYPE_MISMATCH) addressed to the sender,
    then the unchanged value; every parameter downloads unchanged afterwards."""
    m = dialect
    vehicle = sim("--speedup", "5")
    conn = vehicle.connect()
    replies = Replies(conn)
    before = download_params(conn)
    real, int32 = m.MAV_PARAM_TYPE_REAL32, m.MAV_PARAM_TYPE_INT32
    cases = []
    for name in ("SV_ALT_P", "MIS_TAKEOFF_ALT", "MPC_XY_VEL_MAX", "SV_PLATE_TRAVEL"):
        for v in (*NON_FINITE, 1e30, -1e30, 3.4e38):
            cases.append((name, v, real, m.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE))
    for name in ("NAV_DLL_ACT", "SIM_MODEL", "GF_ACTION"):
        for v in NON_FINITE:
            bits = struct.unpack("<f", struct.pack("<i", int_bits(v)))[0]
            cases.append((name, bits, int32, m.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE))
        cases.append((name, NAN, real, m.MAV_PARAM_ERROR_TYPE_MISMATCH))
    failures = []
    for name, value, ptype, error in cases:
        mark = replies.mark()
        conn.mav.param_set_send(1, 1, name.encode(), value, ptype)
        sync(conn, replies)
        errors, values = param_replies(replies, mark, name)
        label = f"{name} = {value!r} (type {ptype})"
        if [e.error for e in errors] != [error]:
            failures.append(f"{label}: PARAM_ERRORs {[e.error for e in errors]}, want [{error}]")
        elif (errors[0].target_system, errors[0].target_component) != (GCS_SYSID, GCS_COMPID):
            failures.append(f"{label}: PARAM_ERROR addressed to {errors[0].target_system}")
        old_bits, old_type = before[name]
        echo = [(struct.unpack("<I", struct.pack("<f", v.param_value))[0], v.param_type)
                for v in values]
        if echo != [(old_bits, old_type)]:
            failures.append(f"{label}: echoed {echo}, old value {(old_bits, old_type)}")
    assert not failures, "\n".join(failures)
    assert download_params(conn) == before
    assert_alive(vehicle, conn)


@pytest.mark.timeout(60)
def test_sixteen_character_parameter_names_without_a_nul(sim, dialect):
    """Names filling all 16 bytes of param_id (no terminating NUL): the existing ones
    (COM_DISARM_PRFLT, MPC_Z_VEL_MAX_DN, MPC_Z_VEL_MAX_UP) are read by name and set, and
    echoed with all 16 characters; 16-character names that do not exist (one an existing
    15-character name plus a letter, one unknown) get PARAM_ERROR DOES_NOT_EXIST with the
    name echoed, and so does a 15-character prefix of a 16-character name. Bytes after a
    NUL are not part of the name (C-string semantics, as PX4). Nothing else changes."""
    m = dialect
    vehicle = sim("--speedup", "5")
    conn = vehicle.connect()
    replies = Replies(conn)
    before = download_params(conn)
    sixteen = [n for n in before if len(n) == 16]
    assert {"COM_DISARM_PRFLT", "MPC_Z_VEL_MAX_DN", "MPC_Z_VEL_MAX_UP"} <= set(sixteen), sixteen

    for name in sixteen:
        raw = name.encode()
        assert len(raw) == 16
        mark = replies.mark()
        conn.mav.param_request_read_send(1, 1, raw, -1)
        sync(conn, replies)
        errors, values = param_replies(replies, mark, name)
        assert not errors and len(values) == 1, (name, errors, values)
        assert values[0].get_msgbuf()[10 + 8 : 10 + 8 + 16] == raw, "name not sent in full"

    real = m.MAV_PARAM_TYPE_REAL32
    mark = replies.mark()
    conn.mav.param_set_send(1, 1, b"MPC_Z_VEL_MAX_UP", 2.5, real)
    sync(conn, replies)
    errors, values = param_replies(replies, mark, "MPC_Z_VEL_MAX_UP")
    assert not errors and [v.param_value for v in values] == [2.5], (errors, values)
    now = download_params(conn)
    assert {k for k in now if now[k] != before[k]} == {"MPC_Z_VEL_MAX_UP"}

    for raw, echoed in [
        (b"MIS_TAKEOFF_ALTX", "MIS_TAKEOFF_ALTX"),
        (b"SV_NO_SUCH_PARAM", "SV_NO_SUCH_PARAM"),
        (b"MPC_Z_VEL_MAX_U", "MPC_Z_VEL_MAX_U"),
    ]:
        for request in ("set", "read"):
            mark = replies.mark()
            if request == "set":
                conn.mav.param_set_send(1, 1, raw, 3.0, real)
            else:
                conn.mav.param_request_read_send(1, 1, raw, -1)
            sync(conn, replies)
            got = replies.since(mark)
            errors = [g for g in got if g.get_type() == "PARAM_ERROR"]
            values = [g for g in got if g.get_type() == "PARAM_VALUE"]
            assert not values, f"{raw} {request}: {values}"
            assert [(e.param_id, e.error) for e in errors] == [
                (echoed, m.MAV_PARAM_ERROR_DOES_NOT_EXIST)
            ], f"{raw} {request}: {errors}"

    # After a NUL the bytes do not count: this sets SV_ALT_P.
    mark = replies.mark()
    conn.mav.param_set_send(1, 1, b"SV_ALT_P\x00GARBAGE", 9.0, real)
    sync(conn, replies)
    errors, values = param_replies(replies, mark, "SV_ALT_P")
    assert not errors and [v.param_value for v in values] == [9.0], (errors, values)

    for name, value in (("MPC_Z_VEL_MAX_UP", 3.0), ("SV_ALT_P", f32(10.1))):
        conn.mav.param_set_send(1, 1, name.encode(), value, real)
    sync(conn, replies)
    assert download_params(conn) == before
    assert_alive(vehicle, conn)


@pytest.mark.timeout(60)
def test_undefined_param_and_mission_types_are_answered_with_an_error(sim, dialect):
    """A PARAM_SET with a param_type that MAV_PARAM_TYPE does not define (0, 99) is a set
    "of the wrong type": PARAM_ERROR and the old value, as the README says. MISSION_COUNT,
    MISSION_REQUEST_LIST, MISSION_REQUEST_INT and MISSION_CLEAR_ALL with an undefined
    mission_type (99) get a MISSION_ACK with an error (as svquad does for the types it does
    not serve). Nothing changes."""
    m = dialect
    vehicle = sim("--speedup", "5")
    conn = vehicle.connect()
    replies = Replies(conn)
    before = download_params(conn)
    failures = []
    for ptype in (0, 99):
        mark = replies.mark()
        conn.mav.send(m.MAVLink_param_set_message(1, 1, b"SV_ALT_P", 3.0, ptype))
        sync(conn, replies)
        errors, values = param_replies(replies, mark, "SV_ALT_P")
        if len(errors) != 1 or [v.param_value for v in values] != [f32(10.1)]:
            failures.append(f"PARAM_SET type {ptype}: PARAM_ERROR {errors}, PARAM_VALUE {values}")
    for msg in (
        m.MAVLink_mission_count_message(1, 1, 2, 99, 0),
        m.MAVLink_mission_request_list_message(1, 1, 99),
        m.MAVLink_mission_request_int_message(1, 1, 0, 99),
        m.MAVLink_mission_clear_all_message(1, 1, 99),
    ):
        mark = replies.mark()
        conn.mav.send(msg)
        sync(conn, replies)
        acks = replies.since(mark, "MISSION_ACK")
        if len(acks) != 1 or acks[0].type == m.MAV_MISSION_ACCEPTED:
            failures.append(f"{msg.get_type()} type 99: MISSION_ACKs {[a.type for a in acks]}")
    assert not failures, "\n".join(failures)
    assert download_params(conn) == before
    assert_alive(vehicle, conn)


# --------------------------------------------------------------------------------------------
# NaN and ±Inf: mission items
# --------------------------------------------------------------------------------------------


def item_cases(m, home):
    """(label, mission_type, item, expected MISSION_ACK) for NaN/±Inf in each parameter of the
    mission, fence and rally items svquad stores."""
    lat, lon = home.latitude, home.longitude
    n_lat, n_lon = offset_latlon_e7(lat, lon, 10.0, 0.0)
    A = m.MAV_MISSION_ACCEPTED
    bad = {
        1: m.MAV_MISSION_INVALID_PARAM1,
        2: m.MAV_MISSION_INVALID_PARAM2,
        3: m.MAV_MISSION_INVALID_PARAM3,
        4: m.MAV_MISSION_INVALID_PARAM4,
        7: m.MAV_MISSION_INVALID_PARAM7,
    }
    field = {1: "p1", 2: "p2", 3: "p3", 4: "p4", 7: "z"}
    specs = [
        # name, type, base item, {param: (NaN result, ±Inf result)}
        ("NAV_WAYPOINT", MISSION, PlanItem(16, 3, 0, 0, 0, NAN, n_lat, n_lon, 10),
         {1: (A, bad[1]), 2: (A, bad[2]), 3: (A, A), 4: (A, bad[4]), 7: (A, bad[7])}),
        ("NAV_TAKEOFF", MISSION, PlanItem(22, 3, 0, 0, 0, NAN, lat, lon, 10),
         {1: (A, A), 4: (A, bad[4]), 7: (A, bad[7])}),
        ("NAV_LAND", MISSION, PlanItem(21, 3, 0, 0, 0, NAN, lat, lon, 0),
         {4: (A, bad[4]), 7: (A, bad[7])}),
        ("NAV_LOITER_TIME", MISSION, PlanItem(19, 3, 5, 0, 0, 0, n_lat, n_lon, 10),
         {1: (A, bad[1]), 7: (A, bad[7])}),
        ("NAV_LOITER_UNLIM", MISSION, PlanItem(17, 3, 0, 0, 0, NAN, n_lat, n_lon, 10),
         {4: (A, bad[4]), 7: (A, bad[7])}),
        ("DO_CHANGE_SPEED", MISSION, PlanItem(178, 2, 1, 5, -1, 0, 0, 0, 0),
         {1: (A, A), 2: (A, bad[2])}),
        ("DO_SET_PLATES", MISSION, PlanItem(46100, 2, 0.05, 0.0, 0, 0, 0, 0, 0),
         {1: (A, bad[1]), 2: (A, bad[2]), 3: (A, bad[3])}),
        ("DO_JUMP", MISSION, PlanItem(177, 2, 0, 1, 0, 0, 0, 0, 0),
         {1: (bad[1], bad[1]), 2: (bad[2], bad[2])}),
        ("NAV_DELAY", MISSION, PlanItem(93, 2, 3, -1, -1, -1, 0, 0, 0),
         {1: (bad[1], bad[1])}),
        ("FENCE_CIRCLE_INCLUSION", 1, PlanItem(5003, 0, 100, 0, 0, 0, lat, lon, 0),
         {1: (bad[1], bad[1])}),
        ("RALLY_POINT", 2, PlanItem(5100, 3, 0, 0, 0, 0, n_lat, n_lon, 15),
         {7: (A, bad[7])}),
    ]
    cases = []
    for name, mission_type, base, params in specs:
        for index, (nan_result, inf_result) in params.items():
            for v in NON_FINITE:
                item = base._replace(**{field[index]: v})
                expected = nan_result if math.isnan(v) else inf_result
                cases.append((f"{name} {field[index]}={fmt(v)}", mission_type, item, expected))
    return cases


@pytest.mark.timeout(90)
def test_non_finite_mission_item_parameters_are_refused_or_stored_bit_for_bit(sim, dialect):
    """MISSION_ITEM_INT of every mission, fence and rally item kind svquad stores, NaN, +Inf
    and -Inf in each parameter it reads (and in some it does not): NaN where the item defines
    it ("keep", "default", "none") and any value in an unused parameter are accepted and
    stored bit for bit (the download returns the NaN); ±Inf, and NaN where it means nothing
    (a jump target, a delay, a fence radius), end the upload with the MISSION_ACK code
    naming the parameter (MAV_MISSION_INVALID_PARAMn) and leave the stored plan as it was."""
    m = dialect
    vehicle = sim("--speedup", "5")
    conn = vehicle.connect()
    home = get_home(conn)
    reference = square_items(home)
    assert upload_plan(conn, reference).type == m.MAV_MISSION_ACCEPTED
    plans = {MISSION: reference, 1: [], 2: []}
    failures = []
    for label, mission_type, item, expected in item_cases(m, home):
        items = [item] if mission_type else [reference[0], item]
        ack = upload_plan(conn, items, mission_type)
        if ack.type != expected:
            failures.append(f"{label}: MISSION_ACK {ack.type}, expected {expected}")
            continue
        if expected == m.MAV_MISSION_ACCEPTED:
            got, _ = download_plan(conn, mission_type)
            if [plan_item_key(i) for i in got] != [plan_item_key(i) for i in items]:
                failures.append(f"{label}: stored {got}, uploaded {items}")
            plans[mission_type] = items
        else:
            got, _ = download_plan(conn, mission_type)
            keys = [plan_item_key(i) for i in plans[mission_type]]
            if [plan_item_key(i) for i in got] != keys:
                failures.append(f"{label}: a refused upload changed the stored plan")
    assert not failures, "\n".join(failures)
    assert_alive(vehicle, conn)


# --------------------------------------------------------------------------------------------
# Absurd values
# --------------------------------------------------------------------------------------------


def fastest(conn, sim_s, start=None):
    """Largest horizontal speed, climb rate and yaw rate seen over ``sim_s`` of sim time, and
    the last GLOBAL_POSITION_INT; every value is checked to be finite."""
    t0 = wait_msg(conn, "ATTITUDE").time_boot_ms if start is None else start
    speed = climb = yaw_rate = 0.0
    last = None
    while True:
        msg = wait_msg(conn, ["GLOBAL_POSITION_INT", "ATTITUDE"], timeout=10)
        if msg.get_type() == "GLOBAL_POSITION_INT":
            vals = (msg.vx, msg.vy, msg.vz, msg.lat, msg.lon, msg.relative_alt)
            assert all(math.isfinite(v) for v in vals), msg
            speed = max(speed, math.hypot(msg.vx, msg.vy) / 100)
            climb = max(climb, -msg.vz / 100)
            last = msg
        else:
            assert all(math.isfinite(v) for v in (msg.roll, msg.pitch, msg.yaw)), msg
            yaw_rate = max(yaw_rate, abs(msg.yawspeed))
        if msg.time_boot_ms - t0 >= sim_s * 1e3 and last is not None:
            return speed, climb, yaw_rate, last


@pytest.mark.timeout(120)
def test_absurd_targets_are_refused_and_absurd_speeds_clamped(sim, dialect):
    """Hovering in AUTO.LOITER inside a 300 m geofence. Decisions (PX4 has no such checks
    for most of these; svquad is a simulator of a small vehicle and refuses what it cannot
    mean):

    * refused (DENIED), nothing moves: DO_REPOSITION to −1e9 m or +1e9 m AMSL, to −1e9 m
      relative, to a point 10^6 m away, to latitude 100° or longitude 200° (COMMAND_INT and
      COMMAND_LONG with 1e30°), DO_SET_HOME 10^9 m down, DO_CHANGE_SPEED −1e9 m/s,
      DO_SET_PLATES 1e30 m (and PLATE_SETPOINT 1e30 m: refused with a STATUSTEXT),
      NAV_TAKEOFF to 1e9 m (on the ground); NAV_TAKEOFF to −1e9 m climbs to the minimum takeoff
      altitude once armed, as PX4's;
    * clamped, as PX4 clamps them to MPC_XY_VEL_MAX and to the stick range: DO_CHANGE_SPEED
      1e9 m/s and a DO_REPOSITION at 1e9 m/s fly no faster than MPC_XY_VEL_MAX (12 m/s);
      MANUAL_CONTROL at ±32767 (the range is ±1000) flies full stick, no more;
    * wrapped: DO_REPOSITION yaw 1e30 names a heading like any angle (PX4 wraps it too): the
      vehicle turns to wrap_pi(1e30) and holds its position.

    Throughout, every reported value stays finite, the geofence is never breached, the
    vehicle ends armed in LOITER, at its place and altitude."""
    m = dialect
    vehicle = sim(*FLIGHT)
    conn = vehicle.connect()
    replies = Replies(conn)
    home = get_home(conn)
    h = home.altitude / 1e3
    fence = [PlanItem(5003, 0, 300.0, 0, 0, 0, home.latitude, home.longitude, 0)]
    assert upload_plan(conn, fence, 1).type == m.MAV_MISSION_ACCEPTED
    failures = []

    def expect(ack, *results, what):
        if ack.result not in [getattr(m, f"MAV_RESULT_{x}") for x in results]:
            failures.append(f"{what}: {result_name(ack.result)}, expected {results}")

    # Beyond 1,000 m above home is refused; below home PX4 takes the minimum takeoff altitude
    # (navigator takeoff.cpp), and so does svquad: the vehicle waits in AUTO.TAKEOFF to be armed.
    ack = command_long(conn, 22, NAN, 0, 0, NAN, NAN, NAN, 1e9)
    expect(ack, "DENIED", what="takeoff 1e9")
    assert snapshot(conn).custom_mode == px4_custom_mode(3)
    ack = command_long(conn, 22, NAN, 0, 0, NAN, NAN, NAN, -1e9)
    expect(ack, "ACCEPTED", what="takeoff -1e9")
    assert snapshot(conn).custom_mode == px4_custom_mode(4, 2)
    set_mode(conn, "POSCTL")

    arm_and_takeoff(conn, 10.0)
    set_mode(conn, "LOITER")
    wait_time(conn, 1.0)
    before = snapshot(conn)
    home_before = get_home(conn)
    lat, lon = home.latitude, home.longitude
    far_lat, far_lon = offset_latlon_e7(lat, lon, 1e6, 0.0)
    int_cases = [
        ("AMSL -1e9", m.MAV_FRAME_GLOBAL_INT, INT32_MAX, INT32_MAX, -1e9),
        ("AMSL +1e9", m.MAV_FRAME_GLOBAL_INT, INT32_MAX, INT32_MAX, 1e9),
        ("relative -1e9", m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, INT32_MAX, INT32_MAX, -1e9),
        ("10^6 m north", m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, far_lat, far_lon, 10.0),
        ("latitude 100 deg", m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 1_000_000_000, lon, 10.0),
        ("longitude 200 deg", m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, lat, 2_000_000_000, 10.0),
        ("INT32_MIN", m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -(2**31), -(2**31), 10.0),
    ]
    for what, frame, x, y, z in int_cases:
        ack = command_int(conn, 192, frame, -1, 0, 0, NAN, x, y, z)
        expect(ack, "DENIED", what=f"reposition {what}")
    ack = command_long(conn, 192, -1, 0, 0, NAN, 1e30, 1e30, NAN)
    expect(ack, "DENIED", what="reposition 1e30 deg")
    ack = command_long(conn, 179, 0, 0, 0, 0, lat / 1e7, lon / 1e7, h - 1e9)
    expect(ack, "DENIED", what="set home 1e9 m down")
    expect(command_long(conn, 178, 1, -1e9, -1, 0), "DENIED", what="speed -1e9")
    expect(command_long(conn, 46100, 1e30, NAN, NAN), "DENIED", what="plates 1e30")
    mark = replies.mark()
    conn.mav.plate_setpoint_send(1, 1, 1e30, -1e30, 255)
    sync(conn, replies)
    if not any(t.text.startswith("Setpoint ignored") for t in replies.since(mark, "STATUSTEXT")):
        failures.append("PLATE_SETPOINT 1e30: no refusal")
    after = snapshot(conn)
    assert not failures, "\n".join(failures)
    assert_same_state(before, after, pos_tol=0.5, what="after absurd targets")
    home_after = get_home(conn)
    assert (home_after.latitude, home_after.longitude, home_after.altitude) == (
        home_before.latitude, home_before.longitude, home_before.altitude
    )

    # Yaw 1e30: a heading like any other.
    heading = wrap_pi(math.fmod(f32(1e30) + math.pi, 2 * math.pi) - math.pi)
    assert_result(command_long(conn, 192, -1, 0, 0, 1e30, NAN, NAN, NAN), m.MAV_RESULT_ACCEPTED)
    att = wait_msg(conn, "ATTITUDE", lambda a: abs(wrap_pi(a.yaw - heading)) < 0.05,
                   timeout=30, hold_s=1.0)
    assert math.isfinite(att.yaw)
    held = snapshot(conn)
    assert math.dist(held.pos, before.pos) < 0.5, (held.pos, before.pos)

    # Speeds: clamped to MPC_XY_VEL_MAX.
    vmax = 12.0
    limit = 1.1 * vmax + 0.5
    assert_result(command_long(conn, 178, 1, 1e9, -1, 0), m.MAV_RESULT_ACCEPTED)
    east_lat, east_lon = offset_latlon_e7(lat, lon, 0.0, 120.0)
    frame = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert_result(command_int(conn, 192, frame, -1, 0, 0, NAN, east_lat, east_lon, 10.0),
                  m.MAV_RESULT_ACCEPTED)
    speed, _, _, at = fastest(conn, 16.0)
    assert speed <= limit, f"{speed:.1f} m/s after DO_CHANGE_SPEED 1e9"
    assert speed >= vmax - 2.0, f"only {speed:.1f} m/s: the speed was not taken at all"
    assert ground_distance_m(at.lat, at.lon, east_lat, east_lon) < 2.5
    assert_result(command_int(conn, 192, frame, 1e9, 0, 0, NAN, lat, lon, 10.0),
                  m.MAV_RESULT_ACCEPTED)
    speed, _, _, at = fastest(conn, 16.0)
    assert speed <= limit, f"{speed:.1f} m/s after DO_REPOSITION at 1e9 m/s"
    assert ground_distance_m(at.lat, at.lon, lat, lon) < 2.5

    # Sticks beyond their range: full stick, no more (POSCTL: velocity, climb and yaw rate).
    set_mode(conn, "POSCTL")
    sticks = {"v": (32767, -32768, 32767, 32767)}
    with Streamer(conn, lambda: conn.mav.manual_control_send(1, *sticks["v"], 0), hz_sim=20.0):
        speed, climb, yaw_rate, _ = fastest(conn, 2.5)
        sticks["v"] = (-32768, 32767, 500, -32768)
        speed2, _, yaw_rate2, _ = fastest(conn, 2.5)
        sticks["v"] = (0, 0, 500, 0)
        wait_time(conn, 3.0)
    assert max(speed, speed2) <= limit, f"{max(speed, speed2):.1f} m/s from sticks at 32767"
    assert climb <= 1.1 * 3.0 + 0.5, f"climbed at {climb:.1f} m/s (MPC_Z_VEL_MAX_UP 3)"
    assert max(yaw_rate, yaw_rate2) <= 2.618 * 1.2 + 0.2, f"yawed at {yaw_rate:.2f} rad/s"
    assert speed >= 3.0, "the sticks did nothing at all"
    set_mode(conn, "LOITER")

    end = snapshot(conn)
    assert end.armed and end.custom_mode == px4_custom_mode(4, 3), end
    texts = [t.text for t in replies.msgs if t.get_type() == "STATUSTEXT"]
    assert not any("Geofence" in t for t in texts), texts
    gpi = wait_msg(conn, "GLOBAL_POSITION_INT")
    assert ground_distance_m(gpi.lat, gpi.lon, lat, lon) < 300
    assert_alive(vehicle, conn)


# --------------------------------------------------------------------------------------------
# Commands in the wrong state
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(120)
def test_commands_in_the_wrong_state_are_refused_or_harmless(sim, dialect):
    """What PX4 does, and svquad with it:

    * on the ground, disarmed, no mission: MISSION_START, AUTO.MISSION, DO_PAUSE_CONTINUE
      (continue) are DENIED (no mission), DO_SET_MISSION_CURRENT is FAILED (out of range, as
      its definition says); DO_REPOSITION is DENIED
      (not flying); OFFBOARD without setpoints is TEMPORARILY_REJECTED; DISARM when disarmed
      is ACCEPTED and changes nothing; NAV_LAND is ACCEPTED (AUTO.LAND) and nothing moves;
      NAV_TAKEOFF is ACCEPTED (PX4 and QGroundControl: AUTO.TAKEOFF waits for arming) and
      the vehicle does not leave the ground while disarmed;
    * flying: ARM is ACCEPTED (already armed: a no-op, PX4's TRANSITION_NOT_CHANGED), a
      DISARM without force is refused (PX4: TEMPORARILY_REJECTED, svquad: DENIED) and the
      vehicle stays armed and in the air; MISSION_START without a mission, OFFBOARD without
      setpoints and STABILIZED without stick input are refused and the mode stays LOITER;
      DO_SET_MISSION_CURRENT past the end of a mission is FAILED;
    * landed again and disarmed: DISARM is ACCEPTED, a no-op."""
    m = dialect
    vehicle = sim(*FLIGHT)
    conn = vehicle.connect()
    D, T, A = m.MAV_RESULT_DENIED, m.MAV_RESULT_TEMPORARILY_REJECTED, m.MAV_RESULT_ACCEPTED
    F = m.MAV_RESULT_FAILED
    failures = []

    def expect(ack, results, what):
        if ack.result not in results:
            failures.append(f"{what}: {result_name(ack.result)}, expected "
                            f"{[result_name(x) for x in results]}")

    before = snapshot(conn)
    expect(command_long(conn, 300, 0, 0), [D], "MISSION_START, no mission")
    expect(command_long(conn, 176, 1, 4, 4), [D], "AUTO.MISSION, no mission")
    expect(command_long(conn, 193, 1), [D], "DO_PAUSE_CONTINUE continue, no mission")
    expect(command_long(conn, 224, 3, 0), [F], "DO_SET_MISSION_CURRENT, no mission")
    expect(command_long(conn, 192, -1, 0, 0, NAN, NAN, NAN, NAN), [D], "DO_REPOSITION landed")
    expect(command_long(conn, 176, 1, 6, 0), [T], "OFFBOARD without setpoints")
    expect(command_long(conn, 400, 0, 0), [A], "DISARM when disarmed")
    assert_same_state(before, snapshot(conn), what="refused commands on the ground")
    expect(command_long(conn, 21, 0, 0, 0, NAN, NAN, NAN, NAN), [A], "NAV_LAND on the ground")
    wait_time(conn, 1.0)
    landed = snapshot(conn)
    assert not landed.armed and landed.custom_mode == px4_custom_mode(4, 6), landed
    assert math.dist(landed.pos, before.pos) < 0.05
    home = get_home(conn)
    ack = command_long(conn, 22, NAN, 0, 0, NAN, NAN, NAN, home.altitude / 1e3 + 5)
    expect(ack, [A], "NAV_TAKEOFF disarmed")
    wait_time(conn, 3.0)
    waiting = snapshot(conn)
    assert not waiting.armed and waiting.custom_mode == px4_custom_mode(4, 2), waiting
    assert math.dist(waiting.pos, before.pos) < 0.05, "climbed while disarmed"
    set_mode(conn, "POSCTL")

    arm_and_takeoff(conn, 6.0)
    set_mode(conn, "LOITER")
    wait_time(conn, 1.0)
    flying = snapshot(conn)
    expect(command_long(conn, 400, 1, 0), [A], "ARM when armed")
    expect(command_long(conn, 400, 0, 0), [D, T], "DISARM in the air")
    expect(command_long(conn, 300, 0, 0), [D], "MISSION_START in the air, no mission")
    expect(command_long(conn, 176, 1, 6, 0), [T], "OFFBOARD in the air without setpoints")
    expect(command_long(conn, 176, 1, 7, 0), [D], "STABILIZED without sticks")
    wait_time(conn, 1.0)
    assert_same_state(flying, snapshot(conn), pos_tol=0.5, what="refused commands in the air")
    assert upload_plan(conn, square_items(home)).type == m.MAV_MISSION_ACCEPTED
    expect(command_long(conn, 224, 99, 0), [F], "DO_SET_MISSION_CURRENT past the end")
    cur = wait_msg(conn, "MISSION_CURRENT")
    assert cur.seq == 0, cur
    assert not failures, "\n".join(failures)

    assert_result(command_long(conn, 21, 0, 0, 0, NAN, NAN, NAN, NAN), A)
    wait_armed(conn, False, timeout=60)
    expect(command_long(conn, 400, 0, 0), [A], "DISARM after landing")
    assert not failures, "\n".join(failures)
    assert_alive(vehicle, conn)


@pytest.mark.timeout(90)
def test_a_takeoff_command_in_flight_never_descends(sim, dialect):
    """Hovering at 10 m, NAV_TAKEOFF with the default altitude (NaN: MIS_TAKEOFF_ALT 2.5 m)
    and with 5 m above home: PX4's takeoff never goes down ("Already higher than takeoff
    altitude"): the vehicle stays at 10 m."""
    m = dialect
    conn = sim(*FLIGHT).connect()
    home = arm_and_takeoff(conn, 10.0)
    for p7 in (NAN, home.altitude / 1e3 + 5.0):
        ack = command_long(conn, 22, NAN, 0, 0, NAN, NAN, NAN, p7)
        t0 = wait_msg(conn, "ATTITUDE").time_boot_ms
        lowest = min(
            -p.z
            for p in [wait_msg(conn, "LOCAL_POSITION_NED") for _ in range(90)]
            if p.time_boot_ms >= t0
        )
        result = result_name(ack.result)
        assert lowest > 9.0, f"NAV_TAKEOFF p7={p7} ({result}): down to {lowest:.1f} m"


# --------------------------------------------------------------------------------------------
# Duplicated and replayed mission items
# --------------------------------------------------------------------------------------------


def mission_traffic(replies, mark):
    return [
        (g.get_type(), getattr(g, "seq", None), getattr(g, "type", None))
        for g in replies.since(mark)
        if g.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK") and g.target_system == GCS_SYSID
    ]


@pytest.mark.timeout(90)
def test_duplicated_and_replayed_mission_items_leave_exactly_the_upload(sim, dialect):
    """An upload whose partner sends item 0 twice, a changed copy of item 1 right after item 1,
    and stale copies of items 0 and 1 after item 2: the vehicle asks for each item once, in
    order, ignores the repeats (PX4), acknowledges once with ACCEPTED, and stores exactly the
    upload (downloaded bit for bit). After the upload: the last item again is answered with
    ACCEPTED again (its ACK may have been lost), the same opaque id; another old item, and
    an item past the end, are ignored. A replayed complete upload is ACCEPTED with the same
    opaque id; a MISSION_COUNT replayed halfway restarts the upload from item 0. The stored
    mission always downloads identical to the last complete upload."""
    m = dialect
    vehicle = sim("--speedup", "5")
    conn = vehicle.connect()
    replies = Replies(conn)
    home = get_home(conn)
    mission = square_items(home)
    changed = [i._replace(p1=7.0, z=33.0) for i in mission]
    A = m.MAV_MISSION_ACCEPTED

    mark = replies.mark()
    conn.mav.mission_count_send(1, 1, len(mission), mission_type=MISSION)
    served = set()
    deadline = time.monotonic() + 15
    ack = None
    while ack is None:
        assert time.monotonic() < deadline, mission_traffic(replies, mark)
        msg = conn.recv_match(
            type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=0.5
        )
        if msg is None or not is_from_vehicle(msg) or msg.target_system != GCS_SYSID:
            continue
        if msg.get_type() == "MISSION_ACK":
            ack = msg
            break
        seq = msg.seq
        assert seq not in served, f"item {seq} requested twice: {mission_traffic(replies, mark)}"
        served.add(seq)
        send_plan_item(conn, mission[seq], seq)
        if seq == 0:
            send_plan_item(conn, mission[0], 0)
        elif seq == 1:
            send_plan_item(conn, changed[1], 1)
        elif seq == 2:
            send_plan_item(conn, changed[0], 0)
            send_plan_item(conn, changed[1], 1)
    sync(conn, replies)
    traffic = mission_traffic(replies, mark)
    assert traffic == [("MISSION_REQUEST_INT", s, None) for s in range(4)] + [
        ("MISSION_ACK", None, A)
    ], traffic
    first_id = ack.opaque_id
    count = assert_plan(conn, mission, "after duplicates")
    assert count.opaque_id == first_id

    # After the upload: the last item again (lost ACK) is ACKed again; others are ignored.
    mark = replies.mark()
    send_plan_item(conn, mission[3], 3)
    sync(conn, replies)
    again = [g for g in replies.since(mark, "MISSION_ACK") if g.target_system == GCS_SYSID]
    assert [(a.type, a.opaque_id) for a in again] == [(A, first_id)], again
    mark = replies.mark()
    send_plan_item(conn, changed[1], 1)
    send_plan_item(conn, changed[3], 4)
    send_plan_item(conn, changed[0], 0)
    sync(conn, replies)
    assert mission_traffic(replies, mark) == [], mission_traffic(replies, mark)
    assert_plan(conn, mission, "after items past the upload")

    # A replayed complete upload: accepted, same plan, same id.
    ack = upload_plan(conn, mission)
    assert (ack.type, ack.opaque_id) == (A, first_id), ack
    assert_plan(conn, mission, "after a replayed upload")

    # MISSION_COUNT replayed halfway through another upload: it starts over from item 0.
    mark = replies.mark()
    conn.mav.mission_count_send(1, 1, len(changed), mission_type=MISSION)
    for seq in range(2):
        wait_msg(
            conn,
            "MISSION_REQUEST_INT",
            lambda q, s=seq: q.seq == s and q.target_system == GCS_SYSID,
        )
        send_plan_item(conn, changed[seq], seq)
    wait_msg(conn, "MISSION_REQUEST_INT", lambda q: q.seq == 2 and q.target_system == GCS_SYSID)
    ack = upload_plan(conn, mission)  # its MISSION_COUNT restarts the transfer
    assert (ack.type, ack.opaque_id) == (A, first_id), ack
    requests = [t[1] for t in mission_traffic(replies, mark) if t[0] == "MISSION_REQUEST_INT"]
    assert requests == [0, 1, 2, 0, 1, 2, 3], requests
    assert_plan(conn, mission, "after a restarted upload")
    cur = wait_msg(conn, "MISSION_CURRENT", lambda c: c.mission_id == first_id, timeout=5)
    assert cur.total == len(mission)
    assert_alive(vehicle, conn)


# --------------------------------------------------------------------------------------------
# Parameters that make the physics diverge
# --------------------------------------------------------------------------------------------


def statustext_messages(conn, severity, timeout=10.0):
    """Yields whole STATUSTEXT messages of ``severity``, reassembled from their chunks (MAVLink 2:
    chunks share a non-zero id; the last one is shorter than the 50-byte field)."""
    chunks = {}
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        st = conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.5)
        if st is None or st.severity != severity or not is_from_vehicle(st):
            continue
        if st.id == 0:
            yield st.text
            continue
        chunks.setdefault(st.id, []).append(st.text)
        if len(st.text.encode()) < 50:
            yield "".join(chunks.pop(st.id))


@pytest.mark.timeout(90)
def test_parameters_that_make_the_physics_diverge_halt_the_vehicle_until_a_reboot(sim, dialect):
    """In flight, SV_DRAG_FACTOR 1.0 (6,000 times the paper's yaw drag) with SV_THR_MAX 200 and
    a yaw command ask about 10⁷ rad/s² of yaw: fixed-step RK4 at 1 kHz cannot follow. The
    vehicle must not fly on NaN: it halts its physics, disarms, says why in a STATUSTEXT of
    severity EMERGENCY, reports MAV_STATE_EMERGENCY, keeps sending finite telemetry from where
    it stopped, and denies arming, even forced. pymavlink's reboot_autopilot
    (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, denied while armed) then brings it back to the ground
    at home, and with the parameters put back it flies again."""
    m = dialect
    vehicle = sim(*FLIGHT)
    conn = vehicle.connect()
    defaults = {}
    for name in ("SV_THR_MAX", "SV_DRAG_FACTOR"):
        conn.mav.param_request_read_send(1, 1, name.encode(), -1)
        defaults[name] = wait_msg(conn, "PARAM_VALUE", lambda p, n=name: p.param_id == n).param_value
    home = arm_and_takeoff(conn, 5.0)
    ack = command_long(conn, m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)
    assert_result(ack, m.MAV_RESULT_DENIED)
    for name, value in (("SV_THR_MAX", 200.0), ("SV_DRAG_FACTOR", 1.0)):
        conn.mav.param_set_send(1, 1, name.encode(), value, m.MAV_PARAM_TYPE_REAL32)
        wait_msg(conn, "PARAM_VALUE", lambda p, n=name: p.param_id == n and p.param_value == value)
    ack = command_int(conn, m.MAV_CMD_DO_REPOSITION, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                      -1, 0, 0, 90.0, home.latitude, home.longitude, 5.0)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    text = next(statustext_messages(conn, m.MAV_SEVERITY_EMERGENCY), None)
    assert text is not None, "no EMERGENCY STATUSTEXT"
    assert text.startswith("Simulation halted: the physics diverged at t = "), text
    assert "SIM_RATE_HZ" in text and text.endswith("Reboot the vehicle to fly again"), text
    hb = wait_msg(conn, "HEARTBEAT", lambda h: not is_armed(h), timeout=5)
    assert hb.system_status == m.MAV_STATE_EMERGENCY
    # Frozen where it stopped: the same finite attitude and position, time still running.
    first = [wait_msg(conn, t) for t in ("ATTITUDE", "LOCAL_POSITION_NED")]
    wait_time(conn, 1.0)
    later = [wait_msg(conn, t) for t in ("ATTITUDE", "LOCAL_POSITION_NED")]
    for a, b in zip(first, later):
        fields = [f for f in a.get_fieldnames() if f != "time_boot_ms"]
        values = [getattr(b, f) for f in fields]
        assert all(math.isfinite(v) for v in values), b
        assert values == [getattr(a, f) for f in fields], f"{a} -> {b}"
        assert b.time_boot_ms > a.time_boot_ms
    for force in (0, 2989):
        ack = command_long(conn, m.MAV_CMD_COMPONENT_ARM_DISARM, 1, force)
        assert_result(ack, m.MAV_RESULT_DENIED)

    for name, value in defaults.items():
        conn.mav.param_set_send(1, 1, name.encode(), value, m.MAV_PARAM_TYPE_REAL32)
        wait_msg(conn, "PARAM_VALUE", lambda p, n=name, v=value: p.param_id == n and p.param_value == v)
    conn.reboot_autopilot()
    ack = wait_msg(conn, "COMMAND_ACK", lambda a: a.command == m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
    hb = wait_msg(conn, "HEARTBEAT", lambda h: h.system_status == m.MAV_STATE_STANDBY, timeout=5)
    assert not is_armed(hb)
    pos = wait_msg(conn, "GLOBAL_POSITION_INT", lambda p: p.time_boot_ms > later[0].time_boot_ms)
    assert abs(pos.lat - home.latitude) <= 1 and abs(pos.lon - home.longitude) <= 1, pos
    assert abs(pos.relative_alt) < 10 and (pos.vx, pos.vy, pos.vz) == (0, 0, 0), pos
    arm_and_takeoff(conn, 5.0)
    assert_alive(vehicle, conn)
