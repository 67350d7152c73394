//! MAVLink FTP: the vehicle has no file system to offer, and says so at once, in the
//! protocol's own terms, so clients fall back to the parameter and mission protocols without
//! waiting for a timeout.

use super::dialect::{FILE_TRANSFER_PROTOCOL_DATA, MavMessage};

/// FTP opcodes (the MAVLink FTP specification's table).
mod op {
    pub const TERMINATE_SESSION: u8 = 1;
    pub const RESET_SESSIONS: u8 = 2;
    pub const LIST_DIRECTORY: u8 = 3;
    pub const OPEN_FILE_RO: u8 = 4;
    pub const READ_FILE: u8 = 5;
    pub const CREATE_FILE: u8 = 6;
    pub const WRITE_FILE: u8 = 7;
    pub const REMOVE_FILE: u8 = 8;
    pub const CREATE_DIRECTORY: u8 = 9;
    pub const REMOVE_DIRECTORY: u8 = 10;
    pub const OPEN_FILE_WO: u8 = 11;
    pub const TRUNCATE_FILE: u8 = 12;
    pub const RENAME: u8 = 13;
    pub const CALC_FILE_CRC32: u8 = 14;
    pub const BURST_READ_FILE: u8 = 15;
    pub const ACK: u8 = 128;
    pub const NAK: u8 = 129;
}

/// FTP error codes.
mod err {
    pub const INVALID_SESSION: u8 = 4;
    pub const UNKNOWN_COMMAND: u8 = 7;
    pub const FILE_PROTECTED: u8 = 9;
    pub const FILE_NOT_FOUND: u8 = 10;
}

/// The answer to FTP request `req` from `from`: an ACK of a session reset (there are no
/// sessions), a NAK saying why anything else cannot be done, and nothing at all for an ACK or
/// NAK, which are answers themselves.
pub fn reply(req: &FILE_TRANSFER_PROTOCOL_DATA, from: (u8, u8)) -> Option<MavMessage> {
    // Payload: seq u16, session u8, opcode u8, size u8, req_opcode u8, burst u8, pad u8,
    // offset u32, data.
    let opcode = req.payload[3];
    let answer = match opcode {
        op::ACK | op::NAK => return None,
        op::RESET_SESSIONS => None,
        // No session was ever opened.
        op::TERMINATE_SESSION | op::READ_FILE | op::BURST_READ_FILE | op::WRITE_FILE => {
            Some(err::INVALID_SESSION)
        }
        op::LIST_DIRECTORY | op::OPEN_FILE_RO | op::CALC_FILE_CRC32 | op::REMOVE_FILE => {
            Some(err::FILE_NOT_FOUND)
        }
        op::CREATE_FILE
        | op::CREATE_DIRECTORY
        | op::REMOVE_DIRECTORY
        | op::OPEN_FILE_WO
        | op::TRUNCATE_FILE
        | op::RENAME => Some(err::FILE_PROTECTED),
        _ => Some(err::UNKNOWN_COMMAND),
    };
    let seq = u16::from_le_bytes([req.payload[0], req.payload[1]]).wrapping_add(1);
    let mut payload = [0u8; 251];
    payload[0..2].copy_from_slice(&seq.to_le_bytes());
    payload[2] = req.payload[2];
    payload[5] = opcode;
    match answer {
        None => payload[3] = op::ACK,
        Some(code) => {
            payload[3] = op::NAK;
            payload[4] = 1;
            payload[12] = code;
        }
    }
    Some(MavMessage::FILE_TRANSFER_PROTOCOL(
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: from.0,
            target_component: from.1,
            payload,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(opcode: u8) -> FILE_TRANSFER_PROTOCOL_DATA {
        let mut payload = [0u8; 251];
        payload[0..2].copy_from_slice(&41u16.to_le_bytes());
        payload[2] = 3;
        payload[3] = opcode;
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: 1,
            payload,
        }
    }

    /// (opcode, size, req_opcode, error) of the answer to `opcode`, or None for no answer.
    fn answer(opcode: u8) -> Option<(u8, u8, u8, u8)> {
        reply(&request(opcode), (255, 190)).map(|m| {
            let MavMessage::FILE_TRANSFER_PROTOCOL(f) = m else {
                panic!("not FTP")
            };
            assert_eq!(u16::from_le_bytes([f.payload[0], f.payload[1]]), 42);
            assert_eq!(
                (f.payload[2], f.target_system, f.target_component),
                (3, 255, 190)
            );
            (f.payload[3], f.payload[4], f.payload[5], f.payload[12])
        })
    }

    #[test]
    fn each_request_is_answered_in_the_protocols_terms_and_answers_are_not() {
        assert_eq!(answer(op::ACK), None);
        assert_eq!(answer(op::NAK), None);
        assert_eq!(
            answer(op::RESET_SESSIONS),
            Some((op::ACK, 0, op::RESET_SESSIONS, 0))
        );
        for (opcode, code) in [
            (op::TERMINATE_SESSION, err::INVALID_SESSION),
            (op::READ_FILE, err::INVALID_SESSION),
            (op::OPEN_FILE_RO, err::FILE_NOT_FOUND),
            (op::LIST_DIRECTORY, err::FILE_NOT_FOUND),
            (op::CREATE_FILE, err::FILE_PROTECTED),
            (op::RENAME, err::FILE_PROTECTED),
            (0, err::UNKNOWN_COMMAND),
            (99, err::UNKNOWN_COMMAND),
        ] {
            assert_eq!(answer(opcode), Some((op::NAK, 1, opcode, code)), "{opcode}");
        }
    }
}
