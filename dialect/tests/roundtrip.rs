//! The generated dialect on the wire: the plate messages and command, and a common message,
//! written as MAVLink 2 frames with mavlink-core and read back, as the vehicle's links do.

use svquad_dialect::mavlink_core::error::{MessageReadError, ParserError};
use svquad_dialect::mavlink_core::{
    MAVLinkMessageRaw, MavHeader, MavlinkReader, MavlinkVersion, Message, MessageData,
    write_v1_msg, write_v2_msg,
};
use svquad_dialect::num_traits::{FromPrimitive, ToPrimitive};
use svquad_dialect::{
    COMMAND_ACK_DATA, COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage,
    MavModeFlag, MavResult, MavState, MavType, PLATE_SETPOINT_DATA, PLATE_STATUS_DATA, PlateMode,
    PlateStatusFlags,
};

/// The vehicle's header: sysid 1, compid 1 (autopilot).
const VEHICLE: MavHeader = MavHeader {
    system_id: 1,
    component_id: 1,
    sequence: 7,
};

/// A ground station's header: sysid 255, compid 190 (MAV_COMP_ID_MISSIONPLANNER).
const GCS: MavHeader = MavHeader {
    system_id: 255,
    component_id: 190,
    sequence: 42,
};

/// Encodes one message as a MAVLink 2 frame.
fn frame(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut buf = Vec::new();
    let written = write_v2_msg(&mut buf, header, msg).expect("writing to a Vec cannot fail");
    assert_eq!(written, buf.len());
    buf
}

/// Decodes exactly one MAVLink 2 frame from `bytes`.
fn read_one(bytes: &[u8]) -> (MavHeader, MavMessage) {
    let mut reader = MavlinkReader::new(bytes);
    let decoded = reader
        .read_message::<MavMessage>(MavlinkVersion::V2)
        .expect("a valid frame");
    assert!(
        matches!(
            reader.read_message::<MavMessage>(MavlinkVersion::V2),
            Err(MessageReadError::Io(_))
        ),
        "exactly one frame expected"
    );
    decoded
}

fn plate_status() -> PLATE_STATUS_DATA {
    PLATE_STATUS_DATA {
        time_boot_ms: 123_456,
        ep1_pos: 0.15,
        ep2_pos: -0.05,
        ep1_vel: 0.0,
        ep2_vel: -0.2,
        ep1_setpoint: 0.15,
        ep2_setpoint: -0.1,
        ep1_force: 1.5,
        ep2_force: -0.75,
        com_x: -0.004,
        com_y: 0.012,
        ixx: 0.021,
        iyy: 0.019,
        izz: 0.035,
        mode: PlateMode::PLATE_MODE_ASSIST,
        flags: PlateStatusFlags::PLATE_STATUS_FLAGS_EP1_AT_STOP,
    }
}

#[test]
fn plate_status_roundtrips_through_a_mavlink2_frame() {
    let msg = MavMessage::PLATE_STATUS(plate_status());
    let bytes = frame(VEHICLE, &msg);

    // MAVLink 2 magic, and the 24-bit message id 53100 in the header.
    assert_eq!(bytes[0], 0xFD);
    assert_eq!(&bytes[7..10], &53_100u32.to_le_bytes()[..3]);

    let (header, decoded) = read_one(&bytes);
    assert_eq!(header, VEHICLE);
    assert_eq!(decoded, msg);
    assert_eq!(decoded.message_id(), 53_100);
    assert_eq!(decoded.message_name(), "PLATE_STATUS");
}

#[test]
fn plate_status_flags_keep_both_stop_bits() {
    let mut status = plate_status();
    status.flags = PlateStatusFlags::PLATE_STATUS_FLAGS_EP1_AT_STOP
        | PlateStatusFlags::PLATE_STATUS_FLAGS_EP2_AT_STOP;
    status.mode = PlateMode::PLATE_MODE_LOCKED;
    let (_, decoded) = read_one(&frame(VEHICLE, &MavMessage::PLATE_STATUS(status)));
    let MavMessage::PLATE_STATUS(decoded) = decoded else {
        panic!("expected PLATE_STATUS, got {decoded:?}");
    };
    assert_eq!(decoded.flags.bits(), 0b11);
    assert_eq!(decoded.mode, PlateMode::PLATE_MODE_LOCKED);
}

