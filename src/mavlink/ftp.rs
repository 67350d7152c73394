//! MAVLink FTP: every request is refused at once, so clients fall back to the parameter and
//! mission protocols without waiting for a timeout.

use super::dialect::*;

/// FTP opcode of a negative acknowledgement.
const OP_NAK: u8 = 129;
/// FTP error code: file not found.
const ERR_FILE_NOT_FOUND: u8 = 10;

/// The NAK answering FTP request `req` from `from`.
pub fn nak(req: &FILE_TRANSFER_PROTOCOL_DATA, from: (u8, u8)) -> MavMessage {
    // Payload: seq u16, session u8, opcode u8, size u8, req_opcode u8, burst u8, pad u8,
    // offset u32, data.
    let seq = u16::from_le_bytes([req.payload[0], req.payload[1]]).wrapping_add(1);
    let mut payload = [0u8; 251];
    payload[0..2].copy_from_slice(&seq.to_le_bytes());
    payload[2] = req.payload[2];
    payload[3] = OP_NAK;
    payload[4] = 1;
    payload[5] = req.payload[3];
    payload[12] = ERR_FILE_NOT_FOUND;
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: from.0,
        target_component: from.1,
        payload,
    })
}
