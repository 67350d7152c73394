"""QGroundControl's connect sequence and guided actions, replayed with pymavlink.

There is no QGroundControl binary here, so these tests send exactly what QGC sends (the PX4
firmware plugin, v5.0/master era) and apply QGC's own timeouts and retry rules, as recorded in
/work/shared/research/qgc_mavproxy.md §1–§2:

* the GCS heartbeat from 255/190: MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, base_mode
  MAV_MODE_MANUAL_ARMED, MAV_STATE_ACTIVE, 1 Hz, the first one as soon as the vehicle appears;
* on the GCS link: QGC listens on a UDP port and the vehicle sends to it (``--gcs``), so the
  replay binds that port (pymavlink ``udpin:``) and answers the address the vehicle sends from;
* the state order AutopilotVersion → StandardModes → CompInfo → Parameters → Mission →
  GeoFence → RallyPoints; REQUEST_MESSAGE acks within 1200 ms (3 tries), the requested message
  within 1000 ms of an ACCEPTED ack; PARAM_REQUEST_LIST to component 0 with missing indices
  re-requested by index; MISSION_COUNT within 1500 ms, each item within 250 ms, then MISSION_ACK;
* SET_MODE (message 11) with PX4 custom modes, validated from the heartbeat within 1.3 s;
  NAV_TAKEOFF with an AMSL altitude sent while disarmed and arming after it is ACCEPTED;
  DO_REPOSITION as COMMAND_INT (frame GLOBAL, z = current AMSL altitude) for "go to here".

Every retry the replay had to make is recorded; the tests assert that none was needed.
"""

import math
import time
from dataclasses import dataclass, field

import pytest
from pymavlink import mavutil

from client_support import free_port, isolate_home, isolation_args
from conftest import DIALECT_NAME, ground_distance_m, offset_latlon_e7


@pytest.fixture(autouse=True)
def _isolated_home(monkeypatch, tmp_path):
    """Nothing this suite starts writes to the real home directory."""
    return isolate_home(monkeypatch, tmp_path)


NAN = float("nan")
CONNECT_LIMIT_S = 2.0

# QGC's timeouts (research §1.3–§1.4, §2.2).
ACK_TIMEOUT_S = 1.2  # master MavCommandQueue; v5.0 waits 3 s
MESSAGE_AFTER_ACK_S = 1.0
REQUEST_TRIES = 3
PARAM_LIST_TIMEOUT_S = 5.0
PARAM_SILENCE_S = 3.0
MISSION_ACK_TIMEOUT_S = 1.5
MISSION_ITEM_RETRY_S = 0.25
MISSION_MAX_RETRIES = 5
MODE_VALIDATE_S = 1.3
MODE_TRIES = 3

VEHICLE = (1, 1)


@dataclass
class Outcome:
    """What one step of the replay saw."""

    ack: object = None
    messages: list = field(default_factory=list)


