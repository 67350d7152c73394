"""MAVLink 2 message signing against the real binary, with pymavlink's own signing.

The vehicle gets its key from ``--signing-key FILE`` (64 hexadecimal digits) or from a
SETUP_SIGNING message; with a key installed it signs every frame it sends and ignores inbound
frames that are unsigned, signed with another key, or replayed (a timestamp not newer than the
last one of their stream), counting them for the run summary.

The connections here are made by ``open_link`` rather than ``Sim.connect``: that one sends
unsigned heartbeats from a background thread, and these tests need to know exactly which frames
went out unsigned. Frames that must go out unsigned, signed with another key or byte for byte
again are packed with a separate encoder and written to the same socket (so the vehicle answers
the same peer).

Negative checks ("no COMMAND_ACK") wait NO_ACK_WALL_S of wall time; the vehicle answers a
command within milliseconds, so a missing answer after that long is a refusal, not lateness.
"""

import re
import socket
import struct
import subprocess
import time

import pytest
from pymavlink import mavutil

from conftest import (
    DIALECT_NAME,
    GCS_COMPID,
    GCS_SYSID,
    REPO,
    binary_path,
    drain,
    is_armed,
    is_from_vehicle,
    vehicle_texts,
    wait_armed,
    wait_msg,
    wait_text,
)

KEY = bytes(range(0x10, 0x30))  # 32 bytes, the vehicle's key
OTHER_KEY = bytes([0x5A] * 32)  # a key the vehicle does not know
ZERO_KEY = bytes(32)

SIGNING_EPOCH_UNIX_S = 1_420_070_400  # 2015-01-01T00:00:00Z
MAVLINK_IFLAG_SIGNED = 0x01

NO_ACK_WALL_S = 1.5

ARM_DISARM = 400  # MAV_CMD_COMPONENT_ARM_DISARM

# Auto-disarm after arming without a takeoff would disarm behind the tests' backs.
NO_PREFLIGHT_DISARM = "COM_DISARM_PRFLT -1\n"


def signing_timestamp_now():
    """Now as a MAVLink signing timestamp: 10 µs units since 2015-01-01."""
    return int((time.time() - SIGNING_EPOCH_UNIX_S) * 100_000)


def write_key_file(path, key):
    """A key file as svquad reads it: 64 hexadecimal digits (and a newline)."""
    path.write_text(key.hex() + "\n")
    return path


def start(sim, tmp_path, *args, key=KEY):
    """A simulator with ``key`` installed from a key file (None: no key) and no pre-flight
    auto-disarm."""
    params = tmp_path / "signing.params"
    params.write_text(NO_PREFLIGHT_DISARM)
    extra = ["--params", str(params), *args]
    if key is not None:
        extra += ["--signing-key", str(write_key_file(tmp_path / "vehicle.key", key))]
    return sim(*extra)


def accept_all(_mav, _msg_id):
    """pymavlink's allow_unsigned_callback: let every frame through, so that the test can look
    at each frame's signature state itself (``get_signed()``) instead of losing it."""
    return True


def open_link(sim, key=None, link_id=1, timeout=10.0):
    """A pymavlink connection as GCS 255/190 to the simulator's UDP port, made after a heartbeat
    each way. With ``key`` everything it sends is signed with it (pymavlink's setup_signing),
    from the very first frame; received frames are all kept (``get_signed()`` says whether their
    signature checked out against ``key``). No background heartbeat thread."""
    conn = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{sim.udp_port}",
        source_system=GCS_SYSID,
        source_component=GCS_COMPID,
        dialect=DIALECT_NAME,
    )
    sim._connections.append(conn)  # closed by the fixture with the simulator
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    conn.svquad_sim = sim
    conn.svquad_acks = []
    conn.svquad_statustexts = []

    def record(_conn, msg):
        if msg.get_type() == "COMMAND_ACK":
            conn.svquad_acks.append(msg)
        elif msg.get_type() == "STATUSTEXT":
            conn.svquad_statustexts.append(msg)

    conn.message_hooks.append(record)
    if key is not None:
        sign_with(conn, key, link_id)
    deadline = time.monotonic() + timeout
    m = mavutil.mavlink
    while True:
        conn.mav.heartbeat_send(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, m.MAV_STATE_ACTIVE)
        msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.25)
        if msg is not None and is_from_vehicle(msg):
            return conn
        assert sim.proc.poll() is None, f"simulator exited\n{sim.describe()}"
        assert time.monotonic() < deadline, f"no HEARTBEAT within {timeout} s\n{sim.describe()}"


