"""svquad.xml through pymavlink's own generator: the module the client suites use.

No simulator needed: these tests check the XML (validated against MAVLink's schema with strict
units), the generated plate vocabulary, the MAVLink 2 wire bytes (the same golden frames as the
Rust dialect crate's tests), and the route by which mavutil connections pick the dialect up.
"""

import math
import socket
import struct

import pytest
from pymavlink import mavutil

from conftest import DIALECT_NAME

# Golden frames, shared with dialect/tests/roundtrip.rs: the Rust bindings must produce the same
# bytes. Update both together when the XML changes on purpose.
GOLDEN_PLATE_SETPOINT = "fd0b000000ffbe6dcf000000003e000080bd0101015712"
GOLDEN_PLATE_STATUS = (
    "fd3a00000001016ccf00e80300000000003e000080bd0000003f000080be"
    "0000003e000000be0000c03f000000c00000003c000080bb0000003d0000"
    "803d0000c03d01026135"
)


def f32(x):
    """``x`` rounded to float32, as it travels on the wire."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def decode_one(dialect, buf):
    """Parses one frame with a fresh MAVLink parser."""
    parser = dialect.MAVLink(None, srcSystem=0, srcComponent=0)
    msgs = parser.parse_buffer(bytes(buf))
    assert msgs is not None and len(msgs) == 1, msgs
    return msgs[0]


def test_dialect_defines_the_plate_vocabulary(dialect):
    assert dialect.MAVLINK_MSG_ID_PLATE_STATUS == 53100
    assert dialect.MAVLINK_MSG_ID_PLATE_SETPOINT == 53101
    assert dialect.MAV_CMD_DO_SET_PLATES == 46100
    assert (dialect.PLATE_MODE_MANUAL, dialect.PLATE_MODE_ASSIST, dialect.PLATE_MODE_LOCKED) == (
        0,
        1,
        2,
    )
    assert dialect.enums["PLATE_STATUS_FLAGS"].bitmask
    assert dialect.PLATE_STATUS_FLAGS_EP1_AT_STOP == 1
    assert dialect.PLATE_STATUS_FLAGS_EP2_AT_STOP == 2
    assert dialect.MAVLink_plate_status_message.crc_extra == 207
    assert dialect.MAVLink_plate_setpoint_message.crc_extra == 216
    # The plate command is a DO command with three labelled params, the rest reserved.
    entry = dialect.enums["MAV_CMD"][46100]
    assert entry.name == "MAV_CMD_DO_SET_PLATES"
    assert (entry.label[1], entry.label[2], entry.label[3]) == ("EP1", "EP2", "Mode")


def test_dialect_keeps_common_messages(dialect):
    assert dialect.MAVLINK_MSG_ID_HEARTBEAT == 0
    assert dialect.MAVLINK_MSG_ID_COMMAND_LONG == 76
    assert dialect.MAVLINK_MSG_ID_HOME_POSITION == 242
    assert dialect.MAV_AUTOPILOT_PX4 == 12
    assert dialect.MAV_TYPE_QUADROTOR == 2


def test_plate_setpoint_encodes_decodes_and_matches_the_golden_frame(dialect):
    mav = dialect.MAVLink(None, srcSystem=255, srcComponent=190)
    msg = dialect.MAVLink_plate_setpoint_message(1, 1, 0.125, -0.0625, dialect.PLATE_MODE_ASSIST)
    buf = msg.pack(mav)
    assert buf[0] == 0xFD, "MAVLink 2 frame"
    assert int.from_bytes(buf[7:10], "little") == 53101
    assert buf.hex() == GOLDEN_PLATE_SETPOINT

    decoded = decode_one(dialect, buf)
    assert decoded.get_type() == "PLATE_SETPOINT"
    assert (decoded.get_srcSystem(), decoded.get_srcComponent()) == (255, 190)
    assert (decoded.target_system, decoded.target_component) == (1, 1)
    assert (decoded.ep1, decoded.ep2, decoded.mode) == (0.125, -0.0625, 1)


def test_plate_setpoint_carries_keep_values(dialect):
    mav = dialect.MAVLink(None, srcSystem=255, srcComponent=190)
    buf = dialect.MAVLink_plate_setpoint_message(1, 1, math.nan, 0.15, 255).pack(mav)
    decoded = decode_one(dialect, buf)
    assert math.isnan(decoded.ep1)
    assert decoded.ep2 == pytest.approx(f32(0.15))
    assert decoded.mode == 255


def test_plate_status_encodes_decodes_and_matches_the_golden_frame(dialect):
    mav = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
    fields = dict(
        time_boot_ms=1000,
        ep1_pos=0.125,
        ep2_pos=-0.0625,
        ep1_vel=0.5,
        ep2_vel=-0.25,
        ep1_setpoint=0.125,
        ep2_setpoint=-0.125,
        ep1_force=1.5,
        ep2_force=-2.0,
        com_x=0.0078125,
        com_y=-0.00390625,
        ixx=0.03125,
        iyy=0.0625,
        izz=0.09375,
        mode=dialect.PLATE_MODE_ASSIST,
        flags=dialect.PLATE_STATUS_FLAGS_EP2_AT_STOP,
    )
    buf = dialect.MAVLink_plate_status_message(**fields).pack(mav)
    assert buf[0] == 0xFD
    assert int.from_bytes(buf[7:10], "little") == 53100
    assert buf.hex() == GOLDEN_PLATE_STATUS

    decoded = decode_one(dialect, buf)
    assert decoded.get_type() == "PLATE_STATUS"
    for name, value in fields.items():
        assert getattr(decoded, name) == value, name


def test_plate_status_roundtrips_arbitrary_values(dialect):
    mav = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
    fields = dict(
        time_boot_ms=123456,
        ep1_pos=0.15,
        ep2_pos=-0.03,
        ep1_vel=0.0,
        ep2_vel=-0.2,
        ep1_setpoint=0.15,
        ep2_setpoint=-0.05,
        ep1_force=0.7,
        ep2_force=-0.4,
        com_x=-0.004,
        com_y=0.012,
        ixx=0.021,
        iyy=0.019,
        izz=0.035,
        mode=dialect.PLATE_MODE_LOCKED,
        flags=dialect.PLATE_STATUS_FLAGS_EP1_AT_STOP | dialect.PLATE_STATUS_FLAGS_EP2_AT_STOP,
    )
    decoded = decode_one(dialect, dialect.MAVLink_plate_status_message(**fields).pack(mav))
    for name, value in fields.items():
        expected = f32(value) if isinstance(value, float) else value
        assert getattr(decoded, name) == expected, name


def test_mavutil_connections_use_the_generated_dialect(dialect):
    # mavutil resolves dialects by name (pymavlink.dialects.v20.<name>); conftest makes that name
    # resolve to the generated module. Check the whole route over a real loopback socket pair.
    mavutil.set_dialect(DIALECT_NAME)
    assert mavutil.mavlink is dialect
    assert mavutil.current_dialect == DIALECT_NAME

    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    receiver = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", dialect=DIALECT_NAME)
    sender = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=1, source_component=1, dialect=DIALECT_NAME
    )
    try:
        assert sender.WIRE_PROTOCOL_VERSION == "2.0"
        sender.mav.plate_status_send(
            42,
            0.1,
            0.0,
            0.0,
            0.0,
            0.1,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.02,
            0.02,
            0.04,
            dialect.PLATE_MODE_MANUAL,
            0,
        )
        sender.mav.command_long_send(
            1, 1, dialect.MAV_CMD_DO_SET_PLATES, 0, 0.1, math.nan, math.nan, 0, 0, 0, 0
        )
        status = receiver.recv_match(type="PLATE_STATUS", blocking=True, timeout=5)
        assert status is not None, "PLATE_STATUS not received through mavutil"
        assert status.time_boot_ms == 42
        assert status.ep1_pos == pytest.approx(0.1)
        cmd = receiver.recv_match(type="COMMAND_LONG", blocking=True, timeout=5)
        assert cmd is not None and cmd.command == 46100
        assert math.isnan(cmd.param2)
    finally:
        sender.close()
        receiver.close()
