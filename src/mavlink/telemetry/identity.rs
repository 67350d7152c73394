//! Who the vehicle is and what mode it is in: HEARTBEAT, CURRENT_MODE, AVAILABLE_MODES,
//! AUTOPILOT_VERSION and PROTOCOL_VERSION.

use super::{Build, Sources, Stream};
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{
    AUTOPILOT_VERSION_DATA, AVAILABLE_MODES_DATA, CURRENT_MODE_DATA, HEARTBEAT_DATA, MavAutopilot,
    MavMessage, MavModeFlag, MavModeProperty, MavProtocolCapability, MavStandardMode, MavState,
    MavType, PROTOCOL_VERSION_DATA,
};
use crate::mavlink::mode::{SELECTABLE, px4_custom_mode};
use crate::vehicle::px4_mode::px4_mode;
use crate::vehicle::{AutoMode, Autopilot, FlightMode};

/// HEARTBEAT, at 1 Hz whatever is asked.
pub const HEARTBEAT: Stream = Stream {
    id: HEARTBEAT_DATA::ID,
    default_hz: Some(1.0),
    group: None,
    build: Build::State(|src| Some(heartbeat(src.ap))),
};

/// CURRENT_MODE, off until asked.
pub const CURRENT_MODE: Stream = Stream {
    id: CURRENT_MODE_DATA::ID,
    default_hz: Some(0.0),
    group: None,
    build: Build::State(current_mode),
};

/// AUTOPILOT_VERSION, on request.
pub const AUTOPILOT_VERSION: Stream = Stream {
    id: AUTOPILOT_VERSION_DATA::ID,
    default_hz: None,
    group: None,
    build: Build::State(|_| Some(autopilot_version())),
};

/// PROTOCOL_VERSION, on request.
pub const PROTOCOL_VERSION: Stream = Stream {
    id: PROTOCOL_VERSION_DATA::ID,
    default_hz: None,
    group: None,
    build: Build::State(|_| Some(protocol_version())),
};

/// AVAILABLE_MODES, on request: param2 is the mode index (0 = all).
pub const AVAILABLE_MODES: Stream = Stream {
    id: AVAILABLE_MODES_DATA::ID,
    default_hz: None,
    group: None,
    build: Build::Indexed(available_modes),
};

/// The HEARTBEAT's base mode: custom mode on, the flags PX4 gives the mode for a
/// multicopter (`get_mavlink_navigation_mode`; the kind of each mode is in the mode table),
/// and armed.
pub fn base_mode(ap: &Autopilot) -> MavModeFlag {
    let mut m = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mode_flags(ap.mode());
    if ap.armed() {
        m |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    m
}

/// The flags that say what kind of mode `mode` is.
fn mode_flags(mode: FlightMode) -> MavModeFlag {
    let kind = px4_mode(mode).kind;
    let mut flags = MavModeFlag::empty();
    for (on, flag) in [
        (
            kind.manual_input,
            MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
        ),
        (
            kind.stabilized,
            MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED,
        ),
        (kind.guided, MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED),
        (kind.auto, MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED),
    ] {
        if on {
            flags |= flag;
        }
    }
    flags
}

/// HEARTBEAT: PX4 identity, mode and state.
pub fn heartbeat(ap: &Autopilot) -> MavMessage {
    let system_status = if ap.diverged().is_some() {
        MavState::MAV_STATE_EMERGENCY
    } else if ap.in_failsafe() || !ap.failures().none() {
        MavState::MAV_STATE_CRITICAL
    } else if ap.armed() {
        MavState::MAV_STATE_ACTIVE
    } else {
        MavState::MAV_STATE_STANDBY
    };
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: px4_custom_mode(ap.mode()),
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base_mode(ap),
        system_status,
        mavlink_version: 3,
    })
}

fn current_mode(src: &Sources<'_>) -> Option<MavMessage> {
    let mode = src.ap.mode();
    Some(MavMessage::CURRENT_MODE(CURRENT_MODE_DATA {
        custom_mode: px4_custom_mode(mode),
        intended_custom_mode: px4_custom_mode(mode),
        standard_mode: standard_mode(mode),
    }))
}