#[test]
fn plate_setpoint_roundtrips_through_a_mavlink2_frame() {
    let msg = MavMessage::PLATE_SETPOINT(PLATE_SETPOINT_DATA {
        target_system: 1,
        target_component: 1,
        ep1: 0.15,
        ep2: -0.1,
        mode: PlateMode::PLATE_MODE_MANUAL.to_u8().expect("fits a u8"),
    });
    let (header, decoded) = read_one(&frame(GCS, &msg));
    assert_eq!(header, GCS);
    assert_eq!(decoded, msg);
    assert_eq!(decoded.message_id(), 53_101);
    assert_eq!(decoded.target_system_id(), Some(1));
    assert_eq!(decoded.target_component_id(), Some(1));
}

#[test]
fn plate_setpoint_keep_values_survive_the_wire() {
    // NaN = keep the setpoint, 255 = keep the mode. `mode` is a plain u8 precisely so that 255
    // decodes: an enum-typed field would fail with ParserError::InvalidEnum.
    let msg = MavMessage::PLATE_SETPOINT(PLATE_SETPOINT_DATA {
        target_system: 1,
        target_component: 0,
        ep1: f32::NAN,
        ep2: 0.05,
        mode: 255,
    });
    let (_, decoded) = read_one(&frame(GCS, &msg));
    let MavMessage::PLATE_SETPOINT(sp) = decoded else {
        panic!("expected PLATE_SETPOINT, got {decoded:?}");
    };
    assert!(sp.ep1.is_nan());
    assert_eq!(sp.ep2, 0.05);
    assert_eq!(sp.mode, 255);
    assert_eq!(PlateMode::from_u8(sp.mode), None);
    assert_eq!(PlateMode::from_u8(1), Some(PlateMode::PLATE_MODE_ASSIST));
}

#[test]
fn plate_messages_are_mavlink2_only() {
    let msg = MavMessage::PLATE_STATUS(plate_status());
    let mut buf = Vec::new();
    assert!(write_v1_msg(&mut buf, VEHICLE, &msg).is_err());
    assert!(buf.is_empty());
}

#[test]
fn do_set_plates_is_command_46100() {
    assert_eq!(MavCmd::MAV_CMD_DO_SET_PLATES as u32, 46_100);
    assert_eq!(
        MavCmd::from_u16(46_100),
        Some(MavCmd::MAV_CMD_DO_SET_PLATES)
    );

    let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        target_system: 1,
        target_component: 1,
        command: MavCmd::MAV_CMD_DO_SET_PLATES,
        confirmation: 0,
        param1: 0.1,
        param2: f32::NAN,
        param3: f32::NAN,
        param4: 0.0,
        param5: 0.0,
        param6: 0.0,
        param7: 0.0,
    });
    let (_, decoded) = read_one(&frame(GCS, &msg));
    let MavMessage::COMMAND_LONG(cmd) = decoded else {
        panic!("expected COMMAND_LONG, got {decoded:?}");
    };
    assert_eq!(cmd.command, MavCmd::MAV_CMD_DO_SET_PLATES);
    assert_eq!(cmd.param1, 0.1);
    assert!(cmd.param2.is_nan() && cmd.param3.is_nan());
}

#[test]
fn heartbeat_roundtrips_through_a_mavlink2_frame() {
    let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: (2 << 16) as u32,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    let bytes = frame(VEHICLE, &msg);
    assert_eq!(bytes[7], 0, "HEARTBEAT is message id 0");
    let (header, decoded) = read_one(&bytes);
    assert_eq!(header, VEHICLE);
    assert_eq!(decoded, msg);
}

#[test]
fn extension_fields_are_on_the_wire() {
    // mavlink-bindgen drops <extensions/> fields unless built with `mav2-message-extensions`;
    // COMMAND_ACK's target_system/target_component are extensions.
    let msg = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        result: MavResult::MAV_RESULT_DENIED,
        progress: 0,
        result_param2: 0,
        target_system: 255,
        target_component: 190,
    });
    assert_eq!(COMMAND_ACK_DATA::ENCODED_LEN, 10);
    let (_, decoded) = read_one(&frame(VEHICLE, &msg));
    assert_eq!(decoded, msg);
}