def sign_with(conn, key, link_id=1):
    """Makes ``conn`` sign what it sends with ``key`` and check what it receives against it."""
    conn.setup_signing(
        key, sign_outgoing=True, allow_unsigned_callback=accept_all, link_id=link_id
    )


class Encoder:
    """Packs messages into frames from GCS 255/190 outside the connection: unsigned, or signed
    with ``key`` on its own signing stream (``link_id``) starting at ``timestamp``."""

    def __init__(self, dialect, key=None, link_id=7, timestamp=None):
        self.mav = dialect.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = link_id
            self.mav.signing.timestamp = timestamp or signing_timestamp_now()

    def frame(self, msg):
        buf = bytes(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf


def fresh_timestamp(conn):
    """A signing timestamp no older than anything ``conn`` has sent or seen (the vehicle's
    timestamps follow simulation time, which may run ahead of the wall clock)."""
    return max(signing_timestamp_now(), conn.mav.signing.timestamp) + 1000


def arm_msg(dialect, arm):
    return dialect.MAVLink_command_long_message(1, 1, ARM_DISARM, 0, float(arm), 0, 0, 0, 0, 0, 0)


def acks_since(conn, since, command=ARM_DISARM):
    return [a for a in conn.svquad_acks[since:] if a.command == command and is_from_vehicle(a)]


def send_expect_ack(conn, buf, timeout=5.0):
    """Writes the frame ``buf`` and returns the vehicle's COMMAND_ACK for ARM_DISARM."""
    since = len(conn.svquad_acks)
    conn.write(buf)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        drain(conn, 0.05)
        acks = acks_since(conn, since)
        if acks:
            return acks[0]
    raise AssertionError(f"no COMMAND_ACK within {timeout} s")


def send_expect_no_ack(conn, buf, what):
    """Writes the frame ``buf`` and asserts that no COMMAND_ACK for ARM_DISARM comes back."""
    since = len(conn.svquad_acks)
    conn.write(buf)
    drain(conn, NO_ACK_WALL_S)
    acks = acks_since(conn, since)
    assert not acks, f"{what} was answered: {acks}"


def signed_arm(conn, arm=True):
    """ARM/DISARM through ``conn`` itself (signed if it signs); returns the ACK."""
    since = len(conn.svquad_acks)
    conn.mav.command_long_send(1, 1, ARM_DISARM, 0, 1.0 if arm else 0.0, 0, 0, 0, 0, 0, 0)
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        drain(conn, 0.05)
        acks = acks_since(conn, since)
        if acks:
            return acks[0]
    raise AssertionError("no COMMAND_ACK for a signed ARM_DISARM within 5 s")


def current_armed(conn):
    return is_armed(wait_msg(conn, "HEARTBEAT", timeout=5.0))


def vehicle_frames(conn, wall_s):
    """Every message from the vehicle over ``wall_s`` seconds of wall time."""
    msgs = []
    deadline = time.monotonic() + wall_s
    while (remaining := deadline - time.monotonic()) > 0:
        msg = conn.recv_match(blocking=True, timeout=min(remaining, 0.2))
        if msg is not None and msg.get_type() != "BAD_DATA" and is_from_vehicle(msg):
            msgs.append(msg)
    return msgs


def is_signed_frame(msg):
    """True when the frame on the wire carries MAVLink 2's signed flag."""
    buf = msg.get_msgbuf()
    return buf[0] == 0xFD and bool(buf[2] & MAVLINK_IFLAG_SIGNED)


SUMMARY_IGNORED = re.compile(r"(\d+) frames ignored by the signing check")


def run_summary(sim):
    """The closing ``svquad: simulated ...`` line (the simulator must have stopped)."""
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        lines = [line for line in sim.stdout_tail if line.startswith("svquad: simulated")]
        if lines:
            return lines[-1]
        time.sleep(0.05)
    raise AssertionError(f"no run summary on stdout\n{sim.describe()}")


# --------------------------------------------------------------------------------------------
# A key from a file
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_with_a_key_file_every_frame_the_vehicle_sends_is_signed_with_that_key(
    sim, dialect, tmp_path
):
    s = start(sim, tmp_path)
    conn = open_link(s, KEY)
    msgs = vehicle_frames(conn, 1.5)
    kinds = {m.get_type() for m in msgs}
    assert {"HEARTBEAT", "ATTITUDE", "SYS_STATUS", "PLATE_STATUS"} <= kinds, kinds
    unsigned = [m.get_type() for m in msgs if not is_signed_frame(m)]
    assert not unsigned, f"frames without the signed flag: {unsigned[:10]}"
    bad = [m.get_type() for m in msgs if not m.get_signed()]
    assert not bad, f"frames whose signature does not check out with the key: {bad[:10]}"
    assert conn.mav.signing.goodsig_count >= len(msgs)

    # The same frames do not check out against another key: the signature is really made with
    # the key of the file (and pymavlink really checks it). (A peer that signs with another
    # key is sent nothing at all, test_hostile_peers.py: the frames are checked here.)
    other = dialect.MAVLink(None)
    other.signing.secret_key = OTHER_KEY
    other.signing.allow_unsigned_callback = accept_all
    checked = [other.parse_char(bytes(m.get_msgbuf())) for m in msgs]
    assert checked and all(is_signed_frame(m) for m in checked)
    assert not any(m.get_signed() for m in checked), "frames verified with a key the vehicle lacks"

    # Signed commands are obeyed (a heartbeat signed with another key is ignored, so the
    # summary counts it; everything `conn` sent was accepted).
    heartbeat = dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    conn.write(Encoder(dialect, OTHER_KEY, link_id=2).frame(heartbeat))
    ack = signed_arm(conn, True)
    assert ack.result == dialect.MAV_RESULT_ACCEPTED
    s.stop()
    match = SUMMARY_IGNORED.search(run_summary(s))
    assert match, run_summary(s)
    assert int(match.group(1)) >= 1


@pytest.mark.timeout(60)
def test_an_unsigned_arm_is_ignored_and_a_statustext_says_so(sim, dialect, tmp_path):
    s = start(sim, tmp_path)
    conn = open_link(s, KEY)
    send_expect_no_ack(conn, Encoder(dialect).frame(arm_msg(dialect, 1)), "an unsigned ARM")
    assert not current_armed(conn), "an unsigned ARM armed the vehicle"
    text = wait_text(conn, r"(?i)unsigned.*ignored")
    assert "Signing required" in text, text
    # MAVLink 1 cannot be signed at all: ignored too.
    v1 = bytes(arm_msg(dialect, 1).pack(Encoder(dialect).mav, force_mavlink1=True))
    assert v1[0] == 0xFE
    send_expect_no_ack(conn, v1, "a MAVLink 1 ARM")
    assert not current_armed(conn), "a MAVLink 1 ARM armed the vehicle"


def with_payload(dialect, frame, payload):
    """``frame`` (a signed MAVLink 2 COMMAND_LONG) with another payload of the same length and
    a CRC that matches it, the signature block left as it was: what an attacker who cannot
    sign could make of a captured frame."""
    length = frame[1]
    assert len(payload) == length
    body = bytearray(frame[: 10 + length])
    body[10:] = payload
    crc = dialect.x25crc(bytes(body[1:]))
    crc.accumulate(bytes([dialect.MAVLink_command_long_message.crc_extra]))
    return bytes(body) + crc.crc.to_bytes(2, "little") + frame[12 + length :]


@pytest.mark.timeout(60)
def test_a_signed_frame_altered_in_transit_is_ignored(sim, dialect, tmp_path):
    s = start(sim, tmp_path)
    conn = open_link(s, KEY)
    # A signed DISARM (param1 0) turned into an ARM (param1 1) with a correct CRC: the
    # signature no longer matches, so the frame is ignored.
    disarm = Encoder(dialect, KEY, link_id=6, timestamp=fresh_timestamp(conn)).frame(
        arm_msg(dialect, 0)
    )
    payload = bytearray(disarm[10 : 10 + disarm[1]])
    assert payload[0:4] == struct.pack("<f", 0.0)
    payload[0:4] = struct.pack("<f", 1.0)
    altered = with_payload(dialect, disarm, payload)
    # A well-formed frame (its CRC checks out) that carries an ARM; only the signature is off.
    decoded = dialect.MAVLink(None).decode(bytearray(altered))
    assert decoded.get_type() == "COMMAND_LONG" and decoded.param1 == 1.0
    send_expect_no_ack(conn, altered, "an altered signed frame")
    assert not current_armed(conn), "an altered signed frame armed the vehicle"
    # The untouched frame is accepted (so the alteration was all that made the difference).
    assert send_expect_ack(conn, disarm).result == dialect.MAV_RESULT_ACCEPTED


@pytest.mark.timeout(60)
def test_a_signed_arm_with_the_key_is_accepted_and_arms(sim, dialect, tmp_path):
    s = start(sim, tmp_path)
    conn = open_link(s, KEY)
    ack = signed_arm(conn, True)
    assert ack.result == dialect.MAV_RESULT_ACCEPTED
    assert ack.get_signed(), "the ACK itself is signed with the key"
    wait_armed(conn, True)
    ack = signed_arm(conn, False)
    assert ack.result == dialect.MAV_RESULT_ACCEPTED
    wait_armed(conn, False)


@pytest.mark.timeout(60)
def test_a_command_signed_with_another_key_is_ignored(sim, dialect, tmp_path):
    s = start(sim, tmp_path)
    conn = open_link(s, KEY)
    wrong = Encoder(dialect, OTHER_KEY, link_id=9, timestamp=fresh_timestamp(conn))
    send_expect_no_ack(conn, wrong.frame(arm_msg(dialect, 1)), "an ARM signed with another key")
    assert not current_armed(conn)
    # The same command signed with the right key is obeyed: only the key made the difference.
    right = Encoder(dialect, KEY, link_id=9, timestamp=fresh_timestamp(conn))
    assert send_expect_ack(conn, right.frame(arm_msg(dialect, 1))).result == (
        dialect.MAV_RESULT_ACCEPTED
    )
    wait_armed(conn, True)


@pytest.mark.timeout(60)
def test_an_exact_replay_of_a_signed_disarm_is_ignored(sim, dialect, tmp_path):
    s = start(sim, tmp_path)
    conn = open_link(s, KEY)
    assert signed_arm(conn, True).result == dialect.MAV_RESULT_ACCEPTED
    wait_armed(conn, True)

    # A DISARM signed with the key, captured as bytes: it works the first time...
    captured = Encoder(dialect, KEY, link_id=5, timestamp=fresh_timestamp(conn)).frame(
        arm_msg(dialect, 0)
    )
    assert captured[2] & MAVLINK_IFLAG_SIGNED
    assert send_expect_ack(conn, captured).result == dialect.MAV_RESULT_ACCEPTED
    wait_armed(conn, False)

    # ...re-arm, and the very same bytes sent again are ignored: the vehicle stays armed.
    assert signed_arm(conn, True).result == dialect.MAV_RESULT_ACCEPTED
    wait_armed(conn, True)
    send_expect_no_ack(conn, captured, "a replayed signed DISARM")
    assert current_armed(conn), "a replayed DISARM disarmed the vehicle"
    drain(conn, 0.5)
    assert current_armed(conn)


# --------------------------------------------------------------------------------------------
# SETUP_SIGNING over the link
# --------------------------------------------------------------------------------------------


def frames_signed_state(conn, wall_s=0.6):
    """(signed flag, verified with conn's key) of every vehicle frame over ``wall_s``."""
    msgs = vehicle_frames(conn, wall_s)
    assert msgs, "no frames from the vehicle"
    return {(is_signed_frame(m), bool(m.get_signed())) for m in msgs}


@pytest.mark.timeout(90)
def test_setup_signing_installs_changes_only_when_signed_and_a_zero_key_turns_it_off(
    sim, dialect, tmp_path
):
    s = start(sim, tmp_path, key=None)
    conn = open_link(s, None)
    plain = Encoder(dialect)
    # Without a key nothing is signed and unsigned commands are obeyed.
    assert frames_signed_state(conn) == {(False, False)}
    assert send_expect_ack(conn, plain.frame(arm_msg(dialect, 1))).result == (
        dialect.MAV_RESULT_ACCEPTED
    )
    assert send_expect_ack(conn, plain.frame(arm_msg(dialect, 0))).result == (
        dialect.MAV_RESULT_ACCEPTED
    )
    wait_armed(conn, False)

    # SETUP_SIGNING with K (unsigned: no key is installed yet).
    since = len(conn.svquad_statustexts)
    stamp = signing_timestamp_now()
    conn.write(plain.frame(dialect.MAVLink_setup_signing_message(1, 1, list(KEY), stamp)))
    wait_text(conn, r"Signing key installed", since)
    sign_with(conn, KEY, link_id=3)
    conn.mav.signing.timestamp = max(conn.mav.signing.timestamp, stamp)
    assert frames_signed_state(conn) == {(True, True)}, "the vehicle does not sign with K"

    # Unsigned commands are now ignored, K-signed ones obeyed.
    send_expect_no_ack(conn, plain.frame(arm_msg(dialect, 1)), "an unsigned ARM after setup")
    assert not current_armed(conn)
    assert signed_arm(conn, True).result == dialect.MAV_RESULT_ACCEPTED
    wait_armed(conn, True)

    # An unsigned SETUP_SIGNING cannot change the key.
    conn.write(plain.frame(dialect.MAVLink_setup_signing_message(1, 1, list(OTHER_KEY), stamp)))
    drain(conn, 0.5)
    assert frames_signed_state(conn) == {(True, True)}, "an unsigned SETUP_SIGNING changed the key"
    other = Encoder(dialect, OTHER_KEY, link_id=4, timestamp=fresh_timestamp(conn))
    send_expect_no_ack(conn, other.frame(arm_msg(dialect, 0)), "a DISARM signed with the key "
                       "an unsigned SETUP_SIGNING tried to install")
    assert current_armed(conn)
    assert signed_arm(conn, False).result == dialect.MAV_RESULT_ACCEPTED
    wait_armed(conn, False)

    # SETUP_SIGNING with the all-zero key, signed with K: signing off.
    since = len(conn.svquad_statustexts)
    conn.mav.setup_signing_send(1, 1, list(ZERO_KEY), 0)
    wait_text(conn, r"Signing off", since)
    assert frames_signed_state(conn) == {(False, False)}, "the vehicle still signs"
    assert send_expect_ack(conn, plain.frame(arm_msg(dialect, 1))).result == (
        dialect.MAV_RESULT_ACCEPTED
    ), "unsigned commands are not obeyed after signing was turned off"
    wait_armed(conn, True)


# --------------------------------------------------------------------------------------------
# Bad key files
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "content, complaint",
    [
        ("abc\n", "expected 64 hexadecimal digits"),
        ("ab" * 33 + "\n", "expected 64 hexadecimal digits"),
        ("zz" * 32 + "\n", "expected 64 hexadecimal digits"),
        ("00" * 32 + "\n", "all-zero key"),
        (None, "cannot read signing key"),
    ],
    ids=["too-short", "too-long", "not-hex", "all-zeros", "missing"],
)
@pytest.mark.timeout(30)
def test_a_bad_key_file_stops_the_start_with_an_error_naming_the_file(
    tmp_path, content, complaint
):
    key = tmp_path / "bad-signing.key"
    if content is not None:
        key.write_text(content)
    args = ["--gcs", "off", "--api", "off", "--tcp", "off", "--udp", "127.0.0.1:0"]
    args += ["--state-dir", str(tmp_path / "state"), "--signing-key", str(key)]
    result = subprocess.run(
        [str(binary_path()), *args],
        capture_output=True,
        text=True,
        timeout=15,
        cwd=REPO,
        env={"PATH": "/usr/bin:/bin", "RUST_BACKTRACE": "0"},
    )
    assert result.returncode != 0, result
    assert "svquad: ready" not in result.stdout
    assert str(key) in result.stderr, result.stderr
    assert complaint in result.stderr, result.stderr
    assert "--signing-key" in result.stderr, result.stderr