class QgcReplay:
    """A pymavlink ground station that behaves as QGroundControl's PX4 plugin does."""

    def __init__(self, port, dialect):
        self.m = dialect
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}",
            source_system=255,
            source_component=190,  # MAV_COMP_ID_MISSIONPLANNER
            dialect=DIALECT_NAME,
        )
        self.retries = []  # (step, attempt): every resend QGC's rules called for
        self.unanswered = []
        self.last_heartbeat = None  # last HEARTBEAT from the vehicle
        self.seen = {}  # message type -> count, from the vehicle
        self.texts = []  # STATUSTEXTs from the vehicle (chunks as they came)
        self._next_gcs_heartbeat = 0.0

    def close(self):
        self.conn.close()

    # -- the link ---------------------------------------------------------------------------

    def send_heartbeat(self):
        m = self.m
        self.conn.mav.heartbeat_send(
            m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, m.MAV_MODE_MANUAL_ARMED, 0, m.MAV_STATE_ACTIVE
        )
        self._next_gcs_heartbeat = time.monotonic() + 1.0

    def recv(self, timeout):
        """The next message from the vehicle (None after ``timeout``); keeps the 1 Hz heartbeat."""
        deadline = time.monotonic() + timeout
        while True:
            now = time.monotonic()
            if self.conn.last_address is not None and now >= self._next_gcs_heartbeat:
                self.send_heartbeat()
            remaining = deadline - now
            if remaining <= 0:
                return None
            msg = self.conn.recv_match(blocking=True, timeout=min(remaining, 0.05))
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            if (msg.get_srcSystem(), msg.get_srcComponent()) != VEHICLE:
                continue
            kind = msg.get_type()
            self.seen[kind] = self.seen.get(kind, 0) + 1
            if kind == "HEARTBEAT":
                self.last_heartbeat = msg
            elif kind == "STATUSTEXT":
                self.texts.append(msg.text)
            return msg

    def wait_vehicle(self, timeout=10.0):
        """Waits for the vehicle's first HEARTBEAT (QGC creates the vehicle on it)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.recv(deadline - time.monotonic())
            if msg is not None and msg.get_type() == "HEARTBEAT":
                assert msg.autopilot == self.m.MAV_AUTOPILOT_PX4
                assert msg.type == self.m.MAV_TYPE_QUADROTOR
                self.send_heartbeat()  # once immediately when the vehicle is created
                return msg
        raise AssertionError(f"no HEARTBEAT from the vehicle within {timeout} s")

    # -- commands ---------------------------------------------------------------------------

    def command_long(self, command, *params, retry=True, collect=(), done=None, step=None):
        """COMMAND_LONG as QGC's command queue sends it; returns the Outcome.

        ``collect`` lists message types to gather while waiting; ``done(outcome)`` says when the
        requested messages are complete (after an ACCEPTED ack QGC waits up to 1 s for them).
        Only commands on QGC's retry list (REQUEST_MESSAGE, ...) are resent, 3 tries in all.
        """
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        step = step or f"command {command} {p[:2]}"
        outcome = Outcome()
        for attempt in range(REQUEST_TRIES if retry else 1):
            if attempt:
                self.retries.append((step, attempt))
            self.conn.mav.command_long_send(*VEHICLE, command, attempt, *p)
            if self._await_ack(command, outcome, collect, done, ACK_TIMEOUT_S):
                break
        else:
            self.unanswered.append(step)
            raise AssertionError(f"{step}: no COMMAND_ACK after {REQUEST_TRIES} tries")
        return outcome

    def command_int(self, command, frame, p1, p2, p3, p4, x, y, z, step=None):
        """COMMAND_INT, sent once (QGC does not resend guided commands)."""
        step = step or f"command_int {command}"
        outcome = Outcome()
        self.conn.mav.command_int_send(
            *VEHICLE,
            frame,
            command,
            0,
            0,
            float(p1),
            float(p2),
            float(p3),
            float(p4),
            int(x),
            int(y),
            float(z),
        )
        if not self._await_ack(command, outcome, (), None, ACK_TIMEOUT_S):
            self.unanswered.append(step)
            raise AssertionError(f"{step}: no COMMAND_ACK within {ACK_TIMEOUT_S} s")
        return outcome

    def _await_ack(self, command, outcome, collect, done, timeout):
        deadline = time.monotonic() + timeout
        while True:
            if outcome.ack is not None:
                accepted = outcome.ack.result == self.m.MAV_RESULT_ACCEPTED
                if not accepted or done is None or done(outcome):
                    return True
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return outcome.ack is not None and done is not None and done(outcome)
            msg = self.recv(remaining)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "COMMAND_ACK" and msg.command == command and outcome.ack is None:
                outcome.ack = msg
                # After ACCEPTED the message has its own 1 s window.
                deadline = (
                    max(deadline, time.monotonic() + MESSAGE_AFTER_ACK_S) if done else deadline
                )
            elif kind in collect:
                outcome.messages.append(msg)

    def request_message(self, msg_id, param2=0.0, collect=(), done=None):
        """MAV_CMD_REQUEST_MESSAGE (512) as QGC's RequestMessageCoordinator sends it."""
        return self.command_long(
            self.m.MAV_CMD_REQUEST_MESSAGE,
            msg_id,
            param2,
            collect=collect,
            done=done,
            step=f"REQUEST_MESSAGE {msg_id} (param2 {param2:g})",
        )

    # -- the connect sequence ---------------------------------------------------------------

    def autopilot_version(self):
        outcome = self.request_message(
            148, collect=("AUTOPILOT_VERSION",), done=lambda o: bool(o.messages)
        )
        assert outcome.ack.result == self.m.MAV_RESULT_ACCEPTED, outcome.ack
        assert outcome.messages, "AUTOPILOT_VERSION did not arrive within 1 s of the ACK"
        return outcome.messages[0]

    def standard_modes_all_at_once(self):
        """REQUEST_MESSAGE(435, param2 = 0): every AVAILABLE_MODES in one go."""

        def complete(o):
            return (
                bool(o.messages)
                and len({m.mode_index for m in o.messages}) >= o.messages[0].number_modes
            )

        outcome = self.request_message(435, 0, collect=("AVAILABLE_MODES",), done=complete)
        assert outcome.ack.result == self.m.MAV_RESULT_ACCEPTED, outcome.ack
        assert complete(outcome), f"incomplete AVAILABLE_MODES: {outcome.messages}"
        return {m.mode_index: m for m in outcome.messages}

    def standard_modes_one_by_one(self):
        """REQUEST_MESSAGE(435, param2 = i) for i = 1, 2, … until mode_index >= number_modes."""
        modes = {}
        index = 1
        while True:
            outcome = self.request_message(
                435,
                index,
                collect=("AVAILABLE_MODES",),
                done=lambda o, i=index: any(m.mode_index == i for m in o.messages),
            )
            assert outcome.ack.result == self.m.MAV_RESULT_ACCEPTED, (index, outcome.ack)
            reply = [m for m in outcome.messages if m.mode_index == index]
            assert reply, f"no AVAILABLE_MODES with mode_index {index}"
            modes[index] = reply[0]
            if reply[0].mode_index >= reply[0].number_modes:
                return modes
            index = reply[0].mode_index + 1

    def component_information(self):
        """COMPONENT_METADATA (397), then the deprecated COMPONENT_INFORMATION (395)."""
        results = {}
        for msg_id in (397, 395):
            outcome = self.request_message(msg_id)
            results[msg_id] = outcome.ack.result
        return results

    def parameters(self):
        """PARAM_REQUEST_LIST to component 0; returns {index: PARAM_VALUE}."""
        values = {}
        count = None
        self.conn.mav.param_request_list_send(VEHICLE[0], 0)  # MAV_COMP_ID_ALL
        list_tries = 1
        last_rx = time.monotonic()
        re_requests = {}
        while count is None or len(values) < count:
            msg = self.recv(0.05)
            now = time.monotonic()
            if msg is not None and msg.get_type() == "PARAM_VALUE":
                last_rx = now
                if msg.param_index != 65535:  # PX4's _HASH_CHECK is not a parameter
                    count = msg.param_count
                    values[msg.param_index] = msg
                continue
            if count is None and now - last_rx > PARAM_LIST_TIMEOUT_S:
                assert list_tries < 5, "PARAM_REQUEST_LIST never answered"
                self.retries.append(("PARAM_REQUEST_LIST", list_tries))
                self.conn.mav.param_request_list_send(VEHICLE[0], 0)
                list_tries += 1
                last_rx = now
            elif count is not None and now - last_rx > PARAM_SILENCE_S:
                missing = [i for i in range(count) if i not in values][:10]
                for i in missing:
                    re_requests[i] = re_requests.get(i, 0) + 1
                    assert re_requests[i] <= 5, f"parameter index {i} never arrived"
                    self.retries.append((f"PARAM_REQUEST_READ index {i}", re_requests[i]))
                    self.conn.mav.param_request_read_send(VEHICLE[0], VEHICLE[1], b"", i)
                last_rx = now
        # Parameters ready: QGC sends SYSTEM_TIME twice.
        for _ in range(2):
            self.conn.mav.system_time_send(int(time.time() * 1e6), 0)
        return values

    def download_plan(self, mission_type):
        """MISSION_REQUEST_LIST → MISSION_COUNT → MISSION_REQUEST_INT/ITEM_INT … → MISSION_ACK."""
        name = {0: "mission", 1: "fence", 2: "rally"}[mission_type]
        count = None
        for attempt in range(MISSION_MAX_RETRIES + 2):
            if attempt:
                self.retries.append((f"{name} MISSION_REQUEST_LIST", attempt))
            self.conn.mav.mission_request_list_send(*VEHICLE, mission_type)
            reply = self._wait(
                lambda msg: msg.get_type() == "MISSION_COUNT" and msg.mission_type == mission_type,
                MISSION_ACK_TIMEOUT_S,
            )
            if reply is not None:
                assert (reply.target_system, reply.target_component) in ((255, 190), (0, 0)), reply
                count = reply.count
                break
        else:
            self.unanswered.append(f"{name} MISSION_REQUEST_LIST")
            raise AssertionError(f"{name}: MISSION_REQUEST_LIST never answered")
        items = []
        for seq in range(count):
            for attempt in range(MISSION_MAX_RETRIES + 1):
                if attempt:
                    self.retries.append((f"{name} MISSION_REQUEST_INT {seq}", attempt))
                self.conn.mav.mission_request_int_send(*VEHICLE, seq, mission_type)
                item = self._wait(
                    lambda msg, s=seq: (
                        msg.get_type() == "MISSION_ITEM_INT"
                        and msg.seq == s
                        and msg.mission_type == mission_type
                    ),
                    MISSION_ITEM_RETRY_S,
                )
                if item is not None:
                    items.append(item)
                    break
            else:
                self.unanswered.append(f"{name} item {seq}")
                raise AssertionError(f"{name}: item {seq} never arrived")
        self.conn.mav.mission_ack_send(*VEHICLE, self.m.MAV_MISSION_ACCEPTED, mission_type, 0)
        return items

    def _wait(self, cond, timeout):
        deadline = time.monotonic() + timeout
        while (remaining := deadline - time.monotonic()) > 0:
            msg = self.recv(remaining)
            if msg is not None and cond(msg):
                return msg
        return None

    def wait_for(self, cond, timeout, what):
        msg = self._wait(cond, timeout)
        assert msg is not None, f"{what} within {timeout} s"
        return msg

    def param_set(self, name, value, param_type):
        """PARAM_SET as QGC's ParameterManager writes a value: waits 1 s for the echo, 2 resends."""
        for attempt in range(3):
            if attempt:
                self.retries.append((f"PARAM_SET {name}", attempt))
            self.conn.mav.param_set_send(*VEHICLE, name.encode(), value, param_type)
            echo = self._wait(
                lambda msg: msg.get_type() == "PARAM_VALUE" and msg.param_id == name, 1.0
            )
            if echo is not None:
                return echo
        self.unanswered.append(f"PARAM_SET {name}")
        raise AssertionError(f"PARAM_SET {name}: no PARAM_VALUE echo")

    # -- guided actions ---------------------------------------------------------------------

    def set_mode(self, custom_mode):
        """SET_MODE (message 11) as PX4FirmwarePlugin::setFlightMode, validated like QGC."""
        m = self.m
        for attempt in range(MODE_TRIES):
            if attempt:
                self.retries.append((f"SET_MODE {custom_mode:#x}", attempt))
            base = self.last_heartbeat.base_mode if self.last_heartbeat is not None else 0
            base = (
                base & ~m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            ) | m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            self.conn.mav.set_mode_send(VEHICLE[0], base, custom_mode)
            hb = self._wait(
                lambda msg: msg.get_type() == "HEARTBEAT" and msg.custom_mode == custom_mode,
                MODE_VALIDATE_S,
            )
            if hb is not None:
                return hb
        raise AssertionError(f"vehicle never reported custom_mode {custom_mode:#x}")