#[test]
fn several_frames_in_one_datagram_are_read_in_order() {
    let mut datagram = frame(GCS, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
    datagram.extend(frame(
        GCS,
        &MavMessage::PLATE_SETPOINT(PLATE_SETPOINT_DATA::default()),
    ));
    let mut reader = MavlinkReader::new(&datagram[..]);
    let (_, first) = reader.read_any_message::<MavMessage>().expect("first");
    let (_, second) = reader.read_any_message::<MavMessage>().expect("second");
    assert_eq!(first.message_id(), HEARTBEAT_DATA::ID);
    assert_eq!(second.message_id(), PLATE_SETPOINT_DATA::ID);
    assert!(matches!(
        reader.read_any_message::<MavMessage>(),
        Err(MessageReadError::Io(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof
    ));
}

#[test]
fn unknown_command_id_fails_to_decode_but_its_raw_frame_is_readable() {
    // COMMAND_LONG.command is typed MavCmd, so an id outside the dialect cannot be decoded.
    // A vehicle must still answer it (COMMAND_ACK UNSUPPORTED), so it has to read the raw frame.
    let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        target_system: 1,
        target_component: 1,
        command: MavCmd::MAV_CMD_DO_SET_PLATES,
        ..COMMAND_LONG_DATA::DEFAULT
    });
    let mut bytes = frame(GCS, &msg);
    // Patch the command field (payload offset 28, u16 LE) to an id no dialect defines, and redo
    // the CRC so the frame stays valid.
    const UNKNOWN: u16 = 64_999;
    let payload_start = 10;
    let payload_len = usize::from(bytes[1]);
    bytes[payload_start + 28..payload_start + 30].copy_from_slice(&UNKNOWN.to_le_bytes());
    let crc = svquad_dialect::mavlink_core::calculate_crc(
        &bytes[1..payload_start + payload_len],
        COMMAND_LONG_DATA::EXTRA_CRC,
    );
    bytes[payload_start + payload_len..payload_start + payload_len + 2]
        .copy_from_slice(&crc.to_le_bytes());

    let decoded = MavlinkReader::new(&bytes[..]).read_any_message::<MavMessage>();
    assert!(matches!(
        decoded,
        Err(MessageReadError::Parse(ParserError::InvalidEnum { value, .. })) if value == u64::from(UNKNOWN)
    ));

    let raw = MavlinkReader::new(&bytes[..])
        .read_any_raw_message::<MavMessage>()
        .expect("the raw frame has a valid CRC");
    let MAVLinkMessageRaw::V2(raw) = raw else {
        panic!("expected a MAVLink 2 frame");
    };
    assert_eq!(raw.message_id(), COMMAND_LONG_DATA::ID);
    assert_eq!(raw.system_id(), 255);
    assert_eq!(raw.component_id(), 190);
    assert_eq!(
        u16::from_le_bytes([raw.payload()[28], raw.payload()[29]]),
        UNKNOWN
    );
}

#[cfg(feature = "signing")]
#[test]
fn signed_plate_setpoint_verifies_and_a_wrong_key_rejects_it() {
    use svquad_dialect::mavlink_core::{SigningConfig, SigningData, write_v2_msg_signed};

    let key = [7u8; 32];
    let sender = SigningData::from_config(SigningConfig::new(key, 0, true, false));
    let msg = MavMessage::PLATE_SETPOINT(PLATE_SETPOINT_DATA {
        target_system: 1,
        target_component: 1,
        ep1: -0.1,
        ep2: 0.1,
        mode: 0,
    });
    let mut bytes = Vec::new();
    write_v2_msg_signed(&mut bytes, GCS, &msg, Some(&sender)).expect("write");
    assert_eq!(bytes[2] & 0x01, 0x01, "IFLAG_SIGNED set");

    let receiver = SigningData::from_config(SigningConfig::new(key, 0, false, false));
    let (_, decoded) = MavlinkReader::new(&bytes[..])
        .read_message_signed::<MavMessage>(MavlinkVersion::V2, Some(&receiver))
        .expect("valid signature");
    assert_eq!(decoded, msg);

    // A frame with a bad signature is skipped silently; the reader then hits the end of input.
    let stranger = SigningData::from_config(SigningConfig::new([8u8; 32], 0, false, false));
    assert!(matches!(
        MavlinkReader::new(&bytes[..])
            .read_message_signed::<MavMessage>(MavlinkVersion::V2, Some(&stranger)),
        Err(MessageReadError::Io(_))
    ));
}

/// Decodes a lowercase hex string.
fn unhex(hex: &str) -> Vec<u8> {
    (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).expect("hex"))
        .collect()
}

