//! Bytes to frames and frames to bytes.
//!
//! Inbound bytes are CRC-checked and framed by mavlink-core, then decoded against the svquad
//! dialect. COMMAND_LONG, COMMAND_INT and MISSION_ITEM_INT whose command id (or frame) the
//! dialect does not know cannot be decoded into typed messages, but must still be answered, so
//! their few fixed fields are read from the payload directly. Outbound messages are MAVLink 2
//! frames.

use super::dialect::mavlink_core::{
    self, MAVLinkMessageRaw, MavHeader, MavlinkReader, MavlinkVersion, Message,
    error::MessageReadError,
};
use super::dialect::num_traits::FromPrimitive;
use super::dialect::{MavCmd, MavFrame, MavMessage, MavResult};
use super::signing::Signature;
use std::io::Read;

/// Message ids read directly from the payload when typed decoding fails.
const PARAM_SET_ID: u32 = 23;
const MISSION_REQUEST_LIST_ID: u32 = 43;
const MISSION_COUNT_ID: u32 = 44;
const MISSION_CLEAR_ALL_ID: u32 = 45;
const MISSION_REQUEST_INT_ID: u32 = 51;
const MISSION_ITEM_INT_ID: u32 = 73;
const COMMAND_INT_ID: u32 = 75;
const COMMAND_LONG_ID: u32 = 76;
const COMMAND_ACK_ID: u32 = 77;

/// One decoded inbound frame.
// Nearly every frame is a `Message`; boxing it would cost an allocation per frame.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Frame {
    /// A message of the dialect.
    Message {
        /// Sender and sequence.
        header: MavHeader,
        /// Wire version of the frame.
        version: MavlinkVersion,
        /// The message.
        msg: MavMessage,
    },
    /// A COMMAND_LONG or COMMAND_INT that could not be decoded (unknown command id or frame).
    UndecodableCommand {
        /// Sender and sequence.
        header: MavHeader,
        /// The raw command id.
        command: u16,
        /// Addressed system.
        target_system: u8,
        /// Addressed component.
        target_component: u8,
        /// True when the dialect knows the command id (so the fault is another field).
        known_command: bool,
    },
    /// A MISSION_ITEM_INT that could not be decoded (unknown command id, frame or mission type).
    UndecodableMissionItem {
        /// Sender and sequence.
        header: MavHeader,
        /// The item's sequence number.
        seq: u16,
        /// The raw command id.
        command: u16,
        /// The raw frame.
        frame: u8,
        /// The raw mission type.
        mission_type: u8,
        /// Addressed system.
        target_system: u8,
        /// Addressed component.
        target_component: u8,
        /// True when the dialect knows the command id.
        known_command: bool,
        /// True when the dialect knows the frame.
        known_frame: bool,
    },
    /// A PARAM_SET whose param_type is not a MAV_PARAM_TYPE (answered as a type mismatch).
    UndecodableParamSet {
        /// Sender and sequence.
        header: MavHeader,
        /// The parameter's name, as sent (16 bytes, NUL-padded or not).
        param_id: [u8; 16],
        /// Addressed system.
        target_system: u8,
        /// Addressed component.
        target_component: u8,
    },
    /// A MISSION_REQUEST_LIST, MISSION_COUNT, MISSION_CLEAR_ALL or MISSION_REQUEST_INT whose
    /// mission_type is not a MAV_MISSION_TYPE (answered MAV_MISSION_UNSUPPORTED).
    UndecodableMissionRequest {
        /// Sender and sequence.
        header: MavHeader,
        /// Addressed system.
        target_system: u8,
        /// Addressed component.
        target_component: u8,
    },
    /// A CRC-valid frame of a known message whose payload does not decode.
    Malformed {
        /// Message id.
        msg_id: u32,
    },
}