def px4_mode(main, sub=0):
    return (sub << 24) | (main << 16)


POSCTL = px4_mode(3)
ALTCTL = px4_mode(2)
AUTO_TAKEOFF = px4_mode(4, 2)
AUTO_LOITER = px4_mode(4, 3)
AUTO_RTL = px4_mode(4, 5)
AUTO_LAND = px4_mode(4, 6)


def start_vehicle(sim, tmp_path, dialect, *extra):
    """A simulator with its GCS link sending to a port the replay listens on."""
    gcs_port = free_port("udp")
    replay = QgcReplay(gcs_port, dialect)  # bound before the vehicle starts sending
    try:
        sim("--gcs", f"127.0.0.1:{gcs_port}", *isolation_args(tmp_path), *extra)
    except BaseException:
        replay.close()
        raise
    return replay


def connect_sequence(qgc):
    """QGC's initial connect, from the first vehicle heartbeat; returns what it learnt."""
    m = qgc.m
    qgc.wait_vehicle()
    started = time.monotonic()
    learnt = {"autopilot_version": qgc.autopilot_version()}
    # GimbalController asks every component that sends a heartbeat (in parallel to the rest).
    learnt["gimbal_ack"] = qgc.request_message(280).ack.result
    learnt["modes_all"] = qgc.standard_modes_all_at_once()
    learnt["modes_each"] = qgc.standard_modes_one_by_one()
    learnt["comp_info"] = qgc.component_information()
    learnt["params"] = qgc.parameters()
    caps = learnt["autopilot_version"].capabilities
    learnt["plans"] = {0: qgc.download_plan(0)}
    # GeoFence and Rally run only with the capability bits (and MAVLink 2).
    if caps & m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE:
        learnt["plans"][1] = qgc.download_plan(1)
    if caps & m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY:
        learnt["plans"][2] = qgc.download_plan(2)
    learnt["elapsed_s"] = time.monotonic() - started
    return learnt


