//! What a ground station sends, for driving a node without a socket: the benchmarks, the
//! fuzz harness and the microservices' tests build their inbound frames here.

use super::codec::Frame;
use super::dialect::mavlink_core::{MavHeader, MavlinkVersion};
use super::dialect::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavState,
    MavType,
};
use super::mode::px4_main_sub;
use crate::vehicle::FlightMode;

/// The ground station's system and component id.
pub const GCS: (u8, u8) = (255, 190);

/// The header of a frame from `from` (system, component), sequence 0.
pub fn header(from: (u8, u8)) -> MavHeader {
    MavHeader {
        system_id: u32::from(from.0),
        component_id: from.1,
        sequence: 0,
    }
}

/// `msg` as a MAVLink 2 frame from `from` (system, component), as [`super::Node::handle`]
/// takes it.
pub fn frame_from(from: (u8, u8), msg: MavMessage) -> Frame {
    Frame::Message {
        header: header(from),
        version: MavlinkVersion::V2,
        msg,
    }
}

/// `msg` as a MAVLink 2 frame from the ground station ([`GCS`]).
pub fn frame(msg: MavMessage) -> Frame {
    frame_from(GCS, msg)
}

/// A ground station's HEARTBEAT.
pub fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// COMMAND_LONG `command` with `p` as param1…param7, to vehicle 1's autopilot.
pub fn command_long(command: MavCmd, p: [f32; 7]) -> MavMessage {
    command_long_to((1, 1), command, p)
}

/// COMMAND_LONG `command` with `p` as param1…param7, to `target` (system, component).
pub fn command_long_to(target: (u8, u8), command: MavCmd, p: [f32; 7]) -> MavMessage {
    let [param1, param2, param3, param4, param5, param6, param7] = p;
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1,
        param2,
        param3,
        param4,
        param5,
        param6,
        param7,
        command,
        target_system: target.0,
        target_component: target.1,
        confirmation: 0,
    })
}

/// Arm (`true`) or disarm.
pub fn arm(on: bool) -> MavMessage {
    let p1 = if on { 1.0 } else { 0.0 };
    command_long(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [p1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// Take off to MIS_TAKEOFF_ALT (no altitude given).
pub fn takeoff() -> MavMessage {
    let nan = f32::NAN;
    command_long(
        MavCmd::MAV_CMD_NAV_TAKEOFF,
        [0.0, 0.0, 0.0, nan, nan, nan, nan],
    )
}

/// MAV_CMD_DO_SET_MODE to `mode`, by its PX4 main and sub mode numbers.
pub fn flight_mode(mode: FlightMode) -> MavMessage {
    let (main, sub) = px4_main_sub(mode);
    set_mode(main, sub)
}

/// MAV_CMD_DO_SET_MODE to PX4 main mode `main`, sub mode `sub`, whatever they are (the fuzz
/// seeds send unknown ones too).
pub fn set_mode(main: u8, sub: u8) -> MavMessage {
    command_long(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [1.0, f32::from(main), f32::from(sub), 0.0, 0.0, 0.0, 0.0],
    )
}

/// MAV_CMD_DO_REPOSITION (a goto) to latitude and longitude in degrees and altitude AMSL in
/// metres, at the default speed and keeping the heading.
pub fn reposition(lat_deg: f64, lon_deg: f64, alt_amsl_m: f64) -> MavMessage {
    let nan = f32::NAN;
    command_long(
        MavCmd::MAV_CMD_DO_REPOSITION,
        [
            nan,
            nan,
            nan,
            nan,
            lat_deg as f32,
            lon_deg as f32,
            alt_amsl_m as f32,
        ],
    )
}
