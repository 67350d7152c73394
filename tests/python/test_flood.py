"""Load: a second client floods the vehicle while it flies a mission.

A mission client (GCS 255/190, pymavlink on its own UDP socket) uploads a mission and starts
it; then a flooder on another socket, speaking to the same UDP link, sends 10,000 messages per
*simulated* second for 60 s of simulated time: valid but harmless traffic (HEARTBEATs of other
systems, PARAM_REQUEST_READ, REQUEST_MESSAGE, MISSION_REQUEST_LIST, unknown commands,
commands, PARAM_SETs, mission and plate messages, modes and sticks addressed to other
systems, NaN/Inf setpoints and values addressed to us) and invalid bytes (the harmful
commands with a broken CRC, cut short, garbage, frames of unknown message ids, MAVLink 1).
The frames are encoded once and sent with ``socket.sendto``, several per datagram, paced by
the vehicle's own clock (the time_boot_ms of its telemetry), so that the rate is per simulated
second whatever the achieved speed-up.

Why measure heartbeats in simulation time: the run is at ``--speedup 2`` so that 60 s of
simulated flight take 30 s of wall time. A HEARTBEAT carries no timestamp, so each one is
placed between the time_boot_ms of the last timestamped telemetry message received before it
and the first one after it (ATTITUDE, LOCAL_POSITION_NED and GLOBAL_POSITION_INT, 110 Hz
together, on the same telemetry queue as the HEARTBEAT): the gap between two heartbeats is
bounded from above by (first stamp after the second) − (last stamp before the first), a
conservative figure. That alone would hide a simulation that stalls under the load (its clock
would stall with it), so the test also requires the achieved speed-up over the flood to stay
within 10 % of the requested one, and reports the wall-clock gaps (× speed-up) as well.

Pass criteria, all printed (``pytest -s``) and in the assertion messages: the mission flies
every item in order (MISSION_ITEM_REACHED) and lands and disarms where it says; the worst
heartbeat gap is below 1.5 s of simulated time; the achieved flood rate is at least 10,000
messages per simulated second over at least 60 s; VmRSS after the flood is within
RSS_GROWTH_BOUND_KIB of VmRSS before it; every parameter and the stored mission download
unchanged. And the flood did reach the vehicle: at least 95 % of the commands it addressed to
us are ACKed (to their senders, which the vehicle's replies reach on the shared link).
"""

import math
import os
import random
import select
import socket
import struct
import threading
import time

import pytest
from pymavlink import mavutil

from client_support import (
    PlanItem,
    download_params,
    download_plan,
    long_msg,
    plan_item_key,
    raw_frame,
    upload_plan,
    vm_rss_kib,
)
from conftest import (
    GCS_SYSID,
    NAN,
    arm,
    assert_result,
    command_long,
    get_home,
    ground_distance_m,
    offset_latlon_e7,
    set_mode,
    wait_msg,
)

SPEEDUP = float(os.environ.get("SVQUAD_FLOOD_SPEEDUP", "2"))
RATE_PER_SIM_S = 10_000
FLOOD_SIM_S = 60.0
# The flooder's pool: this many datagrams of this many messages, sent round and round.
POOL_DATAGRAMS = 2_000
PER_DATAGRAM = 10
# VmRSS may grow by this much over the flood (queues and buffers fill once; nothing may pile
# up): about the vehicle's whole footprint at rest (8 MB).
RSS_GROWTH_BOUND_KIB = 8 * 1024
# Commands to us in the flood that must be ACKed. Not all: a garbage byte that happens to be a
# start marker announces a frame longer than the rest of its datagram, and the valid frames
# after it in that datagram are lost with it (a datagram holds whole frames, so the decoder
# starts afresh with the next one; PX4's parser, which keeps its state across datagrams,
# loses at least as much).
ANSWERED_FRACTION = 0.95
# The mission client's own commands during the flood are ACKed within this, wall time.
ACK_DELAY_LIMIT_S = 0.5
HEARTBEAT_GAP_LIMIT_S = 1.5
INF = float("inf")

# Message ids the mission client's raw reader decodes.
HEARTBEAT, MISSION_CURRENT, MISSION_ITEM_REACHED, COMMAND_ACK = 0, 42, 46, 77
EXTENDED_SYS_STATE, STATUSTEXT = 245, 253
CLOCKS = {30, 32, 33}  # ATTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT: time_boot_ms first


# --------------------------------------------------------------------------------------------
# The mission
# --------------------------------------------------------------------------------------------