# --------------------------------------------------------------------------------------------
# The tests
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_qgc_connect_sequence_is_answered_in_under_2_s_without_retries(sim, dialect, tmp_path):
    m = dialect
    qgc = start_vehicle(sim, tmp_path, dialect)
    try:
        learnt = connect_sequence(qgc)
        print(f"QGC connect sequence: {learnt['elapsed_s']:.3f} s, {len(learnt['params'])} params")
        assert not qgc.retries, f"QGC would have had to retry: {qgc.retries}"
        assert not qgc.unanswered, qgc.unanswered
        assert learnt["elapsed_s"] < CONNECT_LIMIT_S, f"connect took {learnt['elapsed_s']:.2f} s"

        version = learnt["autopilot_version"]
        assert version.flight_sw_version >> 24 >= 1 and version.flight_sw_version != 0
        major, minor = version.flight_sw_version >> 24, (version.flight_sw_version >> 16) & 0xFF
        assert (major, minor) >= (1, 4), "QGC's PX4 plugin warns below 1.4.1"
        for bit in ("MISSION_INT", "COMMAND_INT", "MISSION_FENCE", "MISSION_RALLY", "MAVLINK2"):
            assert version.capabilities & getattr(m, f"MAV_PROTOCOL_CAPABILITY_{bit}"), bit

        # Both forms of the standard-modes request describe the same modes, PX4-encoded.
        all_modes, each_modes = learnt["modes_all"], learnt["modes_each"]
        assert sorted(all_modes) == sorted(each_modes) == list(range(1, len(all_modes) + 1))
        for index, mode in all_modes.items():
            other = each_modes[index]
            assert (mode.custom_mode, mode.standard_mode, mode.mode_name) == (
                other.custom_mode,
                other.standard_mode,
                other.mode_name,
            )
            assert mode.custom_mode & 0xFFFF == 0, f"not a PX4 custom mode: {mode}"
            assert mode.mode_name, mode
        customs = {mode.custom_mode for mode in all_modes.values()}
        assert {POSCTL, ALTCTL, px4_mode(6), AUTO_LOITER, AUTO_RTL, AUTO_LAND} <= customs
        hb = qgc.last_heartbeat
        assert hb.custom_mode in customs, "the current mode is one of the listed ones"

        # Component information: UNSUPPORTED ends that step at once.
        assert learnt["comp_info"] == {397: m.MAV_RESULT_UNSUPPORTED, 395: m.MAV_RESULT_UNSUPPORTED}
        assert learnt["gimbal_ack"] in (m.MAV_RESULT_UNSUPPORTED, m.MAV_RESULT_ACCEPTED)

        # Parameters: every index once, PX4 names QGC reads, sane PX4 setup values.
        params = learnt["params"]
        names = {p.param_id: p for p in params.values()}
        assert len(names) == len(params) == params[0].param_count
        for name in (
            "SYS_AUTOSTART",
            "CAL_GYRO0_ID",
            "CAL_ACC0_ID",
            "CAL_MAG0_ID",
            "COM_RC_IN_MODE",
        ):
            assert name in names, name
        assert all(
            p.param_type in (m.MAV_PARAM_TYPE_REAL32, m.MAV_PARAM_TYPE_INT32)
            for p in params.values()
        )

        # Plans: nothing stored yet, fence and rally downloaded as well.
        assert learnt["plans"] == {0: [], 1: [], 2: []}

        # The streams QGC relies on arrived during the sequence, and the GCS heartbeat
        # (MAV_MODE_MANUAL_ARMED in its base_mode) did not arm anything.
        home_deadline = time.monotonic() + 3.0
        while "HOME_POSITION" not in qgc.seen and time.monotonic() < home_deadline:
            qgc.recv(0.1)
        for kind in (
            "SYS_STATUS",
            "GLOBAL_POSITION_INT",
            "ATTITUDE_QUATERNION",
            "VFR_HUD",
            "GPS_RAW_INT",
            "BATTERY_STATUS",
            "EXTENDED_SYS_STATE",
            "HOME_POSITION",
        ):
            assert kind in qgc.seen, f"{kind} never streamed: {sorted(qgc.seen)}"
        assert not qgc.last_heartbeat.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
    finally:
        qgc.close()