// Golden frames, produced by pymavlink 2.4.50's mavgen from the same XML files; the same bytes
// are checked in tests/python/test_dialect.py. A mismatch means the two generators disagree about
// the wire format (field order, CRC_EXTRA), or the XML changed: then update both tests together.
const GOLDEN_PLATE_SETPOINT: &str = "fd0b000000ffbe6dcf000000003e000080bd0101015712";
const GOLDEN_PLATE_STATUS: &str = "fd3a00000001016ccf00e80300000000003e000080bd0000003f000080be\
                                   0000003e000000be0000c03f000000c00000003c000080bb0000003d0000\
                                   803d0000c03d01026135";

#[test]
fn plate_frames_match_pymavlink_byte_for_byte() {
    assert_eq!(PLATE_SETPOINT_DATA::EXTRA_CRC, 216);
    assert_eq!(PLATE_STATUS_DATA::EXTRA_CRC, 207);

    let setpoint = MavMessage::PLATE_SETPOINT(PLATE_SETPOINT_DATA {
        target_system: 1,
        target_component: 1,
        ep1: 0.125,
        ep2: -0.0625,
        mode: 1,
    });
    let gcs = MavHeader { sequence: 0, ..GCS };
    assert_eq!(frame(gcs, &setpoint), unhex(GOLDEN_PLATE_SETPOINT));

    let status = MavMessage::PLATE_STATUS(PLATE_STATUS_DATA {
        time_boot_ms: 1000,
        ep1_pos: 0.125,
        ep2_pos: -0.0625,
        ep1_vel: 0.5,
        ep2_vel: -0.25,
        ep1_setpoint: 0.125,
        ep2_setpoint: -0.125,
        ep1_force: 1.5,
        ep2_force: -2.0,
        com_x: 0.0078125,
        com_y: -0.00390625,
        ixx: 0.03125,
        iyy: 0.0625,
        izz: 0.09375,
        mode: PlateMode::PLATE_MODE_ASSIST,
        flags: PlateStatusFlags::PLATE_STATUS_FLAGS_EP2_AT_STOP,
    });
    let vehicle = MavHeader {
        sequence: 0,
        ..VEHICLE
    };
    assert_eq!(frame(vehicle, &status), unhex(GOLDEN_PLATE_STATUS));
}

/// A byte source that has only what has arrived so far, and says `WouldBlock` when empty: how a
/// stream transport (TCP) can feed one persistent `MavlinkReader` chunk by chunk.
#[derive(Default)]
struct Arrivals(std::collections::VecDeque<u8>);

impl std::io::Read for Arrivals {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.0.is_empty() {
            return Err(std::io::ErrorKind::WouldBlock.into());
        }
        let n = buf.len().min(self.0.len());
        for (dst, src) in buf.iter_mut().zip(self.0.drain(..n)) {
            *dst = src;
        }
        Ok(n)
    }
}

#[test]
fn a_frame_split_across_stream_reads_is_decoded_once_complete() {
    let msg = MavMessage::PLATE_STATUS(plate_status());
    let bytes = frame(VEHICLE, &msg);
    let (first, rest) = bytes.split_at(20);

    let mut reader = MavlinkReader::new(Arrivals::default());
    reader.get_mut().0.extend(first);
    assert!(matches!(
        reader.read_any_message::<MavMessage>(),
        Err(MessageReadError::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock
    ));
    // The partial frame stays buffered inside the reader across the WouldBlock.
    reader.get_mut().0.extend(rest);
    let (header, decoded) = reader
        .read_any_message::<MavMessage>()
        .expect("complete frame");
    assert_eq!(header, VEHICLE);
    assert_eq!(decoded, msg);
}