impl Frame {
    /// The (system, component) an undecodable frame is addressed to, read from its raw
    /// payload (None for decoded messages, whose targets the message itself carries).
    pub fn raw_target(&self) -> Option<(u8, u8)> {
        match self {
            Frame::UndecodableCommand {
                target_system,
                target_component,
                ..
            }
            | Frame::UndecodableMissionItem {
                target_system,
                target_component,
                ..
            }
            | Frame::UndecodableParamSet {
                target_system,
                target_component,
                ..
            }
            | Frame::UndecodableMissionRequest {
                target_system,
                target_component,
                ..
            } => Some((*target_system, *target_component)),
            Frame::Message { .. } | Frame::Malformed { .. } => None,
        }
    }

    /// The system the frame is addressed to (0 = broadcast or no target field).
    pub fn target_system(&self) -> u8 {
        match self {
            Frame::Message { msg, .. } => msg.target_system_id().unwrap_or(0),
            Frame::UndecodableCommand { target_system, .. }
            | Frame::UndecodableMissionItem { target_system, .. }
            | Frame::UndecodableParamSet { target_system, .. }
            | Frame::UndecodableMissionRequest { target_system, .. } => *target_system,
            Frame::Malformed { .. } => 0,
        }
    }
}

/// A byte queue that mavlink-core's reader pulls from.
#[derive(Default)]
struct Feed {
    bytes: Vec<u8>,
    pos: usize,
}

impl Read for Feed {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = (self.bytes.len() - self.pos).min(buf.len());
        buf[..n].copy_from_slice(&self.bytes[self.pos..self.pos + n]);
        self.pos += n;
        if self.pos == self.bytes.len() {
            self.bytes.clear();
            self.pos = 0;
        }
        Ok(n)
    }
}

/// Frames MAVLink from a byte stream that arrives in arbitrary pieces.
pub struct Decoder {
    reader: MavlinkReader<Feed>,
    last_raw: Vec<u8>,
    last_signature: Option<Signature>,
}

impl Default for Decoder {
    fn default() -> Self {
        Decoder::new()
    }
}

impl Decoder {
    /// A decoder with nothing buffered.
    pub fn new() -> Decoder {
        Decoder {
            reader: MavlinkReader::with_capacity(4096, Feed::default()),
            last_raw: Vec::new(),
            last_signature: None,
        }
    }

    /// The bytes of the frame `next_frame` returned last (for telemetry logs).
    pub fn last_raw(&self) -> &[u8] {
        &self.last_raw
    }

    /// The signature block of the frame `next_frame` returned last, if it was signed.
    pub fn last_signature(&mut self) -> Option<Signature> {
        self.last_signature.take()
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.reader.get_mut().bytes.extend_from_slice(bytes);
    }

    /// Appends one whole datagram, after which nothing more of it will come.
    ///
    /// The framing rule: after a bad length or CRC the framer scans again from the byte after
    /// the false start marker, and a datagram's end ends any partial frame. A false marker
    /// near the end announces more bytes than the datagram has left, and the framer would
    /// wait for them and hold back the valid frames after the marker; so zeros follow the
    /// datagram, enough for the longest frame: they hold no start marker, so they begin no
    /// frame of their own; they complete every false candidate that starts in the datagram,
    /// which fails its CRC (as any garbage does, but for a 1 in 65,536 chance), and framing
    /// resumes inside it.
    pub fn push_datagram(&mut self, bytes: &[u8]) {
        self.push(bytes);
        self.push(&[0; mavlink_core::consts::MAX_FRAME_SIZE]);
    }

    /// The next complete frame, or None when more bytes are needed. Garbage and frames with a
    /// bad CRC or an unknown message id are skipped by the framer.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            match self.reader.read_any_raw_message::<MavMessage>() {
                Ok(raw) => {
                    self.last_raw.clear();
                    self.last_raw.extend_from_slice(match &raw {
                        MAVLinkMessageRaw::V1(m) => m.raw_bytes(),
                        MAVLinkMessageRaw::V2(m) => m.raw_bytes(),
                    });
                    self.last_signature = match &raw {
                        MAVLinkMessageRaw::V1(_) => None,
                        MAVLinkMessageRaw::V2(m) => Signature::of(m),
                    };
                    return Some(decode(&raw));
                }
                Err(MessageReadError::Io(_)) => return None,
                // The framer reports unparseable candidates; keep looking.
                Err(MessageReadError::Parse(_)) => continue,
            }
        }
    }
}