def flood_mission(home):
    """About 55 s of flight: takeoff to 10 m, 5 m/s, a 30 m square with a plate action and a
    loiter, land at home."""
    lat, lon = home.latitude, home.longitude

    def at(n, e):
        return offset_latlon_e7(lat, lon, n, e)

    return [
        PlanItem(22, 3, 0, 0, 0, NAN, lat, lon, 10),
        PlanItem(178, 2, 1, 5, -1, 0, 0, 0, 0),
        PlanItem(16, 3, 0, 1.5, 0, NAN, *at(30, 0), 10),
        PlanItem(46100, 2, 0.05, NAN, NAN, 0, 0, 0, 0),
        PlanItem(16, 3, 0, 0, 0, NAN, *at(30, 30), 10),
        PlanItem(19, 3, 4, 0, 0, 0, *at(0, 30), 10),
        PlanItem(46100, 2, 0.0, NAN, NAN, 0, 0, 0, 0),
        PlanItem(16, 3, 0, 1.5, 0, NAN, lat, lon, 10),
        PlanItem(21, 3, 0, 0, 0, NAN, lat, lon, 0),
    ]


# --------------------------------------------------------------------------------------------
# The flood
# --------------------------------------------------------------------------------------------


def harmless_valid(m, rng, home):
    """One valid message that must change nothing, and its sender."""
    us = (1, 1)
    other = (rng.randrange(2, 250), rng.choice([1, 0, 190]))
    src = (rng.randrange(2, 250), rng.randrange(1, 255))
    pick = rng.random()
    nan_inf = rng.choice([NAN, INF, -INF])
    if pick < 0.15:
        kind = rng.choice([m.MAV_TYPE_GCS, m.MAV_TYPE_QUADROTOR, m.MAV_TYPE_ONBOARD_CONTROLLER])
        return m.MAVLink_heartbeat_message(kind, m.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3), src, False
    if pick < 0.25:
        index = rng.randrange(0, 88)
        return m.MAVLink_param_request_read_message(*us, b"", index), src, False
    if pick < 0.30:
        name = rng.choice([b"SV_ALT_P", b"MIS_TAKEOFF_ALT", b"COM_DISARM_PRFLT", b"NO_SUCH"])
        return m.MAVLink_param_request_read_message(*us, name, -1), src, False
    if pick < 0.35:
        wanted = rng.choice([1, 147])  # SYS_STATUS, BATTERY_STATUS: no timestamps
        return (
            long_msg(m, us, m.MAV_CMD_REQUEST_MESSAGE, wanted),
            src,
            False,
        )
    if pick < 0.38:
        return long_msg(m, us, 60000), src, False
    if pick < 0.40:
        return m.MAVLink_mission_request_list_message(*us, 0), src, False
    if pick < 0.50:
        h = home.altitude / 1e3
        command = rng.choice([
            (m.MAV_CMD_COMPONENT_ARM_DISARM, [0, 21196, 0, 0, 0, 0, 0]),
            (m.MAV_CMD_DO_FLIGHTTERMINATION, [1, 0, 0, 0, 0, 0, 0]),
            (m.MAV_CMD_NAV_RETURN_TO_LAUNCH, [0] * 7),
            (m.MAV_CMD_NAV_LAND, [0, 0, 0, NAN, NAN, NAN, NAN]),
            (m.MAV_CMD_DO_SET_MODE, [1, 4, 3, 0, 0, 0, 0]),
            (m.MAV_CMD_DO_SET_HOME, [0, 0, 0, 0, 47.0, 8.0, h]),
            (m.MAV_CMD_DO_REPOSITION, [-1, 0, 0, NAN, 47.4, 8.6, h + 50]),
            (m.MAV_CMD_PREFLIGHT_STORAGE, [2, 0, 0, 0, 0, 0, 0]),
            (m.MAV_CMD_DO_SET_PLATES, [0.1, 0.1, 1, 0, 0, 0, 0]),
        ])
        return long_msg(m, other, command[0], *command[1]), src, False
    if pick < 0.55:
        name = rng.choice([b"SV_ALT_P", b"MPC_XY_CRUISE", b"NAV_ACC_RAD", b"GF_ACTION"])
        return m.MAVLink_param_set_message(*other, name, 3.0, m.MAV_PARAM_TYPE_REAL32), src, False
    if pick < 0.58:
        name = rng.choice([b"SV_ALT_P", b"MPC_XY_CRUISE", b"NAV_ACC_RAD"])
        return m.MAVLink_param_set_message(*us, name, nan_inf, m.MAV_PARAM_TYPE_REAL32), src, False
    if pick < 0.63:
        choice = rng.randrange(3)
        if choice == 0:
            return m.MAVLink_mission_count_message(*other, 3, 0, 0), src, False
        if choice == 1:
            return m.MAVLink_mission_clear_all_message(*other, 0), src, False
        return (
            m.MAVLink_mission_item_int_message(
                *other, 0, 3, 16, 0, 1, 0, 0, 0, 0, home.latitude, home.longitude, 10, 0
            ),
            src,
            False,
        )
    if pick < 0.68:
        mask = 0b1101_1111_1000  # position and yaw only (velocity, acceleration, yaw rate ignored)
        return (
            m.MAVLink_set_position_target_local_ned_message(
                0, *us, 1, mask, nan_inf, 0, -5, 0, 0, 0, 0, 0, 0, 0, 0
            ),
            src,
            False,
        )
    if pick < 0.70:
        return (
            m.MAVLink_set_attitude_target_message(0, *us, 7, [nan_inf, 0, 0, 0], 0, 0, 0, 0.5),
            src,
            False,
        )
    if pick < 0.72:
        return m.MAVLink_plate_setpoint_message(*other, 0.1, -0.1, 1), src, False
    if pick < 0.73:
        return m.MAVLink_plate_setpoint_message(*us, nan_inf, 0.1, 1), src, False
    if pick < 0.75:
        return (
            m.MAVLink_set_mode_message(other[0], m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 3 << 16),
            src,
            False,
        )
    if pick < 0.77:
        return m.MAVLink_manual_control_message(other[0], 1000, 1000, 1000, 1000, 0), src, False
    if pick < 0.79:
        return m.MAVLink_ping_message(rng.getrandbits(40), rng.getrandbits(16), 0, 0), src, False
    hb = m.MAVLink_heartbeat_message(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)
    return hb, src, True  # MAVLink 1