def upload_plan(qgc, mission_type, items):
    """Uploads ``items`` (MISSION_ITEM_INT field tuples) with pymavlink before QGC connects."""
    m = qgc.m
    qgc.conn.mav.mission_count_send(*VEHICLE, len(items), mission_type, 0)
    for _ in range(len(items)):
        req = qgc.wait_for(
            lambda msg: (
                msg.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK")
                and msg.mission_type == mission_type
            ),
            2.0,
            "MISSION_REQUEST_INT",
        )
        assert req.get_type() == "MISSION_REQUEST_INT", f"upload refused: {req}"
        frame, command, p1, p2, p3, p4, x, y, z = items[req.seq]
        qgc.conn.mav.mission_item_int_send(
            *VEHICLE,
            req.seq,
            frame,
            command,
            int(req.seq == 0),
            1,
            p1,
            p2,
            p3,
            p4,
            x,
            y,
            z,
            mission_type,
        )
    ack = qgc.wait_for(
        lambda msg: msg.get_type() == "MISSION_ACK" and msg.mission_type == mission_type,
        2.0,
        "MISSION_ACK",
    )
    assert ack.type == m.MAV_MISSION_ACCEPTED, ack


@pytest.mark.timeout(60)
def test_qgc_downloads_stored_mission_fence_and_rally_items_without_retries(sim, dialect, tmp_path):
    m = dialect
    qgc = start_vehicle(sim, tmp_path, dialect)
    try:
        qgc.wait_vehicle()
        home = qgc.wait_for(lambda msg: msg.get_type() == "GLOBAL_POSITION_INT", 5, "position")
        lat, lon = home.lat, home.lon
        n_lat, n_lon = offset_latlon_e7(lat, lon, 20.0, 0.0)
        rel, glob_int = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_FRAME_GLOBAL_INT
        mission = [
            (rel, m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, lat, lon, 10.0),
            (rel, m.MAV_CMD_NAV_WAYPOINT, 0, 1.0, 0, NAN, n_lat, n_lon, 10.0),
            (m.MAV_FRAME_MISSION, m.MAV_CMD_DO_SET_PLATES, 0.05, 0.0, 0, 0, 0, 0, 0.0),
            (rel, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0.0),
        ]
        fence = [
            (glob_int, m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 200.0, 0, 0, 0, lat, lon, 0.0),
        ]
        rally = [
            (rel, m.MAV_CMD_NAV_RALLY_POINT, 0, 0, 0, 0, n_lat, n_lon, 15.0),
        ]
        for mission_type, items in ((0, mission), (1, fence), (2, rally)):
            upload_plan(qgc, mission_type, items)

        learnt = connect_sequence(qgc)
        assert not qgc.retries, f"QGC would have had to retry: {qgc.retries}"
        assert learnt["elapsed_s"] < CONNECT_LIMIT_S, f"connect took {learnt['elapsed_s']:.2f} s"
        for mission_type, items in ((0, mission), (1, fence), (2, rally)):
            got = learnt["plans"][mission_type]
            assert [i.seq for i in got] == list(range(len(items)))
            for item, (frame, command, *_rest, x, y, _z) in zip(got, items, strict=True):
                assert (item.frame, item.command, item.x, item.y) == (frame, command, x, y), item
    finally:
        qgc.close()