fn decode(raw: &MAVLinkMessageRaw) -> Frame {
    let header = MavHeader {
        system_id: raw.system_id(),
        component_id: raw.component_id(),
        sequence: raw.sequence(),
    };
    let id = raw.message_id();
    match MavMessage::parse(raw.version(), id, raw.payload()) {
        Ok(msg) => Frame::Message {
            header,
            version: raw.version(),
            msg,
        },
        Err(_) if id == COMMAND_LONG_ID || id == COMMAND_INT_ID => {
            // Both messages keep command, target_system, target_component at bytes 28..32
            // (after their 28 bytes of 4-byte fields); MAVLink 2 trims trailing zeros.
            let mut p = [0u8; 35];
            let n = raw.payload().len().min(p.len());
            p[..n].copy_from_slice(&raw.payload()[..n]);
            let command = u16::from_le_bytes([p[28], p[29]]);
            Frame::UndecodableCommand {
                header,
                command,
                target_system: p[30],
                target_component: p[31],
                known_command: MavCmd::from_u16(command).is_some(),
            }
        }
        Err(_) if id == MISSION_ITEM_INT_ID => {
            // Wire order: param1..4, x, y, z (28 bytes), seq u16, command u16, target_system,
            // target_component, frame, current, autocontinue, mission_type (extension).
            let mut p = [0u8; 38];
            let n = raw.payload().len().min(p.len());
            p[..n].copy_from_slice(&raw.payload()[..n]);
            let command = u16::from_le_bytes([p[30], p[31]]);
            Frame::UndecodableMissionItem {
                header,
                seq: u16::from_le_bytes([p[28], p[29]]),
                command,
                frame: p[34],
                mission_type: p[37],
                target_system: p[32],
                target_component: p[33],
                known_command: MavCmd::from_u16(command).is_some(),
                known_frame: MavFrame::from_u8(p[34]).is_some(),
            }
        }
        Err(_) if id == PARAM_SET_ID => {
            // Wire order: param_value f32, target_system, target_component, param_id[16],
            // param_type.
            let mut p = [0u8; 23];
            let n = raw.payload().len().min(p.len());
            p[..n].copy_from_slice(&raw.payload()[..n]);
            let mut param_id = [0u8; 16];
            param_id.copy_from_slice(&p[6..22]);
            Frame::UndecodableParamSet {
                header,
                param_id,
                target_system: p[4],
                target_component: p[5],
            }
        }
        Err(_)
            if matches!(
                id,
                MISSION_REQUEST_LIST_ID
                    | MISSION_COUNT_ID
                    | MISSION_CLEAR_ALL_ID
                    | MISSION_REQUEST_INT_ID
            ) =>
        {
            // The targets follow a u16 (count or seq) in MISSION_COUNT and
            // MISSION_REQUEST_INT, and open the payload of the other two.
            let at = if matches!(id, MISSION_COUNT_ID | MISSION_REQUEST_INT_ID) {
                2
            } else {
                0
            };
            let mut p = [0u8; 4];
            let n = raw.payload().len().min(p.len());
            p[..n].copy_from_slice(&raw.payload()[..n]);
            Frame::UndecodableMissionRequest {
                header,
                target_system: p[at],
                target_component: p[at + 1],
            }
        }
        Err(_) => Frame::Malformed { msg_id: id },
    }
}

/// Encodes `msg` as a MAVLink 2 frame from `header`, appending to `out`.
pub fn encode(out: &mut Vec<u8>, header: MavHeader, msg: &MavMessage) {
    // Writing into a Vec cannot fail.
    let _ = mavlink_core::write_v2_msg(out, header, msg);
}