def harmful_for_us(m):
    """Commands that would wreck the flight; sent only with broken bytes."""
    return [
        long_msg(m, (1, 1), m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196),
        long_msg(m, (1, 1), m.MAV_CMD_DO_FLIGHTTERMINATION, 1),
        long_msg(m, (1, 1), m.MAV_CMD_DO_SET_MODE, 1, 4, 5),
        m.MAVLink_param_set_message(1, 1, b"MPC_XY_CRUISE", 1.0, m.MAV_PARAM_TYPE_REAL32),
        m.MAVLink_mission_clear_all_message(1, 1, 0),
        m.MAVLink_mission_count_message(1, 1, 0, 0, 0),
        long_msg(m, (1, 1), m.MAV_CMD_PREFLIGHT_STORAGE, 2),
    ]


def invalid_bytes(m, rng, harmful):
    """One invalid message: a harmful frame with a broken CRC or cut short, garbage, or a
    well-formed frame of an unknown message id."""
    pick = rng.random()
    frame = raw_frame(m, rng.choice(harmful), mavlink1=rng.random() < 0.3, seq=rng.randrange(256))
    if pick < 0.40:
        b = bytearray(frame)
        b[len(b) - 1 - rng.randrange(2)] ^= 1 << rng.randrange(8)
        return bytes(b)
    if pick < 0.65:
        return frame[: rng.randrange(1, len(frame) - 1)]
    if pick < 0.85:
        return bytes(rng.getrandbits(8) for _ in range(rng.randrange(8, 120)))
    msgid = rng.choice([0x7FFFFF, 0x123456, 60000, 12000])
    payload = bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 60)))
    header = bytes([len(payload), 0, 0, 0, 250, 1, msgid & 0xFF, (msgid >> 8) & 0xFF, msgid >> 16])
    crc = mavutil.x25crc(header + payload)
    crc.accumulate(bytes([0]))
    return b"\xfd" + header + payload + struct.pack("<H", crc.crc)


def acked(msg):
    """True for a frame the vehicle must answer with a COMMAND_ACK (a command to us)."""
    return msg.get_type() == "COMMAND_LONG" and (msg.target_system, msg.target_component) == (1, 1)