# --------------------------------------------------------------------------------------------
# The run summary
# --------------------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_the_run_summary_counts_the_frames_the_signing_check_ignored(sim, dialect, tmp_path):
    duration_s, speedup = 16, 4
    s = start(sim, tmp_path, "--duration", duration_s, "--speedup", speedup)
    conn = open_link(s, KEY)
    plain = Encoder(dialect)
    for _ in range(3):
        conn.write(plain.frame(arm_msg(dialect, 1)))
    wrong = Encoder(dialect, OTHER_KEY, link_id=9, timestamp=fresh_timestamp(conn))
    for _ in range(2):
        conn.write(wrong.frame(arm_msg(dialect, 1)))
    replayed = Encoder(dialect, KEY, link_id=5, timestamp=fresh_timestamp(conn)).frame(
        arm_msg(dialect, 0)
    )
    conn.write(replayed)
    conn.write(replayed)  # the first is accepted, the second ignored
    assert s.proc.poll() is None, "the run ended before the frames were sent; raise --duration"

    # --duration: the simulator stops by itself, successfully, and says what it did.
    assert s.proc.wait(timeout=duration_s / speedup + 20) == 0, s.describe()
    summary = run_summary(s)
    match = re.search(r"simulated ([\d.]+) s for 1 vehicle", summary)
    assert match and abs(float(match.group(1)) - duration_s) < 0.1, summary
    match = SUMMARY_IGNORED.search(summary)
    assert match, summary
    assert int(match.group(1)) == 3 + 2 + 1, summary