/// Encodes a COMMAND_ACK for a command id the dialect does not know, appending to `out`.
pub fn encode_raw_command_ack(
    out: &mut Vec<u8>,
    header: MavHeader,
    command: u16,
    result: MavResult,
    target_system: u8,
    target_component: u8,
) {
    // Payload in wire order: command u16, result u8, progress u8, result_param2 i32,
    // target_system u8, target_component u8.
    let mut payload = [0u8; 10];
    payload[0..2].copy_from_slice(&command.to_le_bytes());
    payload[2] = result as u8;
    payload[8] = target_system;
    payload[9] = target_component;
    let mut len = payload.len();
    while len > 1 && payload[len - 1] == 0 {
        len -= 1;
    }
    let start = out.len();
    out.extend_from_slice(&[
        mavlink_core::MAV_STX_V2,
        len as u8,
        0,
        0,
        header.sequence,
        header.system_id as u8,
        header.component_id,
        COMMAND_ACK_ID as u8,
        0,
        0,
    ]);
    out.extend_from_slice(&payload[..len]);
    let crc = mavlink_core::calculate_crc(&out[start + 1..], MavMessage::extra_crc(COMMAND_ACK_ID));
    out.extend_from_slice(&crc.to_le_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::dialect::HEARTBEAT_DATA;

    fn header() -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 7,
        }
    }

    fn heartbeat_frame() -> Vec<u8> {
        let mut b = Vec::new();
        encode(
            &mut b,
            header(),
            &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        );
        b
    }

    fn count_frames(d: &mut Decoder, bytes: &[u8], chunk: usize) -> usize {
        let mut seen = 0;
        for c in bytes.chunks(chunk) {
            d.push(c);
            while let Some(f) = d.next_frame() {
                assert!(matches!(
                    f,
                    Frame::Message {
                        msg: MavMessage::HEARTBEAT(_),
                        ..
                    }
                ));
                seen += 1;
            }
        }
        seen
    }

    #[test]
    fn frames_split_across_pushes_and_between_garbage_decode() {
        // Garbage, including a short false start marker, between two frames.
        let mut bytes = vec![0x55, 0x13, 0xfd, 0x01, 0x02];
        bytes.extend(heartbeat_frame());
        bytes.extend_from_slice(&[0x00, 0xfd, 0x00, 0x07]);
        bytes.extend(heartbeat_frame());
        assert_eq!(count_frames(&mut Decoder::new(), &bytes, 5), 2);
    }

    #[test]
    fn a_false_long_frame_start_resyncs_once_enough_bytes_arrive() {
        // A MAVLink 1 marker announcing a 253-byte payload swallows what follows until the
        // candidate is complete and fails its CRC; framing then resumes inside it.
        let mut bytes = vec![0xfe, 0xfd];
        for _ in 0..30 {
            bytes.extend(heartbeat_frame());
        }
        let seen = count_frames(&mut Decoder::new(), &bytes, 7);
        assert!((28..=30).contains(&seen), "{seen}");
    }

    #[test]
    fn in_a_datagram_a_false_start_reaching_past_its_end_holds_back_nothing() {
        // MAVLink 1 and 2 markers whose announced lengths reach past the datagram's end.
        for start in [
            &[0xfe, 0xfd][..],
            &[0xfd, 0xff, 0x00],
            &[0x00, 0x13, 0xfd, 0xf0, 0x01],
        ] {
            let mut bytes = start.to_vec();
            for _ in 0..3 {
                bytes.extend(heartbeat_frame());
            }
            let mut d = Decoder::new();
            d.push(&bytes);
            assert!(
                d.next_frame().is_none(),
                "{start:?}: a stream waits for the rest"
            );
            let mut d = Decoder::new();
            d.push_datagram(&bytes);
            let mut seen = 0;
            while let Some(f) = d.next_frame() {
                assert!(matches!(f, Frame::Message { .. }), "{start:?}");
                assert_eq!(d.last_raw(), &heartbeat_frame()[..]);
                seen += 1;
            }
            assert_eq!(seen, 3, "{start:?}");
        }
    }

    #[test]
    fn a_false_start_of_any_length_anywhere_in_a_datagram_loses_no_frame_of_it_or_the_next() {
        let frames: Vec<Vec<u8>> = (0..4).map(|_| heartbeat_frame()).collect();
        let frame_len = frames[0].len();
        for marker in [mavlink_core::MAV_STX, mavlink_core::MAV_STX_V2] {
            for len in 0..=255u8 {
                // The false start before the first frame, between two, and at the very end.
                for at in [0, 2, 4] {
                    let mut bytes = Vec::new();
                    for (k, f) in frames.iter().enumerate() {
                        if k == at {
                            bytes.extend([marker, len]);
                        }
                        bytes.extend(f);
                    }
                    if at == frames.len() {
                        bytes.extend([marker, len]);
                    }
                    let mut d = Decoder::new();
                    d.push_datagram(&bytes);
                    // The next datagram is framed whole as well.
                    d.push_datagram(&frames[0]);
                    let mut seen = 0;
                    while let Some(f) = d.next_frame() {
                        assert!(matches!(f, Frame::Message { .. }));
                        assert_eq!(d.last_raw().len(), frame_len);
                        seen += 1;
                    }
                    assert_eq!(
                        seen,
                        frames.len() + 1,
                        "marker {marker:#x} len {len} at {at}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_corrupted_crc_is_dropped() {
        let mut bytes = Vec::new();
        encode(
            &mut bytes,
            header(),
            &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        );
        let last = bytes.len() - 1;
        bytes[last] ^= 0xff;
        let mut d = Decoder::new();
        d.push(&bytes);
        assert!(d.next_frame().is_none());
    }

    #[test]
    fn the_raw_ack_decodes_as_a_command_ack() {
        let mut bytes = Vec::new();
        encode_raw_command_ack(
            &mut bytes,
            header(),
            16,
            MavResult::MAV_RESULT_UNSUPPORTED,
            255,
            190,
        );
        let mut d = Decoder::new();
        d.push(&bytes);
        match d.next_frame() {
            Some(Frame::Message {
                msg: MavMessage::COMMAND_ACK(a),
                ..
            }) => {
                assert_eq!(a.command, MavCmd::MAV_CMD_NAV_WAYPOINT);
                assert_eq!(a.result, MavResult::MAV_RESULT_UNSUPPORTED);
                assert_eq!((a.target_system, a.target_component), (255, 190));
            }
            other => panic!("{other:?}"),
        }
    }

    /// A MISSION_ITEM_INT frame with its command and frame bytes replaced (CRC recomputed).
    fn mission_item_with(command: u16, frame: u8) -> Vec<u8> {
        use crate::mavlink::dialect::{MISSION_ITEM_INT_DATA, MavFrame, MavMissionType};
        let item = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            param1: 1.0,
            param2: 2.0,
            param3: 3.0,
            param4: 4.0,
            x: 5,
            y: 6,
            z: 7.0,
            seq: 9,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            current: 0,
            autocontinue: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
        });
        let mut b = Vec::new();
        encode(&mut b, header(), &item);
        let len = usize::from(b[1]);
        b[10 + 30..10 + 32].copy_from_slice(&command.to_le_bytes());
        b[10 + 34] = frame;
        let crc = mavlink_core::calculate_crc(
            &b[1..10 + len],
            MavMessage::extra_crc(MISSION_ITEM_INT_ID),
        );
        b[10 + len..10 + len + 2].copy_from_slice(&crc.to_le_bytes());
        b
    }

    #[test]
    fn a_mission_item_with_an_unknown_command_or_frame_is_still_read() {
        let mut d = Decoder::new();
        d.push(&mission_item_with(60_000, 3));
        match d.next_frame() {
            Some(Frame::UndecodableMissionItem {
                seq,
                command,
                frame,
                mission_type,
                target_system,
                known_command,
                known_frame,
                ..
            }) => {
                assert_eq!((seq, command, frame, mission_type), (9, 60_000, 3, 1));
                assert_eq!(target_system, 1);
                assert!(!known_command && known_frame);
            }
            other => panic!("{other:?}"),
        }
        d.push(&mission_item_with(16, 99));
        assert!(matches!(
            d.next_frame(),
            Some(Frame::UndecodableMissionItem {
                known_command: true,
                known_frame: false,
                ..
            })
        ));
    }
}