def flood_pool(m, home, seed=61):
    """POOL_DATAGRAMS datagrams of PER_DATAGRAM messages each (about 2/3 valid, 1/3
    invalid), the number of commands to us in each (each must be ACKed), and (valid,
    invalid) counts. Checked with pymavlink's own parser: the bytes of a datagram parse into
    no valid message but the valid ones put there."""
    rng = random.Random(seed)
    harmful = harmful_for_us(m)
    pool, commands, n_valid, n_invalid = [], [], 0, 0
    while len(pool) < POOL_DATAGRAMS:
        parts, intended, n_commands = [], [], 0
        for _ in range(PER_DATAGRAM):
            if rng.random() < 0.66:
                msg, src, v1 = harmless_valid(m, rng, home)
                frame = raw_frame(m, msg, src=src, mavlink1=v1, seq=rng.randrange(256))
                parts.append(frame)
                intended.append(frame)
                n_commands += acked(msg)
            else:
                parts.append(invalid_bytes(m, rng, harmful))
        datagram = b"".join(parts)
        parser = m.MAVLink(None)
        parser.robust_parsing = True
        got = [x.get_msgbuf() for x in (parser.parse_buffer(datagram) or [])
               if x.get_type() != "BAD_DATA"]
        if any(bytes(g) not in intended for g in got):
            continue  # garbage that happens to hold a valid frame: not this datagram
        pool.append(datagram)
        commands.append(n_commands)
        n_valid += len(intended)
        n_invalid += PER_DATAGRAM - len(intended)
    return pool, commands, n_valid, n_invalid


# --------------------------------------------------------------------------------------------
# The mission client's raw reader (pymavlink is too slow for the replies the flood causes)
# --------------------------------------------------------------------------------------------


class RawReader(threading.Thread):
    """Reads the mission client's socket, walks the vehicle's MAVLink 2 frames and records
    what the test needs; every other frame is only counted."""

    def __init__(self, sock):
        super().__init__(name="raw-reader", daemon=True)
        self.sock = sock
        self.stop = threading.Event()
        self.sim_ms = None  # the vehicle's clock: the latest telemetry time_boot_ms
        self.last_stamp_ms = None
        self.heartbeats = []  # (stamp before, wall time, armed, custom_mode)
        self.pending = []  # heartbeats waiting for the next stamp
        self.reached = []  # (seq, wall time)
        self.landed_states = []
        self.mission_states = []
        self.acks = []  # (wall time, command, result) addressed to the mission client
        self.flood_acks = 0  # COMMAND_ACKs addressed to the flood's systems
        self.frames = 0
        self.statustexts = 0
        self.bytes = 0

    def run(self):
        # pymavlink's socket is non-blocking: wait with select, and leave it as it was.
        while not self.stop.is_set():
            if not select.select([self.sock], [], [], 0.2)[0]:
                continue
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                continue
            except OSError:
                return
            now = time.monotonic()
            self.bytes += len(data)
            i, n = 0, len(data)
            while i + 12 <= n:
                if data[i] != 0xFD:
                    i += 1
                    continue
                plen = data[i + 1]
                flen = 12 + plen + (13 if data[i + 2] & 1 else 0)
                if (data[i + 5], data[i + 6]) == (1, 1):
                    msgid = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
                    self.frame(msgid, data[i + 10 : i + 10 + plen] + bytes(48), now)
                i += flen

    def frame(self, msgid, p, now):
        self.frames += 1
        if msgid in CLOCKS:
            (stamp,) = struct.unpack_from("<I", p, 0)
            self.sim_ms = stamp if self.sim_ms is None else max(self.sim_ms, stamp)
            for hb in self.pending:
                hb["after"] = stamp
            self.pending.clear()
            self.last_stamp_ms = stamp
        elif msgid == HEARTBEAT:
            custom_mode, _t, _a, base_mode = struct.unpack_from("<IBBB", p, 0)
            hb = {
                "before": self.last_stamp_ms,
                "after": None,
                "wall": now,
                "armed": bool(base_mode & 128),
                "mode": custom_mode,
            }
            self.heartbeats.append(hb)
            self.pending.append(hb)
        elif msgid == MISSION_ITEM_REACHED:
            self.reached.append((struct.unpack_from("<H", p, 0)[0], now))
        elif msgid == EXTENDED_SYS_STATE:
            self.landed_states.append((self.sim_ms, p[1]))
        elif msgid == MISSION_CURRENT:
            seq, total, state = struct.unpack_from("<HHB", p, 0)
            self.mission_states.append((seq, state))
        elif msgid == COMMAND_ACK:
            command, result = struct.unpack_from("<HB", p, 0)
            if p[8] == GCS_SYSID:
                self.acks.append((now, command, result))
            else:
                self.flood_acks += 1
        elif msgid == STATUSTEXT:
            self.statustexts += 1