@pytest.mark.timeout(120)
def test_qgc_set_mode_takeoff_goto_rtl_with_px4_plugin_commands(sim, dialect, tmp_path):
    m = dialect
    qgc = start_vehicle(sim, tmp_path, dialect, "--speedup", "5")
    try:
        connect_sequence(qgc)
        assert not qgc.retries, qgc.retries

        # A parameter edit, as from QGC's parameter page: a lower RTL altitude.
        echo = qgc.param_set("RTL_RETURN_ALT", 15.0, m.MAV_PARAM_TYPE_REAL32)
        assert (
            echo.param_value == pytest.approx(15.0) and echo.param_type == m.MAV_PARAM_TYPE_REAL32
        )

        # SET_MODE with PX4 custom modes, validated from the heartbeat.
        for custom in (ALTCTL, POSCTL):
            qgc.set_mode(custom)

        # Takeoff as the PX4 plugin does it: NAV_TAKEOFF with an AMSL altitude while still
        # disarmed, and only after ACCEPTED the arm command (sent once, not retried).
        gpi = qgc.wait_for(lambda msg: msg.get_type() == "GLOBAL_POSITION_INT", 3, "position")
        takeoff_amsl = gpi.alt / 1e3 + 10.0
        outcome = qgc.command_long(
            m.MAV_CMD_NAV_TAKEOFF,
            -1,
            0,
            0,
            NAN,
            NAN,
            NAN,
            takeoff_amsl,
            retry=False,
            step="takeoff",
        )
        qgc.recv(0.2)  # the STATUSTEXT that explains a refusal
        assert outcome.ack.result == m.MAV_RESULT_ACCEPTED, (
            f"NAV_TAKEOFF while disarmed (QGC arms only after it is ACCEPTED) got "
            f"result {outcome.ack.result}; vehicle said {qgc.texts[-3:]}"
        )
        outcome = qgc.command_long(m.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, retry=False, step="arm")
        assert outcome.ack.result == m.MAV_RESULT_ACCEPTED, outcome.ack
        qgc.wait_for(
            lambda msg: (
                msg.get_type() == "HEARTBEAT" and msg.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
            ),
            1.5,
            "armed",
        )
        qgc.wait_for(
            lambda msg: (
                msg.get_type() == "GLOBAL_POSITION_INT"
                and abs(msg.relative_alt / 1e3 - 10.0) <= 0.5
            ),
            30,
            "10 m above home",
        )
        qgc.wait_for(
            lambda msg: (
                msg.get_type() == "EXTENDED_SYS_STATE"
                and msg.landed_state == m.MAV_LANDED_STATE_IN_AIR
            ),
            10,
            "flying (EXTENDED_SYS_STATE)",
        )

        # "Go to location": DO_REPOSITION as COMMAND_INT, frame GLOBAL, z = current AMSL altitude.
        gpi = qgc.wait_for(lambda msg: msg.get_type() == "GLOBAL_POSITION_INT", 3, "position")
        lat, lon = offset_latlon_e7(gpi.lat, gpi.lon, 20.0, 15.0)
        amsl = gpi.alt / 1e3
        outcome = qgc.command_int(
            m.MAV_CMD_DO_REPOSITION,
            m.MAV_FRAME_GLOBAL,
            -1,
            m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE,
            0,
            NAN,
            lat,
            lon,
            amsl,
            step="goto",
        )
        assert outcome.ack.result == m.MAV_RESULT_ACCEPTED, outcome.ack
        qgc.wait_for(
            lambda msg: msg.get_type() == "HEARTBEAT" and msg.custom_mode == AUTO_LOITER,
            MODE_VALIDATE_S,
            "Hold after go-to",
        )
        there = qgc.wait_for(
            lambda msg: (
                msg.get_type() == "GLOBAL_POSITION_INT"
                and ground_distance_m(msg.lat, msg.lon, lat, lon) <= 1.0
            ),
            40,
            "the go-to point",
        )
        assert abs(there.alt / 1e3 - amsl) <= 0.7

        # RTL and land through SET_MODE, as guidedModeRTL does.
        qgc.set_mode(AUTO_RTL)
        qgc.wait_for(
            lambda msg: (
                msg.get_type() == "EXTENDED_SYS_STATE"
                and msg.landed_state == m.MAV_LANDED_STATE_ON_GROUND
            ),
            90,
            "landed after RTL",
        )
        home_pos = qgc.wait_for(lambda msg: msg.get_type() == "GLOBAL_POSITION_INT", 3, "position")
        assert ground_distance_m(home_pos.lat, home_pos.lon, gpi.lat, gpi.lon) <= 1.5
        qgc.wait_for(
            lambda msg: (
                msg.get_type() == "HEARTBEAT" and not msg.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
            ),
            15,
            "disarmed after landing",
        )
        assert not qgc.retries, f"QGC would have had to retry: {qgc.retries}"
        assert not qgc.unanswered, qgc.unanswered
        assert math.isfinite(amsl)
    finally:
        qgc.close()