/// The MAVLink standard mode closest to `mode`.
pub fn standard_mode(mode: FlightMode) -> MavStandardMode {
    match mode {
        FlightMode::PosCtl => MavStandardMode::MAV_STANDARD_MODE_POSITION_HOLD,
        FlightMode::AltCtl => MavStandardMode::MAV_STANDARD_MODE_ALTITUDE_HOLD,
        FlightMode::Orbit => MavStandardMode::MAV_STANDARD_MODE_ORBIT,
        FlightMode::Auto(AutoMode::Mission) => MavStandardMode::MAV_STANDARD_MODE_MISSION,
        FlightMode::Auto(AutoMode::Rtl) => MavStandardMode::MAV_STANDARD_MODE_SAFE_RECOVERY,
        FlightMode::Auto(AutoMode::Land) => MavStandardMode::MAV_STANDARD_MODE_LAND,
        FlightMode::Auto(AutoMode::Takeoff) => MavStandardMode::MAV_STANDARD_MODE_TAKEOFF,
        _ => MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD,
    }
}

/// PROTOCOL_VERSION: MAVLink 2, and 1 understood.
pub fn protocol_version() -> MavMessage {
    MavMessage::PROTOCOL_VERSION(PROTOCOL_VERSION_DATA {
        version: 200,
        min_version: 100,
        max_version: 200,
        spec_version_hash: [0; 8],
        library_version_hash: [0; 8],
    })
}

/// AUTOPILOT_VERSION with the capabilities clients look for.
pub fn autopilot_version() -> MavMessage {
    let caps = MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2;
    // Version 1.15.0, type OFFICIAL (255): QGroundControl's PX4 plugin wants at least 1.4.1.
    let sw = (1u32 << 24) | (15 << 16) | 255;
    let mut custom = [0u8; 8];
    custom.copy_from_slice(b"svquad\0\0");
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: caps,
        uid: 0x5351_5541_4400_0001,
        flight_sw_version: sw,
        middleware_sw_version: sw,
        os_sw_version: 0,
        board_version: 0,
        vendor_id: 0,
        product_id: 0,
        flight_custom_version: custom,
        middleware_custom_version: [0; 8],
        os_custom_version: [0; 8],
        uid2: [0; 18],
    })
}

/// AVAILABLE_MODES: one mode (`index` 1…n) or all of them (`index` 0); None for any other
/// index.
fn available_modes(index: f32) -> Option<Vec<MavMessage>> {
    let n = SELECTABLE.len();
    let one = |i: usize| {
        let m = SELECTABLE[i];
        let name = px4_mode(m).name;
        let mut bytes = [0u8; 35];
        bytes[..name.len()].copy_from_slice(name.as_bytes());
        MavMessage::AVAILABLE_MODES(AVAILABLE_MODES_DATA {
            custom_mode: px4_custom_mode(m),
            properties: MavModeProperty::empty(),
            number_modes: n as u8,
            mode_index: (i + 1) as u8,
            standard_mode: standard_mode(m),
            mode_name: bytes.into(),
        })
    };
    if !index.is_finite() || index < 0.0 {
        return None;
    }
    let i = index as usize;
    if i == 0 {
        Some((0..n).map(one).collect())
    } else if i <= n {
        Some(vec![one(i - 1)])
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_mode_has_the_flags_px4_gives_it() {
        // PX4's get_mavlink_navigation_mode for a multicopter, as numbers: MANUAL_INPUT 64,
        // STABILIZE 16, GUIDED 8, AUTO 4 (CUSTOM_MODE 1 and SAFETY_ARMED 128 come on top).
        let px4 = [
            (FlightMode::Manual, 64 | 16),
            (FlightMode::Acro, 64),
            (FlightMode::Stabilized, 64 | 16),
            (FlightMode::AltCtl, 64 | 16),
            (FlightMode::PosCtl, 64 | 16 | 8),
            (FlightMode::Offboard, 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Takeoff), 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Loiter), 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Mission), 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Rtl), 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Land), 4 | 16 | 8),
        ];
        for (mode, bits) in px4 {
            assert_eq!(mode_flags(mode).bits(), bits, "{mode:?}");
        }
    }

    #[test]
    fn available_modes_answers_index_0_with_all_and_refuses_past_the_last() {
        let n = SELECTABLE.len();
        assert_eq!(available_modes(0.0).map(|v| v.len()), Some(n));
        assert_eq!(available_modes(n as f32).map(|v| v.len()), Some(1));
        assert!(available_modes(n as f32 + 1.0).is_none());
        assert!(available_modes(-1.0).is_none());
        assert!(available_modes(f32::NAN).is_none());
    }
}