def cpu_seconds(pid):
    """User + system CPU time of process ``pid`` [s], from /proc/PID/stat."""
    with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def heartbeat_gaps(beats):
    """(worst gap in simulation time, an upper bound; worst wall gap) between consecutive
    HEARTBEATs that both have a stamp before and after them."""
    worst_sim = worst_wall = 0.0
    for a, b in zip(beats, beats[1:]):
        if a["before"] is None or b["after"] is None:
            continue
        worst_sim = max(worst_sim, (b["after"] - a["before"]) / 1e3)
        worst_wall = max(worst_wall, b["wall"] - a["wall"])
    return worst_sim, worst_wall


def mission_over(reader, items):
    """Every item reached and the vehicle disarmed."""
    beats = reader.heartbeats
    return len(reader.reached) >= len(items) and bool(beats) and not beats[-1]["armed"]


def expected_reached(items):
    """A mission without jumps reaches every item once, in order."""
    return list(range(len(items)))


@pytest.mark.timeout(150)
def test_a_flood_of_10000_messages_per_simulated_second_does_not_disturb_a_mission(sim, dialect):
    """The module docstring says what is sent, measured and required; the mission (about
    55 s) is started just before the flood and must be flown to its end within it."""
    m = dialect
    vehicle = sim("--speedup", str(SPEEDUP))
    conn = vehicle.connect()
    home = get_home(conn)
    mission = flood_mission(home)
    assert upload_plan(conn, mission).type == m.MAV_MISSION_ACCEPTED
    params_before = download_params(conn)
    plan_before, count_before = download_plan(conn)
    pool, pool_commands, n_valid, n_invalid = flood_pool(m, home)
    per_datagram = PER_DATAGRAM

    arm(conn)
    set_mode(conn, "MISSION")
    rss_before = vm_rss_kib(vehicle.proc.pid)

    reader = RawReader(conn.port)
    reader.start()
    flooder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    flooder.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 22)
    flooder.bind(("127.0.0.1", 0))
    dest = ("127.0.0.1", vehicle.udp_port)
    sent = datagrams = commands_sent = 0
    cpu_before = cpu_seconds(vehicle.proc.pid)
    deadline = time.monotonic() + 20
    while reader.sim_ms is None:
        assert time.monotonic() < deadline, "no telemetry on the raw reader"
        time.sleep(0.01)
    sim_start_ms = reader.sim_ms
    wall_start = time.monotonic()
    probes = []  # (wall sent, GET_MESSAGE_INTERVAL id) from the mission client meanwhile
    next_probe_s = 2.0
    try:
        while True:
            elapsed = (reader.sim_ms - sim_start_ms) / 1e3
            if elapsed >= FLOOD_SIM_S:
                break
            assert vehicle.proc.poll() is None, f"svquad exited\n{vehicle.describe()}"
            assert time.monotonic() - wall_start < 2.5 * FLOOD_SIM_S / SPEEDUP + 10, (
                f"the vehicle's clock crawls: {elapsed:.1f} s of simulation time in "
                f"{time.monotonic() - wall_start:.1f} s"
            )
            # Stay 20 ms of simulation time ahead of the rate.
            due = RATE_PER_SIM_S * (elapsed + 0.02)
            while sent < due:
                flooder.sendto(pool[datagrams % len(pool)], dest)
                commands_sent += pool_commands[datagrams % len(pool)]
                datagrams += 1
                sent += per_datagram
            if elapsed >= next_probe_s:
                next_probe_s += 5.0
                probes.append((time.monotonic(), 30 + len(probes) % 3))
                conn.mav.command_long_send(
                    1, 1, m.MAV_CMD_GET_MESSAGE_INTERVAL, 0, probes[-1][1], 0, 0, 0, 0, 0, 0
                )
            time.sleep(0.0005)
        sim_end_ms = reader.sim_ms
        wall_end = time.monotonic()
        cpu_flood = cpu_seconds(vehicle.proc.pid) - cpu_before
        rss_after_flood = vm_rss_kib(vehicle.proc.pid)
        # If the mission is not over yet (it should be), give it time to end, for the report.
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not mission_over(reader, mission):
            time.sleep(0.05)
        time.sleep(0.5)
    finally:
        reader.stop.set()
        reader.join(timeout=2)
        flooder.close()
    rss_after = vm_rss_kib(vehicle.proc.pid)

    flood_sim_s = (sim_end_ms - sim_start_ms) / 1e3
    rate = sent / flood_sim_s
    achieved_speedup = flood_sim_s / (wall_end - wall_start)
    beats = [hb for hb in reader.heartbeats if hb["wall"] <= wall_end]
    worst_sim, worst_wall = heartbeat_gaps(beats)
    ack_delays = []
    for wall_sent, _ in probes:
        replies = [t for t, command, _ in reader.acks if command == 510 and t >= wall_sent]
        ack_delays.append(min(replies) - wall_sent if replies else math.inf)
    landed = [state for _, state in reader.landed_states]
    reached = [seq for seq, _ in reader.reached]
    reached_in_flood = [seq for seq, wall in reader.reached if wall <= wall_end]
    figures = (
        f"flood: {sent:,} messages ({sent * n_valid // (n_valid + n_invalid):,} valid, "
        f"{sent * n_invalid // (n_valid + n_invalid):,} invalid) in {datagrams:,} datagrams "
        f"over {flood_sim_s:.1f} s of simulation time = {rate:,.0f} messages per simulated "
        f"second ({sent / (wall_end - wall_start):,.0f} per wall second, achieved speed-up "
        f"{achieved_speedup:.2f} of {SPEEDUP:g}); heartbeats: {len(beats)}, worst gap "
        f"{worst_sim:.3f} s of simulation time (upper bound), {worst_wall:.3f} s wall "
        f"(x{SPEEDUP:g} = {worst_wall * SPEEDUP:.3f} s); commands of the mission client "
        f"during the flood: {len(probes)}, slowest ACK {max(ack_delays) * 1e3:.1f} ms wall; "
        f"VmRSS {rss_before:,} KiB before, {rss_after_flood:,} KiB at the end of the flood, "
        f"{rss_after:,} KiB after; mission: reached {reached} ({len(reached_in_flood)} "
        f"during the flood), landed states "
        f"{sorted(set(landed))}, last heartbeat armed={beats[-1]['armed'] if beats else None}; "
        f"svquad CPU {cpu_flood:.1f} s over {wall_end - wall_start:.1f} s wall; "
        f"commands to us in the flood {commands_sent:,}, COMMAND_ACKs to the flood's "
        f"systems {reader.flood_acks:,}; frames received by the mission client {reader.frames:,} "
        f"({reader.statustexts:,} STATUSTEXT), {reader.bytes:,} bytes"
    )
    print("\n" + figures)

    assert flood_sim_s >= FLOOD_SIM_S, figures
    assert rate >= RATE_PER_SIM_S, figures
    assert achieved_speedup >= 0.9 * SPEEDUP, f"the simulation fell behind: {figures}"
    assert reached == expected_reached(mission), f"mission items: {figures}"
    assert reached_in_flood == reached, f"the mission outlasted the flood: {figures}"
    assert beats[-1]["armed"] is False, f"not disarmed at the end of the flood: {figures}"
    assert landed and landed[-1] == m.MAV_LANDED_STATE_ON_GROUND, f"not landed: {figures}"
    assert worst_sim < HEARTBEAT_GAP_LIMIT_S, f"heartbeat gap: {figures}"
    assert 0.95 * flood_sim_s - 1 <= len(beats) <= 1.05 * flood_sim_s + 2, f"1 Hz: {figures}"
    assert all(d < ACK_DELAY_LIMIT_S for d in ack_delays), f"mission client's ACKs: {figures}"
    assert reader.flood_acks >= ANSWERED_FRACTION * commands_sent, f"flood unanswered: {figures}"
    assert reader.flood_acks <= commands_sent, f"more ACKs than commands: {figures}"
    assert rss_after - rss_before <= RSS_GROWTH_BOUND_KIB, f"memory: {figures}"

    # Nothing the flood carried changed anything.
    assert download_params(conn) == params_before, "a parameter changed"
    plan_after, count_after = download_plan(conn)
    assert [plan_item_key(i) for i in plan_after] == [plan_item_key(i) for i in plan_before]
    assert count_after.opaque_id == count_before.opaque_id
    home_after = get_home(conn)
    assert (home_after.latitude, home_after.longitude) == (home.latitude, home.longitude)
    landed_at = wait_msg(conn, "GLOBAL_POSITION_INT")
    d = ground_distance_m(landed_at.lat, landed_at.lon, home.latitude, home.longitude)
    assert d < 2.5 and landed_at.relative_alt < 500, f"landed {d:.1f} m from home"
    ack = command_long(conn, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert_result(ack, m.MAV_RESULT_ACCEPTED)
